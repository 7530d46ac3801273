"""The bicycle step of the models beyond the paper's (``general_step``: the kinematic model,
Fiala tyres) and the kernels' parameter row, against references written out here:

- the kinematic model with a ramping steering against a DOP853 solution (rtol 1e-12) of
  rolling without slip, ``psi' = vx tan(delta(t)) / L``, ``vy = b psi'``, ending at the
  kinematic ``vy, r`` of the end angle;
- (Fiala tyres below 1 m/s rolling on the exact circle: with the linear tyres, in
  ``test_vehicle.py::test_kinematic_step_below_the_dynamic_speed_rolls_on_the_exact_circle``);
- without a steering rate the steering is constant; no vehicles is an empty step;
- two vehicles with different parameters stepped alternately each keep their own steady
  cornering (the exact closed form of the linear model with the front force
  ``Cf cos(delta) alpha_f``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import BicycleParameters

PAPER = BicycleParameters()
KINEMATIC = dataclasses.replace(PAPER, model="kinematic")
FIALA = dataclasses.replace(PAPER, tyres="fiala", friction=0.9)
A, B = PAPER.cg_to_front_axle, PAPER.cg_to_rear_axle
L = A + B


def rolling(t, y, delta0, rate, vx):
    """Rolling without slip, steering ``delta0 + rate t``: (X, Y, psi)'."""
    _, _, psi = y
    r = vx * np.tan(delta0 + rate * t) / L
    vy = B * r
    return [vx * np.cos(psi) - vy * np.sin(psi), vx * np.sin(psi) + vy * np.cos(psi), r]


@pytest.mark.parametrize(("vx", "delta0", "rate"), [(5.0, 0.05, 0.5), (12.0, 0.2, -0.6)])
def test_kinematic_model_follows_a_steering_ramp(vx, delta0, rate):
    """Five steps of 0.1 s (each sub-stepped: h = 0.1 / 9 at 5 m/s, 0.1 / 4 at 12 m/s),
    the steering ramping by 0.05-0.06 rad per step. The midpoint rule's error is O(h^2):
    up to 2e-4 m in position, 1e-6 rad in heading here; a step that held its start angle
    would be off by 0.015 rad of heading after 0.5 s (0.05 m in position)."""
    dt, steps = 0.1, 5
    start = np.array([1.0, -2.0, 0.4, 0.0, 0.0])
    state = start[None, :].copy()
    for j in range(steps):
        state = vehicle.step(state, np.array([delta0 + rate * j * dt]), np.array([vx]), dt,
                             KINEMATIC, np.array([rate]))
    t = steps * dt
    reference = solve_ivp(rolling, (0.0, t), start[:3], method="DOP853", rtol=1e-12,
                          atol=1e-12, args=(delta0, rate, vx)).y[:, -1]
    np.testing.assert_allclose(state[0, :2], reference[:2], rtol=0, atol=5e-4)
    assert state[0, 2] == pytest.approx(reference[2], abs=5e-6)
    r_end = vx * np.tan(delta0 + rate * t) / L
    assert state[0, 4] == pytest.approx(r_end, rel=1e-12)
    assert state[0, 3] == pytest.approx(B * r_end, rel=1e-12)


@pytest.mark.parametrize("p", [KINEMATIC, FIALA], ids=["kinematic", "fiala"])
def test_without_a_steering_rate_the_steering_is_constant(p):
    """``general_step``'s default steering rate is 0: one step of 0.05 s from a state off
    the kinematic circle gives the kinematic yaw rate of delta (kinematic model) or the
    same state as an explicit rate of 0, and a rate of 1 rad/s changes it."""
    state = np.array([[0.0, 0.0, 0.1, 0.2, 0.05], [3.0, 1.0, -0.5, -0.1, 0.0]])
    delta, vx = np.array([0.1, -0.2]), np.array([8.0, 0.5])
    default = vehicle.general_step(state, delta, vx, 0.05, p)
    np.testing.assert_array_equal(default, vehicle.general_step(state, delta, vx, 0.05, p, 0.0))
    assert not np.allclose(default, vehicle.general_step(state, delta, vx, 0.05, p, 1.0))
    # Both models end at rolling without slip below 1 m/s; the kinematic model always.
    rows = [0, 1] if p.model == "kinematic" else [1]
    np.testing.assert_allclose(default[rows, 4], vx[rows] * np.tan(delta[rows]) / L, rtol=1e-12)
    np.testing.assert_allclose(default[rows, 3], B * default[rows, 4], rtol=1e-12)


@pytest.mark.parametrize("p", [KINEMATIC, FIALA], ids=["kinematic", "fiala"])
def test_no_vehicles_is_an_empty_step_for_every_model(p):
    empty = np.zeros((0, 5))
    assert vehicle.step(empty, np.zeros(0), np.zeros(0), 0.01, p).shape == (0, 5)
    assert vehicle.step(empty, np.zeros(0), np.zeros(0), 0.01, p, np.zeros(0)).shape == (0, 5)


def steady_yaw_rate(p: BicycleParameters, delta: float, vx: float) -> float:
    """Exact steady yaw rate of the linear model (front force Cf cos(delta) alpha_f):
    ``vx / R`` with ``R delta = L + m vx^2 / L (b / (Cf cos delta) - a / Cr)``."""
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    wheelbase = a + b
    radius = (wheelbase + p.mass * vx**2 / wheelbase
              * (b / (p.cornering_front * np.cos(delta)) - a / p.cornering_rear)) / delta
    return vx / radius


def test_vehicles_with_different_parameters_stepped_in_turn_keep_their_own_dynamics():
    """The step hands the kernels the parameter row of the vehicle it is given (a cache of
    the last one): a heavy, soft-tyred vehicle and the paper's, stepped alternately for
    4 s at 15 m/s, each reach their own steady yaw rate (which differ by half)."""
    heavy = BicycleParameters(mass=3000.0, yaw_inertia=6000.0, cornering_front=90000.0,
                              cornering_rear=120000.0)
    rows = {id(p): [p.cg_to_front_axle, p.cg_to_rear_axle, p.cornering_front,
                    p.cornering_rear, p.mass, p.yaw_inertia] for p in (PAPER, heavy)}
    delta, vx = np.array([0.02]), np.array([15.0])
    states = {id(PAPER): np.zeros((1, 5)), id(heavy): np.zeros((1, 5))}
    for _ in range(400):
        for p in (PAPER, heavy):
            states[id(p)] = vehicle.step(states[id(p)], delta, vx, 0.01, p)
            np.testing.assert_array_equal(vehicle.vehicle_row(p), rows[id(p)])
    for p in (PAPER, heavy):
        assert states[id(p)][0, 4] == pytest.approx(steady_yaw_rate(p, 0.02, 15.0), rel=1e-6)
    assert steady_yaw_rate(PAPER, 0.02, 15.0) > 1.5 * steady_yaw_rate(heavy, 0.02, 15.0)
