"""A drivable desired path: smoothing that adapts to the drawn network, and a curvature bound.

Lane shapes of real networks are polylines: OSM shape points a few metres apart in a city and
tens of metres apart on a motorway, kinks where an edge meets a junction-internal lane, and
city corners drawn with radii of 2-3 m, tighter than a car can steer. The desired path is a
smoothing spline of the lane-centre polyline (:mod:`latcosim.road.geometry`) whose smoothing
length L varies along it:

1. **Adaptive smoothing** (unless ``road.smoothing_length`` is given): L is the largest of
   the lengths ``1.0 * 1.6**k`` m (up to about 43 m) for which the fit stays within
   :data:`DEVIATION_TOLERANCE` of the drawn polyline over the fit's reach (``+-2 L``). Long
   straights and finely drawn arcs get long L (the kinks of sparse shape points vanish);
   where the polyline bends sharply L stays short (at least :data:`MIN_SMOOTHING`).
2. **Curvature bound**: wherever the fit is curved more than the vehicle can steer,
   ``kappa_max = tan(max_steer) / (a + b)`` (kinematic bicycle), L grows there until
   ``|kappa| <= PATH_FRACTION * kappa_max`` (:data:`PATH_FRACTION`: headroom for the
   feedback). The path then rounds the corner, inside the lane where it can, and the
   :class:`PathReport` says where and by how much it leaves the lane centre.

Units: metres, radians, 1/m; curvature positive to the left; offsets positive when the path
lies left of the drawn lane centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d

from latcosim.road.geometry import (
    FIT_SPACING,
    Chord,
    Curve,
    arc_table,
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

MAX_SMOOTHING = 50.0
"""Longest smoothing length [m] the curvature bound may use."""

MAX_REACH = 64.0
"""Farthest [m] the curvature bound widens the smoothing around a place that is too tight
(a U-turn between adjacent lanes is not made drivable by smoothing the whole route)."""

BOUND_ITERATIONS = 16
"""Refits allowed to bring the curvature under the bound."""

PATH_FRACTION = 0.85
"""The path is curved at most this fraction of the vehicle's kappa_max: the bicycle model's
linear tyres need ``delta = (a + b) kappa`` at low speed (0.56 rad at kappa_max, more than
``max_steer``), and the feedback needs room to correct errors; at 0.85 the path's
feed-forward takes 93 % of ``max_steer`` (R >= 5.95 m for the default vehicle)."""

MAX_OFFSET_LANES = 2.0
"""How far the curvature bound may move the path off the drawn lane centre, in lane widths:
a corner drawn with R 1.75 m and turned through more than 90 degrees needs the path about
4 m inside it to reach R 5.95 m (a bs3d junction), which is what a car does across the
junction's area; beyond two lane widths (a U-turn between the two lanes of a street) the
bound gives way there and the report says so (``met`` false)."""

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
    ``2 sin(theta / 2) / half_chord`` (a 10 degree kink: 1/11.5 m), so the measure
    does not call every shape point a corner.
    """
    chord = resample_for_fit(x, y, closed)
    s, xs, ys = chord.s, chord.x, chord.y
    k = max(round(half_chord / FIT_SPACING), 1)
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
            "min_radius_bound": finite(1.0 / (PATH_FRACTION * self.max_curvature)),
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


def vertices(chord: Chord) -> np.ndarray:
    """Samples of ``chord`` where the polyline turns (by more than 1e-4 rad), and the ends of
    an open one: the drawn shape points, as opposed to the straight chords between them."""
    dx, dy = np.diff(chord.x), np.diff(chord.y)
    heading = np.arctan2(dy, dx)
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    if chord.closed:
        across = abs(float(np.angle(np.exp(1j * (heading[0] - heading[-1])))))
        turn = np.concatenate(([across], turn, [across]))
    else:
        turn = np.concatenate(([np.inf], turn, [np.inf]))
    return turn > 1e-4


SAG_ALLOWANCE = 0.5
"""Most [m] the adaptive smoothing may add to :data:`DEVIATION_TOLERANCE` at a shape point
for the sag of the chords beside it."""


