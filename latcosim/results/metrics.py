"""Errors on a common arc-length grid, their L2 norms and the string-stability verdict.

L2 norms are over arc length ``l`` of the desired path [m]:
``||e_lat|| = sqrt(integral e_lat^2 dl)`` [m^1.5] and ``||e|| = sqrt(integral (e_lat^2 +
e_heading^2) dl)``. Lateral string stability (the paper's Definition 1): ``||y_i|| < ||y_i-1||``
for every follower i.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

GRID_COLUMNS = ("e_lat", "e_heading", "steer", "speed", "t")


def monotone_rows(l: np.ndarray) -> np.ndarray:
    """Mask of samples where ``l`` strictly exceeds every earlier sample (drops stand-stills
    and backward steps, so interpolation in ``l`` is well defined)."""
    running = np.maximum.accumulate(np.concatenate(([-np.inf], l[:-1])))
    return l > running


def _keys(table: pd.DataFrame) -> list[str]:
    """Columns that order vehicles: ``platoon`` (when recorded) and ``index``."""
    return ["platoon", "index"] if "platoon" in table else ["index"]


def on_arc_length_grid(trajectory: pd.DataFrame, grid: np.ndarray) -> pd.DataFrame:
    """Interpolate each vehicle's log at the arc lengths ``grid`` [m].

    Returns the tidy table ``vehicle, index, l, e_lat, e_heading, steer, speed, t[,
    platoon]``; values outside a vehicle's recorded arc-length range are NaN.
    """
    frames = []
    keys = _keys(trajectory)
    for key, log in trajectory.groupby(keys + ["vehicle"], sort=True):
        l = log["l"].to_numpy()
        keep = monotone_rows(l)
        labels = dict(zip(keys, key[:-1]))
        columns = {"vehicle": key[-1], "index": labels.pop("index"), "l": grid}
        for name in GRID_COLUMNS:
            columns[name] = np.interp(grid, l[keep], log[name].to_numpy()[keep],
                                      left=np.nan, right=np.nan)
        columns.update(labels)
        frames.append(pd.DataFrame(columns))
    return pd.concat(frames, ignore_index=True)


class GridSampler:
    """:func:`on_arc_length_grid` of one vehicle's log fed in pieces, in time order: each
    :meth:`feed` returns the grid points its samples reach, :meth:`finish` the rest (NaN).
    The values equal the whole-log interpolation (same bracketing samples)."""

    def __init__(self, grid: np.ndarray, names=GRID_COLUMNS):
        self.grid, self.names = grid, tuple(names)
        self.next = 0
        self.highest = -np.inf
        self.carry: tuple[float, dict] | None = None

    def feed(self, l: np.ndarray, columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Samples ``l`` [m] with ``columns``; returns ``{"l": grid points, name: values}``."""
        before = np.fmax.accumulate(np.concatenate(([self.highest], l)))[:-1]
        keep = l > before
        kl = l[keep]
        values = {n: np.asarray(columns[n])[keep] for n in self.names}
        if len(kl) and np.isfinite(kl[-1]):
            self.highest = max(self.highest, float(kl[-1]))
        if self.carry is not None:
            kl = np.concatenate(([self.carry[0]], kl))
            values = {n: np.concatenate(([self.carry[1][n]], v)) for n, v in values.items()}
        if not len(kl):
            return self._emit(self.next)
        stop = int(np.searchsorted(self.grid, kl[-1], side="right"))
        g = self.grid[self.next:max(stop, self.next)]
        out = {"l": g, **{n: np.interp(g, kl, v, left=np.nan, right=np.nan)
                          for n, v in values.items()}}
        self.next = max(stop, self.next)
        self.carry = (float(kl[-1]), {n: v[-1] for n, v in values.items()})
        return out

    def finish(self) -> dict[str, np.ndarray]:
        """The grid points no sample reached (NaN values)."""
        return self._emit(len(self.grid))

    def _emit(self, stop: int) -> dict[str, np.ndarray]:
        g = self.grid[self.next:stop]
        self.next = max(stop, self.next)
        return {"l": g, **{n: np.full(len(g), np.nan) for n in self.names}}


