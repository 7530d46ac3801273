"""Tests of latcosim.road.geometry: smoothing of polylines into arc-length curves, projection.

Closed forms used: a circle of radius R has curvature 1/R (sign = turning direction) and
length 2 pi R; a clothoid has curvature linear in arc length; a kink of angle theta turns the
heading by theta, so the smoothed curvature integrates to theta.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from latcosim.road.geometry import (
    drop_duplicate_points,
    polyline_length,
    project_on_windows,
    resample_polyline,
    smooth_curve,
)


def circle_polyline(radius: float, vertex_spacing: float, clockwise: bool = False,
                    phase: float = 0.3):
    """Vertices of a circle centred at the origin, about ``vertex_spacing`` [m] apart."""
    n = round(2.0 * np.pi * radius / vertex_spacing)
    angle = phase + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if clockwise:
        angle = -angle
    return radius * np.cos(angle), radius * np.sin(angle)


def clothoid_polyline(a: float, length: float, vertex_spacing: float):
    """Vertices of the clothoid kappa(s) = s / a^2, s = 0..length, by integrating the heading."""
    s = np.linspace(0.0, length, 200001)
    heading = s**2 / (2.0 * a**2)
    x = cumulative_trapezoid(np.cos(heading), s, initial=0.0)
    y = cumulative_trapezoid(np.sin(heading), s, initial=0.0)
    keep = np.round(np.linspace(0.0, len(s) - 1, round(length / vertex_spacing) + 1))
    keep = keep.astype(int)
    return x[keep], y[keep]


# Vertex spacings as on the test track's curves (0.5 m on the hairpin, about 1 m elsewhere).
CIRCLES = [(7.4, 0.5), (40.0, 0.5), (40.0, 1.0), (500.0, 0.5), (500.0, 1.0)]


# -- small helpers ---------------------------------------------------------------------------
def test_polyline_length_is_cumulative_chord_length():
    x = np.array([0.0, 3.0, 3.0, 0.0])
    y = np.array([0.0, 4.0, 10.0, 10.0])
    np.testing.assert_allclose(polyline_length(x, y), [0.0, 5.0, 11.0, 14.0])


def test_drop_duplicate_points_removes_only_close_consecutive_points():
    x = np.array([0.0, 0.0004, 1.0, 1.0, 2.0, 0.0])
    y = np.zeros(6)
    xd, yd = drop_duplicate_points(x, y)
    np.testing.assert_array_equal(xd, [0.0, 1.0, 2.0, 0.0])
    np.testing.assert_array_equal(yd, np.zeros(4))


def test_resample_polyline_keeps_ends_and_spacing():
    x = np.array([0.0, 10.0, 10.0])
    y = np.array([0.0, 0.0, 7.3])
    s, xs, ys = resample_polyline(x, y, 0.5)
    assert s[-1] == pytest.approx(17.3)
    assert (xs[0], ys[0], xs[-1], ys[-1]) == (0.0, 0.0, 10.0, 7.3)
    step = np.diff(s)
    np.testing.assert_allclose(step, step[0])
    assert step[0] <= 0.5
    # Points lie on the polyline: on the x axis up to s = 10, then on x = 10.
    first = s <= 10.0
    np.testing.assert_allclose(ys[first], 0.0, atol=1e-12)
    np.testing.assert_allclose(xs[~first], 10.0)
    np.testing.assert_allclose(ys[~first], s[~first] - 10.0)


def test_smooth_curve_needs_two_distinct_points():
    with pytest.raises(ValueError):
        smooth_curve(np.array([1.0, 1.0]), np.array([2.0, 2.0]), closed=False)


# -- circles ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("radius", "vertex_spacing"), CIRCLES)
def test_closed_circle_curvature_heading_and_length(radius, vertex_spacing):
    x, y = circle_polyline(radius, vertex_spacing)
    c = smooth_curve(x, y, closed=True)
    # Uniform arc-length samples starting at 0; the duplicate end of the loop is excluded.
    spacing = c.l[1] - c.l[0]
    np.testing.assert_allclose(np.diff(c.l), spacing, rtol=1e-9)
    lap = c.length + spacing
    assert lap == pytest.approx(2.0 * np.pi * radius, rel=1e-3)
    # Curvature 1/R everywhere, including the first and last samples (the join).
    np.testing.assert_allclose(c.curvature * radius, 1.0, rtol=0, atol=0.01)
    # Samples on the circle, to the docstring's (smoothing_length / R)^4 plus the chord sag
    # of the input polygon, h^2 / (8 R).
    bound = (1.5 / radius) ** 4 + vertex_spacing**2 / (8.0 * radius**2)
    assert np.max(np.abs(np.hypot(c.x, c.y) / radius - 1.0)) < 1.2 * bound
    # Heading: tangent of a CCW circle = polar angle + pi/2; continuous, increasing by ds/R,
    # also from the last sample across the join to the first one (plus one turn).
    polar = np.unwrap(np.arctan2(c.y, c.x))
    offset = c.heading - polar - np.pi / 2
    np.testing.assert_allclose(offset, 2.0 * np.pi * np.round(offset[0] / (2.0 * np.pi)),
                               atol=2e-4)
    np.testing.assert_allclose(np.diff(c.heading), spacing / radius, rtol=0.01)
    across = c.heading[0] + 2.0 * np.pi - c.heading[-1]
    assert across == pytest.approx(spacing / radius, rel=0.01)
    assert np.hypot(c.x[0] - c.x[-1], c.y[0] - c.y[-1]) == pytest.approx(spacing, rel=1e-3)


@pytest.mark.parametrize("radius", [7.4, 40.0])
def test_clockwise_circle_has_negative_curvature(radius):
    x, y = circle_polyline(radius, 0.5, clockwise=True)
    c = smooth_curve(x, y, closed=True)
    np.testing.assert_allclose(c.curvature * radius, -1.0, atol=0.01)
    spacing = c.l[1] - c.l[0]
    np.testing.assert_allclose(np.diff(c.heading), -spacing / radius, rtol=0.01)
    assert c.heading[-1] - c.heading[0] == pytest.approx(-2.0 * np.pi, abs=2 * spacing / radius)


def test_closing_vertex_repeated_or_not_gives_the_same_curve():
    x, y = circle_polyline(40.0, 1.0)
    a = smooth_curve(x, y, closed=True)
    b = smooth_curve(np.append(x, x[0]), np.append(y, y[0]), closed=True)
    assert len(a.l) == len(b.l)
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    np.testing.assert_allclose(a.curvature, b.curvature, atol=1e-9)


def test_coarse_vertices_keep_the_mean_curvature_and_bound_the_ripple():
    """Vertices 2 m apart (the test track's 150 m arc has about 2.45 m): the kinks leave a
    curvature ripple of a few per cent, but the mean over a lap is exactly 2 pi / length."""
    radius = 150.0
    x, y = circle_polyline(radius, 2.0)
    c = smooth_curve(x, y, closed=True)
    lap = c.length + (c.l[1] - c.l[0])
    assert np.mean(c.curvature) == pytest.approx(2.0 * np.pi / lap, rel=1e-4)
    assert np.max(np.abs(c.curvature * radius - 1.0)) < 0.05


# -- clothoid (open curve) -------------------------------------------------------------------
A_CLOTHOID = 30.0  # Clothoid parameter [m]: kappa = s / A^2
L_CLOTHOID = 60.0  # Length of the clothoid [m]; end curvature 1/15 1/m


@pytest.mark.parametrize("vertex_spacing", [0.5, 1.0])
def test_clothoid_curvature_is_linear_in_arc_length(vertex_spacing):
    x, y = clothoid_polyline(A_CLOTHOID, L_CLOTHOID, vertex_spacing)
    c = smooth_curve(x, y, closed=False)
    assert c.length == pytest.approx(L_CLOTHOID, rel=1e-3)
    kappa_end = L_CLOTHOID / A_CLOTHOID**2
    # Away from the ends (5 m at the start, 8 m at the end, see the xfail test below).
    inner = (c.l > 5.0) & (c.l < c.length - 8.0)
    err = np.abs(c.curvature[inner] - c.l[inner] / A_CLOTHOID**2)
    assert np.max(err) < 0.02 * kappa_end
    # Heading = s^2 / (2 A^2), relative to the start heading 0.
    np.testing.assert_allclose(c.heading[inner], c.l[inner] ** 2 / (2 * A_CLOTHOID**2),
                               atol=5e-3)


@pytest.mark.xfail(strict=True, reason=(
    "smooth_curve on an open polyline fits natural smoothing splines, whose second "
    "derivative is zero at the ends: the curvature is forced to 0 at the end of an open "
    "curve (here 1/15 1/m) and is off by ~4 % of it 5 m from the end"))
def test_clothoid_curvature_right_up_to_5_m_from_the_ends():
    x, y = clothoid_polyline(A_CLOTHOID, L_CLOTHOID, 0.5)
    c = smooth_curve(x, y, closed=False)
    kappa_end = L_CLOTHOID / A_CLOTHOID**2
    inner = (c.l > 5.0) & (c.l < c.length - 5.0)
    err = np.abs(c.curvature[inner] - c.l[inner] / A_CLOTHOID**2)
    assert np.max(err) < 0.02 * kappa_end


# -- kinks -----------------------------------------------------------------------------------
def naive_curvature(x, y, spacing=0.5):
    """Turning angle / segment length of the polyline resampled every ``spacing`` m."""
    _, xs, ys = resample_polyline(x, y, spacing)
    heading = np.unwrap(np.arctan2(np.diff(ys), np.diff(xs)))
    return np.diff(heading) / np.hypot(np.diff(xs), np.diff(ys))[1:]


@pytest.mark.parametrize(("sides", "smoothing_length"), [(36, 6.0), (72, 3.0), (180, 1.5)])
def test_polygon_kinks_give_no_curvature_spikes(sides, smoothing_length):
    """A closed regular polygon of radius 50 m (kinks of 360/sides degrees): with a
    smoothing length comparable to the side length the curvature is 1/R without spikes,
    whereas the naive discrete curvature of the same polyline spikes at every kink."""
    radius = 50.0
    angle = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    x, y = radius * np.cos(angle), radius * np.sin(angle)
    c = smooth_curve(x, y, closed=True, smoothing_length=smoothing_length)
    assert np.max(np.abs(c.curvature)) < 1.5 / radius
    assert np.max(np.abs(c.curvature * radius - 1.0)) < 0.05
    naive = naive_curvature(np.append(x, x[0]), np.append(y, y[0]))
    assert np.max(naive) * radius > 3.0
    assert np.min(naive) == pytest.approx(0.0, abs=1e-9)


def test_default_smoothing_of_a_36_gon_stays_far_below_the_naive_spike():
    """The default smoothing length (1.5 m) is meant for SUMO shapes with vertices about 1 m
    apart; on the 8.7 m sides of a 36-gon it leaves bumps (peak ~3/R), yet far below the
    naive spike (17.5/R) and with one full turn per lap."""
    radius = 50.0
    angle = np.linspace(0.0, 2.0 * np.pi, 36, endpoint=False)
    c = smooth_curve(radius * np.cos(angle), radius * np.sin(angle), closed=True)
    assert np.max(np.abs(c.curvature)) * radius < 0.25 * np.radians(10.0) / 0.5 * radius
    lap = c.length + (c.l[1] - c.l[0])
    assert np.mean(c.curvature) == pytest.approx(2.0 * np.pi / lap, rel=1e-4)
    assert c.heading[-1] - c.heading[0] == pytest.approx(2.0 * np.pi, abs=0.05)


@pytest.mark.parametrize("vertex_spacing", [0.5, 2.0, 5.0])
@pytest.mark.parametrize("smoothing_length", [1.5, 3.0])
def test_single_kink_is_spread_over_the_smoothing_length(vertex_spacing, smoothing_length):
    """Two straights meeting at a 10 degree corner: the heading turns by exactly 10 degrees,
    the curvature integrates to it, peaks at the corner and has the shape of the smoothing
    spline's equivalent kernel (Silverman 1984), K(u) = exp(-|u|/sqrt2) sin(|u|/sqrt2 + pi/4)
    / (2 L) with u = distance / L: peak theta K(0), so width theta / peak = 2 sqrt2 L."""
    theta = np.radians(10.0)
    s = np.arange(0.0, 100.0 + 1e-9, vertex_spacing)
    x = np.concatenate((s - 100.0, s[1:] * np.cos(theta)))
    y = np.concatenate((0.0 * s, s[1:] * np.sin(theta)))
    c = smooth_curve(x, y, closed=False, smoothing_length=smoothing_length)
    assert c.heading[-1] - c.heading[0] == pytest.approx(theta, rel=1e-6)
    assert np.trapezoid(c.curvature, c.l) == pytest.approx(theta, rel=1e-3)
    peak = np.argmax(c.curvature)
    assert c.l[peak] == pytest.approx(100.0, abs=0.1)
    width = theta / c.curvature[peak]
    assert width == pytest.approx(2.0 * np.sqrt(2.0) * smoothing_length, rel=0.05)
    far = (np.abs(c.l - 100.0) > 8.0 * smoothing_length) & (c.l > 5.0) & (c.l < c.length - 5.0)
    assert np.max(np.abs(c.curvature[far])) < 0.01 * c.curvature[peak]
    # The naive curvature of the same corner is a spike theta / 0.5 m.
    assert np.max(naive_curvature(x, y)) == pytest.approx(theta / 0.5, rel=1e-6)


# -- projection on windows -------------------------------------------------------------------
def test_project_on_windows_closest_point_offset_sign_and_fraction():
    # Window 1: the x axis (0,0)-(10,0)-(20,0); window 2: a right angle (0,0)-(10,0)-(10,10).
    wx = np.array([[0.0, 10.0, 20.0], [0.0, 10.0, 10.0]])
    wy = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 10.0]])
    px = np.array([12.5, 13.0])
    py = np.array([-2.0, 4.0])
    proj = project_on_windows(px, py, wx, wy)
    np.testing.assert_array_equal(proj.index, [1, 1])
    np.testing.assert_allclose(proj.fraction, [0.25, 0.4])
    # Point 1 is right of the x axis (negative); point 2 is right of the segment heading north.
    np.testing.assert_allclose(proj.offset, [-2.0, -3.0])
    np.testing.assert_allclose(proj.distance, [2.0, 3.0])


def test_project_on_windows_clamps_to_segment_ends_and_handles_repeated_vertices():
    # Repeated vertex (zero-length segment) at the end, as History.window produces.
    wx = np.array([[0.0, 10.0, 10.0]])
    wy = np.array([[0.0, 0.0, 0.0]])
    proj = project_on_windows(np.array([13.0]), np.array([4.0]), wx, wy)
    assert proj.distance[0] == pytest.approx(5.0)
    assert np.isfinite(proj.offset[0])
    assert proj.offset[0] == pytest.approx(5.0)  # left of the last real segment
