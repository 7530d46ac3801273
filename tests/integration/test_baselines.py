"""The baseline laws and the Fiala tyres in real SUMO runs on the test track (3 vehicles,
one lap each)."""

from __future__ import annotations

import numpy as np

from latcosim.cosim import loop as cosim
from tests.integration.conftest import assert_roster, ids, paper_config


def test_pure_pursuit_vehicles_track_the_path_independently(tmp_path):
    """No vehicle reads another: identical vehicles on the same path have the same errors
    along it (ratio 1, the theory's 'no predecessor map'), and pure pursuit cuts the
    hairpin (no feedforward, a 10 m look-ahead)."""
    result = cosim.run(paper_config("paper_lfp", "controller.strategy='pure_pursuit'",
                                    "platoon.vehicles=3", "output.figures=false",
                                    f"output.directory='{tmp_path}'"), progress=False)
    assert_roster(result, ids(3))
    summary = result.summary.sort_values("index")
    np.testing.assert_allclose(summary["ratio_e_lat"].iloc[1:], 1.0, atol=2e-3)
    assert summary["max_abs_e_lat"].iloc[0] > 1.0  # the hairpin, R 7.4 m
    # The measured verdict of ratios 1 +- 2e-3 is a coin toss of the numerics (the lap's
    # ends differ by a step per vehicle); the theory says "no map" (see analyze).


def test_fiala_tyres_saturate_at_the_hairpin_and_say_so(tmp_path):
    """Stanley with Fiala tyres at mu 0.5: the hairpin (13.5 m/s^2 asked, 4.9 available)
    saturates every vehicle's tyres there; the log, the events and meta.json say so."""
    result = cosim.run(paper_config("paper_lfp", "controller.strategy='stanley'",
                                    "vehicle.tyres='fiala'", "vehicle.friction=0.5",
                                    "platoon.vehicles=3", "output.figures=false",
                                    f"output.directory='{tmp_path}'"), progress=False)
    assert_roster(result, ids(3))
    events = result.events
    saturation = events[events["kind"] == "tyre_saturation"]
    assert set(saturation["vehicle"]) == set(result.summary["vehicle"])
    hairpin = saturation[(saturation["l"] > 850.0) & (saturation["l"] < 1000.0)]
    assert len(hairpin) >= 3, saturation
    assert all(s > 0.5 for s in result.meta["tyre_saturation_s"].values())
    trajectory = result.trajectory
    trajectory = trajectory if hasattr(trajectory, "columns") else trajectory.frame()
    assert trajectory["tyre_usage"].max() >= 1.0
    # Before the hairpin (gentle curves at 10 m/s) the tyres stay below the limit.
    early = trajectory[(trajectory["l"] > 50.0) & (trajectory["l"] < 300.0)]
    assert early["tyre_usage"].max() < 1.0
