"""The kernels' searches at the cases the other tests do not reach, called directly on
hand-made tables (no SUMO):

- a figure-eight circuit (two circles, net turn 0 over a lap): interpolation, projection
  and tracking on the second and third lap give the closed-form circle points, i.e. the
  closed flag ``meta[4]`` (not the lap's heading gain ``meta[5]``) makes a circuit;
- the projection window at the end of a short open path (the window's start clipped so
  that it stays on the path, also on a path shorter than the window);
- the V2V look-up (``receive_messages``): one message queried at its own arc length, a
  query past the last message of the window (invalid, the window slides on by its width),
  a query inside it (interpolated), against the rules of its documentation written out here;
- the recorded-path search (``project_recorded``): a straight and a circular recorded path
  (closed forms: the arc length along, the offset, the heading error, the curvature ``1 /
  R`` of the central difference, the straight extension past the newest pose), and the walk
  from the pointer against a brute-force numpy search over the whole window, on a noisy
  path in a ring buffer that wrapped.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels as K
from latcosim.road.geometry import Curve
from latcosim.road.path import DesiredPath

R = 20.0
N8 = 1200


def _figure_eight():
    """Two circles of radius R tangent at the origin, counter-clockwise then clockwise;
    sampled uniformly over the lap of 4 pi R. Returns the path's tables, its meta with the
    lap's heading gain set to exactly 0 (it is 0 up to rounding) and the closed form."""
    spacing = 4.0 * math.pi * R / N8
    l = np.arange(N8) * spacing

    def exact(s):
        s = np.mod(s, 4.0 * math.pi * R)
        u = s / R
        first = u < 2.0 * math.pi
        w = np.where(first, u, u - 2.0 * math.pi)
        x = R * np.sin(w)
        y = np.where(first, R - R * np.cos(w), -R + R * np.cos(w))
        heading = np.where(first, w, 2.0 * math.pi - w)
        curvature = np.where(first, 1.0 / R, -1.0 / R)
        return x, y, heading, curvature

    path = DesiredPath(Curve(l, *exact(l)), True)
    assert abs(path.turn) < 1e-9
    meta = path._meta.copy()
    meta[5] = 0.0
    return path._segments, path._samples_table, meta, exact


LAPS = [1.0, 2.0]


@pytest.mark.parametrize("laps", LAPS)
def test_a_figure_eight_is_a_circuit_lap_after_lap(laps):
    segments, samples, meta, exact = _figure_eight()
    length = meta[6]
    assert length == pytest.approx(4.0 * math.pi * R)
    # Away from the tangent point (where the curvature jumps), on both circles.
    s = np.array([3.0, 40.0, 100.0, 140.0, 200.0, 240.0])
    l = s + laps * length
    x, y, heading, curvature = exact(s)
    out = np.full((4, s.size), np.nan)
    K.interpolate_path(l, samples, meta, out)
    np.testing.assert_allclose(out[0], x, atol=1e-3)
    np.testing.assert_allclose(out[1], y, atol=1e-3)
    np.testing.assert_allclose(out[2], heading, atol=1e-9)
    np.testing.assert_allclose(out[3], curvature, atol=1e-12)
    # Points 0.5 m to the left of the path, projected around a hint 1 m off.
    px, py = x - 0.5 * np.sin(heading), y + 0.5 * np.cos(heading)
    out = np.full((4, s.size), np.nan)
    K.project_path(px, py, l + 1.0, segments, samples, meta, out)
    np.testing.assert_allclose(out[0], l, atol=5e-3)   # chords, not arcs
    np.testing.assert_allclose(out[1], 0.5, atol=1e-3)
    np.testing.assert_allclose(out[2], heading, atol=1e-3)
    np.testing.assert_allclose(out[3], curvature, atol=1e-12)
    # The tracking of C.G.s there, heading 0.1 rad to the left of the path's.
    state = np.column_stack((px, py, heading + 0.1, np.zeros(s.size), np.zeros(s.size)))
    rows = np.full((K.OBS_ROWS, s.size), np.nan)
    K.track(state, np.full(s.size, 10.0), l - 1.0, segments, samples, meta, rows)
    np.testing.assert_allclose(rows[K.OBS_L], l, atol=5e-3)
    np.testing.assert_allclose(rows[K.OBS_E_LAT], 0.5, atol=1e-3)
    np.testing.assert_allclose(rows[K.OBS_E_HEADING], 0.1, atol=1e-3)
    np.testing.assert_allclose(rows[K.OBS_CURVATURE], curvature, atol=1e-12)
    np.testing.assert_allclose(rows[K.OBS_HEADING], heading, atol=1e-3)


