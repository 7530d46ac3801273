"""Pure planar geometry: smooth arc-length curves and windowed closest-point projection.

Frames and units: global X-Y in metres (SUMO's network frame), headings in radians
counter-clockwise from the X axis, curvature in 1/m (positive = turning left), arc length in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_smoothing_spline


@dataclass(frozen=True)
class Curve:
    """A curve sampled uniformly in arc length.

    Attributes
    ----------
    l : ndarray
        Arc length of each sample [m], uniform spacing, starting at 0.
    x, y : ndarray
        Position [m].
    heading : ndarray
        Tangent direction [rad], unwrapped (continuous).
    curvature : ndarray
        Signed curvature [1/m], positive to the left.
    """

    l: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray

    @property
    def length(self) -> float:
        """Arc length of the curve [m]."""
        return float(self.l[-1])


def polyline_length(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cumulative chord length of a polyline [m], starting at 0."""
    return np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))


def drop_duplicate_points(x: np.ndarray, y: np.ndarray, tolerance: float = 1e-3):
    """Remove consecutive points closer than ``tolerance`` [m]; returns ``(x, y)``."""
    keep = np.ones(len(x), dtype=bool)
    last = 0
    for i in range(1, len(x)):
        if np.hypot(x[i] - x[last], y[i] - y[last]) < tolerance:
            keep[i] = False
        else:
            last = i
    return x[keep], y[keep]


def resample_polyline(x: np.ndarray, y: np.ndarray, spacing: float):
    """Resample a polyline at (nearly) uniform chord length ``spacing`` [m].

    Returns ``(s, x, y)`` with ``s`` the chord length of the new samples; the end points are
    kept exactly.
    """
    s = polyline_length(x, y)
    n = max(int(np.ceil(s[-1] / spacing)), 1)
    s_new = np.linspace(0.0, s[-1], n + 1)
    return s_new, np.interp(s_new, s, x), np.interp(s_new, s, y)


def smooth_curve(
    x: np.ndarray,
    y: np.ndarray,
    *,
    closed: bool,
    spacing: float = 0.2,
    smoothing_length: float = 1.0,
) -> Curve:
    """Fit a smooth arc-length curve through a polyline with kinks.

    The polyline is resampled every h = 0.5 m, each coordinate is fitted with a cubic
    smoothing spline in chord length (penalty ``lam = smoothing_length**4 / h``, an equivalent
    kernel of width about ``smoothing_length``, which smooths the kinks of SUMO lane shapes
    and leaves arcs of radius R >> smoothing_length unchanged to
    ``(smoothing_length / R)**4``), the spline is
    re-parameterised by its true arc length and sampled every ``spacing`` metres.

    Parameters
    ----------
    x, y : ndarray
        Polyline vertices [m].
    closed : bool
        The polyline is a loop (last point joins the first); the fit then wraps around so the
        curve is smooth across the join, and the returned samples exclude the duplicate end.
    spacing : float
        Arc-length spacing of the returned samples [m].
    smoothing_length : float
        Length scale of the smoothing [m].
    """
    chord = resample_for_fit(x, y, closed)
    spline = fit_spline(chord, smoothing_length)
    return sample_spline(spline, chord, spacing)


FIT_SPACING = 0.5
"""Chord-length spacing h [m] of the resampled polyline a smoothing spline is fitted to."""


