"""The stall watch (pure bookkeeping) and its config keys."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.config.run_config import SimulationConfig
from latcosim.cosim.stall import StallWatch


def test_frontmost_member_standing_long_enough_is_reported_once():
    watch = StallWatch(report_after=20.0, limit=60.0, standing_speed=0.1)
    ids = ["v1", "v2", "v3"]
    assert watch.update(0.0, ids, np.array([5.0, 0.0, 0.0])) == (None, 0.0)
    # v2 and v3 stand from t = 0; v1 drives on: v2 is the frontmost standing member.
    vid, duration = watch.update(20.0, ids, np.array([5.0, 0.05, 0.0]))
    assert (vid, duration) == ("v2", 20.0)
    assert watch.new("v2") and not watch.new("v2")
    assert not watch.over_limit(duration)
    assert watch.update(59.9, ids, np.array([5.0, 0.0, 0.0]))[1] == pytest.approx(59.9)
    assert watch.over_limit(watch.update(60.0, ids, np.array([5.0, 0.0, 0.0]))[1])


def test_moving_on_resets_the_spell():
    watch = StallWatch(report_after=20.0, limit=0.0, standing_speed=0.1)
    ids = ["v1"]
    watch.update(0.0, ids, np.array([0.0]))
    assert watch.update(25.0, ids, np.array([0.0]))[0] == "v1"
    assert watch.new("v1")
    assert watch.update(26.0, ids, np.array([3.0])) == (None, 0.0)
    watch.update(30.0, ids, np.array([0.0]))
    assert watch.update(45.0, ids, np.array([0.0])) == (None, 0.0)   # 15 s: not yet
    assert watch.update(50.0, ids, np.array([0.0]))[0] == "v1"
    assert watch.new("v1")                                             # a new spell
    assert not watch.over_limit(1e9)                                   # limit 0: never


@pytest.mark.parametrize("values", [{"traffic_lights": "blinking"}, {"stall_time": 0.0},
                                    {"stall_time": float("inf")},
                                    {"stall_limit": 10.0, "stall_time": 20.0},
                                    {"stall_limit": -1.0}])
def test_bad_stall_and_light_settings_are_rejected(values):
    with pytest.raises(ValueError, match="simulation"):
        SimulationConfig(**values)
