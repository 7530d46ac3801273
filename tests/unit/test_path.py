"""Tests of latcosim.road.path: the desired path, its lookup over laps and windowed projection.

Closed forms: on a counter-clockwise circle of radius R the tangent at polar angle phi is
phi + pi/2, the arc length is R phi, and a point at radius R - d is d to the left (left of a
CCW circle is inward). The lemniscate of Gerono x = a sin t, y = a sin t cos t crosses itself
at the origin at right angles (headings 45 and 135 degrees) and has zero turning number.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.road.path import DesiredPath, wrap_angle


def circle_path(radius: float, vertex_spacing: float = 0.5, clockwise: bool = False,
                **kwargs) -> DesiredPath:
    """Closed circular path starting at (R, 0)."""
    n = round(2.0 * np.pi * radius / vertex_spacing)
    angle = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if clockwise:
        angle = -angle
    return DesiredPath.from_polyline(radius * np.cos(angle), radius * np.sin(angle), closed=True,
                                     **kwargs)


def gerono(t, a):
    """Point, tangent heading and left normal of the lemniscate of Gerono at parameter t."""
    x, y = a * np.sin(t), a * np.sin(t) * np.cos(t)
    dx, dy = a * np.cos(t), a * np.cos(2.0 * t)
    speed = np.hypot(dx, dy)
    return x, y, np.arctan2(dy, dx), -dy / speed, dx / speed


def test_wrap_angle_range():
    angle = np.array([0.0, np.pi, -np.pi, 1.5 * np.pi, -1.5 * np.pi, 7.0, 2.0 * np.pi])
    wrapped = wrap_angle(angle)
    np.testing.assert_allclose(wrapped, [0.0, np.pi, np.pi, -0.5 * np.pi, 0.5 * np.pi,
                                         7.0 - 2.0 * np.pi, 0.0], atol=1e-12)
    assert np.all((wrapped > -np.pi) & (wrapped <= np.pi))


@pytest.mark.parametrize(("radius", "clockwise"), [(7.4, False), (40.0, False), (500.0, False),
                                                   (40.0, True)])
def test_closed_circle_path_length_and_turn(radius, clockwise):
    path = circle_path(radius, clockwise=clockwise)
    assert path.closed
    assert path.length == pytest.approx(2.0 * np.pi * radius, rel=1e-3)
    sign = -1.0 if clockwise else 1.0
    assert path.turn == pytest.approx(sign * 2.0 * np.pi, abs=1e-9)
    np.testing.assert_allclose(path.curve.curvature * radius, sign, atol=0.01)


def test_at_is_periodic_over_laps_and_continuous_across_the_join():
    path = circle_path(40.0)
    l = np.linspace(0.0, path.length, 997, endpoint=False)
    one, two = path.at(l), path.at(l + path.length)
    np.testing.assert_allclose(two.x, one.x, atol=1e-9)
    np.testing.assert_allclose(two.y, one.y, atol=1e-9)
    np.testing.assert_allclose(two.curvature, one.curvature, atol=1e-12)
    np.testing.assert_allclose(two.heading, one.heading + 2.0 * np.pi, atol=1e-9)
    # Across the join (and at negative arc length: before the start line).
    eps = 0.05
    before, after = path.at(np.array([path.length - eps, -eps])), path.at(
        np.array([path.length + eps, eps]))
    np.testing.assert_allclose(after.heading - before.heading, 2 * eps / 40.0, rtol=1e-2)
    np.testing.assert_allclose(np.hypot(after.x - before.x, after.y - before.y), 2 * eps,
                               rtol=1e-3)
    # Analytical tangent: the path starts at (R, 0) heading north.
    assert path.at(np.array([0.0])).heading[0] == pytest.approx(np.pi / 2, abs=1e-4)


def test_at_interpolates_the_samples_linearly():
    path = circle_path(40.0)
    frame = path.to_frame()
    l = np.array([0.05, 3.333, 100.01, 200.5])
    point = path.at(l)
    for name in ("x", "y", "heading", "curvature"):
        np.testing.assert_allclose(getattr(point, name), np.interp(l, frame["l"], frame[name]),
                                   atol=1e-12)


@pytest.mark.parametrize("radius", [40.0, 7.4])
def test_projection_over_three_laps(radius):
    """Two vehicles driving 3 laps, radially offset by +-d(phi) from a CCW circle, projected
    with the previous step's arc length as hint."""
    path = circle_path(radius)
    step = 0.25  # Arc length per step [m]
    phi = np.arange(0.0, 3.0 * 2.0 * np.pi, step / radius)
    d = 0.8 * np.sin(3.0 * phi)
    hint = np.zeros(2)
    result = []
    for k in range(len(phi)):
        r = radius - np.array([d[k], -d[k]])
        track = path.project(r * np.cos(phi[k]), r * np.sin(phi[k]), hint)
        hint = track.l
        result.append((track.l, track.e_lat, track.heading, track.curvature))
    l, e_lat, heading, curvature = (np.array(v) for v in zip(*result))
    scale = path.length / (2.0 * np.pi)  # l per radian of polar angle
    assert np.all(np.diff(l, axis=0) > 0.0)
    assert l[-1, 0] > 2.9 * path.length
    # A point offset by d projects on a 0.2 m chord of the path up to d * 0.1 m / R away from
    # the arc point at the same polar angle.
    l_tol = 0.8 * 0.1 / radius + 5e-4
    np.testing.assert_allclose(l[:, 0], phi * scale, atol=l_tol)
    np.testing.assert_allclose(l[:, 1], phi * scale, atol=l_tol)
    # e_lat = radius of the path minus radius of the point; the smoothed circle is smaller
    # than R by (1.06 m / R)^4 R (3 mm at R = 7.4 m), so use its own radius.
    r_path = np.mean(np.hypot(path.curve.x, path.curve.y))
    assert r_path == pytest.approx(radius, rel=1e-3)
    sag = 0.2**2 / (8.0 * radius)  # chord sag of the 0.2 m path samples
    np.testing.assert_allclose(e_lat[:, 0], r_path - radius + d, atol=1.5 * sag)
    np.testing.assert_allclose(e_lat[:, 1], r_path - radius - d, atol=1.5 * sag)
    # Heading continuous across laps: the analytical tangent phi + pi/2, not wrapped.
    np.testing.assert_allclose(heading[:, 0], phi + np.pi / 2, atol=2e-4 + l_tol / radius)
    np.testing.assert_allclose(heading[:, 1], phi + np.pi / 2, atol=2e-4 + l_tol / radius)
    np.testing.assert_allclose(curvature * radius, 1.0, atol=0.01)


