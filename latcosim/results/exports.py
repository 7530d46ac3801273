"""Other formats of a results folder: Parquet tables next to the CSV contract, and SUMO's
floating-car-data (``fcd.xml``) of the platoon vehicles.

- ``output.format = "parquet"`` writes ``errors.parquet``, ``trajectory.parquet``,
  ``path.parquet``, ``summary.parquet`` and ``events.parquet`` instead of the CSV files:
  the same columns in the same order, typed (booleans as booleans, missing values null).
  :func:`read_table` reads either.
- ``output.fcd = true`` also writes ``fcd.xml`` in SUMO's ``fcd-export`` format (what
  ``sumo --fcd-output`` writes): one ``<timestep time=...>`` per step with a ``<vehicle>``
  per platoon vehicle, attributes ``id, x, y`` (front bumper [m], network frame, as SUMO
  places a vehicle), ``angle`` (deg clockwise from north), ``type``, ``speed`` [m/s],
  ``pos`` (lane position [m, the lane's length units]), ``lane``, ``slope`` [deg] (0: the
  co-simulation is planar), followed by latcosim's columns (``l, e_lat, e_heading,
  steer, ...``), so SUMO's tools (``sumolib.xml.parse_fast``, ``traceExporter.py``,
  ``plotXMLAttributes.py``) read a latcosim run. The lane is the nearest lane of the
  network to the front bumper (junction-internal lanes included).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

FORMATS = ("csv", "parquet")
"""Table formats of ``output.format``."""

TABLES = ("errors", "trajectory", "path", "summary", "events")
"""The tables of a results folder."""

SEGMENT = 2.0
"""Longest lane-shape segment of the nearest-lane search [m] (longer ones are split)."""


def table_file(directory: Path, name: str) -> Path:
    """The file of table ``name`` in a results folder: ``name.csv``, else ``name.parquet``."""
    directory = Path(directory)
    csv = directory / f"{name}.csv"
    parquet = directory / f"{name}.parquet"
    return parquet if parquet.is_file() and not csv.is_file() else csv


def read_table(directory: Path, name: str, columns: list[str] | None = None) -> pd.DataFrame:
    """Table ``name`` of a results folder, CSV or Parquet (``FileNotFoundError`` if
    neither is there)."""
    file = table_file(directory, name)
    if not file.is_file():
        raise FileNotFoundError(f"results folder {directory} lacks {name}.csv "
                                f"(or {name}.parquet)")
    if file.suffix == ".parquet":
        return pd.read_parquet(file, columns=columns)
    return pd.read_csv(file, usecols=columns, low_memory=False)


def write_parquet(parts, file: Path, header: list[str] | None = None) -> int:
    """Write DataFrames with equal columns to one Parquet file, part by part; returns the
    number of rows. With no rows the file holds the ``header`` columns (an incomplete run's
    table still reads with its columns)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    writer, rows, schema = None, 0, None
    try:
        for part in parts:
            if len(part.columns) == 0:
                continue
            table = pa.Table.from_pandas(part, preserve_index=False)
            if writer is None:
                schema = table.schema
                writer = pq.ParquetWriter(file, schema)
            elif table.schema != schema:
                table = table.cast(schema)
            writer.write_table(table)
            rows += len(part)
    finally:
        if writer is not None:
            writer.close()
    if writer is None:
        pd.DataFrame(columns=header or []).to_parquet(file)
    return rows


class LaneMatcher:
    """Nearest lane and lane position of points, vectorised (a k-d tree of the lanes'
    shape segments, split to at most :data:`SEGMENT` metres, then exact projections)."""

    def __init__(self, net_file: str):
        import sumolib
        from scipy.spatial import cKDTree

        net = sumolib.net.readNet(str(net_file), withInternal=True)
        starts, ends, lanes, offsets, scales = [], [], [], [], []
        self.lane_ids: list[str] = []
        for edge in net.getEdges(withInternal=True):
            for lane in edge.getLanes():
                shape = np.asarray(lane.getShape(), float)[:, :2]
                if len(shape) < 2:
                    continue
                pieces = np.linalg.norm(np.diff(shape, axis=0), axis=1)
                drawn = float(pieces.sum())
                if drawn <= 0.0:
                    continue
                k = len(self.lane_ids)
                self.lane_ids.append(lane.getID())
                along = 0.0
                for a, b, length in zip(shape[:-1], shape[1:], pieces):
                    count = max(int(np.ceil(length / SEGMENT)), 1)
                    for j in range(count):
                        starts.append(a + (b - a) * j / count)
                        ends.append(a + (b - a) * (j + 1) / count)
                        lanes.append(k)
                        offsets.append(along + length * j / count)
                        scales.append(lane.getLength() / drawn)
                    along += length
        self.start, self.end = np.array(starts), np.array(ends)
        self.lane, self.offset = np.array(lanes), np.array(offsets)
        self.scale = np.array(scales)
        self.tree = cKDTree(0.5 * (self.start + self.end))

    def match(self, x: np.ndarray, y: np.ndarray, candidates: int = 12,
              chunk: int = 100_000) -> tuple[np.ndarray, np.ndarray]:
        """Lane ids and lane positions [m, lane-length units] of points ``x, y`` [m]."""
        lanes = np.empty(len(x), dtype=object)
        positions = np.empty(len(x))
        k = min(candidates, len(self.start))
        for begin in range(0, len(x), chunk):
            points = np.column_stack((x[begin:begin + chunk], y[begin:begin + chunk]))
            _, near = self.tree.query(points, k=k)
            near = near.reshape(len(points), k)
            a, b = self.start[near], self.end[near]
            d = b - a
            length2 = np.maximum(np.sum(d * d, axis=-1), 1e-12)
            u = np.clip(np.sum((points[:, None, :] - a) * d, axis=-1) / length2, 0.0, 1.0)
            foot = a + u[..., None] * d
            distance = np.linalg.norm(points[:, None, :] - foot, axis=-1)
            best = np.argmin(distance, axis=1)
            rows = np.arange(len(points))
            segment = near[rows, best]
            along = self.offset[segment] + u[rows, best] * np.sqrt(length2[rows, best])
            positions[begin:begin + chunk] = along * self.scale[segment]
            lanes[begin:begin + chunk] = np.array(self.lane_ids, dtype=object)[
                self.lane[segment]]
        return lanes, positions


