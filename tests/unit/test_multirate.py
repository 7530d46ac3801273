"""Multi-rate settings and the control-step speeds over a SUMO step (no SUMO)."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.config.run_config import SimulationConfig, load
from latcosim.cosim.loop import substep_speeds
from latcosim.cosim.sumo import steps_every
from latcosim.exceptions import ConfigError
from tests.unit.test_config import minimal


def test_control_step_defaults_to_the_step():
    s = SimulationConfig()
    assert s.control_step == 0.0 and s.control_period == s.step == 0.01 and s.substeps == 1
    s = SimulationConfig(step=0.1, control_step=0.01)
    assert s.control_period == 0.01 and s.substeps == 10
    assert SimulationConfig(step=0.05, control_step=0.05).substeps == 1


@pytest.mark.parametrize(("step", "control_step"), [(0.1, 0.03), (0.05, 0.1), (0.1, 0.015)])
def test_a_step_not_a_whole_multiple_of_the_control_step_is_refused(tmp_path, step,
                                                                    control_step):
    data = minimal(simulation={"step": step, "control_step": control_step})
    with pytest.raises(ConfigError) as raised:
        load(data, tmp_path)
    message = str(raised.value)
    assert "\n" not in message
    assert "simulation.step" in message and "simulation.control_step" in message
    assert "whole multiple" in message and "e.g." in message
    # The value it proposes is accepted.
    proposed = float(message.split("e.g. ")[1].split(" s")[0])
    load(minimal(simulation={"step": step, "control_step": proposed}), tmp_path)


@pytest.mark.parametrize("control_step", [1e-4, 0.2, -0.01])
def test_control_step_out_of_range_is_refused(tmp_path, control_step):
    with pytest.raises(ConfigError, match=r"simulation\.control_step must be in \[0.001, 0.1\]"):
        load(minimal(simulation={"step": 0.1, "control_step": control_step}), tmp_path)


@pytest.mark.parametrize(("interval", "step", "expected"),
                         [(0.1, 0.01, 10), (0.1, 0.1, 1), (0.05, 0.1, 1), (0.1, 0.005, 20),
                          (0.05, 0.01, 5), (0.1, 0.03, 3)])
def test_periodic_checks_keep_their_period_in_seconds(interval, step, expected):
    assert steps_every(interval, step) == expected


@pytest.mark.parametrize("ballistic", [False, True])
@pytest.mark.parametrize("n", [1, 2, 10])
def test_control_steps_move_the_distance_sumo_moved(ballistic, n):
    """Euler: SUMO moves the new speed times the step; ballistic: the mean of the old and
    new speeds times the step. The control steps move exactly that far, at speeds that ramp
    with SUMO's acceleration and never go backwards."""
    step = 0.1
    vx = np.array([10.0, 10.3, 9.7, 0.2, 0.0, 0.4])
    a = np.array([0.0, 3.0, -3.0, -4.0, -2.0, 4.0])   # v4 stops, v5 stands, v6 sets off
    speeds = substep_speeds(vx, a, step, n, ballistic)
    assert speeds.shape == (n, len(vx))
    old = vx - a * step
    moved = 0.5 * (np.maximum(old, 0.0) + vx) * step if ballistic else vx * step
    np.testing.assert_allclose(speeds.sum(axis=0) * step / n, moved, rtol=1e-12, atol=1e-15)
    assert speeds.min() >= 0.0
    if n > 1:
        # Where the ramp stays positive it has SUMO's slope.
        slope = np.diff(speeds, axis=0) / (step / n)
        np.testing.assert_allclose(slope[:, :3], np.broadcast_to(a[:3], slope[:, :3].shape),
                                   rtol=1e-9, atol=1e-9)


def test_one_control_step_under_euler_is_the_single_rate_speed():
    vx = np.array([10.0, 12.5, 0.0])
    speeds = substep_speeds(vx, np.array([1.0, -2.0, 0.0]), 0.01, 1)
    assert np.array_equal(speeds[0], vx)


def test_euler_ramps_join_across_steps_at_constant_acceleration():
    """Centred on SUMO's new speed, a step's ramp ends where the next step's begins."""
    step, n, a = 0.1, 10, np.array([2.0])
    first = substep_speeds(np.array([10.0]), a, step, n)
    second = substep_speeds(np.array([10.0 + 2.0 * step]), a, step, n)
    assert second[0, 0] - first[-1, 0] == pytest.approx(a[0] * step / n)