def allowances(chord: Chord, drawn: np.ndarray) -> np.ndarray:
    """Per sample: how far [m] a smooth curve through the shape points lies from the chords
    at a shape point, about ``theta d / 8`` for a point turning by theta (over it and the
    samples beside it) whose nearer neighbouring shape point (beyond 1 m) is d away (the
    sag of an arc's chords, ``d**2 / (8 R)``), at most :data:`SAG_ALLOWANCE`."""
    out = np.zeros(len(chord.s))
    index = np.flatnonzero(drawn)
    if len(index) < 2:
        return out
    heading = np.arctan2(np.diff(chord.y), np.diff(chord.x))
    turn = np.zeros(len(chord.s))
    turn[1:-1] = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    turn = np.convolve(turn, np.ones(3), "same")
    place = chord.s[index]
    if chord.closed:
        place = np.concatenate((place - chord.total, place, place + chord.total))
    later = np.searchsorted(place, chord.s[index] + 1.0, side="right")
    earlier = np.searchsorted(place, chord.s[index] - 1.0, side="left") - 1
    after = np.where(later < len(place), place[np.minimum(later, len(place) - 1)]
                     - chord.s[index], np.inf)
    before = np.where(earlier >= 0, chord.s[index] - place[np.maximum(earlier, 0)], np.inf)
    gap = np.minimum(before, after)
    out[index] = np.minimum(SAG_ALLOWANCE, turn[index] * np.where(np.isfinite(gap), gap, 0.0)
                            / 8.0)
    # The samples of one shape point (within 1 m) share its allowance.
    return np.where(drawn, maximum_filter1d(out, 5, mode="wrap" if chord.closed else
                                            "nearest"), 0.0)


def adaptive_lengths(chord: Chord, tolerance: float | None = None) -> np.ndarray:
    """Smoothing length per sample of ``chord`` [m]: the largest of :data:`LADDER` whose
    fit, and the fits of every shorter one, stays within ``tolerance`` [m] (plus the chords'
    sag, :func:`allowances`) of the drawn shape points (:func:`vertices`; the chords between
    them are not data) within ``+-2 L`` of the sample, growing by at most :data:`SLOPE`."""
    tolerance = DEVIATION_TOLERANCE if tolerance is None else tolerance
    level = np.zeros(len(chord.s), dtype=int)
    still = np.ones(len(chord.s), dtype=bool)
    drawn = vertices(chord)
    allowed = tolerance + allowances(chord, drawn)
    for k, length in enumerate(LADDER):
        if k == 0:
            continue
        deviation = _deviation(fit_spline(chord, float(length), joint=True), chord)
        excess = np.where(drawn, deviation - allowed, -np.inf)
        reach = np.full(len(chord.s), int(np.ceil(2.0 * length / FIT_SPACING)))
        ok = _spread(excess, reach, chord.closed) <= 0.0
        still &= ok
        level[still] = k
        if not still.any():
            break
    return limit_slope(LADDER[level], SLOPE, chord.closed)


SLOPE = 0.25
"""How fast the adaptive smoothing length may grow along the path [m per m]: long L next to
short L would let the weakly held stretch swing about the strongly held one."""


def limit_slope(lengths: np.ndarray, slope: float, closed: bool) -> np.ndarray:
    """The largest ``L' <= lengths`` with ``|dL'/ds| <= slope`` (per sample of
    :data:`FIT_SPACING`): ``L'(s) = min over s' of L(s') + slope |s - s'|``."""
    n = len(lengths)
    values = np.tile(lengths, 3) if closed else lengths
    s = slope * FIT_SPACING * np.arange(len(values))
    forward = s + np.minimum.accumulate(values - s)
    backward = -s + np.minimum.accumulate((values + s)[::-1])[::-1]
    out = np.minimum(forward, backward)
    return out[n:2 * n] if closed else out


