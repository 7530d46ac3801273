"""Turning the logs of a run's groups into its result tables and metadata."""

from __future__ import annotations

import platform

import numpy as np
import pandas as pd

from latcosim import __version__
from latcosim.config.run_config import Config, to_dict
from latcosim.cosim import fates
from latcosim.cosim.group import TRAJECTORY_COLUMNS, Group
from latcosim.results import contract
from latcosim.results.events import VehicleEvents, events_table
from latcosim.results.events import counts as event_counts
from latcosim.results.metrics import GridSampler, Norms, string_stable, with_ratios
from latcosim.results.tables import LazyTable, Results


def assemble(config: Config, groups: list[Group], complete: bool, message: str,
             sumo_version: str, steps: int, wall_time: float) -> Results:
    """The result tables and metadata of a run (one or more groups of platoons)."""
    import numpy
    import scipy

    names = []
    for g in groups:
        g.recorder.flush()
        names += [n for n in TRAJECTORY_COLUMNS + g.recorder.names if n not in names]
    names = contract.order("trajectory.csv", names)
    parts = [_group_tables(config, g, complete, names) for g in groups]
    several = len(groups) > 1
    paths = [g.path.to_frame().assign(group=k + 1) if several else g.path.to_frame()
             for k, g in enumerate(groups)]
    trajectory = _chain([p["trajectory"] for p in parts])
    events = _concat([p["events"] for p in parts]).sort_values(
        ["t", "vehicle"], kind="stable").reset_index(drop=True)
    errors = _chain([p["errors"] for p in parts])
    summary = _concat([p["summary"] for p in parts])
    platoons = [info for p in parts for info in p["platoons"]]
    members = {v: fate for g in groups for v, fate in (g.members or g.roster(
        float("nan"))).items()}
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
                                     float(path.curve.curvature.max())],
                 **(path.report.to_dict() if path.report is not None else {})},
        "lane_changes": [{**change, **({"group": k + 1} if several else {})}
                         for k, g in enumerate(groups) for change in g.path.lane_changes],
        "initial_conditions": {
            "l0": [float(v) for g in groups for v in g.plan.l0],
            "spacing": [g.config.platoon.initial_spacing(g.config.vehicle.length)
                        for g in groups],
            "description": "C.G.s on the desired path, heading along it, vy = r = 0, "
                           "SUMO speed = platoon.speed (at most the lane's limit and the curvature "
                           "speed cap there); spacing C.G. to C.G. along the path",
        },
        "off_road": [v for g in groups for v, off in zip(g.platoon.ids, g.platoon.off_road)
                     if off],
        "left": [v for g in groups for v in g.platoon.left],
        "off_road_rule": "|e_lat| > simulation.off_road_distance, or off SUMO's lanes for 1 s",
        "route_repairs": sum(g.platoon.route_repairs for g in groups),
        "events": event_counts(events),
        "fallback_time_s": _merge([p["fallback"] for p in parts]),
        "off_lane_checks": {v: int(n) for g in groups
                            for v, n in zip(g.platoon.ids, g.platoon.off_lane) if n},
        "window": parts[0]["window"],
        "contacts": contact_summary(events),
        "negative_clearance": {v: float(c) for g in groups for v, c in
                               g.platoon.clearance.items() if c < 0.0},
        "members": members,
        "fate_rule": "finished, removed (by the config's removals), lost (SUMO's reason: "
                     "collision, teleport, route end, unknown), running (the run ended early); "
                     "t [s] and l [m] where; a platoon with a lost member has no verdict",
        "string_stable": fates.overall_verdict([info["string_stable"] for info in platoons]),
    }
    if config.vehicle.friction is not None:
        meta["tyre_saturation_s"] = _merge([{"tyre_saturation": p["saturation"]}
                                            for p in parts]).get("tyre_saturation", {})
    reasons = [info["verdict_reason"] for info in platoons if info.get("verdict_reason")]
    if reasons:
        meta["verdict_reason"] = "; ".join(dict.fromkeys(reasons))
    if len(platoons) > 1:
        meta["platoons"] = platoons
    return Results(_concat(paths), trajectory, errors, summary, meta, events)


