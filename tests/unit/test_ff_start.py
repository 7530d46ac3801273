"""FF: the recorded path a follower starts on (the straight behind its predecessor, or the
curve between the two poses), seen through the follower's first reference errors.

References: plane geometry of the poses placed by hand (a follower ``gap`` behind its
predecessor and ``side`` to its left on the predecessor's heading line has ``e_lat = side``
and ``e_heading = its yaw - the predecessor's`` on the straight), and poses on a circle,
where a follower started on the arc it stands on has errors near zero.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.controllers.base import Observation
from latcosim.controllers.feedback_feedforward import STRAIGHT_SIDE, FeedbackFeedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()


def first_reference(x, y, psi):
    """The followers' reference errors (e_lat, e_heading, curvature) at the first step of an
    FF platoon standing at the poses ``x, y, psi`` (leader first), ideal sensing."""
    n = len(x)
    zeros = np.zeros(n)
    obs = Observation(t=0.0, x=np.asarray(x, float), y=np.asarray(y, float),
                      psi=np.asarray(psi, float), vx=np.full(n, 10.0), vy=zeros, r=zeros,
                      l=zeros, e_lat=zeros, e_heading=zeros, e_lat_rate=zeros,
                      e_heading_rate=zeros, l_rate=np.full(n, 10.0), curvature=zeros)
    controller = FeedbackFeedforward(ControllerGains(strategy="ff"), P, n, 20.0)
    columns = controller.steer(obs).columns
    return (columns["e_lat_ref"][1:], columns["e_heading_ref"][1:],
            columns["curvature_ref"][1:])


def behind(x, y, psi, gap, side, turn):
    """The pose ``gap`` behind ``(x, y, psi)`` and ``side`` to the left of its heading line,
    turned by ``turn`` from it."""
    return (x - gap * np.cos(psi) - side * np.sin(psi),
            y - gap * np.sin(psi) + side * np.cos(psi), psi + turn)


@pytest.mark.parametrize("psi", [0.7, -2.5])
def test_a_platoon_standing_on_a_straight_starts_on_the_straight_behind_each_predecessor(psi):
    """Leader at (100, 50) heading ``psi``; follower 1 20 m behind it, 0.3 m to the left,
    turned by 0.07 rad; follower 2 18 m behind follower 1 (on follower 1's heading line),
    0.2 m to the right, turned by -0.05 rad: each starts with its offset and turn from the
    straight behind its predecessor (every offset and turn within the straight-start
    limits, 1 m and 0.1 rad)."""
    leader = (100.0, 50.0, psi)
    one = behind(*leader, 20.0, 0.3, 0.07)
    two = behind(*one, 18.0, -0.2, -0.05)
    x, y, yaw = zip(leader, one, two)
    e_lat, e_heading, curvature = first_reference(x, y, yaw)
    np.testing.assert_allclose(e_lat, [0.3, -0.2], atol=1e-9)
    np.testing.assert_allclose(e_heading, [0.07, -0.05], atol=1e-12)
    np.testing.assert_allclose(curvature, 0.0, atol=1e-12)


def circle(radius, a):
    """Pose at angle ``a`` [rad] on a left-turning circle of ``radius`` [m] centred at
    (50, 80 + radius), started at (50, 80) heading +X."""
    return 50.0 + radius * np.sin(a), 80.0 + radius - radius * np.cos(a), a


@pytest.mark.parametrize("radius", [100.0, -100.0])
def test_a_platoon_standing_on_a_curve_starts_on_the_arc_it_stands_on(radius):
    """Vehicles 20 m apart on a circle of R 100 m (left or right turn): 2 m off the straight
    behind the predecessor and turned by 0.2 rad, beyond the straight-start limits, so each
    follower starts on the arc: reference errors near zero instead of the 2 m and 0.2 rad
    the straight would give."""
    a = np.array([40.0, 20.0, 0.0]) / radius
    x, y, psi = circle(radius, a)
    side = abs(radius) * (1.0 - np.cos(20.0 / radius))
    assert side > STRAIGHT_SIDE  # 1.99 m
    e_lat, e_heading, curvature = first_reference(x, y, psi)
    np.testing.assert_allclose(e_lat, 0.0, atol=0.02)
    np.testing.assert_allclose(e_heading, 0.0, atol=5e-3)
    # The path turns the circle's way (the straight seed would have none); the follower
    # stands where the arc begins, the straight behind it, so it is not yet 1 / R.
    assert np.all(np.sign(curvature) == np.sign(radius))
    assert np.all(np.abs(curvature) <= 1.0 / abs(radius) * (1 + 1e-3))


def test_a_follower_right_behind_but_turned_away_starts_on_the_curve_between_the_poses():
    """Follower 20 m straight behind its predecessor (0.2 m to the left) but turned by
    0.3 rad (beyond the 0.1 rad limit, however small the offset): it starts on the curve from
    its own pose to its predecessor's, so with its own heading (the straight would give an
    error of 0.3 rad)."""
    leader = (10.0, -30.0, 0.4)
    x, y, psi = zip(leader, behind(*leader, 20.0, 0.2, 0.3))
    e_lat, e_heading, _ = first_reference(x, y, psi)
    np.testing.assert_allclose(e_lat, 0.0, atol=0.02)
    np.testing.assert_allclose(e_heading, 0.0, atol=5e-3)