def test_projection_on_a_clockwise_circle_left_is_outward():
    radius, d = 40.0, 0.5
    path = circle_path(radius, clockwise=True)
    phi = -np.array([0.3, 1.0])
    track = path.project((radius + d) * np.cos(phi), (radius + d) * np.sin(phi),
                         -phi * path.length / (2 * np.pi))
    np.testing.assert_allclose(track.e_lat, d, atol=2e-4)
    np.testing.assert_allclose(track.heading, phi - np.pi / 2, atol=5e-4)


def test_windowed_projection_stays_on_the_right_pass_of_a_figure_eight():
    a, d = 50.0, 1.0
    t = np.pi / 2 + np.linspace(0.0, 2.0 * np.pi, 1200, endpoint=False)
    x, y, _, _, _ = gerono(t, a)
    path = DesiredPath.from_polyline(x, y, closed=True)
    assert path.turn == pytest.approx(0.0, abs=1e-9)
    # A vehicle 1 m left of the pass through the origin at t = pi (heading 135 deg).
    ts = np.pi + np.linspace(-0.25, 0.25, 201)
    px, py, tangent, nx, ny = gerono(ts, a)
    px, py = px + d * nx, py + d * ny
    hint = path.locate(px[0], py[0])
    ls, e_lat, heading = [], [], []
    for k in range(len(ts)):
        track = path.project(px[k:k + 1], py[k:k + 1], hint)
        hint = track.l
        ls.append(track.l[0])
        e_lat.append(track.e_lat[0])
        heading.append(track.heading[0])
    ls, e_lat, heading = np.array(ls), np.array(e_lat), np.array(heading)
    assert np.all(np.diff(ls) > 0.0)
    np.testing.assert_allclose(e_lat, d, atol=2e-3)
    np.testing.assert_allclose(wrap_angle(heading - tangent), 0.0, atol=2e-3)
    # At the crossing the vehicle is on the other pass (heading 45 deg): the global nearest
    # point jumps there, the windowed projection does not.
    mid = len(ts) // 2
    assert wrap_angle(heading[mid] - 0.75 * np.pi) == pytest.approx(0.0, abs=1e-3)
    l_global = path.locate(px[mid], py[mid])[0]
    global_track = path.project(px[mid:mid + 1], py[mid:mid + 1], np.array([l_global]))
    assert abs(global_track.e_lat[0]) < 0.05
    assert wrap_angle(global_track.heading[0] - 0.25 * np.pi) == pytest.approx(0.0, abs=0.02)
    assert abs(l_global - ls[mid]) > 50.0