def contact_summary(events: pd.DataFrame) -> dict:
    """The run's contacts (``collision`` intervals): how many, how many SUMO did not report,
    and per platoon vehicle the count and the peak overlap [m] (None if only SUMO saw it)."""
    rows = events[events["kind"] == "collision"]
    vehicles: dict[str, dict] = {}
    for vid, detail in zip(rows["vehicle"], rows["detail"]):
        entry = vehicles.setdefault(vid, {"count": 0, "peak_overlap_m": None})
        entry["count"] += 1
        if "peak overlap " in detail:
            peak = float(detail.split("peak overlap ")[1].split(" m")[0])
            entry["peak_overlap_m"] = max(entry["peak_overlap_m"] or 0.0, peak)
    return {"count": len(rows),
            "not_reported_by_sumo": int(rows["detail"].fillna("").str.contains(
                "not reported by SUMO").sum()),
            "vehicles": vehicles}


def _chain(tables: list) -> LazyTable:
    """One lazy table of the groups' tables, one after another."""
    def parts():
        for table in tables:
            yield from (table.parts() if isinstance(table, LazyTable) else
                        ([table] if len(table) else []))
    return LazyTable(parts)


def _merge(dicts: list[dict]) -> dict:
    out: dict = {}
    for d in dicts:
        for kind, values in d.items():
            out.setdefault(kind, {}).update(values)
    return out


def _concat(frames: list[pd.DataFrame]) -> pd.DataFrame:
    frames = [f for f in frames if f is not None]
    if len(frames) == 1:
        return frames[0]
    return pd.concat(frames, ignore_index=True)


GRID_INPUTS = ["l", "e_lat", "e_heading", "steer", "speed"]
PIECE_STEPS = 16384
"""Steps of one vehicle's log read at a time by the post-processing and the export."""


def _grid_pieces(recorder, k: int, grid: np.ndarray):
    """Vehicle ``k``'s errors on the arc-length grid, in pieces (one per piece of its log
    that reaches new grid points), as tables ``vehicle, index, l, ..., t, platoon``."""
    sampler = GridSampler(grid)
    vid = recorder.ids[k]
    index, platoon = recorder.labels["index"][k], recorder.labels.get(
        "platoon", np.ones(len(recorder.ids), int))[k]

    def table(values):
        return pd.DataFrame({"vehicle": np.full(len(values["l"]), vid, dtype=object),
                             "index": index, **values, "platoon": platoon})

    for log in recorder.frames([], GRID_INPUTS, PIECE_STEPS, [k]):
        values = sampler.feed(log["l"].to_numpy(), {**{c: log[c].to_numpy() for c in
                                                      GRID_INPUTS[1:]}, "t": log["t"].to_numpy()})
        if len(values["l"]):
            yield table(values)
    rest = sampler.finish()
    if len(rest["l"]):
        yield table(rest)
EVENT_INPUTS = ["l", "e_lat", "v2v_valid", "sensing_valid", "tyre_usage"]


