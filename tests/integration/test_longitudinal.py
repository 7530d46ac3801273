"""SUMO's longitudinal motion stays SUMO's under co-simulation, and SUMO sees latcosim's pose."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim import config as configuration
from latcosim import cosim
from latcosim.formation import insert_platoon
from latcosim.platoon import plan
from latcosim.sumo import Simulation


def _setup(net, **road):
    data = {"road": {"net": str(net), "route": ["a", "b", "c"], **road},
            "platoon": {"vehicles": 3, "speed": 10.0, "spacing": 20.0, "start": 0.0},
            "controller": {"strategy": "lfp"}}
    config = configuration.load(data, net.parent)
    path = cosim.build_path(config)
    return config, path, plan(path, config.platoon, config.vehicle.length)


def _start(config):
    s = config.simulation
    return Simulation(config.road.net, s.step, s.seed, s.lateral_resolution)


def test_speed_and_odometer_match_an_unperturbed_run(straight_net):
    config, path, plan_ = _setup(straight_net)
    sim = _start(config)
    try:
        group, = cosim.insert_groups(sim, [config], [path], [plan_])
        platoon, recorder = group.platoon, group.recorder
        steps = cosim.loop(sim, [group])
        odometer = sim.odometers(platoon.ids)
        lateral = sim.lateral_offsets(platoon.ids)
    finally:
        sim.close()
    speed = recorder.column("speed")

    sim = _start(config)
    try:
        ids = insert_platoon(sim, config, path, plan_).ids
        plain = []
        for _ in range(steps):
            sim.step()
            plain.append(sim.speeds(ids))
        plain_odometer = sim.odometers(ids)
    finally:
        sim.close()
    plain = np.array(plain)

    # The road's 6 m/s section makes SUMO brake and accelerate the platoon: a real test.
    assert speed.min() < 6.5 and speed.max() > 9.5
    # Identical to rounding at nearly every step; where a leader's pose lands exactly on a
    # lane end, moveToXY places it 1 mm short (SUMO keeps a POSITION_EPS), which shifts its
    # follower's speed by < 1e-3 m/s for a few steps.
    exact = np.all(np.abs(speed - plain) < 1e-9, axis=1)
    front = recorder.column("x")[:, 0] + config.vehicle.cg_to_front_bumper
    before_first_lane_end = front < 399.9
    assert before_first_lane_end.sum() > 3000
    assert exact[before_first_lane_end].all()
    np.testing.assert_allclose(speed, plain, atol=1e-3)
    np.testing.assert_allclose(odometer, plain_odometer, atol=1e-2)
    # Zero lateral error on a straight: latcosim's pose is SUMO's lane centre.
    assert np.max(np.abs(recorder.column("e_lat"))) < 1e-6
    assert np.max(np.abs(lateral)) < 1e-6


def test_sumo_sees_the_lateral_pose(straight_net):
    """A desired lane change on edge c: SUMO puts the vehicles on lane 1 because latcosim's
    pose is there (SUMO's own lane changing is off)."""
    config, path, plan_ = _setup(
        straight_net, lane_changes=[{"edge": "c", "pos": 50.0, "length": 60.0, "to_lane": 1}])
    sim = _start(config)
    try:
        group, = cosim.insert_groups(sim, [config], [path], [plan_])
        platoon, recorder = group.platoon, group.recorder
        cosim.loop(sim, [group])
        lanes = sim.lanes(platoon.ids)
        offsets = sim.lateral_offsets(platoon.ids)
    finally:
        sim.close()
    assert all(lane == "c_1" for lane in lanes), lanes
    # On lane 1 after the change, SUMO's lateral offset is the model's lateral error.
    e_lat = recorder.column("e_lat")[-1]
    np.testing.assert_allclose(offsets, e_lat, atol=0.01)
    assert np.max(np.abs(recorder.column("e_lat"))) == pytest.approx(0.0, abs=0.2)
