"""latcosim.path: the path table of a path built from a network (with its lane offset), and
a polyline file of whole metres read as coordinates in metres.

References: the offsets and points written out by hand.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from latcosim.path import DesiredPath, read_polyline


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
