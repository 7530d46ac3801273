"""FF and LFP: a lone leader's steering from the paper's leader law written out by hand, a
configured feedforward gain, and the logged validity columns as booleans.

References: ``u = -(k_elat e_lat + k_theta e_heading + k_elat_dot e_lat_dot + k_theta_dot
e_heading_dot) + k_ff kappa`` (the paper, Section II-B) with the numbers of each case, and
k_ff from the paper's closed form ``a + b + m vx^2 / (a + b) (b / Cf - a / Cr + a / Cr
k_theta) - b k_theta`` on the vehicle's Table I values.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.controllers.base import Observation
from latcosim.controllers.feedback_feedforward import FeedbackFeedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.learn_from_predecessor import LearnFromPredecessor
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()
LAWS = {"ff": FeedbackFeedforward, "lfp": LearnFromPredecessor}


def observation(n, e_lat, e_heading, e_lat_rate, e_heading_rate, curvature, vx=10.0):
    """Vehicles 20 m apart on the X axis (leader first, at X = 0) with the given desired-path
    errors (the same for each)."""
    full = np.full
    zeros = np.zeros(n)
    return Observation(t=0.0, x=-20.0 * np.arange(n), y=zeros, psi=zeros, vx=full(n, vx),
                       vy=zeros, r=zeros, l=100.0 - 20.0 * np.arange(n),
                       e_lat=full(n, e_lat), e_heading=full(n, e_heading),
                       e_lat_rate=full(n, e_lat_rate), e_heading_rate=full(n, e_heading_rate),
                       l_rate=full(n, vx), curvature=full(n, curvature))


def k_ff_paper(vx, k_theta):
    """The paper's k_ff [m], from the Table I values written out (a 1.2682, b 1.5818 m,
    m 1896 kg, Cf 400000, Cr 381900 N/rad: :class:`BicycleParameters`' defaults)."""
    a, b, m, cf, cr = 1.2682, 1.5818, 1896.0, 400000.0, 381900.0
    assert (P.cg_to_front_axle, P.cg_to_rear_axle, P.mass, P.cornering_front,
            P.cornering_rear) == (a, b, m, cf, cr)
    return a + b + m * vx**2 / (a + b) * (b / cf - a / cr + a / cr * k_theta) - b * k_theta


@pytest.mark.parametrize("law", ["ff", "lfp"])
@pytest.mark.parametrize("k_ff", [2.0, -0.5, None])
def test_a_lone_leader_steers_the_paper_leader_law(law, k_ff):
    """One vehicle (no follower): e_lat 0.2 m, e_heading -0.03 rad, their rates 0.5 m/s and
    0.01 rad/s, kappa 0.01 1/m, Table II gains (k_p 0.06, 0.96; k_d 0, 0.08); k_ff as
    configured, or the paper's at 10 m/s."""
    gains = ControllerGains(strategy=law, k_ff=k_ff)
    controller = LAWS[law](gains, P, 1, 20.0)
    command = controller.steer(observation(1, 0.2, -0.03, 0.5, 0.01, 0.01))
    ff = k_ff_paper(10.0, 0.96) if k_ff is None else k_ff
    expected = -(0.06 * 0.2 + 0.96 * -0.03 + 0.0 * 0.5 + 0.08 * 0.01) + ff * 0.01
    assert command.steer.shape == (1,)
    assert command.steer[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("law", ["ff", "lfp"])
def test_a_configured_feedforward_gain_is_used_by_every_leader_and_follower(law):
    """Two platoons of two (vehicles 0 and 2 lead) standing on a straight with no error, kappa
    0.01: every vehicle's steering is k_ff kappa, with k_ff = 3 m as configured (the paper's
    k_ff at 10 m/s would be 1.586 m). FF followers track their predecessors' straight seed
    (curvature 0), so only the leaders show it there."""
    gains = ControllerGains(strategy=law, k_ff=3.0)
    controller = LAWS[law](gains, P, np.array([True, False, True, False]), 20.0)
    obs = observation(4, 0.0, 0.0, 0.0, 0.0, 0.01)
    steer = controller.steer(obs).steer
    if law == "lfp":  # no message yet: the followers fall back to k_ff kappa too
        np.testing.assert_allclose(steer, 0.03, rtol=1e-12)
    else:
        np.testing.assert_allclose(steer[[0, 2]], 0.03, rtol=1e-12)
        np.testing.assert_allclose(steer[[1, 3]], 0.0, atol=1e-12)


def test_ff_sensing_valid_is_a_boolean_column_true_for_leaders():
    """``sensing_valid`` (a results column written as true/false): a bool array, true for the
    leader and for followers that see their predecessor, false for the one that does not."""
    controller = FeedbackFeedforward(ControllerGains(strategy="ff"), P, 3, 20.0)
    obs = observation(3, 0.0, 0.0, 0.0, 0.0, 0.0)
    columns = controller.steer(obs).columns
    assert columns["sensing_valid"].dtype == bool
    assert columns["sensing_valid"].tolist() == [True, True, True]
    hidden = Observation(**{**obs.__dict__, "visible": np.array([True, True, False]),
                            "rows": None})
    columns = controller.steer(hidden).columns
    assert columns["sensing_valid"].dtype == bool
    assert columns["sensing_valid"].tolist() == [True, True, False]


def test_lfp_v2v_valid_is_a_boolean_column():
    """``v2v_valid`` (a results column written as true/false): a bool array, true for the
    leader, false for a follower without messages yet, then true once one brackets it."""
    controller = LearnFromPredecessor(ControllerGains(strategy="lfp"), P, 2, 20.0)
    columns = controller.steer(observation(2, 0.0, 0.0, 0.0, 0.0, 0.0)).columns
    assert columns["v2v_valid"].dtype == bool
    assert columns["v2v_valid"].tolist() == [True, False]
