"""The results of a run as labelled tables that export themselves.

Files written by :meth:`Results.export` (a contract: the exact columns, types and row order
of every file are in :mod:`latcosim.results.contract`): ``errors.csv`` (the errors on the common
arc-length grid, the L2 window), ``trajectory.csv`` (every step), ``path.csv`` (the desired
path), ``summary.csv`` (norms, ratios, clearance), ``events.csv`` (:mod:`latcosim.results.events`),
``meta.json`` (resolved config, versions, window, verdict, ``complete``; with several
platoons, ``platoons`` lists each one's verdict) and ``config.toml``, the resolved config,
runnable again with ``latcosim run``.

The long tables are written by :func:`write_csv` (pyarrow) one vehicle at a time, so an
export needs memory for one vehicle's rows (booleans as ``true``/``false``, missing values
empty).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import tomli_w


class LazyTable:
    """A table produced in parts (one per vehicle) on demand: :meth:`frame` joins them
    (cached), :meth:`to_csv` streams them to a file."""

    def __init__(self, parts: Callable[[], Iterator[pd.DataFrame]]):
        self._parts = parts
        self._frame: pd.DataFrame | None = None

    def parts(self) -> Iterator[pd.DataFrame]:
        """The parts, in order."""
        if self._frame is not None:
            yield self._frame
        else:
            yield from self._parts()

    def frame(self) -> pd.DataFrame:
        """The whole table."""
        if self._frame is None:
            parts = list(self._parts())
            self._frame = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
        return self._frame


SLICE_ROWS = 16384
"""Rows encoded at a time by one thread of :func:`write_csv`."""


EMPTY_HEADERS = {
    "trajectory.csv": ["t", "vehicle", "index", "x", "y", "heading", "speed", "steer", "l",
                       "e_lat", "e_heading", "vy", "r", "off_road", "platoon"],
    "errors.csv": ["vehicle", "index", "l", "e_lat", "e_heading", "steer", "speed", "t",
                   "platoon"],
    "summary.csv": ["vehicle", "index", "l2_e_lat", "l2_e", "max_abs_e_lat", "ratio_e_lat",
                    "ratio_e", "platoon", "min_lateral_clearance"],
    "events.csv": ["t", "l", "vehicle", "kind", "detail"],
    "path.csv": ["l", "x", "y", "heading", "curvature"],
}
"""Header of a table with no rows (an incomplete run), so that every file parses."""


def _with_header(frame: pd.DataFrame, name: str) -> pd.DataFrame:
    if len(frame.columns) == 0:
        return pd.DataFrame(columns=EMPTY_HEADERS[name])
    return frame


def strict_json(value):
    """``value`` with every non-finite float replaced by None (strict JSON has no NaN)."""
    import math

    if isinstance(value, dict):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", 1) == 0:
        value = value.item()  # numpy scalars
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def write_csv(parts, file: Path, header: list[str] | None = None) -> int:
    """Write DataFrames with equal columns to one CSV file; returns the number of rows.

    pyarrow encodes slices of :data:`SLICE_ROWS` rows on a few threads (it releases the GIL)
    and the slices are written in order, so memory stays at a few slices; values unquoted,
    booleans ``true``/``false``, missing values empty.
    """
    import os
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    import pyarrow as pa
    from pyarrow import csv

    options = csv.WriteOptions(quoting_style="none", include_header=False)

    def encode(table):
        sink = pa.BufferOutputStream()
        csv.write_csv(table, sink, options)
        return sink.getvalue()

    rows, schema, threads = 0, None, max(min(os.cpu_count() or 1, 4), 1)
    with open(file, "wb") as out, ThreadPoolExecutor(threads) as pool:
        pending: deque = deque()
        for part in parts:
            if len(part.columns) == 0:
                continue
            table = pa.Table.from_pandas(part, preserve_index=False)
            if schema is None:
                schema = table.schema
                out.write((",".join(schema.names) + "\n").encode())
            elif table.schema != schema:
                table = table.cast(schema)
            for start in range(0, len(table), SLICE_ROWS):
                pending.append(pool.submit(encode, table.slice(start, SLICE_ROWS)))
                while len(pending) > 2 * threads:
                    out.write(pending.popleft().result())
            rows += len(part)
        while pending:
            out.write(pending.popleft().result())
    if schema is None:
        names = header if header is not None else EMPTY_HEADERS.get(Path(file).name, [])
        Path(file).write_text(",".join(names) + "\n")
    return rows


def strict_toml(value):
    """A config dict for ``tomli_w`` (None values dropped)."""
    if isinstance(value, dict):
        return {k: strict_toml(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [strict_toml(v) for v in value]
    return value


def _frame(table) -> pd.DataFrame:
    return table.frame() if isinstance(table, LazyTable) else table


def _parts(table):
    return table.parts() if isinstance(table, LazyTable) else [table]


class Results:
    """Tables and metadata of one run.

    Attributes
    ----------
    path, trajectory, errors, summary, events : DataFrame
        See the module docstring for the columns (``trajectory`` and ``errors`` may be
        produced lazily, one vehicle at a time, and are joined on first access).
    meta : dict
        JSON-serialisable metadata (``config``, ``versions``, ``window``,
        ``string_stable``, ``complete``, ``message``, ...).
    """

    def __init__(self, path: pd.DataFrame, trajectory, errors, summary: pd.DataFrame,
                 meta: dict, events: pd.DataFrame | None = None):
        self.path, self.summary, self.meta, self.events = path, summary, meta, events
        self._trajectory, self._errors = trajectory, errors

    @property
    def trajectory(self) -> pd.DataFrame:
        """Every step of every vehicle."""
        return _frame(self._trajectory)

    @property
    def errors(self) -> pd.DataFrame:
        """Errors on the common arc-length grid."""
        return _frame(self._errors)

    @property
    def complete(self) -> bool:
        """The run reached its planned end."""
        return bool(self.meta.get("complete", False))

    def export(self, directory: Path, claim=None, overwrite: bool = False,
               interrupted: Callable[[], bool] | None = None) -> Path:
        """Write every table and the metadata into ``directory`` atomically
        (:func:`latcosim.results.folder.write_atomically`).

        ``claim`` is the folder's :class:`latcosim.results.folder.Claim` taken before the run;
        without one the folder is claimed now (refused if it holds someone else's files, unless
        ``overwrite``). ``interrupted``, asked just before ``meta.json`` is written, marks the
        result incomplete if it returns true (a Ctrl-C or SIGTERM during the export).
        """
        from latcosim.results import folder as folders

        own = claim is None
        if own:
            claim = folders.claim(Path(directory), overwrite)
        try:
            config_name = claim.config_name
            meta = dict(self.meta)

            def write_meta(file: Path) -> None:
                if interrupted is not None and interrupted() and meta.get("complete"):
                    meta["complete"] = False
                    meta["message"] = "interrupted during the export: the run finished, " \
                                      "but its files may not be the whole result"
                    self.meta.update(complete=False, message=meta["message"])
                meta[folders.MARKER] = {"format": folders.FORMAT, "config_file": config_name}
                file.write_text(json.dumps(strict_json(meta), indent=2, allow_nan=False) + "\n")

            events = self.events if self.events is not None else pd.DataFrame()
            output = self.meta.get("config", {}).get("output", {})
            if output.get("format", "csv") == "parquet":
                from latcosim.results.exports import write_parquet

                def parquet(table, name):
                    return lambda f: write_parquet(
                        [_with_header(table, f"{name}.csv")] if isinstance(table, pd.DataFrame)
                        else _parts(table), f, header=EMPTY_HEADERS.get(f"{name}.csv"))

                writers = {f"{name}.parquet": parquet(table, name) for name, table in (
                    ("path", self.path), ("trajectory", self._trajectory),
                    ("errors", self._errors), ("summary", self.summary), ("events", events))}
            else:
                writers = {
                    "path.csv": lambda f: _with_header(self.path, "path.csv").to_csv(
                        f, index=False),
                    "trajectory.csv": lambda f: write_csv(_parts(self._trajectory), f),
                    "errors.csv": lambda f: write_csv(_parts(self._errors), f),
                    "summary.csv": lambda f: _with_header(self.summary, "summary.csv").to_csv(
                        f, index=False),
                    "events.csv": lambda f: _with_header(events, "events.csv").to_csv(
                        f, index=False),
                }
            if output.get("fcd"):
                from latcosim.results.exports import write_fcd

                writers["fcd.xml"] = lambda f: write_fcd(self.trajectory, self.meta, f)
            writers[config_name] = lambda f: f.write_bytes(
                tomli_w.dumps(strict_toml(self.meta["config"])).encode())
            writers["meta.json"] = write_meta
            stale = tuple(n for n in folders.OWN_FILES if claim.own_config or n != "config.toml")
            folders.write_atomically(claim.folder, writers, stale)
            claim.written = True
        finally:
            if own:
                claim.release()
        return claim.folder

    def report(self) -> str:
        """Human-readable per-vehicle L2 norms and the verdict."""
        lines = [_with_fates(self.summary, self.meta.get("members", {})).to_string(
            index=False, float_format=lambda v: f"{v:.4g}", na_rep="-")]
        path = self.meta.get("path", {})
        if path.get("min_radius_drawn") is not None and path.get("min_radius") is not None:
            lines.append(path_line(path))
        members = self.meta.get("members", {})
        if members:
            counts = pd.Series([f["fate"] for f in members.values()]).value_counts()
            lines.append(f"members: {len(members)}: " + ", ".join(
                f"{n} {fate}" for fate, n in counts.items()))
        window = self.meta.get("window", {})
        if window:
            lines.append(f"window: l = {window['start']:.1f} .. {window['end']:.1f} m")
            if "planned_end" in window:
                lines.append(f"WINDOW CUT SHORT: planned to l = {window['planned_end']:.1f} m, "
                             f"but {window['cut_by']} got only to {window['end']:.1f} m; the "
                             "norms and the verdict compare the members over the shorter "
                             "window")
        stable = self.meta.get("string_stable")
        if stable is not None:
            lines.append(
                f"string stable: e_lat={str(stable['e_lat']).lower()} e={str(stable['e']).lower()}"
            )
        elif self.meta.get("verdict_reason"):
            lines.append(f"string stable: null ({self.meta['verdict_reason']})")
        off_road = self.meta.get("off_road")
        if off_road:
            lines.append(f"off-road (|e_lat| > simulation.off_road_distance, or off SUMO's "
                         f"lanes for 1 s): {', '.join(off_road)}")
        contacts = self.meta.get("contacts") or {}
        if contacts.get("count"):
            worst = ", ".join(f"{v} {c['peak_overlap_m']:.2f} m" if c["peak_overlap_m"] is not
                              None else f"{v}" for v, c in contacts["vehicles"].items())
            lines.append(f"CONTACTS: {contacts['count']} (collision intervals in events.csv; "
                         f"{contacts['not_reported_by_sumo']} not reported by SUMO); peak "
                         f"overlap per vehicle: {worst}")
        negative = self.meta.get("negative_clearance") or {}
        if negative:
            lines.append("NEGATIVE CLEARANCE (bodies overlapping a vehicle alongside): " +
                         ", ".join(f"{v} {c:.2f} m" for v, c in negative.items()))
        if not self.complete:
            lines.append(f"INCOMPLETE: {self.meta.get('message', '')}")
        return "\n".join(lines)


def path_line(path: dict) -> str:
    """The console line(s) on the desired path from ``meta["path"]``: the minimum radius of
    the drawn lanes and of the path, and where the path leaves the lane centre."""
    line = (f"path: min radius drawn {path['min_radius_drawn']:.2f} m (l = "
            f"{path['min_radius_drawn_at']:.0f} m), path {path['min_radius']:.2f} m (l = "
            f"{path['min_radius_at']:.0f} m; vehicle limit {path['min_radius_vehicle']:.2f} m)")
    departures = path.get("lane_departures") or []
    if departures:
        worst = max(departures, key=lambda d: abs(d["offset"]))
        outside = sum(bool(d["outside_lane"]) for d in departures)
        line += (f"\npath leaves the lane centre at {len(departures)} place(s), at most "
                 f"{abs(worst['offset']):.2f} m (l = {worst['l_peak']:.0f} m)"
                 + (f", {outside} of them outside the lane" if outside else ""))
    if path.get("curvature_bound_met") is False:
        line += ("\nWARNING: the path is still tighter than the vehicle can steer (a U-turn "
                 "between adjacent lanes?): see meta.json path")
    return line


def _with_fates(summary: pd.DataFrame, members: dict) -> pd.DataFrame:
    """The summary for the console: a ``fate`` column, and a row for every member without
    norms (lost or removed), with its fate, reason and where."""
    if not members:
        return summary
    table = summary.copy()
    table["fate"] = table["vehicle"].map(lambda v: members.get(v, {}).get("fate", ""))
    rows = []
    for vid, fate in members.items():
        if vid in set(table["vehicle"]):
            continue
        where = f"at t = {fate['t']:.2f} s, l = {fate['l']:.1f} m"
        reason = f" ({fate['reason']})" if fate.get("reason") else ""
        rows.append({"vehicle": vid, "fate": f"{fate['fate']}{reason} {where}"})
    if rows:
        order = {v: k for k, v in enumerate(members)}
        table = pd.concat([table, pd.DataFrame(rows)], ignore_index=True)
        table = table.sort_values("vehicle", key=lambda c: c.map(order), kind="stable")
    return table