def _straight(n, window):
    """An open straight path along x, samples 1 m apart."""
    l = np.arange(float(n))
    return DesiredPath(Curve(l, l.copy(), np.zeros(n), np.zeros(n), np.zeros(n)), False,
                       window=window)


def test_the_projection_window_near_the_end_of_an_open_path():
    # 20 samples, back 2, width 5: at the end the window is segments 14..18.
    path = _straight(20, 2.0)
    assert path._meta[1:4].tolist() == [2.0, 5.0, 20.0]
    out = np.full((4, 3), np.nan)
    K.project_path(np.array([14.5, 18.2, 21.0]), np.array([1.0, -0.3, 0.5]),
                   np.full(3, 19.0), path._segments, path._samples_table, path._meta, out)
    np.testing.assert_allclose(out[0], [14.5, 18.2, 19.0], atol=1e-12)
    np.testing.assert_allclose(out[1], [1.0, -0.3, math.hypot(2.0, 0.5)], atol=1e-12)
    # A path of 5 samples, shorter than its window (width 7): segments 0..3 are searched
    # from any hint.
    path = _straight(5, 3.0)
    out = np.full((4, 2), np.nan)
    K.project_path(np.array([0.5, 3.5]), np.array([0.2, -0.2]), np.array([4.0, 4.0]),
                   path._segments, path._samples_table, path._meta, out)
    np.testing.assert_allclose(out[0], [0.5, 3.5], atol=1e-12)
    np.testing.assert_allclose(out[1], [0.2, -0.2], atol=1e-12)


def _messages(ls, capacity=16):
    """One row of messages at arc lengths ``ls``, channels (l, 10 l + 1)."""
    values = np.zeros((capacity, 1, 2))
    for k, x in enumerate(ls):
        values[k % capacity, 0] = (x, 10.0 * x + 1.0)
    return values, np.array([len(ls)], np.int64)


def test_a_single_message_brackets_nothing_even_at_its_own_arc_length():
    values, count = _messages([5.0])
    for l in (5.0, 4.0, 6.0):
        pointer = np.array([0], np.int64)
        mixed, valid = K.receive_messages(values, count, pointer, np.array([l]), 8)
        assert valid.tolist() == [False] and mixed.tolist() == [[0.0, 0.0]]
        assert valid.dtype == np.bool_
        if l <= 5.0:
            assert pointer[0] == 0          # not past the window: the pointer stays
    # Two messages: their l's are bracketed, both ends included.
    values, count = _messages([5.0, 5.5])
    for l, want in ((5.0, 51.0), (5.5, 56.0), (5.25, 53.5)):
        pointer = np.array([0], np.int64)
        mixed, valid = K.receive_messages(values, count, pointer, np.array([l]), 8)
        assert valid.tolist() == [True]
        assert mixed[0].tolist() == pytest.approx([l, want], rel=1e-14)


