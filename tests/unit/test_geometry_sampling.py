"""How latcosim.road.geometry samples: the number and spacing of the samples of a smoothed
curve and of a resampled polyline, the duplicate-point tolerance, the error for a polyline
without two distinct points.

Closed forms used: a smoothing spline reproduces a straight line exactly (a line has no
second derivative to penalise), so the smoothed curve of a straight polyline of length D is
that line, with arc length D; its samples are the nearest whole number of intervals to
D / spacing (at least two) apart, all on the line, with its heading and no curvature. SUMO's
angle convention (degrees clockwise from north) gives the heading in radians counter-
clockwise from east as pi/2 - radians(angle).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim.road.geometry import (
    drop_duplicate_points,
    polyline_length,
    resample_polyline,
    smooth_curve,
)


def straight(length: float, sumo_angle: float, start=(3.0, -7.0), vertex_spacing: float = 1.0):
    """Vertices of a straight road of ``length`` [m] towards SUMO angle ``sumo_angle`` [deg]
    (clockwise from north), about ``vertex_spacing`` apart, and its heading [rad, CCW from
    east]."""
    heading = math.pi / 2 - math.radians(sumo_angle)
    s = np.linspace(0.0, length, max(round(length / vertex_spacing), 1) + 1)
    return start[0] + s * math.cos(heading), start[1] + s * math.sin(heading), heading


@pytest.mark.parametrize(("length", "spacing", "intervals"), [
    (10.13, 0.2, 51),   # 50.65 intervals: rounded up
    (10.07, 0.2, 50),   # 50.35: rounded down
    (30.0, 0.2, 150),
    (2.2, 1.0, 2),      # 2.2: two intervals of 1.1 m
    (2.0, 3.0, 2),      # 0.67: at least two intervals
])
@pytest.mark.parametrize("sumo_angle", [0.0, 90.0, 225.0])
def test_samples_of_a_straight_line(length, spacing, intervals, sumo_angle):
    x, y, heading = straight(length, sumo_angle)
    c = smooth_curve(x, y, closed=False, spacing=spacing)
    assert len(c.l) == intervals + 1
    assert c.length == pytest.approx(length, rel=1e-9)
    np.testing.assert_allclose(c.l, np.linspace(0.0, length, intervals + 1), atol=1e-9)
    np.testing.assert_allclose(c.x, x[0] + c.l * math.cos(heading), atol=1e-9)
    np.testing.assert_allclose(c.y, y[0] + c.l * math.sin(heading), atol=1e-9)
    # The heading is unwrapped from atan2, in (-pi, pi].
    expected = math.atan2(math.sin(heading), math.cos(heading))
    np.testing.assert_allclose(c.heading, expected, atol=1e-9)
    np.testing.assert_allclose(c.curvature, 0.0, atol=1e-9)


def test_sumo_angles_give_the_headings_of_the_compass():
    """North (0 deg) is +y (pi/2), east (90 deg) is +x (0), south-west (225 deg) is -3 pi/4."""
    for angle, heading in [(0.0, math.pi / 2), (90.0, 0.0), (225.0, -3 * math.pi / 4)]:
        c = smooth_curve(*straight(20.0, angle)[:2], closed=False)
        np.testing.assert_allclose(c.heading, heading, atol=1e-9)


@pytest.mark.parametrize(("x", "y", "spacing", "intervals"), [
    ([0.0, 10.0, 10.0], [0.0, 0.0, 7.3], 0.5, 35),   # 34.6 -> 35 (never above spacing)
    ([0.0, 3.0], [0.0, 4.0], 0.5, 10),                # exactly 10
    ([0.0, 0.3], [0.0, 0.4], 1.0, 1),                 # shorter than spacing: the two ends
    ([0.0, 0.3], [0.0, 0.4], 0.5, 1),                 # exactly one spacing
])
def test_resample_polyline_uses_the_fewest_intervals_not_above_spacing(x, y, spacing,
                                                                        intervals):
    """ceil(length / spacing) intervals, equal, the ends kept."""
    x, y = np.array(x), np.array(y)
    s, xs, ys = resample_polyline(x, y, spacing)
    length = np.sum(np.hypot(np.diff(x), np.diff(y)))
    assert len(s) == intervals + 1
    np.testing.assert_allclose(s, np.linspace(0.0, length, intervals + 1), atol=1e-12)
    assert (xs[0], ys[0], xs[-1], ys[-1]) == (x[0], y[0], x[-1], y[-1])


def test_polyline_length_of_a_right_angle():
    np.testing.assert_allclose(polyline_length(np.array([0.0, 3.0, 3.0]),
                                               np.array([0.0, 0.0, -4.0])), [0.0, 3.0, 7.0])


def test_points_exactly_the_tolerance_apart_are_kept():
    """Only points closer than the tolerance are duplicates: 0.5 m apart with a 0.5 m
    tolerance all stay; a point 0.25 m on is dropped and the next one is measured from the
    last kept point."""
    x = np.array([0.0, 0.5, 1.0, 1.25, 1.5])
    xd, yd = drop_duplicate_points(x, np.zeros(5), tolerance=0.5)
    np.testing.assert_array_equal(xd, [0.0, 0.5, 1.0, 1.5])
    np.testing.assert_array_equal(yd, np.zeros(4))
    # The default tolerance is 1 mm, in y as well.
    y = np.array([0.0, 0.0009, 0.002, 0.0035])
    xd, yd = drop_duplicate_points(np.zeros(4), y)
    np.testing.assert_array_equal(yd, [0.0, 0.002, 0.0035])


@pytest.mark.parametrize("points", [
    ([1.0, 1.0], [2.0, 2.0]),
    ([5.0], [5.0]),
    ([0.0, 0.0004, 0.0008], [0.0, 0.0, 0.0]),
])
def test_a_curve_without_two_distinct_points_is_refused_with_the_reason(points):
    with pytest.raises(ValueError, match="^a curve needs at least two distinct points$"):
        smooth_curve(np.array(points[0]), np.array(points[1]), closed=False)