@dataclass(frozen=True)
class Chord:
    """A polyline resampled every :data:`FIT_SPACING` in chord length, ready for fitting.

    Attributes
    ----------
    s : ndarray
        Chord length of the samples [m], 0 .. ``total``.
    x, y : ndarray
        The samples [m] (on a loop the last one repeats the first).
    closed : bool
        The polyline is a loop.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    closed: bool

    @property
    def total(self) -> float:
        """Chord length of the whole polyline [m]."""
        return float(self.s[-1])


def resample_for_fit(x: np.ndarray, y: np.ndarray, closed: bool) -> Chord:
    """Drop duplicate points, close a loop and resample every :data:`FIT_SPACING` metres."""
    x, y = drop_duplicate_points(np.asarray(x, float), np.asarray(y, float))
    if len(x) < 2:
        raise ValueError("a curve needs at least two distinct points")
    if closed and np.hypot(x[-1] - x[0], y[-1] - y[0]) > 1e-3:
        x, y = np.append(x, x[0]), np.append(y, y[0])
    s, xs, ys = resample_polyline(x, y, FIT_SPACING)
    return Chord(s=s, x=xs, y=ys, closed=closed)


def fit_spline(chord: Chord, smoothing_length, joint: bool = False):
    """Cubic smoothing splines ``(fx, fy)`` of the coordinates in chord length.

    ``smoothing_length`` [m] is one length scale L (penalty ``lam = L**4 / h``), or one per
    sample of ``chord``: the fit then weighs the samples by ``(L_min / L)**4`` with
    ``lam = L_min**4 / h``, so that the equivalent kernel's width is the local L (Silverman
    1984: the kernel's bandwidth is ``(lam / w)**(1/4)`` where samples have weight w).
    A loop is fitted with ``20 L`` of its other end added on each side, so the fit is
    smooth across the join. ``joint`` fits both coordinates in one go (half the set-up
    cost; equal to the separate fits to rounding), as local lengths always do.
    """
    h = FIT_SPACING
    s, xs, ys = chord.s, chord.x, chord.y
    local = np.ndim(smoothing_length) > 0
    largest = float(np.max(smoothing_length))
    weights = None
    if local:
        lengths = np.asarray(smoothing_length, dtype=float)
        reference = float(lengths.min())
        weights = (reference / lengths) ** 4
    else:
        reference = float(smoothing_length)
    if chord.closed:
        total = chord.total
        pad = min(int(np.ceil(20 * largest / h)), len(s) - 2)
        s_fit = np.concatenate((s[-pad - 1:-1] - total, s, s[1:pad + 1] + total))
        x_fit = np.concatenate((xs[-pad - 1:-1], xs, xs[1:pad + 1]))
        y_fit = np.concatenate((ys[-pad - 1:-1], ys, ys[1:pad + 1]))
        if weights is not None:
            weights = np.concatenate((weights[-pad - 1:-1], weights, weights[1:pad + 1]))
    else:
        s_fit, x_fit, y_fit = s, xs, ys
    lam = reference**4 / h
    if weights is None and not joint:
        return (make_smoothing_spline(s_fit, x_fit, lam=lam),
                make_smoothing_spline(s_fit, y_fit, lam=lam))
    # Both coordinates in one fit (the banded system is set up once).
    both = make_smoothing_spline(s_fit, np.column_stack((x_fit, y_fit)),
                                 w=None if weights is None else np.maximum(weights, 1e-12),
                                 lam=lam)
    return _Coordinate(both, 0), _Coordinate(both, 1)


class _Coordinate:
    """One coordinate of a spline fitted to both: called as ``f(u, nu)``."""

    def __init__(self, spline, column: int):
        self.spline, self.column = spline, column

    def __call__(self, u, nu: int = 0):
        return self.spline(u, nu)[..., self.column]


def spline_curvature(spline, u: np.ndarray) -> np.ndarray:
    """Signed curvature [1/m] of the spline curve ``(fx, fy)`` at parameters ``u``."""
    fx, fy = spline
    dx, dy = fx(u, 1), fy(u, 1)
    ddx, ddy = fx(u, 2), fy(u, 2)
    return (dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3


def arc_table(spline, chord: Chord, spacing: float):
    """``(u, arc)``: the spline's true arc length [m] at chord parameters u on a grid of
    ``spacing / 4`` (chord length differs from arc length slightly)."""
    fx, fy = spline
    total = chord.total
    u = np.linspace(0.0, total, max(int(np.ceil(total / (spacing / 4))), 8) + 1)
    speed = np.hypot(fx(u, 1), fy(u, 1))
    arc = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))))
    return u, arc


def sample_spline(spline, chord: Chord, spacing: float) -> Curve:
    """The spline curve re-parameterised by its true arc length and sampled every
    ``spacing`` metres (a loop without its duplicate end)."""
    fx, fy = spline
    u, arc = arc_table(spline, chord, spacing)
    n = max(round(arc[-1] / spacing), 2)
    l = np.linspace(0.0, arc[-1], n + 1)
    u_l = np.interp(l, arc, u)
    if chord.closed:
        l, u_l = l[:-1], u_l[:-1]
    dx, dy = fx(u_l, 1), fy(u_l, 1)
    ddx, ddy = fx(u_l, 2), fy(u_l, 2)
    curvature = (dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3
    heading = np.unwrap(np.arctan2(dy, dx))
    return Curve(l=l, x=fx(u_l), y=fy(u_l), heading=heading, curvature=curvature)


@dataclass(frozen=True)
class Projection:
    """Closest points of several query points on polylines (vectorised).

    Attributes
    ----------
    index : ndarray of int
        Index (into the candidate window) of the start of the closest segment.
    fraction : ndarray
        Position of the closest point along that segment, 0..1.
    offset : ndarray
        Signed distance of the query point from the polyline [m], positive to the left.
    distance : ndarray
        Unsigned distance [m].
    """

    index: np.ndarray
    fraction: np.ndarray
    offset: np.ndarray
    distance: np.ndarray


def project_on_windows(px: np.ndarray, py: np.ndarray, wx: np.ndarray, wy: np.ndarray) -> Projection:
    """Project points on polyline windows, one window per point.

    Parameters
    ----------
    px, py : ndarray, shape (n,)
        Query points [m].
    wx, wy : ndarray, shape (n, w)
        For each query point, ``w >= 2`` consecutive polyline vertices to search [m].

    Returns
    -------
    Projection
        ``index`` in ``0 .. w-2`` is the closest segment ``[index, index + 1]`` of each window.
    """
    sx = wx[:, 1:] - wx[:, :-1]
    sy = wy[:, 1:] - wy[:, :-1]
    seg2 = sx * sx + sy * sy
    seg2 = np.where(seg2 > 0.0, seg2, 1.0)
    return project_on_segments(px, py, wx[:, :-1], wy[:, :-1], sx, sy, seg2)


def project_on_segments(px: np.ndarray, py: np.ndarray, x0: np.ndarray, y0: np.ndarray,
                        sx: np.ndarray, sy: np.ndarray, seg2: np.ndarray) -> Projection:
    """Project points on windows of segments given by their start and direction.

    Parameters
    ----------
    px, py : ndarray, shape (n,)
        Query points [m].
    x0, y0 : ndarray, shape (n, w)
        Start of each of the ``w`` segments searched for each point [m].
    sx, sy : ndarray, shape (n, w)
        Segment vectors, end minus start [m].
    seg2 : ndarray, shape (n, w)
        Squared segment lengths [m^2], 1 for a segment of zero length.

    Returns
    -------
    Projection
        ``index`` in ``0 .. w-1`` is the closest segment of each window.
    """
    rx = px[:, None] - x0
    ry = py[:, None] - y0
    t = (rx * sx + ry * sy) / seg2
    np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
    dx = rx - t * sx
    dy = ry - t * sy
    d2 = dx * dx + dy * dy
    k = d2.argmin(axis=1)
    # The closest segment of each window, as flat indices into the (n, w) arrays.
    closest = k + np.arange(0, d2.size, d2.shape[1])
    rx, ry = rx.take(closest), ry.take(closest)
    cross = sx.take(closest) * ry - sy.take(closest) * rx
    distance = np.sqrt(d2.take(closest))
    offset = np.where(cross >= 0.0, distance, -distance)
    return Projection(index=k, fraction=t.take(closest), offset=offset, distance=distance)


def crosses_itself(x: np.ndarray, y: np.ndarray, closed: bool) -> bool:
    """Whether the polyline crosses itself: two non-adjacent segments intersect properly,
    or the polyline passes through one of its points twice and the two passes cross there
    (a figure eight through a shared vertex, a vertex of one pass on a segment of the
    other with its neighbours on both sides). Touches (the other pass stays on one side,
    an open end lands on a segment) and runs along a segment of itself do not count.
    Repeated points are dropped first. O(n^2), vectorised per segment."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.concatenate(([True], (np.diff(x) != 0.0) | (np.diff(y) != 0.0)))
    x, y = x[keep], y[keep]
    if closed and len(x) > 1 and x[-1] == x[0] and y[-1] == y[0]:
        x, y = x[:-1], y[:-1]
    vertex_x, vertex_y = x, y          # the vertices, a loop's first not repeated
    if closed:
        x, y = np.append(x, x[0]), np.append(y, y[0])
    ax, ay, bx, by = x[:-1], y[:-1], x[1:], y[1:]
    n = len(ax)
    low_x, high_x = np.minimum(ax, bx), np.maximum(ax, bx)
    low_y, high_y = np.minimum(ay, by), np.maximum(ay, by)

    def orientation(px, py, qx, qy, rx, ry):
        return np.sign((qx - px) * (ry - py) - (qy - py) * (rx - px))

    contacts = set()
    for i in range(n - 2):
        j = np.arange(i + 2, n)
        if closed and i == 0:
            j = j[j != n - 1]
        # only segments whose bounding boxes meet segment i's can touch it
        j = j[(low_x[j] <= high_x[i]) & (high_x[j] >= low_x[i]) & (low_y[j] <= high_y[i])
              & (high_y[j] >= low_y[i])]
        if len(j) == 0:
            continue
        d1 = orientation(ax[i], ay[i], bx[i], by[i], ax[j], ay[j])
        d2 = orientation(ax[i], ay[i], bx[i], by[i], bx[j], by[j])
        d3 = orientation(ax[j], ay[j], bx[j], by[j], ax[i], ay[i])
        d4 = orientation(ax[j], ay[j], bx[j], by[j], bx[i], by[i])
        if np.any((d1 * d2 < 0) & (d3 * d4 < 0)):
            return True
        # A vertex lying on a non-adjacent segment, its start excluded (a segment's start
        # is the previous one's end): decided by the two passes around it. Every vertex
        # but an open path's last is the start of a segment, so the starts of the
        # segments j on segment i and of segment i on the segments j are all there are
        # (the others would lie on an adjacent segment: a pass turning back along itself).
        on = np.flatnonzero(d1 == 0)
        contacts.update((int(k), i) for k in j[on[_inside(ax[i], ay[i], bx[i], by[i],
                                                            ax[j[on]], ay[j[on]])]])
        on = np.flatnonzero(d3 == 0)
        contacts.update((i, int(k)) for k in j[on[_inside(ax[j[on]], ay[j[on]], bx[j[on]],
                                                            by[j[on]], ax[i], ay[i])]])
    return any(_passes_cross(vertex_x, vertex_y, closed, vertex, segment)
               for vertex, segment in contacts)


