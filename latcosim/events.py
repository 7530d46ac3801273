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


FALLBACKS = (("v2v_valid", "v2v_fallback"), ("sensing_valid", "sensing_fallback"))


class VehicleEvents:
    """Interval events and fallback seconds of one vehicle, from its log fed in pieces in
    time order (rows after it left the platoon, ``l`` NaN, are skipped); the same as from
    the whole log at once.

    Lane departures: |e_lat| beyond ``lane_width / 2 - vehicle_width / 2``. Fallbacks (of a
    follower, ``index > 1``): no valid V2V message or sensing after its first valid one;
    the start-up wait is not a fallback, unless nothing valid ever arrives.
    """

    def __init__(self, vehicle: str, lane_width: float, vehicle_width: float, step: float):
        self.vehicle, self.step = vehicle, step
        self.limit = lane_width / 2.0 - vehicle_width / 2.0
        self.rows: list[dict] = []
        self.open: dict[str, list] = {}       # kind -> [t0, l0, t_end, l_end, max |e_lat|]
        self.started: dict[str, bool] = {}    # fallback kind -> a valid sample was seen
        self.waiting: dict[str, list] = {}    # kind -> the start-up wait, in case it never ends
        self.invalid: dict[str, int] = {}     # kind -> invalid samples after the first valid
        self.first: tuple[float, float] | None = None
        self.last: tuple[float, float] | None = None

    def feed(self, log: pd.DataFrame) -> None:
        """The next piece of the vehicle's log (``t, index, l, e_lat`` and fallback
        columns)."""
        log = log[log["l"].notna()]
        if log.empty:
            return
        t, l = log["t"].to_numpy(), log["l"].to_numpy()
        e_lat = np.abs(log["e_lat"].to_numpy())
        if self.first is None:
            self.first = (t[0], l[0])
        self._runs("lane_departure", e_lat > self.limit, t, l, e_lat)
        follower = int(log["index"].iloc[0]) > 1
        for column, kind in FALLBACKS:
            if column not in log or not follower:
                continue
            valid = log[column].to_numpy(dtype=bool)
            seen = self.started.get(kind, False)
            ever = seen | np.logical_or.accumulate(valid)
            # Before the first valid sample: the start-up wait (kept aside).
            wait = ~ever
            if wait.any():
                k = np.flatnonzero(wait)[-1]
                self.waiting.setdefault(kind, [t[0], l[0], t[k], l[k], 0.0])[2:4] = [t[k], l[k]]
            self.started[kind] = bool(ever[-1])
            mask = ~valid & ever
            self.invalid[kind] = self.invalid.get(kind, 0) + int(mask.sum())
            self._runs(kind, mask, t, l, e_lat)
        self.last = (t[-1], l[-1])

    def _runs(self, kind: str, mask: np.ndarray, t, l, e_lat) -> None:
        current = self.open.pop(kind, None)
        for a, b in intervals(mask):
            if a == 0 and current is not None:   # continues the run of the last piece
                current[2:4] = [t[b], l[b]]
                current[4] = max(current[4], float(e_lat[a:b + 1].max()))
                run = current
            else:
                if current is not None:
                    self._close(kind, current)
                run = [t[a], l[a], t[b], l[b], float(e_lat[a:b + 1].max())]
            current = None
            if b == len(mask) - 1:
                self.open[kind] = run
            else:
                self._close(kind, run)
        if current is not None:
            self._close(kind, current)

    def _close(self, kind: str, run: list) -> None:
        t0, l0, t1, l1, peak = run
        detail = f"until t = {t1:.2f} s, l = {l1:.1f} m ({t1 - t0:.2f} s)"
        if kind == "lane_departure":
            detail += f", max |e_lat| {peak:.2f} m"
        self.rows.append({"t": t0, "l": l0, "vehicle": self.vehicle, "kind": kind,
                          "detail": detail})

    def finish(self) -> tuple[list[dict], dict[str, float]]:
        """``(rows, fallback seconds by kind)``; a follower that never had a valid sample
        was in fallback from its first sample on."""
        for kind, run in list(self.open.items()):
            self._close(kind, run)
        self.open = {}
        seconds = {}
        for kind, seen in self.started.items():
            if seen:
                count = self.invalid.get(kind, 0)
            else:
                self._close(kind, self.waiting[kind][:4] + [0.0])
                count = round((self.waiting[kind][2] - self.waiting[kind][0]) / self.step) + 1
            if count:
                seconds[kind] = round(count * self.step, 3)
        self.rows.sort(key=lambda r: r["t"])
        return self.rows, seconds


def derived_events(trajectory: pd.DataFrame, lane_width: float, vehicle_width: float,
                   step: float = 0.01):
    """Interval events found in the per-step log."""
    rows = []
    for vehicle, log in trajectory.groupby("vehicle", sort=False):
        stream = VehicleEvents(vehicle, lane_width, vehicle_width, step)
        stream.feed(log)
        rows += stream.finish()[0]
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
