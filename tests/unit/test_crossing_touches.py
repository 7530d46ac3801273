"""Self-crossing of a polyline (latcosim.road.geometry.crosses_itself) where it touches
itself: an end, or a vertex, on another segment, from the left and from the right of it.

Touches do not count (``test_polyline.py::test_touching_is_not_crossing`` has a last
vertex landing on the first segment from its left); passes through one point that change
sides there do. Each touch here is built from whole
metres so that the touching vertex lies exactly on the other segment, and moved across it
by 1 mm it becomes a crossing.
"""

from __future__ import annotations

import pytest

from latcosim.exceptions import LatcosimError
from latcosim.road.geometry import crosses_itself
from latcosim.road.path import read_polyline

# (x, y, index of the touching vertex, direction [dx, dy] that moves it across)
TOUCHES = {
    # The last vertex lands on the first segment (the x axis) from below, its right.
    "end on an earlier segment from the right": (
        [0.0, 10.0, 10.0, 5.0, 5.0], [0.0, 0.0, -5.0, -5.0, 0.0], 4, (0.0, 0.001)),
    # The first vertex lies on the last segment, (10, 0) -> (0, 0).
    "start on a later segment": (
        [5.0, 5.0, 10.0, 10.0, 0.0], [0.0, 5.0, 5.0, 0.0, 0.0], 0, (0.0, -0.001)),
    # A vertex touches the last segment, (12, 0) -> (0, 0), from above (its right) and the
    # path turns back up: a V resting on the line.
    "vertex on a later segment from its right": (
        [5.0, 5.0, 10.0, 12.0, 12.0, 0.0], [5.0, 0.0, 5.0, 5.0, 0.0, 0.0], 1, (0.0, -0.001)),
    # The same V resting on the first segment, (12, 0) -> (0, 0), from below (its left).
    "vertex on an earlier segment from its left": (
        [12.0, 0.0, 0.0, 5.0, 10.0, 10.0], [0.0, 0.0, -5.0, 0.0, -5.0, -9.0], 3,
        (0.0, 0.001)),
}


@pytest.mark.parametrize("name", list(TOUCHES))
def test_a_touch_is_not_a_crossing_and_1_mm_across_it_is(name):
    x, y, k, (dx, dy) = TOUCHES[name]
    assert crosses_itself(x, y, False) is False
    # Reversed, the touch is the same.
    assert crosses_itself(x[::-1], y[::-1], False) is False
    x, y = list(x), list(y)
    x[k] += dx
    y[k] += dy
    assert crosses_itself(x, y, False) is True
    assert crosses_itself(x[::-1], y[::-1], False) is True


# Passes through one point twice, built on whole metres so the point is exact: (x, y, closed,
# whether they cross). Crossing: the second pass's neighbours lie on both sides of the first.
PASSES = {
    "figure eight through a shared vertex (closed)": (
        [0.0, 5.0, 10.0, 10.0, 5.0, 0.0], [0.0, 5.0, 10.0, 0.0, 5.0, 10.0], True, True),
    "figure eight through a shared vertex (open)": (
        [0.0, 5.0, 10.0, 10.0, 5.0, 0.0], [0.0, 5.0, 10.0, 0.0, 5.0, 10.0], False, True),
    "a vertex crossing the inside of a segment": (
        [0.0, 10.0, 10.0, 5.0, 5.0, 5.0], [0.0, 0.0, 5.0, 5.0, 0.0, -5.0], False, True),
    "two passes kissing at a shared vertex": (
        [0.0, 5.0, 10.0, 10.0, 5.0, 0.0], [0.0, 5.0, 0.0, 10.0, 5.0, 10.0], True, False),
    "a shared vertex, the second pass on one side at a right angle": (
        [0.0, 5.0, 10.0, 10.0, 5.0, 5.0, 0.0], [0.0, 0.0, 0.0, 5.0, 0.0, 5.0, 5.0], True,
        False),
    # the first pass bends at (5, 5), from below to the right; the second goes through it
    "a shared vertex, the second pass straight across a bend of the first": (
        [0.0, 5.0, 5.0, 10.0, 10.0, 0.0, 5.0, 10.0], [0.0, 0.0, 5.0, 5.0, 10.0, 10.0, 5.0, 0.0],
        False, True),
    "a shared vertex, the second pass in and out on the outside of the bend": (
        [0.0, 5.0, 5.0, 10.0, 10.0, 0.0, 5.0, 0.0], [0.0, 0.0, 5.0, 5.0, 10.0, 10.0, 5.0, 6.0],
        False, False),
    "an out-and-back spike along a segment (an overlap, not a crossing)": (
        [0.0, 10.0, 10.0, 5.0, 5.0, 15.0], [0.0, 0.0, 5.0, 5.0, 0.0, 0.0], False, False),
    "an open end on a shared vertex": (
        [0.0, 10.0, 10.0, 5.0, 5.0], [0.0, 0.0, 5.0, 5.0, 0.0], False, False),
    "a shared vertex, the second pass in and out on the side of the bend's corner": (
        [0.0, 5.0, 5.0, 10.0, 20.0, 20.0, 0.0, 0.0, 5.0, 10.0],
        [0.0, 0.0, 5.0, 5.0, 5.0, 20.0, 20.0, 10.0, 5.0, 10.0], False, False),
    # the first pass bends at (5, 5) from below to the right; the second comes in and goes
    # out inside that corner (x > 5, y < 5)
    "a shared vertex, the second pass in and out inside the bend's corner": (
        [0.0, 5.0, 5.0, 10.0, 10.0, 30.0, 30.0, 10.0, 5.0, 8.0, 8.0],
        [0.0, 0.0, 5.0, 5.0, 20.0, 20.0, 1.0, 1.0, 5.0, 0.0, -10.0], False, False),
    "two bends crossing at a shared vertex": (
        [0.0, 5.0, 5.0, 10.0, 10.0, 30.0, 30.0, 10.0, 5.0, 0.0, -10.0],
        [0.0, 0.0, 5.0, 5.0, 20.0, 20.0, 1.0, 1.0, 5.0, 10.0, 10.0], False, True),
    # a spike up to (5, 5) and back down, its tip a vertex of a later pass straight along
    # y = 5 (from the left to the right): the spike stays below, a touch
    "the tip of a spike on a shared vertex of a straight pass": (
        [5.0, 5.0, 5.0, 20.0, 20.0, 0.0, 0.0, 5.0, 10.0],
        [0.0, 5.0, 1.0, 1.0, 20.0, 20.0, 5.0, 5.0, 5.0], False, False),
    "a figure eight through a shared vertex, the vertex repeated": (
        [0.0, 5.0, 5.0, 10.0, 10.0, 5.0, 0.0, 0.0], [0.0, 5.0, 5.0, 10.0, 0.0, 5.0, 10.0, 0.0],
        True, True),
}


