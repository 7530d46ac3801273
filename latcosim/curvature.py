"""A drivable desired path: smoothing that adapts to the drawn network, and a curvature bound.

Lane shapes of real networks are polylines: OSM shape points a few metres apart in a city and
tens of metres apart on a motorway, kinks where an edge meets a junction-internal lane, and
city corners drawn with radii of 2-3 m, tighter than a car can steer. The desired path is a
smoothing spline of the lane-centre polyline (:mod:`latcosim.geometry`) whose smoothing
length L varies along it:

1. **Adaptive smoothing** (unless ``road.smoothing_length`` is given): L is the largest of
   the lengths ``1.0 * 1.6**k`` m (up to about 43 m) for which the fit stays within
   :data:`DEVIATION_TOLERANCE` of the drawn polyline over the fit's reach (``+-2 L``). Long
   straights and finely drawn arcs get long L (the kinks of sparse shape points vanish);
   where the polyline bends sharply L stays short (at least :data:`MIN_SMOOTHING`).
2. **Curvature bound**: wherever the fit is curved more than the vehicle can steer,
   ``kappa_max = tan(max_steer) / (a + b)`` (kinematic bicycle), L grows there until
   ``|kappa| <= kappa_max``. The path then rounds the corner inside the lane, and the
   :class:`PathReport` says where and by how much it leaves the lane centre.

Units: metres, radians, 1/m; curvature positive to the left; offsets positive when the path
lies left of the drawn lane centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d

from latcosim.geometry import (
    FIT_SPACING,
    Chord,
    Curve,
    fit_spline,
    project_on_windows,
    resample_for_fit,
    sample_spline,
    spline_curvature,
)

MIN_SMOOTHING = 1.0
"""Shortest smoothing length [m] (the one that suits finely drawn networks, such as the
test track)."""

LADDER = MIN_SMOOTHING * 1.6 ** np.arange(9)
"""Smoothing lengths [m] tried by the adaptive smoothing, 1 .. 43 m."""

DEVIATION_TOLERANCE = 0.15
"""How far [m] the adaptive smoothing may move the path off the drawn lane centre: below
the drawing accuracy of OSM shapes (decimetres) and a small part of the 0.65 m either side
of a 1.9 m car in a 3.2 m lane."""

MAX_SMOOTHING = 200.0
"""Longest smoothing length [m] the curvature bound may use."""

BOUND_ITERATIONS = 16
"""Refits allowed to bring the curvature under the bound."""

DEPARTURE_THRESHOLD = 0.25
"""Offsets of the path from the drawn lane centre above this [m] are listed as places
where the path leaves the lane centre."""


def max_curvature(max_steer: float, wheelbase: float) -> float:
    """Largest curvature [1/m] a kinematic bicycle steers: ``tan(max_steer) / wheelbase``
    (``max_steer`` [rad] road-wheel angle, ``wheelbase`` a + b [m])."""
    return math.tan(max_steer) / wheelbase


def drawn_curvature(x: np.ndarray, y: np.ndarray, closed: bool,
                    half_chord: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Curvature of a drawn polyline as a driver sees it: ``(s, kappa)`` with ``kappa`` [1/m]
    the unsigned curvature of the circle through the points ``half_chord`` metres before and
    after ``s`` along the polyline (resampled every 0.5 m).

    A drawn arc of radius R >> ``half_chord`` gives 1/R; a kink of angle theta gives
    ``2 sin(theta / 2) / (2 half_chord)`` (a 10 degree kink: 1/11.5 m), so the measure
    does not call every shape point a corner.
    """
    chord = resample_for_fit(x, y, closed)
    s, xs, ys = chord.s, chord.x, chord.y
    k = max(int(round(half_chord / FIT_SPACING)), 1)
    if closed:
        xs, ys = xs[:-1], ys[:-1]
        idx = np.arange(len(xs))
        a, c = (idx - k) % len(xs), (idx + k) % len(xs)
        b = idx
        s = s[:-1]
    else:
        if len(xs) <= 2 * k:
            return s, np.zeros_like(s)
        b = np.arange(k, len(xs) - k)
        a, c = b - k, b + k
        s = s[b]
    ax, ay, bx, by, cx, cy = xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]
    cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    sides = np.hypot(bx - ax, by - ay) * np.hypot(cx - bx, cy - by) * np.hypot(cx - ax, cy - ay)
    return s, 2.0 * np.abs(cross) / np.maximum(sides, 1e-12)