def _group_tables(config: Config, group: Group, complete: bool, names: list[str]) -> dict:
    """Trajectory (lazy), events, errors on the arc-length grid (lazy), summary and
    per-platoon verdicts of one group, reading one vehicle's log at a time."""
    recorder = group.recorder
    recorder.flush()
    trajectory = LazyTable(lambda: recorder.frames(TRAJECTORY_COLUMNS, names, PIECE_STEPS))
    lane_width = getattr(group.path, "lane_width", 3.2)
    inputs = [c for c in EVENT_INPUTS if c in recorder.names]
    logged = list(group.platoon.events) + group.surroundings.contacts.finish()
    fallback, saturation = {}, {}
    for k, vid in enumerate(recorder.ids):
        stream = VehicleEvents(vid, lane_width, config.vehicle.width,
                                config.simulation.control_period)
        for log in recorder.frames([], inputs, PIECE_STEPS, [k]):
            stream.feed(log)
        rows, seconds = stream.finish()
        logged += rows
        for kind, value in seconds.items():
            fallback.setdefault(kind, {})[vid] = value
        if "tyre_usage" in inputs:
            saturation[vid] = round(stream.saturated * config.simulation.control_period, 3)
    events = events_table(logged, pd.DataFrame(), lane_width, config.vehicle.width)
    numbers = recorder.labels.get("platoon", np.ones(len(recorder.ids), int))
    events["platoon"] = events["vehicle"].map(dict(zip(recorder.ids, numbers.tolist()))
                                              ).astype("Int64")
    start, end = group.plan.window
    empty = {"trajectory": trajectory, "events": events, "errors": pd.DataFrame(),
             "summary": pd.DataFrame(), "window": {"start": start, "end": start},
             "platoons": _verdicts(group, pd.DataFrame(columns=["vehicle", "platoon"])),
             "fallback": fallback, "saturation": saturation}
    if recorder.steps == 0:
        return empty
    left = set(group.platoon.left)
    kept = [k for k, v in enumerate(recorder.ids) if v not in left]
    reach = {recorder.ids[k]: max(float(np.nanmax(part["l"])) if part["l"].notna().any()
                                  else -np.inf
                                  for part in recorder.frames([], ["l"], PIECE_STEPS, [k]))
             for k in kept}
    planned = float(end)
    reached = min(reach.values(), default=start)
    end = float(min(end, reached))
    if not end > start:
        return empty
    spacing = config.output.grid_spacing
    grid = start + spacing * np.arange(int(np.floor((end - start) / spacing + 1e-9)) + 1)

    def errors_parts():
        for k in kept:
            yield from _grid_pieces(recorder, k, grid)

    norms: dict[str, Norms] = {}
    labels: dict[str, dict] = {}
    for part in errors_parts():
        vid = part["vehicle"].iloc[0]
        norms.setdefault(vid, Norms()).feed(part["l"].to_numpy(), part["e_lat"].to_numpy(),
                                           part["e_heading"].to_numpy())
        labels[vid] = {"index": part["index"].iloc[0], "platoon": part["platoon"].iloc[0]}
    summary = with_ratios(pd.DataFrame([
        {"vehicle": vid, "index": labels[vid]["index"], **n.row(),
         "platoon": labels[vid]["platoon"]} for vid, n in norms.items()]))
    summary.insert(summary.columns.get_loc("platoon"), "min_lateral_clearance",
                   summary["vehicle"].map(group.platoon.clearance))
    platoons = _verdicts(group, summary)
    window = {"start": start, "end": end,
              "full_lap": bool(group.plan.closed and complete)}
    if end < planned - config.output.grid_spacing:
        # A member fell behind (stopped, or crawled): the norms compare the members over
        # the road all of them covered, which is shorter than planned.
        window["planned_end"] = planned
        window["cut_by"] = min(reach, key=reach.get)
    return {"trajectory": trajectory, "events": events, "errors": LazyTable(errors_parts),
            "summary": summary, "window": window, "platoons": platoons, "fallback": fallback,
            "saturation": saturation}


def _verdicts(group: Group, summary: pd.DataFrame) -> list[dict]:
    """Each platoon of a group: its vehicles with norms and its verdict, none (with the
    reason) over a chain broken by a lost member (:func:`latcosim.cosim.fates.chain_verdict`)."""
    recorder = group.recorder
    members = group.members or group.roster(float("nan"))
    numbers = np.asarray(recorder.labels.get("platoon", np.ones(len(recorder.ids), int)))
    platoons = []
    for number in sorted(set(numbers.tolist())):
        part = summary[summary["platoon"] == number]
        crew = [v for v, n in zip(recorder.ids, numbers.tolist()) if n == number]
        verdict, reason = fates.chain_verdict(string_stable(part) if len(part) else None,
                                              crew, members)
        info = {
            "platoon": int(number), "group": group.number + 1,
            "strategy": group.config.controller.strategy,
            "vehicles": list(part["vehicle"]),
            "string_stable": verdict,
            "max_ratio_e_lat": float(part["ratio_e_lat"].max()) if len(part) else None,
        }
        if reason:
            info["verdict_reason"] = reason
        platoons.append(info)
    return platoons
