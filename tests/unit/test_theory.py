"""The frequency-domain theory (latcosim.theory.model, latcosim.theory.analysis) against closed
forms and independent computations.

The independent route never uses the package's state-space matrices: it works with the
plant's second-order form ``P(s) = vx^2 M s^2 + vx (C + B K_D) s + L + B K_P`` (arc length,
``u = -K_P e - vx K_D e' + u_ext``), so ``T_u(s) = P(s)^-1 B`` and ``T_u(0) = (L + B K_P)^-1 B``.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from latcosim.controllers.gains import ControllerGains, feedforward_gain
from latcosim.theory import analysis
from latcosim.theory import model as theory
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()
TABLE_II = ControllerGains()
LATERAL = np.array([[1.0, 0.0]])


# --- independent helpers ------------------------------------------------------------------


def dynamic_matrix(pl: theory.Plant, k_p, k_d, s) -> np.ndarray:
    """``P(s) = vx^2 M s^2 + vx (C + B K_D) s + L + B K_P`` for each s: (n, 2, 2)."""
    s = np.atleast_1d(np.asarray(s, complex))[:, None, None]
    damping = pl.C + np.outer(pl.B, k_d)
    stiffness = pl.L + np.outer(pl.B, k_p)
    return pl.vx**2 * pl.M * s**2 + pl.vx * damping * s + stiffness


def input_response(pl: theory.Plant, k_p, k_d, omega) -> np.ndarray:
    """``T_u(j omega) = P(j omega)^-1 B``: (n, 2)."""
    omega = np.atleast_1d(np.asarray(omega, float))
    rhs = np.broadcast_to(pl.B.astype(complex), (len(omega), 2))[..., None]
    return np.linalg.solve(dynamic_matrix(pl, k_p, k_d, 1j * omega), rhs)[..., 0]


def static_matrix(pl: theory.Plant, k_p) -> np.ndarray:
    """``L + B K_P``, the s = 0 value of ``P(s)``."""
    return pl.L + np.outer(pl.B, k_p)


def det_polynomial(pl: theory.Plant, k_p, k_d, scale: float = 1.0) -> np.ndarray:
    """Coefficients (highest first) of ``det(scale^2 M s^2 + scale (C + B K_D) s + L + B K_P)``:
    ``scale = vx`` gives the arc-length characteristic polynomial, ``scale = 1`` the time one."""
    damping = pl.C + np.outer(pl.B, k_d)
    stiffness = pl.L + np.outer(pl.B, k_p)
    entry = [[np.array([scale**2 * pl.M[i, j], scale * damping[i, j], stiffness[i, j]])
              for j in range(2)] for i in range(2)]
    return np.polysub(np.polymul(entry[0][0], entry[1][1]), np.polymul(entry[0][1], entry[1][0]))


def second_order(zeta: float, wn: float) -> theory.StateSpace:
    """``wn^2 / (s^2 + 2 zeta wn s + wn^2)``."""
    return theory.StateSpace(A=np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]]),
                             B=np.array([[0.0], [wn * wn]]), C=np.array([[1.0, 0.0]]),
                             D=np.zeros((1, 1)))


def random_stable_gains(rng: np.random.Generator, strategy: str, vx: float) -> ControllerGains:
    """Random K_P, K_D with a stable closed loop (rejection sampling) and random 1x2 K_LP, K_LD."""
    for _ in range(100):
        gains = ControllerGains(
            strategy=strategy, output="e",
            k_p=(float(rng.uniform(-0.05, 0.3)), float(rng.uniform(0.1, 3.0))),
            k_d=(float(rng.uniform(0.0, 0.05)), float(rng.uniform(0.0, 0.3))),
            k_lp=tuple(float(v) for v in rng.uniform(-0.3, 0.3, 2)),
            k_ld=tuple(float(v) for v in rng.uniform(-1.0, 1.0, 2)))
        if theory.closed_loop(P, vx, gains).stable():
            return gains
    raise AssertionError("no stable random gains found")


# --- plant and closed loop ----------------------------------------------------------------


@pytest.mark.parametrize("vx", [5.0, 10.0, 30.0])
def test_plant_matrices_are_the_papers(vx):
    m, iz, cf, cr, a, b = 1896.0, 3803.0, 400000.0, 381900.0, 1.2682, 1.5818
    pl = theory.plant(P, vx)
    np.testing.assert_allclose(pl.M, [[m, 0], [0, iz]])
    np.testing.assert_allclose(pl.C * vx, [[cf + cr, a * cf - b * cr],
                                           [a * cf - b * cr, a * a * cf + b * b * cr]])
    np.testing.assert_allclose(pl.L, [[0, -(cf + cr)], [0, -(a * cf - b * cr)]])
    np.testing.assert_allclose(pl.B, [cf, a * cf])
    np.testing.assert_allclose(pl.F, [m * vx * vx + a * cf - b * cr, a * a * cf + b * b * cr])


GAIN_SETS = [((0.06, 0.96), (0.0, 0.08)), ((0.2, 1.5), (0.01, 0.2)), ((0.02, 0.5), (0.0, 0.0))]


@pytest.mark.parametrize("vx", [5.0, 10.0, 30.0])
@pytest.mark.parametrize("k_p, k_d", GAIN_SETS)
def test_closed_loop_poles_are_roots_of_the_characteristic_determinant(vx, k_p, k_d):
    gains = ControllerGains(k_p=k_p, k_d=k_d)
    pl = theory.plant(P, vx)
    loop = theory.closed_loop(P, vx, gains)
    expected = np.sort_complex(np.roots(det_polynomial(pl, k_p, k_d, scale=vx)))
    np.testing.assert_allclose(loop.poles(), expected, rtol=1e-8, atol=1e-12)
    # time domain: det(M lambda^2 + (C + B K_D) lambda + L + B K_P) = 0, lambda = vx s
    time_poles = np.sort_complex(np.roots(det_polynomial(pl, k_p, k_d, scale=1.0)))
    np.testing.assert_allclose(vx * loop.poles(), time_poles, rtol=1e-8, atol=1e-10)
    # product of the roots: det(L + B K_P) / det(vx^2 M) = Cf Cr (a + b) k_elat / (vx^4 m Iz)
    product = (P.cornering_front * P.cornering_rear * P.wheelbase * k_p[0]
               / (vx**4 * P.mass * P.yaw_inertia))
    assert np.prod(loop.poles()).real == pytest.approx(product, rel=1e-8)
    assert loop.stable() is bool(np.all(expected.real < 0))


def test_negative_lateral_gain_destabilises():
    # det(L + B K_P) = Cf Cr (a + b) k_elat < 0: the quartic has a positive real root
    loop = theory.closed_loop(P, 10.0, ControllerGains(k_p=(-0.06, 0.96)))
    assert not loop.stable()
    assert np.max(loop.poles().real) > 0.0


def test_analyze_reports_the_closed_loop_poles_in_both_domains():
    result = analysis.analyze(P, 10.0, TABLE_II)
    pl = theory.plant(P, 10.0)
    expected = np.sort_complex(np.roots(det_polynomial(pl, TABLE_II.k_p, TABLE_II.k_d, 10.0)))
    poles = np.array([complex(re, im) for re, im in result["closed_loop"]["poles"]])
    poles_time = np.array([complex(re, im) for re, im in result["closed_loop"]["poles_time"]])
    np.testing.assert_allclose(poles, expected, rtol=1e-8)
    np.testing.assert_allclose(poles_time, 10.0 * expected, rtol=1e-8)
    assert result["closed_loop"]["stable"] is True


# --- DC values from the steady-state equations ---------------------------------------------


@pytest.mark.parametrize("vx", [5.0, 10.0, 25.0])
@pytest.mark.parametrize("k_lp", [-0.04, -0.1, 0.03])
def test_lfp_lateral_map_dc(vx, k_lp):
    gains = replace(TABLE_II, k_lp=(k_lp,))
    pl = theory.plant(P, vx)
    tu0 = np.linalg.solve(static_matrix(pl, gains.k_p), pl.B)
    # L's first column is zero: T_u(0) = [1/k_elat, 0]
    np.testing.assert_allclose(tu0, [1.0 / gains.k_p[0], 0.0], rtol=1e-12, atol=1e-12)
    loop = theory.closed_loop(P, vx, gains)
    h0 = theory.learned_map(loop, k_lp, gains.k_ld[0], LATERAL).response([0.0])[0, 0, 0]
    assert h0.real == pytest.approx(1.0 + tu0[0] * k_lp, rel=1e-9)
    assert abs(h0.imag) < 1e-12
    norm = theory.system_norm(theory.learned_map(loop, k_lp, gains.k_ld[0], LATERAL))
    assert norm.limit_zero == pytest.approx(abs(1.0 + k_lp / gains.k_p[0]), rel=1e-6)


@pytest.mark.parametrize("k_lp", [(-0.04, 0.0), (-0.02, 0.3), (0.05, -0.2)])
def test_lfp_vector_map_dc(k_lp):
    gains = replace(TABLE_II, output="e", k_lp=k_lp, k_ld=(-0.3, 0.1))
    pl = theory.plant(P, 10.0)
    tu0 = np.linalg.solve(static_matrix(pl, gains.k_p), pl.B)
    loop = theory.closed_loop(P, 10.0, gains)
    h0 = theory.learned_map(loop, *analysis.learning_gains(gains, "e")).response([0.0])[0]
    np.testing.assert_allclose(h0, np.eye(2) + np.outer(tu0, k_lp), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("vx", [5.0, 10.0, 30.0])
@pytest.mark.parametrize("k_p, k_d", GAIN_SETS)
def test_ff_increment_map_dc_inherits_a_lateral_offset(vx, k_p, k_d):
    gains = ControllerGains(strategy="ff", k_p=k_p, k_d=k_d)
    pl = theory.plant(P, vx)
    a_ff0 = np.linalg.solve(static_matrix(pl, k_p), np.outer(pl.B, k_p))
    loop = theory.closed_loop(P, vx, gains)
    first, increment = analysis.ff_maps(loop, gains)
    np.testing.assert_allclose(increment.response([0.0])[0], a_ff0, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(first.response([0.0])[0], np.eye(2) + a_ff0, rtol=1e-9,
                               atol=1e-12)
    # A_ff(0) [1, 0]^T = [1, 0]^T, and A_ff(0) = [[1, k_theta / k_elat], [0, 0]]
    np.testing.assert_allclose(a_ff0 @ [1.0, 0.0], [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(a_ff0, [[1.0, k_p[1] / k_p[0]], [0.0, 0.0]], atol=1e-10)


def steady_errors(pl: theory.Plant, k_p, k_ff: float, kappa: float = 1.0):
    """Leader and first FF follower on a constant curvature, from the static equations:
    ``(L + B K_P) e_1 = (B k_ff - F) kappa`` and ``(L + B K_P) e_2 = B K_P e_1 + (B k_ff - F)
    kappa`` (follower: ``u = -K_P (e_2 - e_1) + k_ff kappa``, derivatives zero)."""
    stiffness = static_matrix(pl, k_p)
    drive = (pl.B * k_ff - pl.F) * kappa
    e1 = np.linalg.solve(stiffness, drive)
    e2 = np.linalg.solve(stiffness, pl.B * (np.asarray(k_p) @ e1) + drive)
    return e1, e2


@pytest.mark.parametrize("vx", [5.0, 10.0, 20.0])
@pytest.mark.parametrize("k_p", [(0.06, 0.96), (0.1, 1.5)])
def test_ff_steady_follower_error_is_k_theta_over_k_elat_times_leader_heading(vx, k_p):
    pl = theory.plant(P, vx)
    k_ff = float(feedforward_gain(P, vx, k_p[1]))
    e1, e2 = steady_errors(pl, k_p, k_ff, kappa=0.01)
    assert abs(e1[0]) < 1e-12
    assert e2[0] == pytest.approx(k_p[1] / k_p[0] * e1[1], rel=1e-9)
    assert e2[1] == pytest.approx(e1[1], rel=1e-9)
    loop = theory.closed_loop(P, vx, ControllerGains(strategy="ff", k_p=k_p))
    first, _ = analysis.ff_maps(loop, ControllerGains(strategy="ff", k_p=k_p))
    np.testing.assert_allclose(first.response([0.0])[0].real @ e1, e2, rtol=1e-9, atol=1e-14)


def test_ff_table_ii_follower_error_is_16_times_leader_heading():
    e1, e2 = steady_errors(theory.plant(P, 10.0), TABLE_II.k_p, feedforward_gain(P, 10.0, 0.96))
    assert e2[0] / e1[1] == pytest.approx(16.0, rel=1e-9)
    ff = analysis.analyze(P, 10.0, TABLE_II)["cases"]["ff/e_lat"]
    assert ff["unbounded"] is True and ff["string_stable"] is False and ff["hinf"] is None
    assert "16 x" in ff["note"]
    dc = analysis.analyze(P, 10.0, TABLE_II)["cases"]["ff/e"]["increment_map_dc"]
    np.testing.assert_allclose(dc, [[1.0, 16.0], [0.0, 0.0]], atol=1e-6)


def test_ff_lateral_ratio_grows_like_one_over_omega_at_low_frequency():
    # leader e_lat(0) = 0 (k_ff), follower e_lat(0) = 16 theta_1(0): the ratio ~ 1/omega
    loop = theory.closed_loop(P, 10.0, TABLE_II)
    gain = analysis.ff_lateral_gain(loop, TABLE_II)
    low = gain(np.array([1e-7, 1e-6, 1e-5]))
    np.testing.assert_allclose(low[:-1] / low[1:], [10.0, 10.0], rtol=1e-3)


@pytest.mark.parametrize("vx", [5.0, 10.0, 30.0])
@pytest.mark.parametrize("k_p, k_d", GAIN_SETS)
def test_leader_steady_state_on_constant_curvature(vx, k_p, k_d):
    gains = ControllerGains(k_p=k_p, k_d=k_d)
    loop = theory.closed_loop(P, vx, gains)
    pl = theory.plant(P, vx)
    kappa = 0.02
    expected, _ = steady_errors(pl, k_p, loop.k_ff, kappa)
    np.testing.assert_allclose(theory.steady_state_error(loop, kappa), expected, rtol=1e-9,
                               atol=1e-14)
    np.testing.assert_allclose(theory.curvature_response(loop).response([0.0])[0, :, 0].real,
                               expected / kappa, rtol=1e-9, atol=1e-12)
    # closed forms: heading error = -(kinematic sideslip) = -b kappa + a m vx^2 kappa/(Cr (a+b))
    a, b = P.cg_to_front_axle, P.cg_to_rear_axle
    heading = -b * kappa + a * P.mass * vx**2 * kappa / (P.cornering_rear * P.wheelbase)
    assert expected[1] == pytest.approx(heading, rel=1e-9)
    # steady steer = Ackermann + understeer: (a + b) kappa + K_us vx^2 kappa
    steer = loop.k_ff * kappa - np.asarray(k_p) @ expected
    assert steer == pytest.approx(P.wheelbase * kappa + P.understeer_gradient * vx**2 * kappa,
                                  rel=1e-9)


# --- k_ff ---------------------------------------------------------------------------------


@pytest.mark.parametrize("vx", [5.0, 10.0, 15.0, 20.0, 25.0, 30.0])
@pytest.mark.parametrize("k_theta", [0.5, 0.96, 1.5])
@pytest.mark.parametrize("k_elat", [0.06, 0.2])
def test_feedforward_gain_is_the_zero_steady_lateral_error_condition(vx, k_theta, k_elat):
    pl = theory.plant(P, vx)
    # e = (L + B K_P)^-1 (B k - F) kappa; e_lat = r.B k - r.F = 0 with r the first row
    r = np.linalg.inv(static_matrix(pl, (k_elat, k_theta)))[0]
    k = (r @ pl.F) / (r @ pl.B)
    assert float(feedforward_gain(P, vx, k_theta)) == pytest.approx(k, rel=1e-9)
    loop = theory.closed_loop(P, vx, ControllerGains(k_p=(k_elat, k_theta)))
    assert loop.k_ff == pytest.approx(k, rel=1e-9)
    steady = theory.steady_state_error(loop, kappa=1.0)
    assert abs(steady[0]) < 1e-9 * abs(steady[1])


def test_feedforward_gain_table_ii_and_vectorised():
    assert float(feedforward_gain(P, 10.0, 0.96)) == pytest.approx(1.586, abs=5e-4)
    speeds = np.array([5.0, 10.0, 20.0])
    np.testing.assert_allclose(feedforward_gain(P, speeds, 0.96),
                               [float(feedforward_gain(P, v, 0.96)) for v in speeds])


def test_fixed_k_ff_is_kept_and_leaves_a_steady_lateral_error():
    loop = theory.closed_loop(P, 10.0, replace(TABLE_II, k_ff=0.0))
    assert loop.k_ff == 0.0
    expected, _ = steady_errors(theory.plant(P, 10.0), TABLE_II.k_p, 0.0)
    np.testing.assert_allclose(theory.steady_state_error(loop), expected, rtol=1e-9)
    assert abs(expected[0]) > 1.0


# --- Theorem 2 ----------------------------------------------------------------------------

OMEGA = np.logspace(-5, 5, 1001)


@pytest.mark.parametrize("seed", range(6))
def test_theorem_2_lfp_vector_map_random_gains(seed):
    rng = np.random.default_rng(seed)
    vx = float(rng.uniform(5.0, 30.0))
    gains = random_stable_gains(rng, "lfp", vx)
    loop = theory.closed_loop(P, vx, gains)
    k_lp, k_ld, c_out = analysis.learning_gains(gains, "e")
    np.testing.assert_array_equal(k_lp, gains.k_lp)
    system = theory.learned_map(loop, k_lp, k_ld, c_out)
    h = system.response(OMEGA)
    # independent: H = I + T_u (K_LP + K_LD j omega)
    lam = np.asarray(k_lp)[None] + 1j * OMEGA[:, None] * np.asarray(k_ld)[None]
    tu = input_response(theory.plant(P, vx), gains.k_p, gains.k_d, OMEGA)
    expected = np.eye(2)[None] + tu[:, :, None] * lam[:, None, :]
    np.testing.assert_allclose(h, expected, rtol=1e-7, atol=1e-9)
    # a null vector of Lambda is left alone: H v = v, hence sigma_max >= 1
    v = np.column_stack((lam[:, 1], -lam[:, 0]))
    np.testing.assert_allclose(np.einsum("wij,wj->wi", h, v), v, rtol=1e-7, atol=1e-9)
    assert np.all(theory.largest_singular_value(h) >= 1.0 - 1e-12)
    bound = theory.rank_deficient_identity_bound(system, analysis.THEOREM_OMEGA)
    assert bound["rank_deficient"] and bound["bound_holds"]
    assert bound["min_sigma_max"] >= 1.0 - 1e-12
    assert theory.system_norm(system).value >= 1.0 - 1e-12


@pytest.mark.parametrize("seed", range(6))
def test_theorem_2_ff_map_random_gains(seed):
    rng = np.random.default_rng(100 + seed)
    vx = float(rng.uniform(5.0, 30.0))
    gains = random_stable_gains(rng, "ff", vx)
    loop = theory.closed_loop(P, vx, gains)
    first, increment = analysis.ff_maps(loop, gains)
    # independent: A_ff = T_u (K_P + (vx K_D + k_ff [0 1]) j omega)
    row = (np.asarray(gains.k_p)[None] + 1j * OMEGA[:, None]
           * (vx * np.asarray(gains.k_d) + loop.k_ff * np.array([0.0, 1.0]))[None])
    tu = input_response(theory.plant(P, vx), gains.k_p, gains.k_d, OMEGA)
    np.testing.assert_allclose(increment.response(OMEGA), tu[:, :, None] * row[:, None, :],
                               rtol=1e-7, atol=1e-9)
    h = first.response(OMEGA)
    np.testing.assert_allclose(h, np.eye(2)[None] + increment.response(OMEGA), atol=1e-12)
    assert np.all(theory.largest_singular_value(h) >= 1.0 - 1e-12)
    bound = theory.rank_deficient_identity_bound(first, analysis.THEOREM_OMEGA)
    assert bound["rank_deficient"] and bound["bound_holds"]


def test_rank_deficient_bound_detects_a_full_rank_remainder():
    # H = s/(s+1) I = I + R with R = -1/(s+1) I of full rank; sigma_max(H) < 1 everywhere
    system = theory.StateSpace(A=-np.eye(2), B=np.eye(2), C=-np.eye(2), D=np.eye(2))
    omega = np.logspace(-2, 2, 50)
    bound = theory.rank_deficient_identity_bound(system, omega)
    assert bound["rank_deficient"] is False and bound["bound_holds"] is False
    assert bound["min_sigma_max"] == pytest.approx(0.01 / np.sqrt(1.0 + 1e-4), rel=1e-9)
    assert bound["max_relative_smallest_singular"] == pytest.approx(1.0)


# --- the LFP lateral map with Table II gains ----------------------------------------------


def lateral_map_independent(vx: float, gains: ControllerGains, omega: np.ndarray) -> np.ndarray:
    """``H(j omega) = 1 + G(j omega) (K_LP + K_LD j omega)``, ``G = [1 0] P^-1 B``."""
    g = input_response(theory.plant(P, vx), gains.k_p, gains.k_d, omega)[:, 0]
    return 1.0 + g * (gains.k_lp[0] + 1j * omega * gains.k_ld[0])


def test_lfp_lateral_map_below_one_at_every_finite_frequency():
    omega = np.logspace(-6, 6, 24001)
    h = np.abs(lateral_map_independent(10.0, TABLE_II, omega))
    assert np.all(h < 1.0)
    loop = theory.closed_loop(P, 10.0, TABLE_II)
    system = theory.learned_map(loop, TABLE_II.k_lp[0], TABLE_II.k_ld[0], LATERAL)
    np.testing.assert_allclose(np.abs(system.response(omega)[:, 0, 0]), h, rtol=1e-10)
    norm = theory.system_norm(system)
    assert norm.value == pytest.approx(1.0, abs=1e-9)
    assert norm.attained is False and norm.omega_peak == np.inf


def test_lfp_lateral_map_approaches_one_from_below_as_omega_grows():
    # H = 1 + K_LD g2/s + (K_LD g3 + K_LP g2)/s^2 + ..., with P^-1 B = g2/s^2 + g3/s^3 + ...:
    # 1 - |H(j omega)| ~ c / omega^2, c = (2 (K_LD g3 + K_LP g2) - (K_LD g2)^2) / 2 > 0
    vx, k_lp, k_ld = 10.0, TABLE_II.k_lp[0], TABLE_II.k_ld[0]
    pl = theory.plant(vx=vx, p=P)
    inv_m = np.linalg.inv(vx * vx * pl.M)
    damping = vx * (pl.C + np.outer(pl.B, TABLE_II.k_d))
    g2 = (inv_m @ pl.B)[0]
    g3 = -(inv_m @ damping @ inv_m @ pl.B)[0]
    c = (2.0 * (k_ld * g3 + k_lp * g2) - (k_ld * g2) ** 2) / 2.0
    assert c > 0.0
    omega = np.array([1e3, 1e4, 1e5])
    h = np.abs(lateral_map_independent(vx, TABLE_II, omega))
    np.testing.assert_allclose(omega**2 * (1.0 - h), c, rtol=2e-3)
    low = np.abs(lateral_map_independent(vx, TABLE_II, np.array([1e-8])))[0]
    assert low == pytest.approx(1.0 + k_lp / TABLE_II.k_p[0], rel=1e-6)   # 1/3


def test_analyze_verdicts_table_ii():
    result = analysis.analyze(P, 10.0, TABLE_II)
    cases = result["cases"]
    assert set(cases) == {"lfp/e_lat", "lfp/e", "ff/e_lat", "ff/e"}
    assert {name: case["string_stable"] for name, case in cases.items()} == {
        "lfp/e_lat": True, "lfp/e": False, "ff/e_lat": False, "ff/e": False}
    lateral = cases["lfp/e_lat"]
    assert lateral["hinf"] == pytest.approx(1.0, abs=1e-9)
    assert lateral["supremum_at"] == "infinity" and lateral["omega_peak"] is None
    assert lateral["limit_zero"] == pytest.approx(1.0 / 3.0, rel=1e-6)
    assert cases["lfp/e"]["hinf"] > 1.0 and cases["lfp/e"]["supremum_at"] == "peak"
    # ff/e: the supremum is sigma_max(I + A_ff(0)) = sigma_max([[2, 16], [0, 1]])
    assert cases["ff/e"]["hinf"] == pytest.approx(
        np.linalg.svd([[2.0, 16.0], [0.0, 1.0]], compute_uv=False)[0], rel=1e-6)
    assert cases["ff/e"]["supremum_at"] == "dc"
    assert result["kff"] == pytest.approx(float(feedforward_gain(P, 10.0, 0.96)))
    text = json.dumps(result, allow_nan=False)
    assert json.loads(text)["cases"]["lfp/e_lat"]["string_stable"] is True
    assert "lfp/e_lat" in analysis.report(result)


@pytest.mark.parametrize("vx", [30.0, 35.0])
def test_lfp_lateral_map_is_not_string_stable_at_high_speed(vx):
    lateral = analysis.analyze(P, vx, TABLE_II)["cases"]["lfp/e_lat"]
    omega = np.logspace(-4, 3, 4001)
    peak = np.abs(lateral_map_independent(vx, TABLE_II, omega)).max()
    assert peak > 1.0
    assert lateral["string_stable"] is False
    assert lateral["hinf"] == pytest.approx(peak, rel=1e-5)
    assert lateral["hinf"] >= peak


# --- Hinf norms: the sweep against python-control's Hamiltonian bisection --------------------


def _maps():
    loop = theory.closed_loop(P, 10.0, TABLE_II)
    vector = theory.learned_map(loop, *analysis.learning_gains(TABLE_II, "e"))
    first, increment = analysis.ff_maps(loop, TABLE_II)
    fast = replace(TABLE_II, output="e", k_lp=(-0.04, 0.1), k_ld=(-0.3, 0.2))
    loop20 = theory.closed_loop(P, 20.0, fast)
    return {"lfp/e": vector, "ff/e": first, "ff increment": increment,
            "lfp/e 20 m/s": theory.learned_map(loop20, *analysis.learning_gains(fast, "e")),
            "second order": second_order(0.05, 1.5)}


MAPS = _maps()


@pytest.mark.parametrize("name", list(MAPS))
def test_system_norm_agrees_with_python_control(name):
    control = pytest.importorskip("control")
    system = MAPS[name]
    ours = theory.system_norm(system).value
    theirs = control.norm(system.to_control(), "inf", tol=1e-9)
    assert ours == pytest.approx(theirs, rel=1e-4)
    omega = np.logspace(-5, 3, 4001)
    assert ours >= theory.largest_singular_value(system.response(omega)).max() - 1e-12


@pytest.mark.parametrize("zeta", [0.01, 0.05, 0.2, 0.5, 0.7])
@pytest.mark.parametrize("wn", [0.3, 2.0, 40.0])
def test_second_order_peak_closed_form(zeta, wn):
    norm = theory.system_norm(second_order(zeta, wn))
    assert norm.value == pytest.approx(1.0 / (2.0 * zeta * np.sqrt(1.0 - zeta * zeta)),
                                       rel=1e-6)
    assert norm.omega_peak == pytest.approx(wn * np.sqrt(1.0 - 2.0 * zeta * zeta), rel=1e-4)
    assert norm.attained is True
    assert norm.limit_zero == pytest.approx(1.0, rel=1e-9)
    assert norm.limit_infinity < 1e-6


def test_norm_at_dc_and_at_infinity():
    overdamped = theory.system_norm(second_order(0.9, 1.0))     # monotone: sup at DC
    assert overdamped.value == pytest.approx(1.0, rel=1e-9)
    assert overdamped.omega_peak == 0.0 and overdamped.attained is True
    # high-pass 2 s / (s + 1): sup 2 approached as omega -> inf
    high_pass = theory.StateSpace(A=np.array([[-1.0]]), B=np.array([[1.0]]),
                                  C=np.array([[-2.0]]), D=np.array([[2.0]]))
    norm = theory.system_norm(high_pass)
    assert norm.value == pytest.approx(2.0, rel=1e-9)
    assert norm.omega_peak == np.inf and norm.attained is False
    assert norm.limit_zero == pytest.approx(0.0, abs=1e-12)       # H(0) = 0 exactly
    assert norm.method == "hamiltonian"


def _parallel(first: theory.StateSpace, second: theory.StateSpace) -> theory.StateSpace:
    from scipy.linalg import block_diag

    return theory.StateSpace(A=block_diag(first.A, second.A), B=np.vstack((first.B, second.B)),
                             C=np.hstack((first.C, second.C)), D=first.D + second.D)


@pytest.mark.slow
def test_hinf_finds_a_narrow_resonance_the_grid_misses():
    # a broad peak 1 / (2 zeta sqrt(1 - zeta^2)) = 2.066 (zeta 0.25) at 1 rad/m, plus a
    # resonance of gain 5.0 at damping 1e-4 at 37 rad/m: far narrower than the grid's steps
    broad = second_order(0.25, 1.0)
    zeta, wn = 1e-4, 37.0
    narrow = second_order(zeta, wn)
    narrow = theory.StateSpace(narrow.A, narrow.B, narrow.C * 5.0 * 2.0 * zeta, narrow.D)
    system = _parallel(broad, narrow)
    grid = theory.hinf_norm(lambda w: theory.largest_singular_value(system.response(w)))
    assert grid.value == pytest.approx(2.066, abs=1e-3)          # the grid alone misses it
    norm = theory.system_norm(system, cross_check=False)
    peak = np.abs(system.response(np.linspace(36.99, 37.01, 200001))[:, 0, 0]).max()
    assert norm.value == pytest.approx(peak, rel=1e-7) and norm.value > 4.99
    assert norm.omega_peak == pytest.approx(wn, rel=1e-6) and norm.attained is True
    control = pytest.importorskip("control")
    assert norm.value == pytest.approx(control.norm(system.to_control(), "inf", tol=1e-10),
                                       rel=1e-6)


def test_hinf_of_an_unstable_system_is_infinite():
    unstable = theory.StateSpace(A=np.array([[0.5]]), B=np.array([[1.0]]),
                                 C=np.array([[1.0]]), D=np.zeros((1, 1)))
    norm = theory.system_norm(unstable)
    assert norm.value == np.inf and norm.method == "unstable" and norm.attained is False


def test_analyze_unbounded_relation_has_no_peak_value():
    case = analysis.analyze(P, 10.0, TABLE_II)["cases"]["ff/e_lat"]
    assert case["unbounded"] is True and case["hinf"] is None
    assert case["attained"] is False and case["peak_at_finite_frequency"] is None
    assert case["supremum_at"] == "dc" and case["grid_hinf"] is None
    for name, other in analysis.analyze(P, 10.0, TABLE_II)["cases"].items():
        if name != "ff/e_lat":
            assert other["method"] == "hamiltonian"
            assert other["grid_hinf"] <= other["hinf"] * (1 + 1e-6)
