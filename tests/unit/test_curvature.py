"""The drivable desired path (latcosim.road.curvature), without SUMO: curvature bound, rounding
inside the lane, adaptive smoothing, the report."""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim.road.curvature import (
    DEPARTURE_THRESHOLD,
    MAX_OFFSET_LANES,
    PATH_FRACTION,
    drawn_curvature,
    drivable_curve,
    max_curvature,
)
from latcosim.road.geometry import smooth_curve
from latcosim.vehicle.bicycle import BicycleParameters

KAPPA_MAX = max_curvature(BicycleParameters().max_steer, BicycleParameters().wheelbase)
LANE_WIDTH = 3.2


def corner_polyline(radius: float, turn: float = math.pi / 2, straight: float = 60.0,
                    spacing: float = 1.0):
    """Two straights joined by an arc of ``radius`` [m] turning ``turn`` [rad] to the left,
    sampled every ``spacing`` metres (as SUMO lane shapes are after route_polyline)."""
    s_in = np.arange(-straight, 0.0, spacing)
    arc = np.arange(0.0, radius * turn, min(spacing, radius * turn / 8))
    s_out = np.arange(0.0, straight + 1e-9, spacing)
    x = np.concatenate((s_in, radius * np.sin(arc / radius),
                        radius * np.sin(turn) + s_out * np.cos(turn)))
    y = np.concatenate((0 * s_in, radius * (1 - np.cos(arc / radius)),
                        radius * (1 - np.cos(turn)) + s_out * np.sin(turn)))
    return x, y


def test_kappa_max_is_the_kinematic_bicycle_limit():
    # Apollo's MKZ: 8.203 rad at the wheel / 16 -> 0.5127 rad; R = (a + b) / tan = 5.06 m.
    p = BicycleParameters()
    assert p.max_steer == pytest.approx(8.20304748437 / 16.0, rel=1e-3)
    assert 1.0 / KAPPA_MAX == pytest.approx(2.85 / math.tan(0.5127), rel=1e-9)
    assert 1.0 / KAPPA_MAX == pytest.approx(5.06, abs=0.01)


@pytest.mark.parametrize("smoothing_length", [None, 1.0])
@pytest.mark.parametrize("radius", [2.0, 3.0])
def test_a_tight_corner_is_rounded_to_the_bound(radius, smoothing_length):
    """A 90 degree corner drawn with R = 2 m or 3 m: the path's |kappa| never exceeds the
    bound, PATH_FRACTION kappa_max (the unbounded smoothing gives about 1/R), it still
    turns by exactly 90 degrees, and it cuts the corner by at least what an arc of the
    bound's radius R_b tangent to both straights would, (R_b - R)(sqrt 2 - 1), and by at
    most 1.3 times that (the spline's curvature is bell-shaped, not a plateau). That is
    inside the lane for R = 3 m (arc 1.22 m, path 1.50 m); for R = 2 m even the arc needs 1.64 m, more than
    half the 3.2 m lane, and the report says the path leaves it."""
    x, y = corner_polyline(radius)
    unbounded = smooth_curve(x, y, closed=False, smoothing_length=1.0)
    assert np.max(np.abs(unbounded.curvature)) > 1.5 * KAPPA_MAX
    curve, offset, report = drivable_curve(x, y, False, kappa_max=KAPPA_MAX,
                                           lane_width=LANE_WIDTH,
                                           smoothing_length=smoothing_length)
    bound = PATH_FRACTION * KAPPA_MAX
    assert np.max(np.abs(curve.curvature)) <= bound * (1 + 1e-9)
    assert report.met and report.bounded
    assert curve.heading[-1] - curve.heading[0] == pytest.approx(math.pi / 2, abs=1e-3)
    arc = (1.0 / bound - radius) * (math.sqrt(2.0) - 1.0)
    cut = np.max(np.abs(offset))
    assert arc <= cut < 1.3 * arc
    # The path cuts to the inside: left of the drawn centre in a left turn.
    assert offset[np.argmax(np.abs(offset))] > 0.0
    # Far from the corner the path is on the lane centre.
    far = np.abs(curve.l - curve.l[np.argmax(np.abs(offset))]) > 25.0
    assert np.max(np.abs(offset[far])) < 0.03
    # The report: the drawn radius is the corner's (to within the 2 m half-chord's blur),
    # the path's is the bound's, and the one departure names the corner.
    assert 0.95 * radius <= report.min_radius_drawn < radius + 0.6
    assert report.min_radius == pytest.approx(1.0 / bound, rel=0.05)
    assert len(report.departures) == 1
    departure = report.departures[0]
    assert departure["l_start"] < departure["l_peak"] < departure["l_end"]
    assert abs(departure["offset"]) > DEPARTURE_THRESHOLD
    assert departure["outside_lane"] is bool(cut > LANE_WIDTH / 2)
    assert departure["outside_lane"] is (radius == 2.0)
    assert report.max_offset == pytest.approx(abs(departure["offset"]), abs=1e-3)


