"""The events table of a run: ``t, l, vehicle, kind, detail``.

Kinds: ``cut_in`` and ``collision`` (logged during the run), ``cleared`` (a background
vehicle removed to make room for the platoon's insertion), ``member_left`` (a platoon
vehicle SUMO lost), and from the logged columns: ``v2v_fallback`` (an LFP follower without a
message for its arc length), ``sensing_fallback`` (an FF follower not seeing its
predecessor), ``lane_departure`` (|e_lat| beyond half the lane width minus half the vehicle
width). Interval kinds are one row per interval, at its start, with its end in ``detail``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

COLUMNS = ["t", "l", "vehicle", "kind", "detail"]


def intervals(mask: np.ndarray):
    """``(start, end)`` index pairs of the runs of True in ``mask`` (end inclusive)."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def derived_events(trajectory: pd.DataFrame, lane_width: float, vehicle_width: float):
    """Interval events found in the per-step log."""
    rows = []
    limit = lane_width / 2.0 - vehicle_width / 2.0
    for vehicle, log in trajectory.groupby("vehicle", sort=False):
        log = log[log["l"].notna()]  # steps after the vehicle left the platoon
        if log.empty:
            continue
        t, l = log["t"].to_numpy(), log["l"].to_numpy()
        checks = {"lane_departure": np.abs(log["e_lat"].to_numpy()) > limit}
        for column, kind in (("v2v_valid", "v2v_fallback"), ("sensing_valid", "sensing_fallback")):
            if column in log and int(log["index"].iloc[0]) > 1:
                valid = log[column].to_numpy(dtype=bool)
                started = np.flatnonzero(valid)
                # Before the first message the follower has never heard its predecessor: that
                # start-up wait is not a fallback of the channel, unless nothing ever arrives.
                checks[kind] = ~valid & (np.arange(len(valid)) > (started[0] if len(started)
                                                                    else -1))
        for kind, mask in checks.items():
            for a, b in intervals(mask):
                detail = f"until t = {t[b]:.2f} s, l = {l[b]:.1f} m ({t[b] - t[a]:.2f} s)"
                if kind == "lane_departure":
                    detail += f", max |e_lat| {np.abs(log['e_lat'].to_numpy()[a:b + 1]).max():.2f} m"
                rows.append({"t": t[a], "l": l[a], "vehicle": vehicle, "kind": kind,
                             "detail": detail})
    return rows


def events_table(logged: list[dict], trajectory: pd.DataFrame, lane_width: float,
                 vehicle_width: float) -> pd.DataFrame:
    """All events of a run, in time order."""
    rows = list(logged)
    if len(trajectory):
        rows += derived_events(trajectory, lane_width, vehicle_width)
    table = pd.DataFrame(rows, columns=COLUMNS)
    return table.sort_values(["t", "vehicle"], kind="stable").reset_index(drop=True)


def counts(table: pd.DataFrame) -> dict[str, int]:
    """Events per kind."""
    return {str(k): int(v) for k, v in table["kind"].value_counts().sort_index().items()}


def fallback_time(trajectory: pd.DataFrame, step: float) -> dict[str, dict[str, float]]:
    """Seconds each follower spent in V2V or sensing fallback (after its first valid datum)."""
    out: dict[str, dict[str, float]] = {}
    for column, kind in (("v2v_valid", "v2v_fallback"), ("sensing_valid", "sensing_fallback")):
        if column not in trajectory:
            continue
        for vehicle, log in trajectory[trajectory["index"] > 1].groupby("vehicle", sort=False):
            log = log[log["l"].notna()]
            valid = log[column].to_numpy(dtype=bool)
            started = np.flatnonzero(valid)
            seconds = float(np.sum(~valid[started[0] if len(started) else 0:]) * step)
            if seconds > 0.0:
                out.setdefault(kind, {})[str(vehicle)] = round(seconds, 3)
    return out