def test_the_message_window_covers_width_messages_from_two_before_the_pointer():
    ls = [float(k) for k in range(30)]          # message k at l = k
    values, count = _messages(ls, capacity=32)
    width = 8
    # Pointer 10: the window is messages 8..15.
    for l, valid_, pointer_ in ((8.5, True, 8), (9.5, True, 9), (12.5, True, 12), (15.0, True, 14),
                                (15.5, False, 13), (20.0, False, 13), (7.5, False, 10)):
        pointer = np.array([10], np.int64)
        mixed, valid = K.receive_messages(values, count, pointer, np.array([l]), width)
        assert (bool(valid[0]), int(pointer[0])) == (valid_, pointer_), l
        if valid_:
            assert mixed[0].tolist() == pytest.approx([l, 10.0 * l + 1.0], rel=1e-14)
        else:
            assert mixed[0].tolist() == [0.0, 0.0]
    # Past the window the pointer moves to the window's last message - 2 (the next window
    # starts 4 before the last one's end) until the window brackets l.
    pointer = np.array([10], np.int64)
    found = []
    for _ in range(3):
        mixed, valid = K.receive_messages(values, count, pointer, np.array([19.5]), width)
        found.append((bool(valid[0]), int(pointer[0])))
    assert found == [(False, 13), (False, 16), (True, 19)]
    # Near the newest message: the pair ends at the newest (29), queried at its own l.
    pointer = np.array([27], np.int64)
    mixed, valid = K.receive_messages(values, count, pointer, np.array([29.0]), width)
    assert valid.tolist() == [True] and pointer.tolist() == [28]
    assert mixed[0].tolist() == pytest.approx([29.0, 291.0], rel=1e-14)
    pointer = np.array([27], np.int64)
    mixed, valid = K.receive_messages(values, count, pointer, np.array([29.5]), width)
    assert valid.tolist() == [False]


def _recorded(x, y, psi, s, capacity):
    values = np.zeros((capacity, 1, 4))
    for k in range(len(x)):
        values[k % capacity, 0] = (x[k], y[k], psi[k], s[k])
    return values, np.array([len(x)], np.int64)


@pytest.mark.parametrize("local", [True, False])
def test_a_straight_recorded_path(local):
    n = 40
    x = 0.5 * np.arange(n)
    values, count = _recorded(x, np.full(n, 2.0), np.zeros(n), x - x[0], 64)
    for px, py, psi, pointer0, want in (
            (7.3, 2.4, 0.05, 14, (7.3, 0.4, 0.05, 14)),
            (3.1, 1.0, -0.2, 9, (3.1, -1.0, -0.2, 6)),
            (2.2, 2.3, 0.0, 9, (2.2, 0.3, 0.0, 4)),           # the window's first segment
            (11.2, 1.9, 0.0, 9, (11.2, -0.1, 0.0, 22)),       # and its last one
            (13.0, 2.4, 0.0, 9, (11.5, math.hypot(1.5, 0.4), 0.0, 22)),   # past the window
            (19.5, 2.0, 0.0, 30, (19.5, 0.0, 0.0, 38)),       # the newest pose
            (21.0, 2.5, 0.1, 36, (21.0, 0.5, 0.1, 38)),       # past it: straight on
    ):
        pointer = np.array([pointer0], np.int64)
        out = np.full((4, 1), np.nan)
        K.project_recorded(values, count, pointer, np.array([px]), np.array([py]),
                           np.array([psi]), 5, 20, 3, local, out)
        assert out[:, 0].tolist() == pytest.approx([*want[:3], 0.0], abs=1e-12), (px, py)
        assert pointer[0] == want[3]


