"""Self-crossing of a polyline (latcosim.road.geometry.crosses_itself) where it touches
itself: an end, or a vertex, on another segment, from the left and from the right of it.

Only proper crossings count (``test_polyline.py::test_touching_is_not_crossing`` has a last
vertex landing on the first segment from its left): each touch here is built from whole
metres so that the touching vertex lies exactly on the other segment, and moved across it
by 1 mm it becomes a crossing.
"""

from __future__ import annotations

import pytest

from latcosim.road.geometry import crosses_itself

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


@pytest.mark.xfail(strict=True, reason=(
    "crosses_itself counts proper crossings of two segments only: a figure eight whose "
    "crossing point is a vertex of both passes (or a path crossing a segment through one "
    "of its vertices) is a touch to it, so such a polyline is not reported as crossing "
    "itself"))
def test_a_figure_eight_crossing_at_a_shared_vertex_crosses_itself():
    x, y = [0.0, 5.0, 10.0, 10.0, 5.0, 0.0], [0.0, 5.0, 10.0, 0.0, 5.0, 10.0]
    assert crosses_itself(x, y, True) is True
