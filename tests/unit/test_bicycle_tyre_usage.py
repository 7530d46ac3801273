"""``tyre_usage``, the share of the friction an axle uses, against closed forms written out
here (no latcosim helper computes an expectation):

- rolling without slip (the kinematic model, and the dynamic one below 1 m/s) needs the
  lateral force ``m vx r``, split over the axles like the static loads ``m g b / L`` (front)
  and ``m g a / L`` (rear); the front force acts in the wheel frame, so it is
  ``m vx r b / (L cos delta)``: the usage is ``vx r / (mu g cos delta)`` (front), at least
  the rear's ``vx r / (mu g)``;
- linear tyres make ``C alpha`` whatever the friction: the usage ``|C alpha| / (mu Fz)``
  exceeds 1 without a cap (the small-angle slips ``alpha_f = delta - (vy + a r) / vx``,
  ``alpha_r = (b r - vy) / vx``);
- between 1 and 3 m/s the usage blends linearly from the kinematic to the dynamic value,
  like the motion; from 3 m/s on it is the dynamic value alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import BicycleParameters

G = 9.81
MU = 0.9
PAPER = BicycleParameters(friction=MU)
# A vehicle with its C.G. close to the front axle (a < 1 m): the axle distances enter the
# force split and the loads differently, so a wrong lever shows.
FRONT_HEAVY = BicycleParameters(cg_to_front_axle=0.8, cg_to_rear_axle=2.0, friction=MU)


def kinematic_usage(vx, r, delta):
    """Closed form of rolling without slip: ``vx r / (mu g cos delta)``."""
    return np.abs(vx * r) / (MU * G * np.cos(delta))


def linear_usage(state, delta, vx, p: BicycleParameters):
    """Linear tyres: ``max(|Cf alpha_f| / (mu Fz_f), |Cr alpha_r| / (mu Fz_r))``, the slips
    at ``max(vx, 1 m/s)``, the static loads ``m g b / L`` and ``m g a / L``."""
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    vy, r = state[:, 3], state[:, 4]
    v = np.maximum(vx, 1.0)
    alpha_f = delta - (vy + a * r) / v
    alpha_r = (b * r - vy) / v
    load_f = p.mass * G * b / (a + b)
    load_r = p.mass * G * a / (a + b)
    return np.maximum(np.abs(p.cornering_front * alpha_f) / (MU * load_f),
                      np.abs(p.cornering_rear * alpha_r) / (MU * load_r))


@pytest.mark.parametrize("p", [PAPER, FRONT_HEAVY], ids=["paper", "front_heavy"])
@pytest.mark.parametrize("delta", [0.1, -0.4])
def test_rolling_without_slip_uses_the_lateral_acceleration_over_mu_g_cos_delta(p, delta):
    kin = dataclasses.replace(p, model="kinematic")
    vx = np.array([2.0, 10.0, 20.0])
    d = np.full(3, delta)
    state = np.zeros((3, 5))
    state[:, 4] = vx * np.tan(delta) / kin.wheelbase       # rolling without slip
    state[:, 3] = kin.cg_to_rear_axle * state[:, 4]
    used = vehicle.tyre_usage(state, d, vx, kin)
    np.testing.assert_allclose(used, kinematic_usage(vx, state[:, 4], d), rtol=1e-12)
    # The lateral acceleration vx^2 tan(delta) / L of the circle: at 20 m/s and 0.4 rad
    # the front axle needs several times the friction.
    np.testing.assert_allclose(used, vx**2 * np.tan(abs(delta)) / kin.wheelbase
                               / (MU * G * np.cos(delta)), rtol=1e-12)


def test_a_kinematic_vehicle_at_speed_is_not_judged_by_tyre_slips():
    """At 10 m/s a kinematic vehicle on its circle has (almost) no small-angle slip
    (``alpha_r = 0``, ``alpha_f = delta - tan(delta)``): its usage is still that of the
    force its motion needs."""
    kin = dataclasses.replace(PAPER, model="kinematic")
    delta, vx = np.array([0.2]), np.array([10.0])
    r = vx * np.tan(delta) / kin.wheelbase
    state = np.array([[0.0, 0.0, 0.0, kin.cg_to_rear_axle * r[0], r[0]]])
    used = vehicle.tyre_usage(state, delta, vx, kin)
    assert used[0] == pytest.approx(kinematic_usage(vx, r, delta)[0], rel=1e-12)
    assert used[0] > 5 * linear_usage(state, delta, vx, kin)[0]


@pytest.mark.parametrize("p", [PAPER, FRONT_HEAVY], ids=["paper", "front_heavy"])
def test_linear_tyres_use_more_than_the_friction_without_a_cap(p):
    """At 20 m/s: a front slip of 0.1 rad (rear 0) and a rear slip of 0.05 rad (front 0)
    ask the linear axle for 2-5 times mu Fz, beyond the Fiala tyre's sliding slip
    ``atan(3 mu Fz / C)``; the usage says so instead of stopping at 1."""
    vx = np.array([20.0, 20.0])
    state = np.zeros((2, 5))
    state[1, 3] = -1.0                      # vy: rear slip 1 / 20, front slip cancelled
    delta = np.array([0.1, -0.05])
    used = vehicle.tyre_usage(state, delta, vx, p)
    expected = linear_usage(state, delta, vx, p)
    np.testing.assert_allclose(used, expected, rtol=1e-12)
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    front = p.cornering_front * 0.1 / (MU * p.mass * G * b / (a + b))
    rear = p.cornering_rear * 0.05 / (MU * p.mass * G * a / (a + b))
    np.testing.assert_allclose(used, [front, rear], rtol=1e-12)
    assert np.all(used > 1.5)


@pytest.mark.parametrize("vx", [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 10.0])
def test_usage_blends_from_kinematic_to_dynamic_between_1_and_3_m_s(vx):
    """A state off the kinematic circle (side slip and a yaw rate of their own), so that
    the two usages differ: below 1 m/s the kinematic one, from 3 m/s the dynamic one,
    between them ``w dynamic + (1 - w) kinematic`` with ``w = (vx - 1) / 2``."""
    state = np.array([[0.0, 0.0, 0.3, 0.4, 0.6]])
    delta = np.array([0.25])
    speed = np.array([vx])
    kin = kinematic_usage(speed, state[:, 4], delta)
    dyn = linear_usage(state, delta, speed, PAPER)
    w = min(max((vx - 1.0) / 2.0, 0.0), 1.0)
    used = vehicle.tyre_usage(state, delta, speed, PAPER)
    assert used[0] == pytest.approx(w * dyn[0] + (1.0 - w) * kin[0], rel=1e-12, abs=1e-15)
    assert abs(dyn[0] - kin[0]) > 0.1 * max(dyn[0], kin[0], 1e-3) or vx == 0.0
