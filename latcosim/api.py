"""The Python API: :func:`run`, :func:`load`, :func:`analyze` and :func:`sweep` (exported
lazily by :mod:`latcosim`, so ``import latcosim`` stays light).

Example (in a notebook)::

    import latcosim
    r = latcosim.run("experiments/paper_lfp.toml", overrides={"platoon.vehicles": 8})
    r.summary                      # pandas: L2 norms and ratios per vehicle
    r.string_stable                # {"e_lat": True, "e": False}
    r.save("results/lfp_8")        # the CLI's results folder (CSV contract)
    same = latcosim.load("results/lfp_8")
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from latcosim.exceptions import LatcosimError

ConfigLike = "str | Path | dict | Config"


def _set(data: dict, key: str, value: Any) -> None:
    """Set dotted ``key`` (``"platoon.vehicles"``) in a raw config dict."""
    target = data
    parts = key.split(".")
    for part in parts[:-1]:
        target = target.setdefault(part, {})
        if not isinstance(target, dict):
            raise LatcosimError(f"override '{key}': '{part}' is not a section")
    target[parts[-1]] = value


def resolve_config(config, overrides: Mapping[str, Any] | None = None,
                   out: str | Path | None = None, require_road: bool = True):
    """A :class:`~latcosim.config.Config` from a TOML path, a raw dict (paths relative to
    the working directory) or a Config, with ``overrides`` (dotted keys to values) and
    ``out`` (the results folder) applied; checked as ``latcosim run`` checks it."""
    import copy

    from latcosim.config import run_config as configuration

    if isinstance(config, configuration.Config):
        data, base = configuration.to_dict(config), Path.cwd()
    elif isinstance(config, Mapping):
        data, base = copy.deepcopy(dict(config)), Path.cwd()
    elif isinstance(config, str | Path):
        path = Path(config)
        data, base = configuration.read_toml(path), path.resolve().parent
    elif config is None:
        data, base = {}, Path.cwd()
    else:
        raise LatcosimError(f"a config is a TOML path, a dict or a Config, not {type(config)}")
    for key, value in (overrides or {}).items():
        _set(data, key, list(value) if isinstance(value, tuple) else value)
    if out is not None:
        _set(data, "output.directory", str(Path(out).resolve()))
    return configuration.load(data, base, require_road=require_road)


class Run:
    """One co-simulation's results, in memory or read back from a results folder.

    Attributes
    ----------
    summary, errors, trajectory, events, path : pandas.DataFrame
        The tables of the results contract (README, "Results folder"): per-vehicle norms,
        errors on the arc-length grid, every step, events, the desired path.
        ``trajectory`` and ``errors`` are read (or joined) on first access.
    meta : dict
        ``meta.json``: resolved config, versions, window, verdicts, ``complete``, ...
    directory : Path or None
        The results folder it was saved to or loaded from.
    """

    def __init__(self, results=None, directory: Path | None = None):
        self._results = results
        self.directory = Path(directory) if directory is not None else None
        self._tables: dict[str, pd.DataFrame] = {}

    def __repr__(self) -> str:
        stable = self.string_stable
        where = f", {self.directory}" if self.directory else ""
        return (f"<latcosim.Run {len(self.summary)} vehicles, string stable e_lat="
                f"{stable.get('e_lat')} e={stable.get('e')}{where}>")

    def _table(self, name: str) -> pd.DataFrame:
        if self._results is not None:
            return getattr(self._results, name)
        if name not in self._tables:
            from latcosim.results.exports import table_file
            from latcosim.results.readback import read_table

            if name == "events" and not table_file(self.directory, name).is_file():
                self._tables[name] = pd.DataFrame(columns=["t", "l", "vehicle", "kind",
                                                           "detail"])
            else:  # a damaged table: one line naming the file (ResultsError)
                self._tables[name] = read_table(self.directory, name, rows=False)
        return self._tables[name]

    summary = property(lambda self: self._table("summary"), doc="Per-vehicle L2 norms.")
    errors = property(lambda self: self._table("errors"), doc="Errors on the l grid.")
    trajectory = property(lambda self: self._table("trajectory"), doc="Every step.")
    events = property(lambda self: self._table("events"), doc="Events (one row each).")
    path = property(lambda self: self._table("path"), doc="The desired path.")

    @property
    def meta(self) -> dict:
        """``meta.json`` as a dict."""
        if self._results is not None:
            return self._results.meta
        if "meta" not in self._tables:
            from latcosim.results.readback import read_meta

            self._tables["meta"] = read_meta(self.directory)
        return self._tables["meta"]

    @property
    def string_stable(self) -> dict[str, bool]:
        """The verdicts ``{"e_lat": bool, "e": bool}`` (Definition 1 over the window)."""
        return dict(self.meta.get("string_stable") or {})

    @property
    def complete(self) -> bool:
        """The run reached its planned end."""
        return bool(self.meta.get("complete", False))

    def report(self) -> str:
        """The text the CLI prints: norms, window, verdict."""
        from latcosim.results.tables import Results

        return Results(self.path, self.trajectory, self.errors, self.summary, self.meta,
                       self.events).report()

    def save(self, directory: str | Path) -> Path:
        """Write the results folder (the CLI's contract) into ``directory``."""
        from latcosim.results.tables import Results

        results = self._results or Results(self.path, self.trajectory, self.errors,
                                           self.summary, self.meta, self.events)
        self.directory = Path(results.export(Path(directory)))
        return self.directory

    def plot(self, out: str | Path | None = None, file_format: str = "png") -> list[Path]:
        """Write the figures (``latcosim plot``) into ``out`` (default: the results
        folder's ``figures/``); a run must be saved (or loaded) first."""
        from latcosim.results.plots import plot_results

        if self.directory is None:
            raise LatcosimError("save the run first (run.save(DIR)) or give run(..., out=DIR)")
        return plot_results(self.directory, out, file_format=file_format)


def run(config: ConfigLike, overrides: Mapping[str, Any] | None = None,
        out: str | Path | None = None, progress: bool = False) -> Run:
    """Run one co-simulation.

    Parameters
    ----------
    config : str, Path, dict or Config
        A TOML file (relative paths against its folder), a raw config dict (against the
        working directory) or a :class:`~latcosim.config.Config`.
    overrides : dict, optional
        Dotted keys to values, e.g. ``{"platoon.vehicles": 8, "controller.k_lp": [-0.05]}``
        (as ``--set``).
    out : str or Path, optional
        Write the results folder there, as ``latcosim run --out`` does (figures too when
        the config sets ``output.figures``); without it nothing is written.
    progress : bool
        Show the progress bar.

    Returns
    -------
    Run
        Its tables, metadata and verdicts. A run cut short (a time limit, Ctrl-C) has
        ``complete`` false and says why in ``meta["message"]``.
    """
    from latcosim.cosim import loop as cosim

    resolved = resolve_config(config, overrides, out)
    result = Run(cosim.run(resolved, progress=progress))
    if out is not None:
        result.save(resolved.output.directory)
        if resolved.output.figures and len(result.summary):
            result.plot()
    return result


def load(directory: str | Path) -> Run:
    """A results folder written by ``latcosim run`` (or :meth:`Run.save`) as a :class:`Run`."""
    from latcosim.results.readback import folder_of, read_meta

    directory = folder_of(Path(directory))
    run = Run(directory=directory)
    run._tables["meta"] = read_meta(directory)  # damaged or missing: one line naming it
    return run


def analyze(config: ConfigLike | None = None, overrides: Mapping[str, Any] | None = None
            ) -> dict:
    """``latcosim analyze`` as a dict: the closed loop, k_ff and the four string-stability
    cases (ff/lfp x e_lat/e) at ``platoon.speed`` for the config's vehicle and gains (no
    SUMO; no network needed). Other strategies give their baseline analysis."""
    resolved = resolve_config(config, overrides, require_road=False)
    strategy = resolved.controller.strategy
    if strategy not in ("ff", "lfp"):
        from latcosim.theory.baselines import analyze_baseline

        return analyze_baseline(strategy, resolved.vehicle, resolved.platoon.speed,
                                resolved.controller,
                                resolved.platoon.initial_spacing(resolved.vehicle.length),
                                resolved.platoon.vehicles)
    from latcosim.theory.analysis import analyze as analyze_config

    return analyze_config(resolved.vehicle, resolved.platoon.speed, resolved.controller)


class Sweep:
    """A sweep's outcome: ``summary`` (``sweep_summary.csv`` as a DataFrame), ``directory``,
    ``points``, ``exit_status`` and :meth:`run` to open a point's results."""

    def __init__(self, outcome):
        self.outcome = outcome
        self.points = outcome.points
        self.exit_status = outcome.exit_status
        self.directory = Path(outcome.summary).parent if outcome.summary else None

    @property
    def summary(self) -> pd.DataFrame:
        """One row per point and vehicle (README, "Sweeps")."""
        if self.outcome.summary is None:
            return pd.DataFrame()
        return pd.read_csv(self.outcome.summary)

    def run(self, hash_: str) -> Run:
        """The results of the point with this hash."""
        point = next((p for p in self.points if p.hash == hash_), None)
        if point is None:
            raise LatcosimError(f"no point {hash_} in this sweep")
        return load(point.run_dir)

    def __repr__(self) -> str:
        return f"<latcosim.Sweep {len(self.points)} points, exit status {self.exit_status}>"


def sweep(file: str | Path, out: str | Path | None = None, workers: int | None = None,
          scheduler: str | None = None, progress: bool = False) -> Sweep:
    """``latcosim sweep``: run every point of a sweep file not done before (each in its own
    process) and summarise; see the README's "Sweeps"."""
    from latcosim.studies.sweep_run import run_sweep

    outcome = run_sweep(Path(file), Path(out) if out is not None else None, workers,
                        scheduler, not progress)
    return Sweep(outcome)
