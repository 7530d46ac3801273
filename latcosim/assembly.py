"""Turning the logs of a run's groups into its result tables and metadata."""

from __future__ import annotations

import platform

import numpy as np
import pandas as pd

from latcosim import __version__
from latcosim.config import Config, to_dict
from latcosim.events import counts as event_counts
from latcosim.events import events_table, fallback_time
from latcosim.group import TRAJECTORY_COLUMNS, Group
from latcosim.metrics import on_arc_length_grid, string_stable, summarise
from latcosim.results import Results


def assemble(config: Config, groups: list[Group], complete: bool, message: str,
             sumo_version: str, steps: int, wall_time: float) -> Results:
    """The result tables and metadata of a run (one or more groups of platoons)."""
    import numpy
    import scipy

    parts = [_group_tables(config, g, complete) for g in groups]
    several = len(groups) > 1
    paths = [g.path.to_frame().assign(group=k + 1) if several else g.path.to_frame()
             for k, g in enumerate(groups)]
    trajectory = _concat([p["trajectory"] for p in parts])
    events = _concat([p["events"] for p in parts])
    errors = _concat([p["errors"] for p in parts])
    summary = _concat([p["summary"] for p in parts])
    platoons = [info for p in parts for info in p["platoons"]]
    verdicts = [info["string_stable"] for info in platoons if info["string_stable"]]
    first = groups[0]
    path = first.path
    meta: dict = {
        "config": to_dict(config),
        "versions": {"latcosim": __version__, "sumo": sumo_version,
                     "python": platform.python_version(), "numpy": numpy.__version__,
                     "scipy": scipy.__version__, "pandas": pd.__version__},
        "complete": complete,
        "message": message,
        "steps": max(g.recorder.steps for g in groups),
        "wall_time_s": round(wall_time, 3),
        "path": {"closed": path.closed, "length": path.length,
                 "min_abs_radius": float(1.0 / np.max(np.abs(path.curve.curvature))),
                 "curvature_range": [float(path.curve.curvature.min()),
                                     float(path.curve.curvature.max())]},
        "initial_conditions": {
            "l0": [float(v) for g in groups for v in g.plan.l0],
            "description": "C.G.s on the desired path, heading along it, vy = r = 0, "
                           "SUMO speed = platoon.speed; spacing C.G. to C.G. along the path",
        },
        "off_road": [v for g in groups for v, off in zip(g.platoon.ids, g.platoon.off_road)
                     if off],
        "left": [v for g in groups for v in g.platoon.left],
        "off_road_rule": "|e_lat| > simulation.off_road_distance, or off SUMO's lanes for 1 s",
        "route_repairs": sum(g.platoon.route_repairs for g in groups),
        "events": event_counts(events),
        "fallback_time_s": fallback_time(trajectory, config.simulation.step),
        "off_lane_checks": {v: int(n) for g in groups
                            for v, n in zip(g.platoon.ids, g.platoon.off_lane) if n},
        "window": parts[0]["window"],
        "string_stable": ({"e_lat": all(v["e_lat"] for v in verdicts),
                           "e": all(v["e"] for v in verdicts)} if verdicts else None),
    }
    if len(platoons) > 1:
        meta["platoons"] = platoons
    return Results(_concat(paths), trajectory, errors, summary, meta, events)


def _concat(frames: list[pd.DataFrame]) -> pd.DataFrame:
    frames = [f for f in frames if f is not None]
    if len(frames) == 1:
        return frames[0]
    return pd.concat(frames, ignore_index=True)


def _group_tables(config: Config, group: Group, complete: bool) -> dict:
    """Trajectory, events, errors on the arc-length grid, summary and per-platoon verdicts
    of one group."""
    trajectory = group.recorder.to_frame(TRAJECTORY_COLUMNS)
    events = events_table(group.platoon.events, trajectory,
                          getattr(group.path, "lane_width", 3.2), config.vehicle.width)
    start, end = group.plan.window
    if group.recorder.steps == 0:
        empty = trajectory.iloc[0:0]
        return {"trajectory": trajectory, "events": events, "errors": empty, "summary": empty,
                "window": {"start": start, "end": start}, "platoons": []}
    finished = trajectory[~trajectory["vehicle"].isin(group.platoon.left)]
    reached = finished.groupby("vehicle")["l"].max().min()
    end = float(min(end, reached))
    spacing = config.output.grid_spacing
    grid = start + spacing * np.arange(int(np.floor((end - start) / spacing + 1e-9)) + 1)
    errors = on_arc_length_grid(finished, grid) if end > start else trajectory.iloc[0:0]
    summary = summarise(errors) if end > start else errors
    if len(summary):
        summary["min_lateral_clearance"] = summary["vehicle"].map(group.platoon.clearance)
    platoons = []
    for number, part in (summary.groupby("platoon", sort=True) if len(summary) else ()):
        platoons.append({
            "platoon": int(number), "group": group.number + 1,
            "strategy": group.config.controller.strategy,
            "vehicles": list(part["vehicle"]),
            "string_stable": string_stable(part),
            "max_ratio_e_lat": float(part["ratio_e_lat"].max()),
        })
    window = {"start": start, "end": end,
              "full_lap": bool(group.plan.closed and complete)}
    return {"trajectory": trajectory, "events": events, "errors": errors, "summary": summary,
            "window": window, "platoons": platoons}