@dataclass(frozen=True)
class PathReport:
    """How the desired path relates to the drawn lanes.

    Attributes
    ----------
    max_curvature : float
        The vehicle's bound kappa_max [1/m].
    min_radius_drawn : float
        Smallest radius of the drawn lane-centre polyline [m] (see :func:`drawn_curvature`),
        and ``min_radius_drawn_at``: the path's arc length there [m].
    min_radius : float
        Smallest radius of the desired path [m], and ``min_radius_at`` [m].
    smoothing : tuple of float
        Smallest and largest smoothing length used [m].
    adaptive : bool
        The smoothing length was adapted (no ``road.smoothing_length`` given).
    bounded : bool
        The curvature bound widened the smoothing somewhere.
    met : bool
        The path's curvature is within the bound everywhere.
    max_offset : float
        Largest |offset| of the path from the drawn lane centre [m].
    departures : tuple of dict
        Stretches where |offset| > :data:`DEPARTURE_THRESHOLD`: ``l_start``, ``l_end``,
        ``l_peak`` [m], ``offset`` [m] (signed, at the peak), ``outside_lane`` (more than
        half a lane width).
    """

    max_curvature: float
    min_radius_drawn: float
    min_radius_drawn_at: float
    min_radius: float
    min_radius_at: float
    smoothing: tuple[float, float]
    adaptive: bool
    bounded: bool
    met: bool
    max_offset: float
    departures: tuple[dict, ...]

    def to_dict(self) -> dict:
        """Plain values for ``meta.json``."""
        def finite(v):
            return round(float(v), 4) if math.isfinite(v) else None

        return {
            "max_curvature": finite(self.max_curvature),
            "min_radius_vehicle": finite(1.0 / self.max_curvature),
            "min_radius_drawn": finite(self.min_radius_drawn),
            "min_radius_drawn_at": finite(self.min_radius_drawn_at),
            "min_radius": finite(self.min_radius),
            "min_radius_at": finite(self.min_radius_at),
            "smoothing_length": [finite(self.smoothing[0]), finite(self.smoothing[1])],
            "adaptive_smoothing": self.adaptive,
            "curvature_bounded": self.bounded,
            "curvature_bound_met": self.met,
            "max_lane_offset": finite(self.max_offset),
            "lane_departures": [dict(d) for d in self.departures],
        }


def _deviation(spline, chord: Chord) -> np.ndarray:
    """Distance [m] of the drawn samples from the fitted curve, normal to it."""
    fx, fy = spline
    u = chord.s
    dx, dy = fx(u, 1), fy(u, 1)
    norm = np.hypot(dx, dy)
    return np.abs(((chord.x - fx(u)) * -dy + (chord.y - fy(u)) * dx) / norm)


def _spread(values: np.ndarray, reach: np.ndarray, closed: bool) -> np.ndarray:
    """Maximum of ``values`` over ``+-reach`` samples (per sample; reach rounded up to a
    few sizes to keep it cheap)."""
    out = np.empty_like(values)
    mode = "wrap" if closed else "nearest"
    for size in np.unique(reach):
        where = reach == size
        out[where] = maximum_filter1d(values, 2 * int(size) + 1, mode=mode)[where]
    return out


VERTICES_ONLY = True