class Norms:
    """L2 norms and max |e_lat| of one vehicle's grid errors fed in pieces (trapezoids
    across the pieces' joins included)."""

    def __init__(self):
        self.lat = self.heading = 0.0
        self.max_abs = -np.inf
        self.last: tuple[float, float, float] | None = None

    def feed(self, l: np.ndarray, e_lat: np.ndarray, e_heading: np.ndarray) -> None:
        """Grid points ``l`` [m] with their errors."""
        if not len(l):
            return
        if self.last is not None:
            l, e_lat, e_heading = (np.concatenate(([a], b)) for a, b in
                                   zip(self.last, (l, e_lat, e_heading)))
        self.lat += float(np.trapezoid(e_lat**2, l))
        self.heading += float(np.trapezoid(e_heading**2, l))
        self.max_abs = max(self.max_abs, float(np.max(np.abs(e_lat))))
        self.last = (float(l[-1]), float(e_lat[-1]), float(e_heading[-1]))

    def row(self) -> dict[str, float]:
        """``l2_e_lat, l2_e, max_abs_e_lat``."""
        return {"l2_e_lat": float(np.sqrt(self.lat)),
                "l2_e": float(np.sqrt(self.lat + self.heading)),
                "max_abs_e_lat": self.max_abs}


def l2_norm(values: np.ndarray, l: np.ndarray) -> float:
    """``sqrt(integral values^2 dl)`` by the trapezoidal rule."""
    return float(np.sqrt(np.trapezoid(values**2, l)))


def summarise(errors: pd.DataFrame) -> pd.DataFrame:
    """Per-vehicle norms on the grid: ``vehicle, index, l2_e_lat, l2_e, max_abs_e_lat,
    ratio_e_lat, ratio_e[, platoon]`` (ratios: this vehicle's norm over its predecessor's
    in its platoon; NaN for leaders)."""
    rows = []
    keys = _keys(errors)
    for key, e in errors.groupby(keys + ["vehicle"], sort=True):
        l = e["l"].to_numpy()
        e_lat, e_heading = e["e_lat"].to_numpy(), e["e_heading"].to_numpy()
        labels = dict(zip(keys, key[:-1]))
        rows.append({
            "vehicle": key[-1],
            "index": labels.pop("index"),
            "l2_e_lat": l2_norm(e_lat, l),
            "l2_e": float(np.sqrt(l2_norm(e_lat, l) ** 2 + l2_norm(e_heading, l) ** 2)),
            "max_abs_e_lat": float(np.max(np.abs(e_lat))),
            **labels,
        })
    summary = pd.DataFrame(rows)
    return with_ratios(summary)


def with_ratios(summary: pd.DataFrame) -> pd.DataFrame:
    """Add ``ratio_e_lat, ratio_e``: each vehicle's norm over its predecessor's in its
    platoon (rows in platoon order)."""
    keys = _keys(summary)
    summary = summary.sort_values(keys, kind="stable").reset_index(drop=True)
    before = (summary.groupby("platoon", sort=False) if "platoon" in summary
              else summary)[["l2_e_lat", "l2_e"]].shift(1)
    summary["ratio_e_lat"] = summary["l2_e_lat"] / before["l2_e_lat"]
    summary["ratio_e"] = summary["l2_e"] / before["l2_e"]
    last = [c for c in summary.columns if c != "platoon"] + (
        ["platoon"] if "platoon" in summary else [])
    return summary[last]


def string_stable(summary: pd.DataFrame) -> dict[str, bool]:
    """Definition 1 for ``y = e_lat`` and ``y = e``: every follower's ratio below one (in
    every platoon of ``summary``)."""
    followers = summary[summary["index"] > summary.groupby(
        "platoon")["index"].transform("min")] if "platoon" in summary else summary.iloc[1:]
    return {
        "e_lat": bool((followers["ratio_e_lat"] < 1.0).all()),
        "e": bool((followers["ratio_e"] < 1.0).all()),
    }