def _turned(x, y, quarter):
    """The polyline turned by ``quarter`` quarter turns about the origin (exact)."""
    for _ in range(quarter):
        x, y = [-v for v in y], list(x)
    return x, y


@pytest.mark.parametrize("place", ["as built", "small and away from the origin"])
@pytest.mark.parametrize("quarter", [0, 1, 2, 3])
@pytest.mark.parametrize("name", list(PASSES))
def test_passes_through_one_point_cross_when_they_change_sides(name, quarter, place):
    x, y, closed, crosses = PASSES[name]
    x, y = _turned(x, y, quarter)
    if place != "as built":         # 1/64 of the size (exact in binary), moved off the origin
        x, y = [v / 64 + 37.0 for v in x], [v / 64 - 11.0 for v in y]
    assert crosses_itself(x, y, closed) is crosses
    assert crosses_itself(x[::-1], y[::-1], closed) is crosses         # the other way round
    mirrored = [-v for v in x]
    assert crosses_itself(mirrored, y, closed) is crosses             # mirror image
    # the same shape with each segment halved: the contact is then a vertex and a segment
    # middle, or two vertices, in other places of the lists
    hx = [v for a, b in zip(x, x[1:] + x[:1] if closed else x[1:]) for v in (a, (a + b) / 2)]
    hy = [v for a, b in zip(y, y[1:] + y[:1] if closed else y[1:]) for v in (a, (a + b) / 2)]
    if not closed:
        hx, hy = hx + [x[-1]], hy + [y[-1]]
    assert crosses_itself(hx, hy, closed) is crosses


def test_a_polyline_file_crossing_itself_at_a_shared_vertex_is_refused(tmp_path):
    x, y, _, _ = PASSES["figure eight through a shared vertex (open)"]
    x, y = [3 * v for v in x], [3 * v for v in y]         # 30 m wide: long enough to read
    csv = tmp_path / "eight.csv"
    csv.write_text("x,y\n" + "".join(f"{a},{b}\n" for a, b in zip(x, y)))
    with pytest.raises(LatcosimError, match="crosses itself.*road.allow_crossing = true"):
        read_polyline(csv)
    assert len(read_polyline(csv, allow_crossing=True)[0]) == len(x)


@pytest.mark.parametrize("name", list(PASSES))
def test_repeated_points_change_nothing(name):
    x, y, closed, crosses = PASSES[name]
    for k in range(len(x)):                     # each point given twice in a row
        assert crosses_itself(x[:k + 1] + x[k:], y[:k + 1] + y[k:], closed) is crosses
    if closed:                                  # a loop given with its closing point
        assert crosses_itself(x + x[:1], y + y[:1], True) is crosses


@pytest.mark.parametrize("name", [name for name in PASSES if PASSES[name][2]])
def test_a_loop_starting_anywhere_is_the_same_loop(name):
    x, y, _, crosses = PASSES[name]
    for start in range(len(x)):
        x2, y2 = x[start:] + x[:start], y[start:] + y[:start]
        assert crosses_itself(x2, y2, True) is crosses
        assert crosses_itself(x2 + x2[:1], y2 + y2[:1], True) is crosses   # closing point given