@pytest.mark.parametrize("local", [True, False])
def test_a_circular_recorded_path_has_curvature_one_over_r(local):
    radius, n, capacity = 50.0, 300, 256           # the ring wrapped: samples 44..299 kept
    theta = 0.01 * np.arange(n)
    values, count = _recorded(radius * np.cos(theta), radius * np.sin(theta),
                              theta + 0.5 * math.pi, radius * theta, capacity)
    for k, offset in ((100, 0.3), (200, -0.4), (250, 0.0)):
        t = theta[k] + 0.004
        px, py = (radius - offset) * math.cos(t), (radius - offset) * math.sin(t)
        pointer = np.array([k + 3], np.int64)
        out = np.full((4, 1), np.nan)
        K.project_recorded(values, count, pointer, np.array([px]), np.array([py]),
                           np.array([t + 0.5 * math.pi + 0.02]), 20, 120, 10, local, out)
        assert pointer[0] == k
        assert out[0, 0] == pytest.approx(radius * t, abs=2e-3)
        assert out[1, 0] == pytest.approx(offset, abs=2e-3)
        assert out[2, 0] == pytest.approx(0.02, abs=1e-4)
        assert out[3, 0] == pytest.approx(1.0 / radius, rel=1e-9)
    # The central difference over one sample each way (0.8 m of arc): still 1 / R.
    theta = 0.01 * np.arange(n)
    values, count = _recorded(40.0 * np.cos(theta), 40.0 * np.sin(theta),
                              theta + 0.5 * math.pi, 40.0 * theta, capacity)
    out, pointer = np.full((4, 1), np.nan), np.array([150], np.int64)
    t = theta[150] + 0.004
    K.project_recorded(values, count, pointer, np.array([40.0 * math.cos(t)]),
                       np.array([40.0 * math.sin(t)]), np.array([t + 0.5 * math.pi]), 20, 120,
                       1, local, out)
    assert out[3, 0] == pytest.approx(1.0 / 40.0, rel=1e-9)


def test_the_walk_from_the_pointer_finds_the_brute_force_closest_segment():
    """Noisy recorded arcs in a ring that wrapped, queries around them: the local walk and
    the full scan give the segment of least distance in the window (numpy, here), its
    fraction, offset and arc length, and leave the pointer on it."""
    rng = np.random.default_rng(4)
    rows, n, capacity, back, width, span = 3, 400, 256, 20, 120, 10
    values = np.zeros((capacity, rows, 4))
    radius = np.array([30.0, 60.0, 45.0])
    for row in range(rows):
        theta = 0.008 * np.arange(n)
        x = radius[row] * np.cos(theta) + rng.normal(0.0, 0.01, n)
        y = radius[row] * np.sin(theta) + rng.normal(0.0, 0.01, n)
        s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
        for k in range(n):
            values[k % capacity, row] = (x[k], y[k], theta[k] + 0.5 * math.pi, s[k])
    count = np.full(rows, n, np.int64)
    for trial in range(25):
        k = rng.integers(170, 380, rows)
        t = 0.008 * (k + rng.uniform(0.0, 1.0, rows))
        offset = rng.normal(0.0, 0.3, rows)
        px, py = (radius - offset) * np.cos(t), (radius - offset) * np.sin(t)
        psi = t + 0.5 * math.pi
        start = k + rng.integers(-6, 7, rows)
        got = {}
        for local in (True, False):
            pointer = start.copy()
            out = np.full((4, rows), np.nan)
            K.project_recorded(values, count, pointer, px, py, psi, back, width, span, local,
                               out)
            got[local] = (out, pointer)
        np.testing.assert_array_equal(got[True][0], got[False][0])
        np.testing.assert_array_equal(got[True][1], got[False][1])
        out, pointer = got[True]
        for row in range(rows):
            # The window's samples (clipped to the stored ones) and its segments.
            window = np.clip(start[row] - back + np.arange(width), n - capacity, n - 1)
            p = values[window % capacity, row]
            a, b = p[:-1], p[1:]
            sx, sy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
            seg2 = np.where(sx * sx + sy * sy > 0.0, sx * sx + sy * sy, 1.0)
            f = np.clip(((px[row] - a[:, 0]) * sx + (py[row] - a[:, 1]) * sy) / seg2, 0.0, 1.0)
            d = np.hypot(px[row] - a[:, 0] - f * sx, py[row] - a[:, 1] - f * sy)
            j = int(np.argmin(d))
            assert pointer[row] == window[j]
            assert abs(out[1, row]) == pytest.approx(d[j], abs=1e-12)
            if abs(offset[row]) > 0.05:                   # well above the noise
                assert np.sign(out[1, row]) == np.sign(offset[row])
            assert out[0, row] == pytest.approx(a[j, 3] + f[j] * (b[j, 3] - a[j, 3]),
                                                abs=1e-12)