def vertices(chord: Chord) -> np.ndarray:
    """Samples of ``chord`` where the polyline turns (by more than 1e-4 rad): the drawn
    shape points, as opposed to the straight chords between them."""
    dx, dy = np.diff(chord.x), np.diff(chord.y)
    heading = np.arctan2(dy, dx)
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    if chord.closed:
        across = abs(float(np.angle(np.exp(1j * (heading[0] - heading[-1])))))
        turn = np.concatenate(([across], turn, [across]))
    else:
        turn = np.concatenate(([0.0], turn, [0.0]))
    return turn > 1e-4


def adaptive_lengths(chord: Chord, tolerance: float | None = None) -> np.ndarray:
    """Smoothing length per sample of ``chord`` [m]: the largest of :data:`LADDER` whose
    fit, and the fits of every shorter one, stays within ``tolerance`` [m] of the drawn
    shape points (:func:`vertices`; the chords between them are not data) within ``+-2 L``
    of the sample."""
    tolerance = DEVIATION_TOLERANCE if tolerance is None else tolerance
    level = np.zeros(len(chord.s), dtype=int)
    still = np.ones(len(chord.s), dtype=bool)
    drawn = vertices(chord) if VERTICES_ONLY else np.ones(len(chord.s), bool)
    for k, length in enumerate(LADDER):
        if k == 0:
            continue
        deviation = _deviation(fit_spline(chord, float(length), joint=True), chord) * drawn
        reach = np.full(len(chord.s), int(np.ceil(2.0 * length / FIT_SPACING)))
        ok = _spread(deviation, reach, chord.closed) <= tolerance
        still &= ok
        level[still] = k
        if not still.any():
            break
    return LADDER[level]


def bound_curvature(chord: Chord, lengths: np.ndarray, kappa_max: float):
    """Widen the smoothing where the fit is curved more than ``kappa_max`` [1/m].

    Each refit multiplies L by the excess ``|kappa| / (0.97 kappa_max)`` (at most 3) over the
    stretch that exceeds it, spread by a reach that starts at ``L / 2`` and grows by 1.4 per
    refit: a narrow stretch of long L lets the fit bridge the corner freely while the drawn
    lanes either side hold it, so the corner is rounded with little offset; where that
    bridge is still too tight, the stretch widens. Returns ``(spline, lengths, bounded,
    met)``: ``met`` is false if :data:`BOUND_ITERATIONS` refits did not reach the bound
    (a U-turn between adjacent lanes, say).
    """
    target = 0.97 * kappa_max
    lengths = np.asarray(lengths, dtype=float)
    uniform = bool(np.all(lengths == lengths[0]))
    spline = fit_spline(chord, float(lengths[0]) if uniform else lengths)
    bounded, met = False, False
    for iteration in range(BOUND_ITERATIONS + 1):
        kappa = np.abs(spline_curvature(spline, chord.s))
        if kappa.max() <= kappa_max:
            met = True
            break
        if iteration == BOUND_ITERATIONS:
            break
        bounded = True
        excess = np.minimum(np.maximum(kappa / target, 1.0), 3.0)
        reach = np.ceil(0.5 * 1.4**iteration * lengths * excess / FIT_SPACING).astype(int)
        reach = 2 ** np.ceil(np.log2(np.maximum(reach, 1))).astype(int)
        lengths = np.minimum(lengths * _spread(excess, reach, chord.closed), MAX_SMOOTHING)
        spline = fit_spline(chord, lengths)
    return spline, lengths, bounded, met


