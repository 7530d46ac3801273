"""``kernels.pair_contacts`` (the contacts of a group's bodies with each other,
:meth:`latcosim.cosim.surroundings.Surroundings.check_contacts`) on rectangles placed by hand,
against the separating-axis closed form (no SUMO):

- the depth of two aligned bodies is the smaller overlap of their extents along x and y
  (``length - |dx|``, ``width - |dy|``); touching bodies have depth 0 and do not count as an
  overlap; apart, the depth is the (negative) larger gap;
- a pair whose centres are ``limit`` or more apart is not tested: depth -inf, not counted,
  even if the rectangles would overlap;
- the depth of a square and a square turned 45 degrees on its diagonal is found by the
  turned square's edge normal: ``1 + sqrt(2) - d sqrt(2)`` for half-sides 1 and centres
  ``(d, d)`` apart;
- a pair whose depth is not a number (a heading that is not a number, a body of infinite
  length: ``inf * 0`` on an edge normal) gets NaN, as ``np.minimum`` gives, and is not
  counted; every other pair of the call is still computed and counted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels

SQRT_HALF = math.sqrt(0.5)


def _contacts(cx, cy, c, s, length, width, limit=100.0):
    """``(depths, count)`` of the pairs ``(0, 1), (0, 2), ..., (1, 2), ...``; each slot is
    pre-filled with 7, so a slot the kernel does not write shows."""
    cx, cy, c, s = (np.asarray(v, float) for v in (cx, cy, c, s))
    depth = np.full(cx.size * (cx.size - 1) // 2, 7.0)
    count = kernels.pair_contacts(cx, cy, c, s, length, width, limit, depth)
    return depth.tolist(), count


def _aligned(cx, cy, length=4.0, width=2.0, limit=100.0):
    """Bodies along the x axis (cos 1, sin 0)."""
    n = len(cx)
    return _contacts(cx, cy, [1.0] * n, [0.0] * n, length, width, limit)


def test_aligned_bodies_overlap_by_the_smaller_extent_overlap():
    # 4 m x 2 m bodies: 3 m apart along x -> 1 m; 1.5 m apart along y -> 0.5 m; both
    # (3 m, 1.5 m) -> min(1, 0.5).
    assert _aligned([0.0, 3.0], [0.0, 0.0]) == ([1.0, ], 1)
    assert _aligned([0.0, 0.0], [0.0, 1.5]) == ([0.5], 1)
    assert _aligned([0.0, 3.0], [0.0, 1.5]) == ([0.5], 1)
    # Apart: 6 m along x -> gap 2 m, depth -2.
    assert _aligned([0.0, 6.0], [0.0, 0.0]) == ([-2.0], 0)


def test_touching_bodies_are_not_an_overlap():
    # End to end (centres a length apart), side by side (a width apart), corner to corner.
    for dx, dy in ((4.0, 0.0), (-4.0, 0.0), (0.0, 2.0), (0.0, -2.0), (4.0, 2.0)):
        assert _aligned([0.0, dx], [0.0, dy]) == ([0.0], 0)
    # Three in a row, each touching the next: no pair overlaps.
    assert _aligned([0.0, 4.0, 8.0], [0.0, 0.0, 0.0]) == ([0.0, -4.0, 0.0], 0)


def test_pairs_in_triu_order_each_counted_once():
    # Centres at x = 0, 3, 5 (4 m bodies): (0, 1) 1 m, (0, 2) -1 m, (1, 2) 2 m.
    assert _aligned([0.0, 3.0, 5.0], [0.0, 0.0, 0.0]) == ([1.0, -1.0, 2.0], 2)


def test_centres_at_the_limit_or_farther_are_not_tested():
    # 10 m squares with centres (3, 4) apart, 5 m: they overlap by min(10 - 3, 10 - 4) = 6.
    assert _aligned([0.0, 3.0], [0.0, 4.0], 10.0, 10.0, limit=5.25) == ([6.0], 1)
    # With a limit of exactly 5 m (or less) the pair is skipped.
    assert _aligned([0.0, 3.0], [0.0, 4.0], 10.0, 10.0, limit=5.0) == ([-math.inf], 0)
    assert _aligned([0.0, 3.0], [0.0, 4.0], 10.0, 10.0, limit=4.75) == ([-math.inf], 0)
    # Only the far pair of three is skipped.
    assert _aligned([0.0, 3.0, 0.0], [0.0, 4.0, 1.0], 10.0, 10.0, limit=5.0) == \
        ([-math.inf, 9.0, 7.0], 2)


@pytest.mark.parametrize("d", [0.5, 1.5, 2.0, 2.5])
def test_a_square_against_a_square_turned_45_degrees_on_its_diagonal(d):
    # Half-sides 1; the turned square's corner points at the first one's corner. Along its
    # own normal (cos 45, sin 45) the first square reaches sqrt(2), it reaches 1, and the
    # centres are d sqrt(2) apart; along the first square's normals the gap is 1 + sqrt(2) - d,
    # always larger.
    depth, count = _contacts([0.0, d], [0.0, d], [1.0, SQRT_HALF], [0.0, SQRT_HALF], 2.0, 2.0)
    want = 1.0 + math.sqrt(2.0) - d * math.sqrt(2.0)
    assert depth == [pytest.approx(want, abs=1e-12)]
    assert count == (want > 0.0)
    # The same pair in the other order (the turned square first).
    depth, _ = _contacts([d, 0.0], [d, 0.0], [SQRT_HALF, 1.0], [SQRT_HALF, 0.0], 2.0, 2.0)
    assert depth == [pytest.approx(want, abs=1e-12)]


def test_a_heading_that_is_not_a_number_gives_no_depth_and_no_contact():
    # Body 1's heading is NaN; bodies 0 and 2 (4 m x 2 m, 3 m apart) overlap by 1 m.
    depth, count = _contacts([0.0, 1.0, 3.0], [0.0, 0.0, 0.0], [1.0, math.nan, 1.0],
                             [0.0, math.nan, 0.0], 4.0, 2.0)
    assert math.isnan(depth[0]) and depth[1] == 1.0 and math.isnan(depth[2])
    assert count == 1


def test_a_body_of_infinite_length_gives_no_depth_and_no_contact():
    # Along the bodies' x normal the extents are infinite (gap inf); along their y normal
    # the half length meets a zero projection: inf * 0, not a number. No pair is counted.
    depth, count = _aligned([0.0, 3.0, 50.0], [0.0, 0.0, 1.0], math.inf, 2.0, limit=math.inf)
    assert len(depth) == 3 and all(math.isnan(x) for x in depth)
    assert count == 0
