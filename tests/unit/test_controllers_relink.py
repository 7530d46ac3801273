"""Members leaving pure pursuit, Stanley and look-ahead platoons, and what these laws log.

References: plane geometry on the straight path y = 0 heading east. Pure pursuit's goal point
lies on the path, so its lateral offset from the rear axle's frame is ``-y`` for a vehicle
heading east; Stanley's front-axle error is ``y + a sin psi``; the look-ahead offset of the
point ``d`` ahead of ``(x, y)`` along ``psi`` from the line through ``(xp, yp)`` along
``psip`` is ``-(x + d cos psi - xp) sin psip + (y + d sin psi - yp) cos psip``.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.controllers.base import Observation
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.look_ahead import LookAheadFollower
from latcosim.controllers.pure_pursuit import PurePursuit
from latcosim.controllers.stanley import Stanley
from latcosim.information.channel import Information, SensingConfig
from latcosim.road.path import DesiredPath
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()
PATH = DesiredPath.from_polyline(np.linspace(0.0, 400.0, 801), np.zeros(801), closed=False)


def observation(x, y, psi, visible=None, vx=10.0):
    """Vehicles near the straight path y = 0 (desired-path errors exact for it)."""
    x, y, psi = (np.asarray(a, float) for a in (x, y, psi))
    n = len(x)
    zeros = np.zeros(n)
    return Observation(t=0.0, x=x, y=y, psi=psi, vx=np.full(n, vx), vy=zeros, r=zeros, l=x,
                       e_lat=y, e_heading=psi, e_lat_rate=vx * np.sin(psi),
                       e_heading_rate=zeros, l_rate=np.full(n, vx), curvature=zeros,
                       visible=None if visible is None else np.asarray(visible, bool))


def offset(x, y, psi, xp, yp, psip, d):
    return -(x + d * np.cos(psi) - xp) * np.sin(psip) + (y + d * np.sin(psi) - yp) * np.cos(psip)


@pytest.mark.parametrize("law", [PurePursuit, Stanley])
def test_path_trackers_drop_a_leaving_member_and_log_their_errors(law):
    gains = ControllerGains(strategy="pure_pursuit" if law is PurePursuit else "stanley")
    controller = law(gains, P, 3, 20.0, Information(path=PATH))
    x, y, psi = np.array([100.0, 80.0, 60.0]), np.array([0.3, -0.2, 0.1]), np.array([0.0, 0.05, -0.02])
    before = controller.steer(observation(x, y, psi))
    controller.relink(1)
    np.testing.assert_array_equal(controller.chain.leaders, [True, False])
    after = controller.steer(observation(x[[0, 2]], y[[0, 2]], psi[[0, 2]]))
    np.testing.assert_allclose(after.steer, before.steer[[0, 2]], rtol=1e-12, atol=1e-15)
    if law is PurePursuit:
        # Rear axle at (x - b cos psi, y - b sin psi); goal on y = 0 ahead: rho_y in the
        # vehicle's frame is -(y_rear) cos psi + (goal_x - x_rear) (-sin psi).
        ld = gains.look_ahead + gains.look_ahead_time * 10.0
        xr, yr = x - P.cg_to_rear_axle * np.cos(psi), y - P.cg_to_rear_axle * np.sin(psi)
        goal_x = x + ld  # the C.G.'s closest point is l = x on this path
        rho_y = -np.sin(psi) * (goal_x - xr) + np.cos(psi) * (0.0 - yr)
        np.testing.assert_allclose(before.columns["goal_offset"], rho_y, atol=1e-9)
    else:
        np.testing.assert_allclose(before.columns["e_lat_front"],
                                   y + P.cg_to_front_axle * np.sin(psi), atol=1e-9)


@pytest.mark.parametrize(("law", "name"), [(PurePursuit, "pure pursuit"),
                                           (Stanley, "Stanley")])
def test_path_trackers_without_the_desired_path_say_so(law, name):
    with pytest.raises(ValueError) as raised:
        law(ControllerGains(), P, 2, 20.0, Information())
    assert str(raised.value) == f"the {name} law needs the desired path (Information.path)"


def test_look_ahead_follower_inherits_what_the_leaving_member_sensed():
    """Five vehicles; vehicle 1 leaves. Vehicle 2 now follows vehicle 0 and, while it cannot
    see it, steers on the pose of vehicle 0 that vehicle 1 last sensed; the others steer on
    their predecessors' current poses."""
    gains = ControllerGains(strategy="look_ahead", follower_gains=(0.1, 0.5))
    controller = LookAheadFollower(gains, P, 5, 20.0, Information(path=PATH))
    d = gains.follower_look_ahead
    x = np.array([100.0, 80.0, 60.0, 40.0, 20.0])
    y = np.array([0.3, 0.0, 0.1, -0.1, 0.0])
    psi = np.array([0.02, 0.0, -0.01, 0.01, 0.0])
    controller.steer(observation(x, y, psi))  # everyone sees its predecessor
    controller.relink(1)
    assert controller.sensor.rows == controller.chain.rows == 3
    keep = [0, 2, 3, 4]
    xs, ys, psis = x[keep] + 1.0, y[keep] + np.array([0.2, 0.0, 0.05, 0.0]), psi[keep]
    command = controller.steer(observation(xs, ys, psis, visible=[True, False, True, True]))
    # Vehicle 2 (now 1) on vehicle 0's old pose; 3 and 4 (now 2, 3) on their predecessors.
    predecessor = [(x[0], y[0], psi[0]), (xs[1], ys[1], psis[1]), (xs[2], ys[2], psis[2])]
    for j, (xp, yp, psip) in enumerate(predecessor, start=1):
        o = offset(xs[j], ys[j], psis[j], xp, yp, psip, d)
        assert command.columns["e_look_ahead"][j] == pytest.approx(o, abs=1e-12)
        assert command.steer[j] == pytest.approx(-0.1 * o + 0.5 * (psip - psis[j]), abs=1e-12)
    np.testing.assert_array_equal(command.columns["sensing_valid"], [True, False, True, True])


def test_look_ahead_follower_with_a_noisy_sensor_after_a_member_left():
    """With sensor noise the remaining followers each get their own noise (one draw per
    follower row) after a member left."""
    information = Information(path=PATH, sensing=SensingConfig(position_noise=0.5))
    controller = LookAheadFollower(ControllerGains(strategy="look_ahead"), P, 5, 20.0,
                                   information)
    x = np.array([100.0, 80.0, 60.0, 40.0, 20.0])
    controller.steer(observation(x, np.zeros(5), np.zeros(5)))
    controller.relink(2)
    assert controller.sensor.rows == 3
    offsets = np.array([controller.steer(observation(x[[0, 1, 3, 4]], np.zeros(4),
                                                     np.zeros(4))).columns["e_look_ahead"][1:]
                        for _ in range(200)])
    # Position noise 0.5 m on the predecessor's y: the offsets' spread is 0.5 m per follower,
    # independent between followers.
    np.testing.assert_allclose(offsets.std(axis=0), 0.5, rtol=0.2)
    corr = np.corrcoef(offsets.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.3)
