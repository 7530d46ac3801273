"""latcosim.road.path.DesiredPath.at for a scalar and a 2-D array of arc lengths, and what a path
not built from a network assumes.

References: a straight along X (x = l, heading 0, curvature 0) and a circle of R 40 m
(x = R cos(l / R), y = R sin(l / R), heading l / R + pi / 2, curvature 1 / R), and SUMO's
default lane width (3.2 m).
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.road.path import DesiredPath

R = 40.0


def circle() -> DesiredPath:
    t = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    return DesiredPath.from_polyline(R * np.cos(t), R * np.sin(t), closed=True)


def test_at_a_scalar_gives_scalars_at_that_arc_length():
    path = circle()
    point = path.at(10.0)
    assert np.ndim(point.x) == 0 and np.ndim(point.curvature) == 0
    assert float(point.l) == 10.0
    assert float(point.x) == pytest.approx(R * np.cos(10.0 / R), abs=2e-3)
    assert float(point.y) == pytest.approx(R * np.sin(10.0 / R), abs=2e-3)
    assert float(point.heading) == pytest.approx(10.0 / R + np.pi / 2, abs=1e-3)
    assert float(point.curvature) == pytest.approx(1.0 / R, rel=0.01)


def test_at_a_2d_array_keeps_its_shape():
    path = circle()
    l = np.array([[0.0, 10.0, 20.0], [30.0, 40.0, 50.0]])
    point = path.at(l)
    assert point.x.shape == point.y.shape == point.heading.shape == (2, 3)
    np.testing.assert_array_equal(point.l, l)
    np.testing.assert_allclose(point.x, R * np.cos(l / R), atol=2e-3)
    np.testing.assert_allclose(point.y, R * np.sin(l / R), atol=2e-3)


def test_at_whole_metres_of_a_circuit_are_float_arc_lengths():
    path = circle()
    point = path.at(np.array([0, 5, 300]))  # 300 m: on the second lap
    assert point.l.dtype == np.float64
    assert point.l.tolist() == [0.0, 5.0, 300.0]
    np.testing.assert_allclose(point.x[2], R * np.cos((300.0 - path.length) / R), atol=2e-3)


def test_a_path_not_built_from_a_network_assumes_sumos_default_lane_and_no_report():
    x = np.linspace(0.0, 50.0, 51)
    path = DesiredPath.from_polyline(x, 0.0 * x, closed=False)
    assert path.lane_width == 3.2
    assert path.report is None and path.lane_offset is None
    assert path.lane_changes == []
