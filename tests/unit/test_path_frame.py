"""latcosim.road.path: the path table of a path built from a network (with its lane offset), and
a polyline file of whole metres read as coordinates in metres.

References: the offsets and points written out by hand.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim.road.path import DesiredPath, read_polyline


def test_a_path_from_a_network_writes_its_lane_offset_as_the_last_column():
    x = np.linspace(0.0, 50.0, 51)
    path = DesiredPath.from_polyline(x, 0.0 * x, closed=False)
    offset = 0.01 * np.arange(len(path.curve.l))  # left of the drawn lane centre
    path.lane_offset = offset
    frame = path.to_frame()
    assert list(frame.columns) == ["l", "x", "y", "heading", "curvature", "lane_offset"]
    np.testing.assert_array_equal(frame["lane_offset"].to_numpy(), offset)


def test_a_polyline_of_whole_metres_is_read_as_float_coordinates(tmp_path):
    file = tmp_path / "path.csv"
    pd.DataFrame({"x": [0, 10, 20, 30], "y": [0, 0, 5, 5]}).to_csv(file, index=False)
    x, y, closed = read_polyline(file)
    assert x.dtype == np.float64 and y.dtype == np.float64
    assert x.tolist() == [0.0, 10.0, 20.0, 30.0] and y.tolist() == [0.0, 0.0, 5.0, 5.0]
    assert not closed


def test_from_polyline_passes_spacing_smoothing_and_window_on():
    """The sample spacing asked for; a longer smoothing flattens a right-angle corner (same
    total turn, spread over more length: a lower peak curvature); a wider search window
    finds a point 8 m from its hint (the default 3 m window stops at the window's edge)."""
    corner_x = np.concatenate((np.linspace(0.0, 50.0, 51), np.full(50, 50.0)))
    corner_y = np.concatenate((np.zeros(51), np.linspace(1.0, 50.0, 50)))
    sharp = DesiredPath.from_polyline(corner_x, corner_y, closed=False, spacing=0.5,
                                      smoothing_length=1.0)
    assert sharp.spacing == pytest.approx(0.5, rel=0.02)
    smooth = DesiredPath.from_polyline(corner_x, corner_y, closed=False, spacing=0.5,
                                       smoothing_length=8.0)
    assert np.max(smooth.curve.curvature) < 0.5 * np.max(sharp.curve.curvature)
    x = np.linspace(0.0, 100.0, 101)
    wide = DesiredPath.from_polyline(x, 0.0 * x, closed=False, window=10.0)
    narrow = DesiredPath.from_polyline(x, 0.0 * x, closed=False)
    far = (np.array([50.0]), np.array([0.5]), np.array([42.0]))
    assert wide.project(*far).l[0] == pytest.approx(50.0, abs=1e-6)
    assert narrow.project(*far).l[0] < 46.0
