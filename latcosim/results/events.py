"""The events table of a run: ``t, l, vehicle, kind, detail``.

Kinds: ``cut_in`` and ``collision`` (logged during the run; a collision is an interval, see
:class:`ContactIntervals`), ``cleared`` (a background
vehicle removed to make room for the platoon's insertion), ``member_left`` (a platoon
member removed by the config or lost, with SUMO's reason: :mod:`latcosim.cosim.fates`),
``teleport`` (SUMO teleported a member), ``stalled`` (the platoon stands still, with
SUMO's cause: :mod:`latcosim.cosim.stall`), and from the logged columns: ``v2v_fallback`` (an LFP follower without a
message for its arc length), ``sensing_fallback`` (an FF follower not seeing its
predecessor), ``lane_departure`` (|e_lat| beyond half the lane width minus half the vehicle
width), ``tyre_saturation`` (``tyre_usage`` >= 1, logged with a friction coefficient: an axle
at or beyond its friction limit; the interval's peak usage in ``detail``). Interval kinds are one row per interval, at its start, with its end in ``detail``.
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
        self.saturated = 0  # samples with tyre_usage >= 1

    def feed(self, log: pd.DataFrame) -> None:
        """The next piece of the vehicle's log (``t, index, l, e_lat`` and fallback
        columns)."""
        log = log[log["l"].notna()]
        if log.empty:
            return
        t, l = log["t"].to_numpy(), log["l"].to_numpy()
        e_lat = np.abs(log["e_lat"].to_numpy())
        self._runs("lane_departure", e_lat > self.limit, t, l, e_lat)
        if "tyre_usage" in log:
            used = log["tyre_usage"].to_numpy(dtype=float)
            self.saturated += int(np.count_nonzero(used >= 1.0))
            self._runs("tyre_saturation", used >= 1.0, t, l, used)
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
        elif kind == "tyre_saturation":
            detail += f", peak tyre usage {peak:.2f}"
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


class ContactIntervals:
    """Contacts between a platoon vehicle and another vehicle as intervals: one ``collision``
    row per contact, at its start, with its end, the other vehicle, the peak overlap
    (penetration depth of the bodies, :func:`latcosim.vehicle.rectangles.overlap_depth`) and whether
    SUMO reported it, in ``detail``.

    A contact is fed by :meth:`seen` at every check that finds the bodies overlapping and by
    SUMO's collision reports; it ends when neither saw it for ``gap`` [s].
    """

    def __init__(self, gap: float):
        self.gap = gap
        self.open: dict[tuple[str, str], dict] = {}
        self.rows: list[dict] = []
        self.peak: dict[str, float] = {}

    def seen(self, t: float, l: float, vehicle: str, other: str, overlap: float | None = None,
             sumo: str = "") -> None:
        """The pair ``(vehicle, other)`` in contact at time ``t`` [s] (``l``: the vehicle's arc
        length [m]); ``overlap`` [m] if measured; ``sumo``: SUMO's report of it."""
        contact = self.open.get((vehicle, other))
        if contact is None:
            contact = self.open[(vehicle, other)] = {"t0": t, "l0": l, "peak": None, "sumo": ""}
        contact["t1"], contact["l1"] = t, l
        if overlap is not None:
            contact["peak"] = max(contact["peak"] or 0.0, float(overlap))
            self.peak[vehicle] = max(self.peak.get(vehicle, 0.0), float(overlap))
        if sumo and not contact["sumo"]:
            contact["sumo"] = sumo

    def close_stale(self, t: float) -> None:
        """End the contacts not seen for ``gap`` before ``t``."""
        for key in [k for k, c in self.open.items() if c["t1"] < t - self.gap - 1e-9]:
            self._close(key)

    def finish(self) -> list[dict]:
        """End every contact; all rows, in time order."""
        for key in list(self.open):
            self._close(key)
        self.rows.sort(key=lambda r: r["t"])
        return self.rows

    def _close(self, key: tuple[str, str]) -> None:
        c = self.open.pop(key)
        vehicle, other = key
        peak = (f"peak overlap {c['peak']:.2f} m" if c["peak"] is not None else
                "overlap not measured")
        reported = f"SUMO: {c['sumo']}" if c["sumo"] else "not reported by SUMO"
        self.rows.append({
            "t": c["t0"], "l": c["l0"], "vehicle": vehicle, "kind": "collision",
            "detail": (f"until t = {c['t1']:.2f} s, l = {c['l1']:.1f} m "
                       f"({c['t1'] - c['t0']:.2f} s), with {other}, {peak}, {reported}")})
