"""latcosim.results.metrics: the labels of the per-vehicle summary (vehicle, index, platoon) and a
streamed log whose first pieces hold no sample yet.

Closed forms as in tests/unit/test_metrics.py: e_lat = A sin l and e_heading = B cos l on
0..2 pi have ||e_lat||^2 = pi A^2 and ||e||^2 = pi (A^2 + B^2).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim.results.metrics import GridSampler, summarise


def grid_errors(rows):
    """Grid tables of (vehicle, index, platoon or None, A, B)."""
    l = np.linspace(0.0, 2.0 * np.pi, 2001)
    frames = []
    for vehicle, index, platoon, a, b in rows:
        frame = pd.DataFrame({"vehicle": vehicle, "index": index, "l": l,
                              "e_lat": a * np.sin(l), "e_heading": b * np.cos(l),
                              "steer": 0.0, "speed": 10.0, "t": l / 10.0})
        if platoon is not None:
            frame["platoon"] = platoon
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def test_summary_of_several_platoons_keeps_each_vehicles_labels():
    rows = [("p2.v1", 1, 2, 0.5, 0.0), ("p1.v2", 2, 1, 0.2, 0.1), ("p1.v1", 1, 1, 0.4, 0.0),
            ("p2.v3", 3, 2, 0.3, 0.2), ("p1.v3", 3, 1, 0.1, 0.0)]
    summary = summarise(grid_errors(rows))
    assert list(summary.columns) == ["vehicle", "index", "l2_e_lat", "l2_e", "max_abs_e_lat",
                                     "ratio_e_lat", "ratio_e", "platoon"]
    order = sorted(rows, key=lambda r: (r[2], r[1]))  # platoon, then index
    assert summary["vehicle"].tolist() == [r[0] for r in order]
    assert summary["index"].tolist() == [r[1] for r in order]
    assert summary["platoon"].tolist() == [r[2] for r in order]
    a = np.array([r[3] for r in order])
    b = np.array([r[4] for r in order])
    np.testing.assert_allclose(summary["l2_e_lat"], a * np.sqrt(np.pi), rtol=1e-9)
    np.testing.assert_allclose(summary["l2_e"], np.sqrt(np.pi * (a**2 + b**2)), rtol=1e-9)
    ratio = summary["ratio_e_lat"].to_numpy()
    first = [0, 3]  # p1.v1 and p2.v1 open their platoons
    assert np.isnan(ratio[first]).all()
    np.testing.assert_allclose(ratio[[1, 2, 4]], [0.2 / 0.4, 0.1 / 0.2, 0.3 / 0.5], rtol=1e-9)


def test_summary_of_one_platoon_names_its_vehicles():
    rows = [("lead", 1, None, 0.4, 0.1), ("second", 2, None, 0.3, 0.1),
            ("third", 3, None, 0.2, 0.05)]
    summary = summarise(grid_errors(rows[::-1]))
    assert summary["vehicle"].tolist() == ["lead", "second", "third"]
    assert summary["index"].tolist() == [1, 2, 3]
    assert "platoon" not in summary


@pytest.mark.parametrize("empty", [np.array([]), np.array([np.nan, np.nan])])
def test_grid_sampler_whose_first_pieces_hold_no_sample(empty):
    """A vehicle whose first pieces of log are empty or NaN: they reach no grid point, and
    the pieces after them are interpolated as if they came first (grid points before the
    first sample are NaN)."""
    grid = np.arange(0.0, 10.0 + 1e-9, 1.0)
    sampler = GridSampler(grid, names=("e_lat",))
    for _ in range(2):
        nothing = sampler.feed(empty, {"e_lat": np.zeros(len(empty))})
        assert len(nothing["l"]) == 0 and len(nothing["e_lat"]) == 0
    got = sampler.feed(np.array([1.5, 4.5, 7.0]), {"e_lat": np.array([15.0, 45.0, 70.0])})
    np.testing.assert_array_equal(got["l"], grid[:8])
    assert np.isnan(got["e_lat"][:2]).all()
    np.testing.assert_allclose(got["e_lat"][2:], [20.0, 30.0, 40.0, 50.0, 60.0, 70.0])
    rest = sampler.finish()
    np.testing.assert_array_equal(rest["l"], grid[8:])
    assert np.isnan(rest["e_lat"]).all()
