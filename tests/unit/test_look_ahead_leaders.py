"""The leaders of look-ahead platoons under pure pursuit or Stanley, and a follower hidden
from its first step.

References (straight path y = 0 heading east, plane geometry): pure pursuit (Coulter's arc
through the goal point ``L_d`` ahead of the C.G.'s closest point, from the rear axle):
``atan(L 2 rho_y / (rho_x^2 + rho_y^2))``; Stanley: ``-psi - atan(k e_f / (k_soft + vx)) -
k_yaw r`` with ``e_f = y + a sin psi``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.look_ahead import LookAheadFollower
from latcosim.information.channel import Information
from tests.unit.test_controllers_relink import PATH, P, observation, offset


@pytest.mark.parametrize(("y", "psi"), [(0.4, 0.0), (-0.3, 0.05)])
def test_look_ahead_platoon_led_by_pure_pursuit(y, psi):
    gains = ControllerGains(strategy="look_ahead", leader="pure_pursuit")
    controller = LookAheadFollower(gains, P, 2, 20.0, Information(path=PATH))
    command = controller.steer(observation([100.0, 80.0], [y, 0.0], [psi, 0.0]))
    ld = gains.look_ahead + gains.look_ahead_time * 10.0
    xr, yr = 100.0 - P.cg_to_rear_axle * np.cos(psi), y - P.cg_to_rear_axle * np.sin(psi)
    dx, dy = 100.0 + ld - xr, -yr
    rho_x, rho_y = np.cos(psi) * dx + np.sin(psi) * dy, -np.sin(psi) * dx + np.cos(psi) * dy
    expected = np.arctan(P.wheelbase * 2.0 * rho_y / (rho_x**2 + rho_y**2))
    assert command.steer[0] == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize(("y", "psi"), [(0.4, 0.0), (-0.3, 0.05)])
def test_look_ahead_platoon_led_by_stanley(y, psi):
    gains = ControllerGains(strategy="look_ahead", leader="stanley")
    controller = LookAheadFollower(gains, P, 2, 20.0, Information(path=PATH))
    command = controller.steer(observation([100.0, 80.0], [y, 0.0], [psi, 0.0]))
    e_front = y + P.cg_to_front_axle * np.sin(psi)
    expected = -psi - np.arctan(gains.stanley_gain * e_front / (gains.stanley_softening + 10.0))
    assert command.steer[0] == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("leader", ["pure_pursuit", "stanley"])
def test_look_ahead_leader_law_needs_the_desired_path(leader):
    with pytest.raises(ValueError) as raised:
        LookAheadFollower(ControllerGains(strategy="look_ahead", leader=leader), P, 2, 20.0,
                          Information())
    assert str(raised.value) == (f"the {leader} leader law needs the desired path "
                                 "(Information.path)")


def test_a_follower_hidden_from_its_first_step_steers_on_the_pose_sensed_then():
    gains = ControllerGains(strategy="look_ahead")
    controller = LookAheadFollower(gains, P, 3, 20.0, Information(path=PATH))
    x, y, psi = [100.0, 80.0, 60.0], [0.3, 0.1, 0.0], [0.02, 0.0, 0.0]
    command = controller.steer(observation(x, y, psi, visible=[True, True, False]))
    for j in (1, 2):
        o = offset(x[j], y[j], psi[j], x[j - 1], y[j - 1], psi[j - 1],
                   gains.follower_look_ahead)
        assert command.columns["e_look_ahead"][j] == pytest.approx(o, abs=1e-12)
    np.testing.assert_array_equal(command.columns["sensing_valid"], [True, True, False])
    assert command.columns["sensing_valid"].dtype == bool  # written as true/false


@pytest.mark.parametrize("leaders", [[True, False, False], [True, False, True, False]])
def test_look_ahead_leaders_steer_by_the_papers_law(leaders):
    """Every platoon's leader (one platoon, or two) steers ``-K_P e - K_D e_dot + k_ff kappa``
    (e_lat = y, e_heading = psi, e_lat_dot = vx sin psi; on curvature kappa = 0.01 1/m, with
    k_ff = L + K_us vx^2 - k_theta (b - m a vx^2 / (Cr L)), the steady-cornering closed form)."""
    gains = ControllerGains(strategy="look_ahead", k_d=(0.2, 0.08))
    n = len(leaders)
    controller = LookAheadFollower(gains, P, np.array(leaders), 20.0, Information(path=PATH))
    x = 100.0 - 20.0 * np.arange(n)
    y = np.array([0.3, 0.0, -0.2, 0.1][:n])
    psi = np.array([0.02, 0.0, -0.03, 0.0][:n])
    kappa = 0.01
    obs = dataclasses.replace(observation(x, y, psi), curvature=np.full(n, kappa))
    command = controller.steer(obs)
    vx, a, b = 10.0, P.cg_to_front_axle, P.cg_to_rear_axle
    k_ff = P.wheelbase + P.understeer_gradient * vx**2 - gains.k_p[1] * (
        b - P.mass * a * vx**2 / (P.cornering_rear * P.wheelbase))
    for j in np.flatnonzero(leaders):
        expected = -(gains.k_p[0] * y[j] + gains.k_p[1] * psi[j]
                     + gains.k_d[0] * vx * np.sin(psi[j])) + k_ff * kappa
        assert command.steer[j] == pytest.approx(expected, abs=1e-12)