FCD_FIRST = ("id", "x", "y", "angle", "type", "speed", "pos", "lane", "slope")
"""SUMO's fcd-export vehicle attributes, in its order."""

_SKIP = {"t", "vehicle", "x", "y", "heading", "speed"}


def _fmt(value) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return "" if not np.isfinite(value) else f"{value:.9g}"
    from xml.sax.saxutils import escape

    return escape(str(value), {'"': "&quot;"})


def fcd_frame(trajectory: pd.DataFrame, meta: dict) -> pd.DataFrame:
    """The fcd-export attributes of every row of a trajectory (front bumper, SUMO's angle,
    lane and lane position), then latcosim's own columns."""
    from latcosim.config.run_config import type_id

    config = meta.get("config", {})
    vehicle = config.get("vehicle", {})
    front = float(vehicle.get("cg_to_front_axle", 1.2682)) + float(
        vehicle.get("front_overhang", 0.9))
    heading = trajectory["heading"].to_numpy(float)
    x = trajectory["x"].to_numpy(float) + front * np.cos(heading)
    y = trajectory["y"].to_numpy(float) + front * np.sin(heading)
    lanes, positions = LaneMatcher(config["road"]["net"]).match(x, y)
    platoon = config.get("platoon", {})
    groups = {int(p["platoon"]): int(p.get("group", 1)) for p in meta.get("platoons", [])}
    if platoon.get("source") == "type" and platoon.get("vehicle_type"):
        types = np.full(len(trajectory), platoon["vehicle_type"], dtype=object)
    elif "platoon" in trajectory and groups:
        types = trajectory["platoon"].map(lambda k: type_id(groups.get(int(k), 1) - 1))
        types = types.to_numpy(dtype=object)
    else:
        types = np.full(len(trajectory), type_id(0), dtype=object)
    frame = pd.DataFrame({
        "time": trajectory["t"].to_numpy(float),
        "id": trajectory["vehicle"].astype(str).to_numpy(),
        "x": x, "y": y,
        "angle": np.mod(90.0 - np.degrees(heading), 360.0),
        "type": types,
        "speed": trajectory["speed"].to_numpy(float),
        "pos": positions, "lane": lanes, "slope": 0.0,
    })
    for column in trajectory.columns:
        if column not in _SKIP and column not in frame:
            frame[column] = trajectory[column].to_numpy()
    frame["heading"] = heading
    return frame


def _strings(values: np.ndarray, fixed: bool) -> list[str]:
    """Attribute strings of one column (SUMO's numbers to 0.1 mm, others to 9 digits)."""
    if values.dtype.kind == "f":
        text = [f"{v:.4f}" if fixed else f"{v:.9g}" for v in values.tolist()]
        return [t if t not in ("nan", "inf", "-inf") else "" for t in text]
    if values.dtype.kind == "b":
        return ["true" if v else "false" for v in values.tolist()]
    return [_fmt(v) for v in values.tolist()]


def write_fcd(trajectory: pd.DataFrame, meta: dict, file: Path) -> int:
    """Write ``fcd.xml`` (see the module docstring); returns the number of vehicle rows."""
    frame = fcd_frame(trajectory, meta)
    order = np.argsort(frame["time"].to_numpy(), kind="stable")
    frame = frame.iloc[order]
    names = [c for c in frame.columns if c != "time"]
    fixed = {"x", "y", "angle", "speed", "pos", "slope"}
    columns = [_strings(frame[n].to_numpy(), n in fixed) for n in names]
    template = "        <vehicle " + " ".join(f'{n}="%s"' for n in names) + "/>\n"
    times = frame["time"].to_numpy()
    starts = np.flatnonzero(np.r_[True, times[1:] != times[:-1]])
    ends = np.r_[starts[1:], len(times)]
    rows = list(zip(*columns))
    with open(file, "w", encoding="utf-8") as out:
        out.write('<?xml version="1.0" encoding="UTF-8"?>\n<!-- written by latcosim -->\n'
                  '<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
                  'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/fcd_file.xsd">\n')
        for begin, end in zip(starts.tolist(), ends.tolist()):
            out.write(f'    <timestep time="{times[begin]:.2f}">\n')
            out.write("".join(template % row for row in rows[begin:end]))
            out.write("    </timestep>\n")
        out.write("</fcd-export>\n")
    return len(frame)
