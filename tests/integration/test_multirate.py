"""Multi-rate co-simulation (SUMO at 0.1 s, control at 0.01 s) against single rate.

The paper's 6-vehicle runs on the test track, with the curvature speed cap on so that SUMO
brakes and accelerates the platoon (at the paper's constant speed the lateral loop sees
the same speeds at both rates and the two runs agree to rounding): the L2 norms and their
ratios within 1 % of the single-rate run's, the same verdicts. The 12-vehicle comparison
is ``experiments/multirate/compare.py``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim.cosim import loop as cosim
from tests.integration.conftest import assert_roster, ids, paper_config

MULTI_RATE = ("simulation.step=0.1", "simulation.control_step=0.01")
VARYING_SPEED = ("platoon.max_lateral_acceleration=2.5", "output.figures=false")


def _norms(result) -> pd.DataFrame:
    return result.summary.sort_values("index").set_index("vehicle")[
        ["l2_e_lat", "l2_e", "ratio_e_lat", "ratio_e"]]


@pytest.mark.parametrize("name", ["paper_lfp", "paper_ff"])
def test_multi_rate_norms_within_one_percent_and_same_verdicts(name):
    single = cosim.run(paper_config(name, *VARYING_SPEED), progress=False)
    multi = cosim.run(paper_config(name, *VARYING_SPEED, *MULTI_RATE), progress=False)
    for result in (single, multi):
        assert_roster(result, ids(6))
    assert multi.meta["config"]["simulation"]["control_step"] == 0.01
    # Recorded every control step.
    t = multi.trajectory[multi.trajectory["vehicle"] == "v1"]["t"].to_numpy()
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)
    # SUMO braked and accelerated the platoon (the cap through the hairpin).
    assert multi.trajectory["speed"].min() < 8.0
    a, b = _norms(single), _norms(multi)
    assert list(a.index) == list(b.index)
    relative = ((b - a).abs() / a.abs()).to_numpy()
    assert np.nanmax(relative) < 0.01, (a, b)
    assert multi.meta["string_stable"] == single.meta["string_stable"]
    assert multi.meta["off_road"] == single.meta["off_road"]


def test_control_step_equal_to_the_step_is_the_single_rate_run():
    """``simulation.control_step = simulation.step`` is today's single-rate loop, to the bit
    (FF with the onboard sensor's occlusion check and the speed cap: every SUMO read of
    the lateral step is exercised)."""
    short = ("platoon.vehicles=3", "simulation.max_time=12", *VARYING_SPEED)
    default = cosim.run(paper_config("paper_ff", *short), progress=False)
    same = cosim.run(paper_config("paper_ff", *short, "simulation.control_step=0.01"),
                     progress=False)
    pd.testing.assert_frame_equal(default.trajectory, same.trajectory, check_exact=True)
    assert default.meta["steps"] == same.meta["steps"]