def test_record_poses_keeps_a_move_of_exactly_the_spacing():
    """Rows: moved exactly 0.5 m (kept), 0.25 m (not), empty (kept at s = 0), hidden (not).
    Kept poses get ``s`` = the last one's plus the distance moved."""
    capacity = 8
    values = np.zeros((capacity, 4, 4))
    count = np.array([3, 3, 0, 3], np.int64)
    newest = np.array([[1.0, 2.0, 0.1, 7.0]] * 4)
    newest[2] = (50.0, 50.0, 0.0, 99.0)         # an empty row: whatever its newest
    # Moves (3, 4): 5 m, the spacing; (0, 4.5), (3.5, 0): less; hidden.
    x, y = np.array([4.0, 1.0, 4.0, 4.5]), np.array([6.0, 6.5, 5.0, 2.0])
    psi = np.array([0.3, 0.2, -0.1, 0.0])
    fewest, most = K.record_poses(values, count, newest, x, y, psi,
                                  np.array([True, True, True, False]), 5.0)
    assert count.tolist() == [4, 3, 1, 3] and (fewest, most) == (1, 4)
    assert values[3, 0].tolist() == [4.0, 6.0, 0.3, 12.0]
    assert values[0, 2].tolist() == [4.0, 5.0, -0.1, 0.0]
    assert values[3, 1].tolist() == [0.0] * 4 and values[3, 3].tolist() == [0.0] * 4
    assert newest[0].tolist() == [4.0, 6.0, 0.3, 12.0]
    assert newest[1].tolist() == [1.0, 2.0, 0.1, 7.0]
    # In x only, in y only: 3.5 and 4.5 m, not kept with a spacing of 5 m; 5 m in x, kept.
    fewest, most = K.record_poses(values, count, newest, np.array([7.5, 1.0, 9.0, 0.0]),
                                  np.array([6.0, 6.5, 5.0, 0.0]),
                                  psi, np.array([True, True, True, False]), 5.0)
    assert count.tolist() == [4, 3, 2, 3]
    assert values[1, 2].tolist() == [9.0, 5.0, -0.1, 5.0]


def test_send_messages_keeps_a_message_that_advanced_exactly_the_spacing():
    values, count = np.zeros((4, 2, 2)), np.array([1, 1], np.int64)
    newest = np.array([[10.0, 1.0], [10.0, 1.0]])
    sample = np.array([[10.5, 2.0], [10.25, 3.0]])
    assert tuple(K.send_messages(values, count, newest, sample, 0.5,
                                 np.array([True, True]))) == (1, 2)
    assert count.tolist() == [2, 1] and values[1, 0].tolist() == [10.5, 2.0]


def test_the_heading_in_the_last_segment_of_each_lap_of_a_circle():
    """A circle of radius 20 m (heading gain 2 pi a lap), between its last sample and the
    lap's end: the heading is l / R + pi / 2, lap after lap."""
    n, radius = 400, 20.0
    u = 2.0 * math.pi * np.arange(n) / n
    l = radius * u
    path = DesiredPath(Curve(l, radius * np.cos(u), radius * np.sin(u), u + 0.5 * math.pi,
                             np.full(n, 1.0 / radius)), True)
    assert path.turn == pytest.approx(2.0 * math.pi)
    spacing = l[1]
    at = np.array([k * path.length + path.length - 0.5 * spacing for k in range(3)])
    out = np.full((4, 3), np.nan)
    K.interpolate_path(at, path._samples_table, path._meta, out)
    np.testing.assert_allclose(out[2], at / radius + 0.5 * math.pi, rtol=0, atol=1e-9)