def lane_offset(curve: Curve, x: np.ndarray, y: np.ndarray, closed: bool,
                window: float = 40.0) -> np.ndarray:
    """Signed offset [m] of each path sample from the drawn polyline ``(x, y)``: positive
    when the path lies left of it. Each sample is projected on the stretch of the polyline
    around its proportional chord length (``+-window`` m), so a route that passes a place
    twice is compared with the right pass."""
    chord = resample_for_fit(x, y, closed)
    px, py = chord.x, chord.y
    n = len(px)
    expected = curve.l / max(curve.l[-1], 1e-9) * (n - 1)
    half = int(np.ceil(window / FIT_SPACING))
    start = np.floor(expected).astype(int)[:, None] - half + np.arange(2 * half + 2)[None, :]
    idx = start % (n - 1) if closed else np.clip(start, 0, n - 1)
    return project_on_windows(curve.x, curve.y, px[idx], py[idx]).offset


def departures(l: np.ndarray, offset: np.ndarray, half_width: float) -> tuple[dict, ...]:
    """Stretches where |offset| > :data:`DEPARTURE_THRESHOLD` (see :class:`PathReport`)."""
    over = np.abs(offset) > DEPARTURE_THRESHOLD
    if not over.any():
        return ()
    edges = np.flatnonzero(np.diff(np.concatenate(([0], over.astype(int), [0]))))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        peak = a + int(np.argmax(np.abs(offset[a:b])))
        out.append({"l_start": round(float(l[a]), 2), "l_end": round(float(l[b - 1]), 2),
                    "l_peak": round(float(l[peak]), 2),
                    "offset": round(float(offset[peak]), 3),
                    "outside_lane": bool(abs(offset[peak]) > half_width)})
    return tuple(out)


def drivable_curve(x: np.ndarray, y: np.ndarray, closed: bool, *, kappa_max: float,
                   lane_width: float, smoothing_length: float | None = None,
                   spacing: float = 0.2) -> tuple[Curve, np.ndarray, PathReport]:
    """The desired path through a drawn polyline, as in the module docstring.

    Parameters
    ----------
    x, y : ndarray
        Drawn lane-centre polyline [m].
    closed : bool
        A loop.
    kappa_max : float
        Curvature bound [1/m] (:func:`max_curvature`).
    lane_width : float
        Width of the lanes [m] (an offset beyond half of it is outside the lane).
    smoothing_length : float or None
        A fixed base smoothing length [m]; None adapts it to the polyline.
    spacing : float
        Arc-length spacing of the samples [m].

    Returns
    -------
    (Curve, ndarray, PathReport)
        The path, its offset from the drawn lane centre at each sample [m], the report.
    """
    chord = resample_for_fit(x, y, closed)
    if smoothing_length is None:
        lengths = adaptive_lengths(chord)
    else:
        lengths = np.full(len(chord.s), float(smoothing_length))
    spline, lengths, bounded, met = bound_curvature(chord, lengths, kappa_max)
    curve = sample_spline(spline, chord, spacing)
    offset = lane_offset(curve, x, y, closed)
    s_drawn, kappa_drawn = drawn_curvature(x, y, closed)
    k_drawn = int(np.argmax(kappa_drawn)) if len(kappa_drawn) else 0
    # Where the tightest drawn place lies on the path (chord length ~ arc length).
    at_drawn = float(s_drawn[k_drawn] / max(chord.total, 1e-9) * curve.l[-1]) \
        if len(kappa_drawn) else 0.0
    k_path = int(np.argmax(np.abs(curve.curvature)))
    kappa_path = float(abs(curve.curvature[k_path]))
    report = PathReport(
        max_curvature=kappa_max,
        min_radius_drawn=1.0 / float(kappa_drawn[k_drawn]) if len(kappa_drawn) and
        kappa_drawn[k_drawn] > 0 else math.inf,
        min_radius_drawn_at=at_drawn,
        min_radius=1.0 / kappa_path if kappa_path > 0 else math.inf,
        min_radius_at=float(curve.l[k_path]),
        smoothing=(float(lengths.min()), float(lengths.max())),
        adaptive=smoothing_length is None,
        bounded=bounded,
        met=met,
        max_offset=float(np.max(np.abs(offset))),
        departures=departures(curve.l, offset, 0.5 * lane_width),
    )
    return curve, offset, report
