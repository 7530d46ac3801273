"""Oriented-rectangle overlap against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels
from latcosim.vehicle.rectangles import body_centre, overlap_depth, reach


@pytest.mark.parametrize("dx, dy", [(0.0, 0.0), (1.0, 0.5), (-3.9, 0.3), (2.0, -1.9),
                                    (4.5, 0.0), (0.0, 2.4), (5.0, 3.0)])
def test_aligned_boxes_overlap_by_the_smaller_interval_overlap(dx, dy):
    # Two 4 m x 2 m bodies side by side: overlap min(4 - |dx|, 2 - |dy|) when both > 0.
    depth = overlap_depth(0.0, 0.0, 0.0, 4.0, 2.0, dx, dy, 0.0, 4.0, 2.0)
    # Apart (negative), it is the smaller of the two interval overlaps too.
    assert depth == pytest.approx(min(4.0 - abs(dx), 2.0 - abs(dy)))


@pytest.mark.parametrize("angle", [0.3, 1.0, 2.5, -2.0])
def test_depth_does_not_depend_on_the_frame(angle):
    # The same two bodies turned together about the origin overlap by the same amount.
    c, s = math.cos(angle), math.sin(angle)
    base = overlap_depth(0.0, 0.0, 0.1, 4.5, 1.8, 1.2, 1.3, 0.4, 12.0, 2.55)
    turned = overlap_depth(0.0, 0.0, 0.1 + angle, 4.5, 1.8, 1.2 * c - 1.3 * s, 1.2 * s + 1.3 * c,
                           0.4 + angle, 12.0, 2.55)
    assert turned == pytest.approx(base)
    assert base > 0.0


@pytest.mark.parametrize("d", [1.0, 1.5, 1.9, 2.5])
def test_square_against_a_square_turned_45_degrees(d):
    # Side 2: along x the turned square reaches sqrt(2), so they touch at d = 1 + sqrt(2)
    # and overlap by 1 + sqrt(2) - d before that (the x axis is the least overlap).
    depth = overlap_depth(0.0, 0.0, 0.0, 2.0, 2.0, d, 0.0, math.pi / 4, 2.0, 2.0)
    assert depth == pytest.approx(1.0 + math.sqrt(2.0) - d)


def test_a_corner_gap_is_found_by_an_edge_normal_of_the_turned_body():
    # Corner to corner along the diagonal: the aligned axes overlap (each by 2 - 1.8 = 0.2),
    # but the turned body's own axis separates them.
    d = 1.8
    depth = overlap_depth(0.0, 0.0, 0.0, 2.0, 2.0, d, d, math.pi / 4, 2.0, 2.0)
    # along (1, 1)/sqrt(2): A reaches sqrt(2), B reaches 1, centres d*sqrt(2) apart.
    assert depth == pytest.approx(math.sqrt(2.0) + 1.0 - d * math.sqrt(2.0))
    assert depth < 0.0


def test_broadcasts_over_many_pairs_and_reach_bounds_contact():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-10, 10, 200), rng.uniform(-10, 10, 200)
    psi = rng.uniform(-np.pi, np.pi, 200)
    depth = overlap_depth(0.0, 0.0, 0.0, 4.5, 1.8, x, y, psi, 4.5, 1.8)
    assert depth.shape == (200,)
    far = np.hypot(x, y) > 2 * reach(4.5, 1.8)
    assert np.all(depth[far] < 0.0)
    assert np.any(depth > 0.0)


def test_body_centre_is_half_a_length_behind_the_front():
    x, y = body_centre(10.0, 5.0, math.pi / 2, 4.0)
    assert (x, y) == pytest.approx((10.0, 3.0))


def test_the_pair_kernel_gives_overlap_depth_exactly():
    """``kernels.pair_contacts`` (a group's contacts with each other, what
    ``Surroundings.check_contacts`` calls) against the numpy ``overlap_depth`` on the
    pairs whose centres are within two reaches, bit for bit: a platoon packed so tightly
    that neighbours overlap, in every heading."""
    rng = np.random.default_rng(11)
    length, width, overlaps = 4.5, 1.8, 0
    for n in (2, 5, 12):
        for _ in range(40):
            x = np.cumsum(rng.uniform(2.0, 9.0, n))
            y = rng.normal(0.0, 1.0, n)
            psi = rng.uniform(-np.pi, np.pi, n)
            cx, cy = body_centre(x, y, psi, length)
            limit = 2.0 * reach(length, width)
            a, b = np.triu_indices(n, 1)
            close = np.hypot(cx[b] - cx[a], cy[b] - cy[a]) < limit
            expected = np.full(len(a), -np.inf)
            expected[close] = overlap_depth(cx[a[close]], cy[a[close]], psi[a[close]], length,
                                            width, cx[b[close]], cy[b[close]], psi[b[close]],
                                            length, width)
            depth = np.empty(len(a))
            count = kernels.pair_contacts(cx, cy, np.cos(psi), np.sin(psi), length, width,
                                          limit, depth)
            np.testing.assert_array_equal(depth, expected)
            assert count == (expected > 0.0).sum()
            overlaps += count
    assert overlaps > 100
