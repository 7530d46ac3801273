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
from latcosim.geometry import (
    Curve,
    crosses_itself,
    polyline_length,
    project_on_windows,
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
        self._offsets = np.arange(2 * self._back + 2)

    @classmethod
    def from_polyline(cls, x, y, closed: bool, spacing: float = 0.2,
                      smoothing_length: float = 1.0, **kwargs) -> DesiredPath:
        """Smooth a raw polyline (e.g. SUMO lane shapes) into a desired path
        (``smoothing_length`` [m]: see :func:`latcosim.geometry.smooth_curve`)."""
        curve = smooth_curve(x, y, closed=closed, spacing=spacing,
                             smoothing_length=smoothing_length)
        return cls(curve, closed, **kwargs)

    # -- sample lookup ---------------------------------------------------------------------
    def _samples(self, index: np.ndarray):
        """Sample arrays at integer indices, wrapped over laps (closed) or clipped (open)."""
        n = len(self.curve.l)
        if self.closed:
            lap, k = np.divmod(index, n)
            return k, lap
        return np.clip(index, 0, n - 1), np.zeros_like(index)

    def at(self, l) -> PathPoint:
        """Interpolated path quantities at arc lengths ``l`` [m]."""
        l = np.asarray(l, dtype=float)
        if not self.closed:
            l = np.clip(l, 0.0, self.length)
        u = l / self.spacing
        i = np.floor(u).astype(int)
        if not self.closed:
            i = np.clip(i, 0, len(self.curve.l) - 2)
        f = u - i
        k0, lap0 = self._samples(i)
        k1, lap1 = self._samples(i + 1)
        c = self.curve

        def lerp(a0, a1):
            return a0 + f * (a1 - a0)

        h0 = c.heading[k0] + lap0 * self.turn
        h1 = c.heading[k1] + lap1 * self.turn
        return PathPoint(
            l=l,
            x=lerp(c.x[k0], c.x[k1]),
            y=lerp(c.y[k0], c.y[k1]),
            heading=lerp(h0, h1),
            curvature=lerp(c.curvature[k0], c.curvature[k1]),
        )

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
        if not self.closed:
            start = np.clip(start, 0, max(len(self.curve.l) - len(self._offsets), 0))
        index = start[:, None] + self._offsets[None, :]
        k, _ = self._samples(index)
        proj = project_on_windows(px, py, self.curve.x[k], self.curve.y[k])
        l = (start + proj.index + proj.fraction) * self.spacing
        point = self.at(l)
        return Tracking(l=l, e_lat=proj.offset, heading=point.heading, curvature=point.curvature)

    def to_frame(self) -> pd.DataFrame:
        """The path as a table: ``l`` [m], ``x`` [m], ``y`` [m], ``heading`` [rad], ``curvature`` [1/m]."""
        c = self.curve
        return pd.DataFrame(
            {"l": c.l, "x": c.x, "y": c.y, "heading": c.heading, "curvature": c.curvature}
        )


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
    closed = bool(np.hypot(x[-1] - x[0], y[-1] - y[0]) < 2.0) and length > 20.0
    if closed:
        x, y = x[:-1], y[:-1]
    if not allow_crossing and crosses_itself(x, y, closed):
        raise LatcosimError(f"desired-path polyline {path} crosses itself: fix it, or set "
                            "road.allow_crossing = true for a figure eight")
    return x, y, closed