def _inside(px, py, qx, qy, rx, ry) -> np.ndarray:
    """Whether the points ``r``, on the line through segment ``p``-``q``, lie on it, its
    start ``p`` excluded and its end ``q`` included."""
    along = (rx - px) * (qx - px) + (ry - py) * (qy - py)
    return (along > 0.0) & (along <= (qx - px) ** 2 + (qy - py) ** 2)


def _passes_cross(x: np.ndarray, y: np.ndarray, closed: bool, vertex: int,
                  segment: int) -> bool:
    """Whether the pass of the polyline through ``vertex``, which lies on ``segment`` (from
    point ``segment``, excluded, to the next), crosses the pass along that segment there:
    the vertex's two neighbours lie strictly on the two sides the other pass divides the
    plane into around it. False at an open end, and where a neighbour lies along the
    other pass (an overlap: not decided here)."""
    count = len(x)

    def point(index):
        if closed:
            return x[index % count], y[index % count]
        return (x[index], y[index]) if 0 <= index < count else None

    p = point(vertex)
    # the other pass around p: through the segment's inside, or through its end vertex
    if p == point(segment + 1):
        other = (point(segment), point(segment + 2))
    else:
        other = (point(segment), point(segment + 1))
    own = (point(vertex - 1), point(vertex + 1))
    if None in other or None in own:
        return False            # an open end: the pass stops here, it cannot cross
    (a1, a2), (b1, b2) = ([(q[0] - p[0], q[1] - p[1]) for q in pair] for pair in (other, own))

    def cross_of(u, v):
        return u[0] * v[1] - u[1] * v[0]

    def dot_of(u, v):
        return u[0] * v[0] + u[1] * v[1]

    if any(cross_of(a, b) == 0.0 and dot_of(a, b) > 0.0 for a in (a1, a2) for b in (b1, b2)):
        return False            # a neighbour along the other pass: an overlap, not decided
    turn = cross_of(a2, a1)
    if turn == 0.0 and dot_of(a2, a1) > 0.0:
        return False            # the other pass turns back on itself: no two sides

    def left(b):
        """Whether ray ``b`` lies in the sector swept counter-clockwise from a2 to a1."""
        if turn > 0.0:
            return cross_of(a2, b) > 0.0 and cross_of(b, a1) > 0.0
        if turn < 0.0:
            return cross_of(a2, b) > 0.0 or cross_of(b, a1) > 0.0
        return cross_of(a2, b) > 0.0

    return left(b1) != left(b2)
