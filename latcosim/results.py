"""The results of a run as labelled tables that export themselves.

Files written by :meth:`Results.export` (a contract: names and units stay):

- ``errors.csv``: ``vehicle, index, l [m], e_lat [m], e_heading [rad], steer [rad],
  speed [m/s], t [s]`` on the common arc-length grid (the L2 window);
- ``trajectory.csv``: ``t, vehicle, index, x, y [m, C.G.], heading [rad], speed, steer, l,
  e_lat, e_heading`` every step, plus ``vy, r, off_road`` and the control law's columns
  (FF followers: ``e_lat_ref, e_heading_ref, curvature_ref`` against the recorded path;
  LFP: ``u_l, v2v_valid``);
- ``path.csv``: ``l, x, y, heading, curvature`` of the desired path (one lap on a circuit);
- ``summary.csv``: ``vehicle, index, l2_e_lat, l2_e, max_abs_e_lat, ratio_e_lat, ratio_e``;
- ``events.csv``: ``t, l, vehicle, kind, detail`` (cut-ins, collisions, fallbacks, lane
  departures, members that left: :mod:`latcosim.events`), counts per kind in ``meta.json``;
- ``meta.json``: resolved config, versions, window, verdict, ``complete``; and
  ``config.toml``, the resolved config, runnable again with ``latcosim run``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import tomli_w

from latcosim.exceptions import LatcosimError


@dataclass
class Results:
    """Tables and metadata of one run.

    Attributes
    ----------
    path, trajectory, errors, summary : DataFrame
        See the module docstring for the columns.
    meta : dict
        JSON-serialisable metadata (``config``, ``versions``, ``window``,
        ``string_stable``, ``complete``, ``message``, ...).
    """

    path: pd.DataFrame
    trajectory: pd.DataFrame
    errors: pd.DataFrame
    summary: pd.DataFrame
    meta: dict
    events: pd.DataFrame | None = None

    @property
    def complete(self) -> bool:
        """The run reached its planned end."""
        return bool(self.meta.get("complete", False))

    def export(self, directory: Path) -> Path:
        """Write every table and the metadata into ``directory`` (created if needed)."""
        directory = Path(directory)
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LatcosimError(f"cannot create results folder {directory}: {exc.strerror}") from None
        self.path.to_csv(directory / "path.csv", index=False)
        self.trajectory.to_csv(directory / "trajectory.csv", index=False)
        self.errors.to_csv(directory / "errors.csv", index=False)
        self.summary.to_csv(directory / "summary.csv", index=False)
        if self.events is not None:
            self.events.to_csv(directory / "events.csv", index=False)
        (directory / "meta.json").write_text(json.dumps(self.meta, indent=2, default=str) + "\n")
        (directory / "config.toml").write_bytes(tomli_w.dumps(self.meta["config"]).encode())
        return directory

    def report(self) -> str:
        """Human-readable per-vehicle L2 norms and the verdict."""
        lines = [self.summary.to_string(index=False, float_format=lambda v: f"{v:.4g}")]
        window = self.meta.get("window", {})
        if window:
            lines.append(f"window: l = {window['start']:.1f} .. {window['end']:.1f} m")
        stable = self.meta.get("string_stable")
        if stable is not None:
            lines.append(
                f"string stable: e_lat={str(stable['e_lat']).lower()} e={str(stable['e']).lower()}"
            )
        off_road = self.meta.get("off_road")
        if off_road:
            lines.append(f"off-road (|e_lat| > simulation.off_road_distance, or off SUMO's "
                         f"lanes for 1 s): {', '.join(off_road)}")
        if not self.complete:
            lines.append(f"INCOMPLETE: {self.meta.get('message', '')}")
        return "\n".join(lines)