def test_a_u_turn_between_adjacent_lanes_is_reported_not_hidden():
    """A U-turn 3.2 m wide (R = 1.6 m) needs 2 / kappa_max = 10.1 m for a car: rounding it
    would take the path farther off the drawn lane than MAX_OFFSET_LANES lane widths, so the
    bound gives way there, and the report says so; the path still makes the U-turn (rounded
    as far as that allows: 112.5 m against the drawn 116 m)."""
    x, y = corner_polyline(1.6, turn=math.pi)
    curve, _offset, report = drivable_curve(x, y, False, kappa_max=KAPPA_MAX,
                                           lane_width=LANE_WIDTH)
    assert report.min_radius_drawn < 2.0
    assert not report.met
    assert report.min_radius < 1.0 / (PATH_FRACTION * KAPPA_MAX)
    assert report.max_offset <= MAX_OFFSET_LANES * LANE_WIDTH
    assert curve.heading[-1] - curve.heading[0] == pytest.approx(math.pi, abs=0.01)
    assert curve.l[-1] > 110.0
    meta = report.to_dict()
    assert meta["curvature_bound_met"] is False
    assert meta["max_lane_offset"] == pytest.approx(report.max_offset, abs=1e-4)
    assert meta["min_radius_vehicle"] == pytest.approx(1.0 / KAPPA_MAX, abs=1e-3)


@pytest.mark.parametrize("radius", [10.0, 40.0])
def test_drivable_arcs_are_left_alone(radius):
    """Arcs wider than the vehicle's limit keep their curvature 1/R and stay on the drawn
    centre (no bound, no departure)."""
    x, y = corner_polyline(radius, turn=math.pi / 2, straight=80.0)
    curve, _offset, report = drivable_curve(x, y, False, kappa_max=KAPPA_MAX,
                                           lane_width=LANE_WIDTH, smoothing_length=1.0)
    assert not report.bounded and report.met
    middle = np.abs(curve.l - (80.0 + radius * math.pi / 4)) < radius * math.pi / 8
    np.testing.assert_allclose(curve.curvature[middle] * radius, 1.0, atol=0.03)
    assert report.departures == ()
    assert report.min_radius_drawn == pytest.approx(radius, rel=0.05)


def test_fixed_smoothing_within_the_bound_is_the_plain_smoothing_spline():
    """An explicit road.smoothing_length on a drivable polyline gives exactly
    geometry.smooth_curve (so configs that fix it keep their results bit for bit)."""
    x, y = corner_polyline(12.0)
    curve, _, report = drivable_curve(x, y, False, kappa_max=KAPPA_MAX,
                                      lane_width=LANE_WIDTH, smoothing_length=1.0)
    plain = smooth_curve(x, y, closed=False, smoothing_length=1.0)
    assert report.smoothing == (1.0, 1.0) and not report.adaptive
    np.testing.assert_array_equal(curve.x, plain.x)
    np.testing.assert_array_equal(curve.curvature, plain.curvature)


def test_adaptive_smoothing_removes_the_kinks_of_sparse_shape_points():
    """A 400 m radius arc drawn with shape points 40 m apart (as on an OSM motorway):
    smoothed with 1 m the curvature is a train of spikes at the vertices (about 100 times
    1/R), the adaptive smoothing makes it the arc's 1/R within a few per cent, staying within
    its 0.15 m tolerance of the vertices plus the chords' sag (d**2 / 8 R = 0.5 m; the
    smooth curve lies between the vertices and the chords)."""
    radius, spacing = 400.0, 40.0
    angle = np.arange(0.0, 0.6 + 1e-9, spacing / radius)
    vx, vy = radius * np.sin(angle), radius * (1 - np.cos(angle))
    # Resampled every 1 m along the chords, as route_polyline does.
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(vx), np.diff(vy)))))
    grid = np.arange(0.0, s[-1] + 1e-9, 1.0)
    x, y = np.interp(grid, s, vx), np.interp(grid, s, vy)
    fine = smooth_curve(x, y, closed=False, smoothing_length=1.0)
    inner = (fine.l > 60.0) & (fine.l < fine.l[-1] - 60.0)
    assert np.max(fine.curvature[inner]) * radius > 10.0
    curve, _offset, report = drivable_curve(x, y, False, kappa_max=KAPPA_MAX,
                                           lane_width=LANE_WIDTH)
    inner = (curve.l > 60.0) & (curve.l < curve.l[-1] - 60.0)
    assert report.adaptive and report.smoothing[1] > 10.0
    np.testing.assert_allclose(curve.curvature[inner] * radius, 1.0, atol=0.05)
    # Within the tolerance of the shape points (chord sag between them is not data).
    vertex_offset = np.min(np.hypot(curve.x[:, None] - vx[None, 1:-1],
                                    curve.y[:, None] - vy[None, 1:-1]), axis=0)
    assert np.max(vertex_offset) < 0.15 + spacing**2 / (8 * radius)


def test_drawn_curvature_of_an_arc_and_of_a_kink():
    """Circle through points 2 m either side: 1/R on an arc; 2 sin(theta/2) / 2 m at a
    kink of theta."""
    x, y = corner_polyline(20.0, straight=30.0)
    _s, kappa = drawn_curvature(x, y, False)
    assert np.max(kappa) == pytest.approx(1.0 / 20.0, rel=0.02)
    theta = np.radians(10.0)
    t = np.arange(0.0, 30.0 + 1e-9, 1.0)
    kx = np.concatenate((t - 30.0, t[1:] * math.cos(theta)))
    ky = np.concatenate((0 * t, t[1:] * math.sin(theta)))
    _, kappa = drawn_curvature(kx, ky, False)
    assert np.max(kappa) == pytest.approx(2.0 * math.sin(theta / 2) / 2.0, rel=0.02)
