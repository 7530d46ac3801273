"""latcosim.theory.linear_platoon.simulate (vehicle after vehicle) against one monolithic state
space of the whole platoon solved in one go, and against the steady states of the static equations.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.signal import lsim

from latcosim.controllers.gains import ControllerGains
from latcosim.theory import linear_platoon
from latcosim.theory import model as theory
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()
TABLE_II = ControllerGains()
VX = 10.0
VEHICLES = 4


def curvature_profile(step: float = 0.01, length: float = 200.0, kappa: float = 0.02):
    """Straight, arc of curvature ``kappa`` from 40 m to 140 m, straight; tanh edges (3 m)."""
    l = np.arange(0.0, length + step / 2, step)
    return l, kappa * 0.5 * (np.tanh((l - 40.0) / 3.0) - np.tanh((l - 140.0) / 3.0))


def monolithic(loop: theory.ClosedLoop, gains: ControllerGains, vehicles: int, l, kappa,
               dkappa) -> np.ndarray:
    """All ``4 N`` states at once. Coupling of vehicle i to j < i through ``u_ext,i``:

    - LFP: ``u_ext,i = k_ff kappa + sum_{j<i} (K_LP y_j + K_LD y_j')``, y = C_out e;
    - FF: ``u_ext,i = K_P e_i-1 + vx K_D e_i-1' + k_ff (kappa + e_heading,i-1')``.
    """
    n = 4
    a = np.kron(np.eye(vehicles), loop.A)
    if gains.strategy == "lfp":
        c_out = np.eye(2)[:1] if gains.output == "e_lat" else np.eye(2)
        row = np.concatenate((np.asarray(gains.k_lp) @ c_out, np.asarray(gains.k_ld) @ c_out))
        pairs = [(i, j) for i in range(vehicles) for j in range(i)]
    else:
        row = np.concatenate((gains.k_p, loop.vx * np.asarray(gains.k_d)
                              + loop.k_ff * np.array([0.0, 1.0])))
        pairs = [(i, i - 1) for i in range(1, vehicles)]
    for i, j in pairs:
        a[n * i:n * i + n, n * j:n * j + n] += np.outer(loop.B_u, row)
    b = np.column_stack((np.tile(loop.B_u * loop.k_ff + loop.B_kappa, vehicles),
                         np.tile(loop.B_dkappa, vehicles)))
    _, _, x = lsim((a, b, np.eye(n * vehicles), np.zeros((n * vehicles, 2))),
                   np.column_stack((kappa, dkappa)), l)
    return x


CASES = {
    "lfp/e_lat": TABLE_II,
    "lfp/e": replace(TABLE_II, output="e", k_lp=(-0.04, 0.05), k_ld=(-0.3, 0.1)),
    "ff": replace(TABLE_II, strategy="ff"),
    "ff other gains": ControllerGains(strategy="ff", k_p=(0.1, 1.2), k_d=(0.01, 0.1)),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_simulate_matches_monolithic_platoon(name):
    gains = CASES[name]
    l, kappa = curvature_profile()
    table = linear_platoon.simulate(P, VX, gains, VEHICLES, l, kappa)
    assert sorted(table["index"].unique()) == list(range(1, VEHICLES + 1))
    loop = theory.closed_loop(P, VX, gains)
    x = monolithic(loop, gains, VEHICLES, l, kappa, np.gradient(kappa, l))
    for i in range(VEHICLES):
        vehicle = table[table["index"] == i + 1]
        np.testing.assert_array_equal(vehicle["l"], l)
        reference = x[:, 4 * i]
        error = np.linalg.norm(vehicle["e_lat"].to_numpy() - reference)
        assert error <= 1e-6 * np.linalg.norm(reference), (name, i + 1)
        heading = np.linalg.norm(vehicle["e_heading"].to_numpy() - x[:, 4 * i + 1])
        assert heading <= 1e-6 * np.linalg.norm(x[:, 4 * i + 1]), (name, i + 1)


def test_leader_without_yaw_acceleration_is_the_papers_model():
    l, kappa = curvature_profile(step=0.05)
    loop = theory.closed_loop(P, VX, TABLE_II)
    system = (loop.A, (loop.B_u * loop.k_ff + loop.B_kappa)[:, None], np.eye(4), np.zeros((4, 1)))
    _, _, x = lsim(system, kappa, l)
    paper = linear_platoon.simulate(P, VX, TABLE_II, 2, l, kappa, yaw_acceleration=False)
    leader = paper[paper["index"] == 1]
    np.testing.assert_allclose(leader["e_lat"], x[:, 0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(leader["e_heading"], x[:, 1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(leader["u_ext"], loop.k_ff * kappa)
    # the yaw-acceleration term does change the transients
    full = linear_platoon.simulate(P, VX, TABLE_II, 1, l, kappa)
    difference = np.linalg.norm(full["e_lat"].to_numpy() - x[:, 0])
    assert difference > 0.05 * np.linalg.norm(x[:, 0])


def long_arc(kappa: float = 0.01):
    """A straight then a long arc: every vehicle reaches its steady state."""
    l = np.arange(0.0, 600.0, 0.05)
    return l, kappa * 0.5 * (1.0 + np.tanh((l - 30.0) / 3.0))


def test_ff_steady_lateral_errors_grow_linearly_along_the_platoon():
    # e_i = e_1 + A_ff(0) e_i-1, A_ff(0) = [[1, k_theta/k_elat], [0, 0]], e_1 = [0, theta]:
    # e_lat,i = (i - 1) (k_theta / k_elat) theta, every heading error theta
    kappa0 = 0.01
    l, kappa = long_arc(kappa0)
    gains = replace(TABLE_II, strategy="ff")
    table = linear_platoon.simulate(P, VX, gains, VEHICLES, l, kappa)
    end = table[table["l"] == l[-1]].set_index("index")
    loop = theory.closed_loop(P, VX, gains)
    theta = theory.steady_state_error(loop, kappa0)[1]
    ratio = gains.k_p[1] / gains.k_p[0]
    for i in range(1, VEHICLES + 1):
        assert end.loc[i, "e_lat"] == pytest.approx((i - 1) * ratio * theta, rel=1e-4, abs=1e-7)
        assert end.loc[i, "e_heading"] == pytest.approx(theta, rel=1e-4)


def test_lfp_steady_lateral_errors_vanish():
    kappa0 = 0.01
    l, kappa = long_arc(kappa0)
    table = linear_platoon.simulate(P, VX, TABLE_II, VEHICLES, l, kappa)
    end = table[table["l"] == l[-1]].set_index("index")
    theta = theory.steady_state_error(theory.closed_loop(P, VX, TABLE_II), kappa0)[1]
    np.testing.assert_allclose(end["e_lat"], 0.0, atol=1e-7)
    np.testing.assert_allclose(end["e_heading"], theta, rtol=1e-4)
    # the learned input of every follower converges to the leader's k_ff kappa
    np.testing.assert_allclose(end["u_ext"], end.loc[1, "u_ext"], rtol=1e-5)


def test_lfp_lateral_norms_decrease_and_ff_increase():
    l, kappa = curvature_profile(step=0.05)
    for strategy, decreasing in (("lfp", True), ("ff", False)):
        table = linear_platoon.simulate(P, VX, replace(TABLE_II, strategy=strategy), VEHICLES,
                                        l, kappa)
        norms = [np.sqrt(np.trapezoid(e["e_lat"] ** 2, e["l"]))
                 for _, e in table.groupby("index")]
        steps = np.diff(norms)
        assert np.all(steps < 0) if decreasing else np.all(steps > 0), (strategy, norms)


def test_unknown_strategy_raises():
    l, kappa = curvature_profile(step=0.5)
    with pytest.raises(ValueError, match="strategy"):
        linear_platoon.simulate(P, VX, replace(TABLE_II, strategy="magic"), 2, l, kappa)


# --- members that leave: the follower re-links to the member before -----------------------


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["ff", "lfp"])
def test_relinked_follower_matches_a_platoon_without_the_member(strategy):
    gains = replace(TABLE_II, strategy=strategy)
    l, kappa = curvature_profile()
    # vehicle 3 follows vehicle 1 all along: it is the second vehicle of a 2-vehicle platoon
    relinked = linear_platoon.simulate(P, VX, gains, 3, l, kappa,
                                       predecessors={3: np.ones(len(l), int)})
    pair = linear_platoon.simulate(P, VX, gains, 2, l, kappa)
    np.testing.assert_allclose(relinked[relinked["index"] == 3]["e_lat"].to_numpy(),
                               pair[pair["index"] == 2]["e_lat"].to_numpy(), rtol=1e-12,
                               atol=1e-15)
    # switching at 100 m: identical to the full chain before, different after
    switched = linear_platoon.simulate(P, VX, gains, 3, l, kappa,
                                       predecessors={3: np.where(l >= 100.0, 1, 2)})
    chain = linear_platoon.simulate(P, VX, gains, 3, l, kappa)
    a = switched[switched["index"] == 3]["e_lat"].to_numpy()
    b = chain[chain["index"] == 3]["e_lat"].to_numpy()
    np.testing.assert_allclose(a[l < 100.0], b[l < 100.0], rtol=1e-12, atol=1e-15)
    assert np.max(np.abs(a[l > 110.0] - b[l > 110.0])) > 1e-3 * np.max(np.abs(b))


def test_predecessors_after_leaving_follow_the_chain():
    # members 3 and then 2 leave: 4 follows 3, then 2 (at its l when 3 left), then 1
    arc = {4: lambda t: 10.0 * t, 5: lambda t: 10.0 * t - 20.0}
    steps = linear_platoon.predecessors_after_leaving(
        5, {3: 5.0, 2: 8.0}, lambda index, t: arc[index](t) if index in arc else np.nan)
    assert steps[4] == [(-np.inf, 3), (50.0, 2), (80.0, 1)]
    assert 5 not in steps                                    # 5 keeps following 4
    assert linear_platoon.predecessors_after_leaving(3, {3: 1.0}, lambda i, t: 0.0) == {}
    arrays = linear_platoon.predecessor_arrays(steps, np.array([0.0, 50.0, 79.0, 90.0]))
    np.testing.assert_array_equal(arrays[4], [3, 2, 2, 1])
