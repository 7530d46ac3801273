"""SUMO's longitudinal motion stays SUMO's under co-simulation, and SUMO sees latcosim's pose."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.config import run_config as configuration
from latcosim.cosim import loop as cosim
from latcosim.cosim.formation import insert_platoon
from latcosim.cosim.platoon import plan
from latcosim.cosim.sumo import Simulation
from tests.integration.conftest import assert_roster, ids


def _setup(net, simulation=None, **road):
    data = {"road": {"net": str(net), "route": ["a", "b", "c"], **road},
            "platoon": {"vehicles": 3, "speed": 10.0, "spacing": 20.0, "start": 0.0},
            "controller": {"strategy": "lfp"}, "simulation": simulation or {}}
    config = configuration.load(data, net.parent)
    path = cosim.build_path(config)
    return config, path, plan(path, config.platoon, config.vehicle.length)


def _start(config):
    s = config.simulation
    return Simulation(config.road.net, s.step, s.seed, s.lateral_resolution,
                      extra=list(s.sumo_options))


@pytest.mark.parametrize("rates", [
    {}, {"step": 0.1, "control_step": 0.01},
    {"step": 0.1, "control_step": 0.01, "sumo_options": ["--step-method.ballistic", "true"]},
    {"sumo_options": ["--step-method.ballistic", "true"]}],
    ids=["single_rate", "sumo_0.1_control_0.01", "ballistic_sumo_0.1_control_0.01",
         "ballistic_single_rate"])
def test_speed_and_odometer_match_an_unperturbed_run(straight_net, rates):
    """SUMO's speeds and distances under co-simulation are those of plain SUMO at the same
    SUMO step: at single rate, and with ten control steps per 0.1 s SUMO step (whose
    speeds, recorded per control step, average to SUMO's speed of their SUMO step: the
    distance SUMO's Euler update moves), also under SUMO's ballistic update (they average
    to the mean of SUMO's speeds before and after the step)."""
    config, path, plan_ = _setup(straight_net, rates)
    n = config.simulation.substeps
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
    x = recorder.column("x")
    ballistic = "--step-method.ballistic" in config.simulation.sumo_options
    if n > 1:
        # One row per SUMO step: the mean speed of its control steps, where its last began.
        rows = speed.shape[0] // n
        speed = speed[:rows * n].reshape(rows, n, -1).mean(axis=1)
        x = x[n - 1::n]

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
    if ballistic:
        # The distance of a ballistic step: the mean of the speeds before and after it.
        before = np.vstack([np.full((1, plain.shape[1]), config.platoon.speed), plain[:-1]])
        plain = 0.5 * (plain + before)

    # The road's 6 m/s section makes SUMO brake and accelerate the platoon: a real test.
    assert speed.min() < 6.5 and speed.max() > 9.5
    # Identical to rounding at nearly every step; where a leader's pose lands exactly on a
    # lane end, moveToXY places it 1 mm short (SUMO keeps a POSITION_EPS), which shifts its
    # follower's speed by < 1e-3 m/s for a few steps.
    exact = np.all(np.abs(speed - plain) < 1e-9, axis=1)
    front = x[:, 0] + config.vehicle.cg_to_front_bumper
    before_first_lane_end = front < 399.9
    assert before_first_lane_end.sum() > 3000 / n
    assert exact[before_first_lane_end].all()
    np.testing.assert_allclose(speed, plain, atol=1e-3)
    np.testing.assert_allclose(odometer, plain_odometer, atol=1e-2)
    # Zero lateral error on a straight: latcosim's pose is SUMO's lane centre.
    assert np.max(np.abs(recorder.column("e_lat"))) < 1e-6
    assert np.max(np.abs(lateral)) < 1e-6


@pytest.mark.parametrize("change", [{"edge": "c", "pos": 50.0, "length": 60.0, "to_lane": 1},
                                    {"at": 650.0, "length": 60.0, "to_lane": 1}])
def test_sumo_sees_the_lateral_pose(straight_net, change):
    """A desired lane change on edge c (given by edge and position, or by the distance along
    the route: a (400 m) + b (200 m) + 50 m): SUMO puts the vehicles on lane 1 because
    latcosim's pose is there (SUMO's own lane changing is off)."""
    config, path, plan_ = _setup(straight_net, lane_changes=[change])
    # The desired path moves one lane (3.2 m) to the left around l = 650..710 m, not before.
    at = path.at(np.array([0.0, 600.0, 760.0, 900.0]))
    np.testing.assert_allclose(np.diff(at.y), [0.0, 3.2, 0.0], atol=0.05)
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


@pytest.mark.parametrize("model", ["IDM", "ACC", "CACC"])
def test_car_following_models_reach_sumo(straight_net, model):
    """platoon.car_following sets SUMO's model of the platoon's vehicle type: through the
    6 m/s section the speeds differ from Krauss's (the option is not ignored), the roster is
    whole and every vehicle stays on its lane centre."""
    def run(name):
        data = {"road": {"net": str(straight_net), "route": ["a", "b", "c"]},
                "platoon": {"vehicles": 3, "speed": 10.0, "spacing": 30.0, "start": 0.0,
                            "car_following": name, "time_gap": 1.2},
                "controller": {"strategy": "lfp"}, "output": {"figures": False}}
        return cosim.run(configuration.load(data, straight_net.parent), progress=False)

    krauss, other = run("Krauss"), run(model)
    for result in (krauss, other):
        assert_roster(result, ids(3))
    assert other.meta["config"]["platoon"]["car_following"] == model
    assert other.trajectory["speed"].min() < 6.5  # SUMO's speed limit holds for every model
    difference = 0.0
    for vehicle in ids(3):
        a, b = (r.trajectory[r.trajectory["vehicle"] == vehicle]["speed"].to_numpy()
                for r in (krauss, other))
        n = min(len(a), len(b))
        difference = max(difference, float(np.max(np.abs(a[:n] - b[:n]))))
    assert difference > 0.1
    assert other.summary["max_abs_e_lat"].max() < 1e-6
