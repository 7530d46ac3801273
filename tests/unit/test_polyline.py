"""Explicit desired-path polylines: reading, closure, self-crossing, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from latcosim.exceptions import LatcosimError
from latcosim.road.geometry import crosses_itself
from latcosim.road.path import DesiredPath, read_polyline

T = np.linspace(0.0, 2.0 * np.pi, 240, endpoint=False) + 0.013


@pytest.mark.parametrize(("x", "y", "closed", "expected"), [
    (50.0 * np.cos(T), 50.0 * np.sin(T), True, False),          # circle
    (80.0 * np.sin(T), 40.0 * np.sin(2.0 * T), True, True),     # figure eight
    (np.arange(20.0), np.zeros(20), False, False),              # straight
    (np.array([0.0, 10, 10, 5, 5]), np.array([0.0, 0, 5, 5, -5]), False, True),  # doubles back
])
def test_crosses_itself(x, y, closed, expected):
    assert crosses_itself(x, y, closed) is expected


def _write(tmp_path, x, y, name="path.csv"):
    file = tmp_path / name
    pd.DataFrame({"x": x, "y": y}).to_csv(file, index=False)
    return file


def test_closed_polyline_becomes_a_circuit_with_the_right_curvature(tmp_path):
    radius = 60.0
    t = np.linspace(0.0, 2.0 * np.pi, 600, endpoint=False)
    x, y = radius * np.cos(t), radius * np.sin(t)
    file = _write(tmp_path, np.append(x, x[0]), np.append(y, y[0]))
    px, py, closed = read_polyline(file)
    assert closed and len(px) == len(t)
    path = DesiredPath.from_polyline(px, py, closed)
    assert path.length == pytest.approx(2.0 * np.pi * radius, rel=2e-3)
    np.testing.assert_allclose(path.curve.curvature, 1.0 / radius, rtol=0.01)


def test_open_polyline_stays_open(tmp_path):
    file = _write(tmp_path, np.linspace(0.0, 100.0, 51), np.zeros(51))
    _, _, closed = read_polyline(file)
    assert closed is False


@pytest.mark.parametrize(("content", "needle"), [
    ("x,y\n0,0\n3,0\n", "too short"),
    ("x,y\n0,0\n", "too short"),
    ("a,b\n0,0\n30,0\n", "columns x, y"),
    ("x,y\n0,zero\n30,0\n", "columns x, y"),
])
def test_bad_polylines_are_rejected_with_a_message(tmp_path, content, needle):
    file = tmp_path / "bad.csv"
    file.write_text(content)
    with pytest.raises(LatcosimError, match=needle):
        read_polyline(file)


def test_self_crossing_polyline_needs_permission(tmp_path):
    x, y = 80.0 * np.sin(T), 40.0 * np.sin(2.0 * T)
    file = _write(tmp_path, np.append(x, x[0]), np.append(y, y[0]))  # a closed figure eight
    with pytest.raises(LatcosimError, match="crosses itself"):
        read_polyline(file)
    x, _, _ = read_polyline(file, allow_crossing=True)
    assert len(x) >= len(T) - 1


# -- the limits of read_polyline, exactly at them ----------------------------------------------
PENTAGON = ([5.0, 35.0, 35.0, 10.0, 5.0], [5.0, 7.0, 35.0, 38.0])  # + the last y


@pytest.mark.parametrize(("end_y", "closed"), [(6.5, True), (6.999, True), (7.0, False),
                                               (7.5, False)])
def test_closed_when_the_ends_are_less_than_2_m_apart(tmp_path, end_y, closed):
    """A loop starting at (5, 5) that ends at (5, end_y): closed for a gap below 2 m (the
    closing point dropped), open at exactly 2 m and beyond. The start and the points next to
    the ends are apart in x and y, so only the two end points decide."""
    x, y = PENTAGON[0], [*PENTAGON[1], end_y]
    got_x, got_y, got_closed = read_polyline(_write(tmp_path, x, y))
    assert got_closed is closed
    kept = 4 if closed else 5
    np.testing.assert_array_equal(got_x, x[:kept])
    np.testing.assert_array_equal(got_y, y[:kept])


@pytest.mark.parametrize(("x", "y", "closed"), [
    ([0.0, 9.0, 9.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0, 0.0], False),      # 20 m: not a loop
    ([0.0, 9.25, 9.25, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0, 0.0], True),     # 20.5 m: a loop
])
def test_a_loop_needs_more_than_20_m(tmp_path, x, y, closed):
    assert read_polyline(_write(tmp_path, x, y), allow_crossing=True)[2] is closed


@pytest.mark.parametrize(("x", "y"), [([0.0, 10.0], [0.0, 0.0]), ([0.0, 15.0], [0.0, 0.0]),
                                      ([0.0, 8.0, 16.0], [0.0, 0.0, 0.0])])
def test_two_points_and_10_m_are_enough(tmp_path, x, y):
    got_x, _, closed = read_polyline(_write(tmp_path, x, y))
    np.testing.assert_array_equal(got_x, x)
    assert closed is False


@pytest.mark.parametrize(("x", "y", "points", "metres"), [
    ([0.0, 9.99], [0.0, 0.0], 2, 9.99), ([3.0], [4.0], 1, 0.0),
    ([0.0, 0.0005, 5.0], [0.0, 0.0, 0.0], 2, 5.0),
])
def test_too_short_names_points_and_length(tmp_path, x, y, points, metres):
    with pytest.raises(LatcosimError, match=rf"is too short \({points} points, {metres:.1f} m\)"
                                            ": give at least 10 m"):
        read_polyline(_write(tmp_path, x, y))


def test_missing_and_crossing_messages_name_the_file_and_the_fix(tmp_path):
    with pytest.raises(LatcosimError, match=r"^desired-path polyline not found: .*nope\.csv$"):
        read_polyline(tmp_path / "nope.csv")
    x, y = 80.0 * np.sin(T), 40.0 * np.sin(2.0 * T)
    eight = _write(tmp_path, np.append(x, x[0]), np.append(y, y[0]))
    with pytest.raises(LatcosimError, match=r"crosses itself: fix it, or set "
                                            r"road\.allow_crossing = true for a figure eight$"):
        read_polyline(eight)


def crosses_by_brute_force(x, y, closed: bool) -> bool:
    """Reference: solve p + s (q - p) = u + t (v - u) for every pair of non-adjacent segments
    (the closing segment included for a loop, adjacent to the first and the last); a
    crossing is 0 < s, t < 1."""
    points = list(zip(x, y)) + ([(x[0], y[0])] if closed else [])
    segments = list(itertools.pairwise(points))
    n = len(segments)
    for i in range(n):
        for j in range(i + 2, n):
            if closed and i == 0 and j == n - 1:
                continue  # the first and the closing segment share the start point
            (px, py), (qx, qy) = segments[i]
            (ux, uy), (vx, vy) = segments[j]
            det = (qx - px) * (-(vy - uy)) - (qy - py) * (-(vx - ux))
            if det == 0.0:
                continue
            s = ((ux - px) * (-(vy - uy)) - (uy - py) * (-(vx - ux))) / det
            t = ((qx - px) * (uy - py) - (qy - py) * (ux - px)) / det
            if 0.0 < s < 1.0 and 0.0 < t < 1.0:
                return True
    return False


@pytest.mark.parametrize("closed", [False, True])
def test_crosses_itself_agrees_with_brute_force_on_random_polylines(closed):
    """300 random walks of 3 to 9 points (both answers occur often): the vectorised test
    equals the pairwise solution, open and closed."""
    rng = np.random.default_rng(11)
    answers = []
    for _ in range(300):
        n = int(rng.integers(3, 10))
        x, y = np.cumsum(rng.normal(size=n)) * 10.0, np.cumsum(rng.normal(size=n)) * 10.0
        expected = crosses_by_brute_force(x.tolist(), y.tolist(), closed)
        assert crosses_itself(x, y, closed) is expected, (x, y)
        answers.append(expected)
    assert 0.2 < np.mean(answers) < 0.8


def test_crossing_of_the_last_segments_and_of_the_closing_segment():
    """A crossing only between the last two non-adjacent segments, and one only through the
    closing segment of a loop."""
    x, y = [0.0, 10.0, 10.0, 20.0, 20.0, 15.0], [0.0, 0.0, 5.0, 5.0, 0.0, 10.0]
    assert crosses_by_brute_force(x, y, False) and crosses_itself(x, y, False)
    assert not crosses_itself(x[:-1], y[:-1], False)
    # The loop A B C D E: only its closing segment E -> A crosses (B C).
    loop = [0.0, 10.0, 10.0, 20.0, 20.0], [0.0, -5.0, 5.0, 5.0, -4.0]
    assert crosses_by_brute_force(*loop, True) and crosses_itself(*loop, True)
    assert not crosses_by_brute_force(*loop, False) and not crosses_itself(*loop, False)


def test_touching_is_not_crossing():
    """Only proper crossings count: a vertex lying on a non-adjacent segment (the path
    touches itself) or a segment ending on another is not a crossing; moved across by 1 mm
    it is."""
    x, y = [0.0, 10.0, 10.0, 5.0, 5.0], [0.0, 0.0, 5.0, 5.0, 0.0]
    assert crosses_by_brute_force(x, y, False) is False
    assert crosses_itself(x, y, False) is False
    y[-1] = -0.001
    assert crosses_itself(x, y, False) is True


def test_a_two_point_polyline_is_a_straight_desired_path(tmp_path):
    """The shortest valid polyline (two points, 15 m) gives a straight desired path of that
    length, heading along it, with no curvature."""
    x, y, closed = read_polyline(_write(tmp_path, [0.0, 9.0], [0.0, 12.0]))
    path = DesiredPath.from_polyline(x, y, closed=closed)
    assert path.length == pytest.approx(15.0, rel=1e-6)
    np.testing.assert_allclose(path.curve.heading, np.arctan2(12.0, 9.0), atol=1e-6)
    np.testing.assert_allclose(path.curve.curvature, 0.0, atol=1e-6)