def bound_curvature(chord: Chord, lengths: np.ndarray, kappa_max: float,
                    max_offset: float = math.inf):
    """Widen the smoothing where the fit is curved more than ``kappa_max`` [1/m].

    Each refit multiplies L by the squared excess ``(|kappa| / (0.97 kappa_max))**2`` (at
    most 3) over the stretch that exceeds it, spread by a reach that starts at ``L / 2`` and
    grows by 1.25 per refit (at most :data:`MAX_REACH`): a narrow stretch of long L lets the
    fit bridge the corner freely while the drawn lanes either side hold it, so the corner is
    rounded with little offset; where that bridge is still too tight, the stretch widens.
    The curvature is checked every 0.1 m. Returns ``(spline, lengths, bounded, met)``:
    ``met`` is false if :data:`BOUND_ITERATIONS` refits did not reach the bound everywhere.
    A place where reaching it would take the path more than ``max_offset`` [m] off the drawn
    polyline (a U-turn between adjacent lanes, say) keeps the last smoothing within
    ``max_offset`` there (``met`` false); the refits go on at every other place, so one
    corner that cannot be rounded does not leave the others unbounded.
    """
    target = 0.97 * kappa_max
    lengths = np.asarray(lengths, dtype=float)
    uniform = bool(np.all(lengths == lengths[0]))
    spline = fit_spline(chord, float(lengths[0]) if uniform else lengths)
    bounded, met = False, False
    check = np.linspace(0.0, chord.total, int(np.ceil(chord.total / 0.1)) + 1)
    frozen = np.zeros(len(chord.s), bool)   # places that may not widen (offset too large)
    for iteration in range(BOUND_ITERATIONS + 1):
        fine = np.abs(spline_curvature(spline, check))
        if fine.max() <= kappa_max:
            met = True
            break
        if iteration == BOUND_ITERATIONS:
            break
        bounded = True
        # The largest curvature within a sample's 0.5 m, at the samples.
        kappa = np.interp(chord.s, check, maximum_filter1d(fine, 7))
        excess = np.minimum(np.maximum(kappa / target, 1.0) ** 2, 3.0)
        if frozen.any():
            excess[frozen] = 1.0
            if not (excess > 1.0).any():
                break   # what is left over the bound cannot be rounded within max_offset
        reach = np.ceil(0.5 * 1.25**iteration * lengths * excess / FIT_SPACING)
        reach = 2 ** np.ceil(np.log2(np.clip(reach, 1, MAX_REACH / FIT_SPACING))).astype(int)
        wider = np.minimum(lengths * _spread(excess, reach, chord.closed), MAX_SMOOTHING)
        if frozen.any():
            wider[frozen] = lengths[frozen]
        candidate = fit_spline(chord, wider)
        over = _deviation(candidate, chord) > max_offset
        if over.any():
            # Where the wider fit went too far off, and the stretch that widened for it,
            # keep the present smoothing; retry the others.
            grew = wider > lengths
            stretch = _spread(over.astype(float), reach, chord.closed) > 0.0
            newly = stretch & grew
            if not newly.any():
                break
            frozen |= newly
            continue
        spline, lengths = candidate, wider
    return spline, lengths, bounded, met


def lane_offset(curve: Curve, chord: Chord, parameter: np.ndarray,
                window: float = 6.0) -> np.ndarray:
    """Signed offset [m] of each path sample from the drawn polyline (``chord``): positive
    when the path lies left of it. Each sample is projected on the stretch of the polyline
    within ``+-window`` m of its own spline parameter ``parameter`` (its chord length), so a
    route that passes a place twice is compared with the right pass."""
    px, py = chord.x, chord.y
    n = len(px)
    half = int(np.ceil(window / FIT_SPACING))
    start = np.floor(parameter / FIT_SPACING).astype(int)[:, None] - half \
        + np.arange(2 * half + 2)[None, :]
    idx = start % (n - 1) if chord.closed else np.clip(start, 0, n - 1)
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
        The vehicle's curvature limit [1/m] (:func:`max_curvature`); the path keeps to
        :data:`PATH_FRACTION` of it.
    lane_width : float
        Width of the lanes [m]: an offset beyond half of it is outside the lane, and the
        curvature bound gives way (``met`` false) rather than move the path more than
        :data:`MAX_OFFSET_LANES` lane widths off the drawn centre.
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
    spline, lengths, bounded, met = bound_curvature(chord, lengths, PATH_FRACTION * kappa_max,
                                                    max_offset=MAX_OFFSET_LANES * lane_width)
    curve = sample_spline(spline, chord, spacing)
    u, arc = arc_table(spline, chord, spacing)
    offset = lane_offset(curve, chord, np.interp(curve.l, arc, u))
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
