"""The desired path: a smooth arc-length curve with windowed closest-point projection.

Arc length ``l`` [m] keeps increasing on a closed circuit (lap 2 starts at ``l = length``);
headings [rad] are counter-clockwise from X and continuous in ``l``; curvature [1/m] is positive
to the left. Lateral errors are positive when the point is left of the path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from latcosim.exceptions import LatcosimError
from latcosim.road.geometry import (
    Curve,
    crosses_itself,
    polyline_length,
    project_on_segments,
    smooth_curve,
)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles [rad] to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


@dataclass(frozen=True)
class PathPoint:
    """Path quantities at arc lengths ``l`` (arrays of equal shape).

    Attributes
    ----------
    l : ndarray
        Arc length [m].
    x, y : ndarray
        Position [m].
    heading : ndarray
        Tangent direction [rad], continuous over laps.
    curvature : ndarray
        Curvature [1/m].
    """

    l: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray


@dataclass(frozen=True)
class Tracking:
    """Closest-point projection of vehicles' positions on the path.

    Attributes
    ----------
    l : ndarray
        Arc length of the closest point [m].
    e_lat : ndarray
        Signed lateral distance of the position from the path [m], left positive.
    heading : ndarray
        Path heading at the closest point [rad].
    curvature : ndarray
        Path curvature at the closest point [1/m].
    """

    l: np.ndarray
    e_lat: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray


class DesiredPath:
    """A smooth path sampled uniformly in arc length, open or closed (a circuit).

    Parameters
    ----------
    curve : Curve
        Samples of one lap (closed) or of the whole path (open).
    closed : bool
        The path is a loop; arc length then continues past ``length`` into the next lap.
    window : float
        Half-width of the projection search window around the expected arc length [m].
    """

    def __init__(self, curve: Curve, closed: bool, window: float = 3.0):
        self.curve = curve
        self.closed = closed
        self.lane_width = 3.2
        """Width [m] of the lanes the path runs on (set from the network when built from it)."""
        self.lane_offset: np.ndarray | None = None
        """Offset [m] of each sample from the drawn lane centre, left positive (set when the
        path is built from a network: :func:`latcosim.cosim.loop.build_path`)."""
        self.report = None
        """The :class:`latcosim.road.curvature.PathReport` of a path built from a network."""
        self.lane_changes: list[dict] = []
        """The lane changes of the path (set when built from a route; see
        :func:`latcosim.cosim.loop.build_path`)."""
        self.spacing = float(curve.l[1] - curve.l[0])
        n = len(curve.l)
        self.length = n * self.spacing if closed else float(curve.l[-1])
        # One lap's heading gain (2 pi for a counter-clockwise circuit).
        if closed:
            last_step = wrap_angle(curve.heading[0] - curve.heading[-1])
            self.turn = float(curve.heading[-1] - curve.heading[0] + last_step)
        else:
            self.turn = 0.0
        self._back = int(np.ceil(window / self.spacing))
        self._offsets = np.arange(2 * self._back + 1)
        self._segments, self._samples_table = self._tables()
        # Every search window as a view: [:, k] is the window that starts at sample k.
        self._windows = np.lib.stride_tricks.sliding_window_view(
            self._segments, len(self._offsets), axis=1)

    def _tables(self):
        """Lookup tables of the samples, so that a projection or an interpolation gathers
        once (columns are samples, rows are quantities).

        ``segments[:, k]``: ``(x, y, sx, sy, seg2)`` of the segment from sample ``k`` to the
        next one (on a circuit ``k`` counts on past the lap's end by one search window,
        wrapping around; after the end of an open path the segments have zero length and
        ``seg2 = 1``). ``samples[:, k]``: ``(x, y, heading, curvature)`` at sample ``k`` and at
        the next one, and the next one's lap increment (0, or 1 from a circuit's last sample).
        """
        c = self.curve
        n = len(c.l)
        reach = np.arange(n + len(self._offsets) + 1)
        if self.closed:
            k, k_next = reach % n, (reach + 1) % n
        else:
            k, k_next = np.minimum(reach, n - 1), np.minimum(reach + 1, n - 1)
        sx, sy = c.x[k_next] - c.x[k], c.y[k_next] - c.y[k]
        seg2 = sx * sx + sy * sy
        segments = np.array((c.x[k], c.y[k], sx, sy, np.where(seg2 > 0.0, seg2, 1.0)))
        k, k_next = k[:n], k_next[:n]
        lap = (reach[:n] + 1) // n if self.closed else np.zeros(n)
        samples = np.array((c.x, c.y, c.heading, c.curvature, c.x[k_next], c.y[k_next],
                            c.heading[k_next], c.curvature[k_next], lap), dtype=float)
        return segments, samples

    @classmethod
    def from_polyline(cls, x, y, closed: bool, spacing: float = 0.2,
                      smoothing_length: float = 1.0, **kwargs) -> DesiredPath:
        """Smooth a raw polyline (e.g. SUMO lane shapes) into a desired path
        (``smoothing_length`` [m]: see :func:`latcosim.road.geometry.smooth_curve`)."""
        curve = smooth_curve(x, y, closed=closed, spacing=spacing,
                             smoothing_length=smoothing_length)
        return cls(curve, closed, **kwargs)

    # -- sample lookup ---------------------------------------------------------------------
    def _interpolate(self, l: np.ndarray) -> np.ndarray:
        """Rows ``(x, y, heading, curvature)`` at arc lengths ``l`` (n,) [m], linearly
        interpolated between samples: array (4, n)."""
        u = l / self.spacing
        i = np.floor(u).astype(int)
        n = len(self.curve.l)
        if self.closed:
            lap, k = i // n, i % n
        else:
            i = np.minimum(np.maximum(i, 0), n - 2)
            k = i
        f = u - i
        g = self._samples_table.take(k, axis=1)
        if self.closed:
            # Headings continue over laps: lap * turn on the sample and on the next one (one
            # lap more for the next one of a lap's last sample).
            g[2:7:4] += lap * self.turn
            if k.max() == n - 1:
                g[6] = self._samples_table[6].take(k) + (lap + g[8]) * self.turn
        a0 = g[:4]
        return a0 + f * (g[4:8] - a0)

    def at(self, l) -> PathPoint:
        """Interpolated path quantities at arc lengths ``l`` [m]."""
        l = np.asarray(l, dtype=float)
        if not self.closed:
            l = np.clip(l, 0.0, self.length)
        point = self._interpolate(l.reshape(-1))
        x, y, heading, curvature = point[:, 0] if l.ndim == 0 else point.reshape((4,) + l.shape)
        return PathPoint(l=l, x=x, y=y, heading=heading, curvature=curvature)

    def locate(self, px, py) -> np.ndarray:
        """Global closest-point arc length (first lap) of points [m]; for initialisation only."""
        px, py = np.atleast_1d(px), np.atleast_1d(py)
        d2 = (self.curve.x[None, :] - px[:, None]) ** 2 + (self.curve.y[None, :] - py[:, None]) ** 2
        guess = self.curve.l[np.argmin(d2, axis=1)]
        return self.project(px, py, guess).l

    def project(self, px: np.ndarray, py: np.ndarray, l_hint: np.ndarray) -> Tracking:
        """Project positions on the path, searching only within the window around ``l_hint``.

        The windowed search keeps the projection on the right lap of a circuit and on the
        right pass of a route that visits a place twice.

        Parameters
        ----------
        px, py : ndarray, shape (n,)
            Positions [m].
        l_hint : ndarray, shape (n,)
            Expected arc lengths (e.g. the previous step's) [m].
        """
        start = np.floor(np.asarray(l_hint) / self.spacing).astype(int) - self._back
        n = len(self.curve.l)
        if self.closed:
            first = start % n
        else:
            start = np.minimum(np.maximum(start, 0), max(n - len(self._offsets) - 1, 0))
            first = start
        x0, y0, sx, sy, seg2 = self._windows[:, first]
        proj = project_on_segments(px, py, x0, y0, sx, sy, seg2)
        l = (start + proj.index + proj.fraction) * self.spacing
        point = self._interpolate(l if self.closed else np.clip(l, 0.0, self.length))
        return Tracking(l=l, e_lat=proj.offset, heading=point[2], curvature=point[3])

    def to_frame(self) -> pd.DataFrame:
        """The path as a table: ``l`` [m], ``x`` [m], ``y`` [m], ``heading`` [rad], ``curvature``
        [1/m], and ``lane_offset`` [m] (offset from the drawn lane centre, left positive) for
        a path built from a network."""
        c = self.curve
        table = {"l": c.l, "x": c.x, "y": c.y, "heading": c.heading, "curvature": c.curvature}
        if self.lane_offset is not None:
            table["lane_offset"] = self.lane_offset
        return pd.DataFrame(table)


def read_polyline(path, allow_crossing: bool = False):
    """An explicit desired path from a CSV with columns ``x, y`` [m]: ``(x, y, closed)``.

    Closed when the ends are less than 2 m apart. Raises :class:`LatcosimError` for a missing
    or malformed file, fewer than 2 distinct points or less than 10 m, and a polyline that
    crosses itself unless ``allow_crossing``.
    """
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        raise LatcosimError(f"desired-path polyline not found: {path}")
    try:
        table = pd.read_csv(path)
        x, y = table["x"].to_numpy(float), table["y"].to_numpy(float)
    except (KeyError, ValueError, pd.errors.ParserError) as exc:
        raise LatcosimError(f"{path} needs numeric columns x, y [m] ({exc})".splitlines()[0]) from None
    keep = np.concatenate(([True], np.hypot(np.diff(x), np.diff(y)) > 1e-3))
    x, y = x[keep], y[keep]
    length = polyline_length(x, y)[-1] if len(x) > 1 else 0.0
    if len(x) < 2 or length < 10.0:
        raise LatcosimError(f"desired-path polyline {path} is too short ({len(x)} points, "
                            f"{length:.1f} m): give at least 10 m")
    closed = bool(np.hypot(x[-1] - x[0], y[-1] - y[0]) < 2.0 and length > 20.0)
    if closed:
        x, y = x[:-1], y[:-1]
    if not allow_crossing and crosses_itself(x, y, closed):
        raise LatcosimError(f"desired-path polyline {path} crosses itself: fix it, or set "
                            "road.allow_crossing = true for a figure eight")
    return x, y, closed
