"""latcosim.controllers.base.Observation and its packed rows (the kernels' layout, rows
``latcosim.kernels.OBS_*``), both ways.

Reference: the layout written out as a table of field name -> row number (the order of
``track``'s output documented in latcosim.kernels), filled with values that tell every row
and vehicle apart.
"""

from __future__ import annotations

import numpy as np

from latcosim.controllers.base import Observation

ROW_OF = {"x": 0, "y": 1, "psi": 2, "vx": 3, "vy": 4, "r": 5, "l": 6, "e_lat": 7,
          "e_heading": 8, "e_lat_rate": 9, "e_heading_rate": 10, "l_rate": 11,
          "curvature": 12}
ROWS = 14  # the 13 fields and the path heading (row 13), which no field holds


def distinct_rows(n: int) -> np.ndarray:
    """Row r, vehicle j holds 100 r + j + 0.5."""
    return 100.0 * np.arange(ROWS)[:, None] + np.arange(n)[None, :] + 0.5


def test_an_observation_of_rows_reads_each_field_from_its_row_and_keeps_rows_and_visible():
    rows = distinct_rows(3)
    visible = np.array([True, False, True])
    obs = Observation.of_rows(rows, 2.5, visible)
    assert obs.t == 2.5
    for name, row in ROW_OF.items():
        np.testing.assert_array_equal(getattr(obs, name), 100.0 * row + np.arange(3) + 0.5)
    assert obs.visible is visible
    assert obs.packed() is rows  # the kernels read the very rows, no copy a step
    assert Observation.of_rows(rows, 0.0).visible is None


def test_an_observation_of_fields_packs_each_field_into_its_row():
    rows = distinct_rows(4)
    obs = Observation(t=0.0, **{name: rows[row].copy() for name, row in ROW_OF.items()})
    packed = obs.packed()
    assert packed.shape == (ROWS, 4)
    for row in ROW_OF.values():
        np.testing.assert_array_equal(packed[row], rows[row])
    np.testing.assert_array_equal(packed[13], 0.0)
