"""Several platoons in one controller (a chain with several leaders), without SUMO.

A controller steering K platoons one after another in one set of arrays must steer every
vehicle exactly as K controllers of one platoon each would: the closed loops below run both
ways on a circle with initial lateral errors and compare the steering angles.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.controllers.base import Chain, leader_mask
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.registry import make_controller
from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import PSI, BicycleParameters, X, Y
from tests.unit.test_controllers import DT, circle, observe

P = BicycleParameters()


def test_leader_mask_of_a_size_and_of_a_mask():
    np.testing.assert_array_equal(leader_mask(3), [True, False, False])
    np.testing.assert_array_equal(leader_mask(np.array([1, 0, 1, 0], bool)),
                                  [True, False, True, False])
    with pytest.raises(ValueError, match="first vehicle"):
        leader_mask(np.array([False, True]))


def test_chain_followers_and_predecessors():
    chain = Chain(np.array([True, False, False, True, False]))
    np.testing.assert_array_equal(chain.followers, [1, 2, 4])
    np.testing.assert_array_equal(chain.predecessors, [0, 1, 3])
    assert chain.rows == 3


@pytest.mark.parametrize("leaving, remove, relocate, leaders", [
    # A middle follower: its follower inherits its row (what it knew of vehicle 0).
    (1, 1, 0, [True, False, True, False]),
    # The last of the first platoon: its own row goes.
    (2, 1, None, [True, False, True, False]),
    # The first platoon's leader: its follower leads, that follower's row goes.
    (0, 0, None, [True, False, True, False]),
    # The second platoon's leader: its follower (vehicle 4, row 2) leads.
    (3, 2, None, [True, False, False, True]),
    # The second platoon's last vehicle.
    (4, 2, None, [True, False, False, True]),
])
def test_chain_leave(leaving, remove, relocate, leaders):
    chain = Chain(np.array([True, False, False, True, False]))
    assert chain.leave(leaving) == (remove, relocate)
    np.testing.assert_array_equal(chain.leaders, leaders)


def test_a_lone_leader_leaving_drops_no_row():
    chain = Chain(np.array([True, True, False]))
    assert chain.leave(0) == (None, None)
    np.testing.assert_array_equal(chain.leaders, [True, False])


def closed_loop(strategy: str, leaders, l0, e0, steps: int = 600):
    """Vehicles on a circle of radius 60 m starting at arc lengths ``l0`` with lateral
    offsets ``e0``, one controller over all of them; returns the steering log (steps x n)."""
    path = circle(60.0)
    controller = make_controller(ControllerGains(strategy=strategy), P, leaders, 20.0)
    start = path.at(np.asarray(l0, float))
    normal = start.heading + np.pi / 2
    state = np.zeros((len(l0), 5))
    state[:, X] = start.x + np.asarray(e0) * np.cos(normal)
    state[:, Y] = start.y + np.asarray(e0) * np.sin(normal)
    state[:, PSI] = start.heading
    l, vx, t, log = np.asarray(l0, float), np.full(len(l0), 10.0), 0.0, []
    for _ in range(steps):
        obs = observe(path, state, l, vx, t)
        steer = np.clip(controller.steer(obs).steer, -P.max_steer, P.max_steer)
        log.append(steer)
        l = obs.l
        state = vehicle.step(state, steer, vx, DT, P)
        t += DT
    return np.array(log)


@pytest.mark.parametrize("strategy", ["lfp", "ff"])
def test_two_platoons_in_one_controller_steer_as_two_controllers(strategy):
    first = {"l0": [-10.0, -30.0, -50.0], "e0": [0.3, 0.0, -0.1]}
    second = {"l0": [-120.0, -140.0], "e0": [-0.2, 0.1]}
    alone = np.hstack([closed_loop(strategy, 3, **first), closed_loop(strategy, 2, **second)])
    together = closed_loop(strategy, np.array([True, False, False, True, False]),
                           l0=first["l0"] + second["l0"], e0=first["e0"] + second["e0"])
    # Equal to rounding (FF seeds every recorded path with one length, so its arc lengths
    # count from another origin).
    np.testing.assert_allclose(together, alone, rtol=1e-10, atol=1e-13)
    # The platoons are not trivially the same: the second leader's first steering differs
    # from the first follower's (which learns from, or tracks, its predecessor).
    assert abs(together[0, 3] - together[0, 1]) > 1e-3