@pytest.mark.parametrize("local", [True, False])
def test_the_ends_of_a_recorded_path(local):
    # One recorded pose: the follower behind it is its distance away, on s = 0 (the
    # zero-length segments of the clipped window do not divide by zero), curvature 0.
    values, count = _recorded([10.0], [0.0], [0.0], [0.0], 8)
    out, pointer = np.full((4, 1), np.nan), np.array([0], np.int64)
    K.project_recorded(values, count, pointer, np.array([5.0]), np.array([1.0]),
                       np.array([0.1]), 2, 6, 2, local, out)
    assert abs(out[1, 0]) == pytest.approx(math.hypot(5.0, 1.0), rel=1e-14)
    assert out[[0, 2, 3], 0].tolist() == pytest.approx([0.0, 0.1, 0.0], abs=1e-15)
    assert pointer[0] == 0
    # Ahead of it along its yaw: straight on (s = along, e_lat across the yaw line).
    out = np.full((4, 1), np.nan)
    K.project_recorded(values, count, pointer, np.array([13.0]), np.array([-0.5]),
                       np.array([0.0]), 2, 6, 2, local, out)
    assert out[:, 0].tolist() == pytest.approx([3.0, -0.5, 0.0, 0.0], abs=1e-15)
    # A pose heading north (yaw pi/2), a follower 0.5 m ahead and 0.5 m to its right.
    values, count = _recorded([10.0], [0.0], [0.5 * math.pi], [4.0], 8)
    out = np.full((4, 1), np.nan)
    K.project_recorded(values, count, pointer, np.array([10.5]), np.array([0.5]),
                       np.array([0.5 * math.pi + 0.1]), 2, 6, 2, local, out)
    assert out[:, 0].tolist() == pytest.approx([4.5, -0.5, 0.1, 0.0], abs=1e-14)
    # Inside the last segment (fraction 0.9) the recorded path is used, even where the
    # point is ahead of the last pose's yaw line (yaw pi/3 there).
    values, count = _recorded([-1.0, 0.0, 1.0], [0.0] * 3, [0.0, 0.0, math.pi / 3.0],
                              [0.0, 1.0, 2.0], 8)
    out, pointer = np.full((4, 1), np.nan), np.array([1], np.int64)
    K.project_recorded(values, count, pointer, np.array([0.9]), np.array([0.5]),
                       np.array([0.3 * math.pi]), 1, 4, 1, local, out)
    assert out[:, 0].tolist() == pytest.approx([1.9, 0.5, 0.0, math.pi / 6.0], abs=1e-14)
    assert pointer[0] == 1


def test_append_rows_of_a_single_row_counts_it():
    values, count, newest = np.zeros((4, 1, 2)), np.zeros(1, np.int64), np.zeros((1, 2))
    for k in range(6):
        sample = np.array([[k, -k]], float)
        assert tuple(K.append_rows(values, count, newest, np.array([True]), sample)) == (k + 1,
                                                                                         k + 1)
        assert values[k % 4, 0].tolist() == [k, -k] and newest[0].tolist() == [k, -k]
    assert tuple(K.append_rows(values, count, newest, np.array([False]), sample)) == (6, 6)


def test_the_walk_looks_eight_segments_past_a_local_minimum():
    """A recorded path along y = 0 with a spike of 7 samples (10..16) at y = 100: walking
    from segment 8 towards the follower at (20, 0.5), segment 9 is a local minimum and the
    next closer segment (16) is 7 steps on: found (LOCAL_REACH = 8), as by the full scan."""
    k = np.arange(31.0)
    y = np.where((k >= 10) & (k <= 16), 100.0, 0.0)
    values, count = _recorded(k, y, np.zeros(31), k, 64)
    for local in (True, False):
        out, pointer = np.full((4, 1), np.nan), np.array([8], np.int64)
        K.project_recorded(values, count, pointer, np.array([20.0]), np.array([0.5]),
                           np.array([0.0]), 5, 30, 2, local, out)
        assert pointer[0] == 19
        assert out[:, 0].tolist() == pytest.approx([20.0, 0.5, 0.0, 0.0], abs=1e-12)
