"""Closest points on polyline windows (latcosim.road.geometry.project_on_windows) whose
vertices change in x and in y from one to the next: a staircase, a right turn and a polygon
on a circle.

Closed forms used: the foot of the perpendicular on a horizontal or vertical segment, the
side of a point (positive to the left of the direction of travel), and a point at radius r
on the bisector of a chord of a circle of radius R, which is r - R cos(half the chord's
angle) from the chord, in its middle.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.road.geometry import project_on_windows


def test_staircase_and_right_turn_windows():
    # Window 1: north-east then east, (0,0)-(10,10)-(20,10); window 2: north then east (a
    # right turn), (0,0)-(0,10)-(10,10), twice, with points on either side.
    wx = np.array([[0.0, 10.0, 20.0], [0.0, 0.0, 10.0], [0.0, 0.0, 10.0], [0.0, 10.0, 20.0]])
    wy = np.array([[0.0, 10.0, 10.0], [0.0, 10.0, 10.0], [0.0, 10.0, 10.0], [0.0, 10.0, 10.0]])
    px = np.array([15.0, -3.0, 5.0, 3.0])
    py = np.array([12.0, 5.0, 8.0, 7.0])
    proj = project_on_windows(px, py, wx, wy)
    # 1: above the eastward segment, 2 m; 2: west of the northward one (its left), 3 m;
    # 3: 2 m south of the eastward segment (right), closer than to the northward one (5 m);
    # 4: left of the diagonal y = x, on its perpendicular through (5, 5), sqrt(8) m.
    np.testing.assert_array_equal(proj.index, [1, 0, 1, 0])
    np.testing.assert_allclose(proj.fraction, [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(proj.distance, [2.0, 3.0, 2.0, np.sqrt(8.0)], atol=1e-12)
    np.testing.assert_allclose(proj.offset, [2.0, 3.0, -2.0, np.sqrt(8.0)], atol=1e-12)


@pytest.mark.parametrize("r", [8.0, 12.0])
@pytest.mark.parametrize("k", [0, 4, 8])
def test_point_on_the_bisector_of_a_chord_of_a_circle(r, k):
    """A CCW polygon on a circle of radius 10 m with vertices every 10 degrees: a point at
    radius r on the bisector of chord k projects onto the middle of that chord, inside the
    circle (left) when r < R cos 5 deg, outside (right) beyond it."""
    radius, step = 10.0, np.radians(10.0)
    angles = np.arange(10) * step
    wx, wy = radius * np.cos(angles)[None, :], radius * np.sin(angles)[None, :]
    bisector = (k + 0.5) * step
    px, py = np.array([r * np.cos(bisector)]), np.array([r * np.sin(bisector)])
    proj = project_on_windows(px, py, wx, wy)
    apothem = radius * np.cos(step / 2)
    assert proj.index[0] == k
    assert proj.fraction[0] == pytest.approx(0.5, abs=1e-12)
    assert proj.distance[0] == pytest.approx(abs(r - apothem), abs=1e-12)
    assert proj.offset[0] == pytest.approx(apothem - r, abs=1e-12)