def test_locate_finds_the_first_lap_arc_length():
    radius = 40.0
    path = circle_path(radius)
    phi = np.array([0.1, 2.0, 5.5])
    l = path.locate(radius * np.cos(phi), radius * np.sin(phi))
    np.testing.assert_allclose(l, phi * path.length / (2 * np.pi), atol=2e-3)


def open_straight(length: float = 100.0) -> DesiredPath:
    x = np.linspace(0.0, length, 101)
    return DesiredPath.from_polyline(x, 0.0 * x, closed=False)


def test_open_path_length_turn_and_projection_inside():
    path = open_straight()
    assert not path.closed
    assert path.length == pytest.approx(100.0, rel=1e-9)
    assert path.turn == 0.0
    track = path.project(np.array([20.0, 70.0]), np.array([1.5, -0.5]), np.array([19.0, 72.0]))
    np.testing.assert_allclose(track.l, [20.0, 70.0], atol=1e-9)
    np.testing.assert_allclose(track.e_lat, [1.5, -0.5], atol=1e-9)
    np.testing.assert_allclose(track.heading, 0.0, atol=1e-9)


def test_open_path_projection_clips_at_the_ends():
    path = open_straight()
    track = path.project(np.array([-3.0, 103.0]), np.array([1.0, -1.0]), np.array([0.0, 100.0]))
    np.testing.assert_allclose(track.l, [0.0, path.length], atol=1e-9)
    np.testing.assert_allclose(np.abs(track.e_lat), np.hypot(3.0, 1.0), atol=1e-9)


def test_open_path_at_clips_at_the_ends():
    path = open_straight()
    point = path.at(np.array([-5.0, path.length + 5.0]))
    np.testing.assert_allclose(point.x, [0.0, path.length], atol=1e-9)


def test_to_frame_columns_match_the_curve():
    path = circle_path(40.0)
    frame = path.to_frame()
    assert list(frame.columns) == ["l", "x", "y", "heading", "curvature"]
    assert len(frame) == len(path.curve.l)
    np.testing.assert_allclose(frame["l"], np.arange(len(frame)) * path.spacing, atol=1e-9)
    np.testing.assert_allclose(np.hypot(frame["x"], frame["y"]), 40.0, rtol=1e-5)
    np.testing.assert_allclose(frame["heading"], path.curve.heading)
    np.testing.assert_allclose(frame["curvature"] * 40.0, 1.0, atol=0.01)
    assert path.spacing == pytest.approx(0.2, rel=0.01)
