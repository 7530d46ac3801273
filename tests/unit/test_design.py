"""latcosim.theory.design: option parsing, the learning-gain map against independent evaluations of
``|1 + G(j omega)(K_LP + K_LD j omega)|`` and the speed sweep against latcosim.theory.analysis."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from latcosim.controllers.gains import ControllerGains
from latcosim.exceptions import LatcosimError
from latcosim.theory import analysis, design
from latcosim.theory import model as theory
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()
TABLE_II = ControllerGains()
LATERAL = np.array([[1.0, 0.0]])


def lateral_map(vx: float, gains: ControllerGains, k_lp: float, k_ld: float,
                omega: np.ndarray = design.OMEGA) -> np.ndarray:
    """``|H(j omega)|`` from theory.learned_map (the state-space route)."""
    loop = theory.closed_loop(P, vx, gains)
    return np.abs(theory.learned_map(loop, k_lp, k_ld, LATERAL).response(omega)[:, 0, 0])


def lateral_input_response(vx: float, gains: ControllerGains, omega: np.ndarray) -> np.ndarray:
    """``G = [1 0] (vx^2 M s^2 + vx (C + B K_D) s + L + B K_P)^-1 B`` at s = j omega."""
    pl = theory.plant(P, vx)
    s = 1j * omega[:, None, None]
    matrix = (vx * vx * pl.M * s**2 + vx * (pl.C + np.outer(pl.B, gains.k_d)) * s
              + pl.L + np.outer(pl.B, gains.k_p))
    rhs = np.broadcast_to(pl.B.astype(complex), (len(omega), 2))[..., None]
    return np.linalg.solve(matrix, rhs)[:, 0, 0]


# --- parsing ------------------------------------------------------------------------------


@pytest.mark.parametrize("text, expected", [
    ("-0.2:0:81", np.linspace(-0.2, 0.0, 81)),
    ("5:35:7", np.array([5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0])),
    ("1:1:1", np.array([1.0])),
])
def test_parse_range(text, expected):
    np.testing.assert_allclose(design.parse_range(text), expected)


@pytest.mark.parametrize("text", ["1:2", "1:2:3:4", "", "a:0:3", "0:1:2.5", "0:1:0",
                                  "0:1:-3", "0:1:x"])
def test_parse_range_errors(text):
    with pytest.raises(LatcosimError, match="range"):
        design.parse_range(text)


def test_parse_grid():
    grid = design.parse_grid("KLP=-0.1:0:11,KLD=-0.5:0:6")
    assert set(grid) == {"KLP", "KLD"}
    np.testing.assert_allclose(grid["KLP"], np.linspace(-0.1, 0.0, 11))
    np.testing.assert_allclose(grid["KLD"], np.linspace(-0.5, 0.0, 6))
    spaced = design.parse_grid(" kld=-0.5:0:6, klp=-0.1:0:11")
    np.testing.assert_allclose(spaced["KLP"], grid["KLP"])


@pytest.mark.parametrize("text", [
    "KLP=-0.1:0:11",
    "KLD=-0.5:0:11",
    "KLP=-0.1:0:11,KXX=0:1:3",
    "KLP=-0.1:0:11,KLP=-0.2:0:3",
    "KLP=-0.1:0:11,KLD=-0.5:0",
    "KLP=-0.1:0:11,KLD=-0.5:0:0",
    "KLP=-0.1:0:11;KLD=-0.5:0:11",
    "",
])
def test_parse_grid_errors(text):
    with pytest.raises(LatcosimError):
        design.parse_grid(text)


# --- gain map -----------------------------------------------------------------------------


def test_lateral_response_is_the_vehicles_lateral_input_response():
    omega = np.concatenate(([0.0], np.logspace(-4, 4, 200)))
    np.testing.assert_allclose(design.lateral_response(P, 10.0, TABLE_II, omega),
                               lateral_input_response(10.0, TABLE_II, omega), rtol=1e-8)
    # DC: L's first column is zero, so G(0) = 1 / k_elat
    assert design.lateral_response(P, 10.0, TABLE_II, np.array([0.0]))[0] == pytest.approx(
        1.0 / TABLE_II.k_p[0], rel=1e-12)


def test_gain_map_table_ii_point():
    k_lp, k_ld = TABLE_II.k_lp[0], TABLE_II.k_ld[0]
    row = design.gain_map(P, 10.0, TABLE_II, np.array([k_lp]), np.array([k_ld])).iloc[0]
    h = lateral_map(10.0, TABLE_II, k_lp, k_ld)
    independent = np.abs(1.0 + lateral_input_response(10.0, TABLE_II, design.OMEGA)
                         * (k_lp + 1j * design.OMEGA * k_ld))
    np.testing.assert_allclose(h, independent, rtol=1e-9)
    assert row["speed"] == 10.0 and row["k_lp"] == k_lp and row["k_ld"] == k_ld
    assert row["peak"] == pytest.approx(h.max(), rel=1e-10)
    assert row["attenuation"] == pytest.approx(h[design.OMEGA <= design.BAND].max(), rel=1e-10)
    assert row["string_stable"] == bool(h.max() < 1.0)
    assert row["string_stable"]
    assert row["peak"] < 1.0 < row["peak"] + 1e-6        # sup 1 approached at high frequency


def test_gain_map_grid_order_and_values():
    k_lp, k_ld = np.array([-0.1, -0.04, 0.02]), np.array([-1.0, -0.3])
    table = design.gain_map(P, 20.0, TABLE_II, k_lp, k_ld)
    assert len(table) == 6
    for _, row in table.iterrows():
        h = lateral_map(20.0, TABLE_II, row["k_lp"], row["k_ld"])
        assert row["peak"] == pytest.approx(h.max(), rel=1e-9)
        assert row["attenuation"] == pytest.approx(h[design.OMEGA <= design.BAND].max(),
                                                   rel=1e-9)
        assert row["string_stable"] == bool(h.max() < 1.0)
    np.testing.assert_allclose(table["k_lp"], np.repeat(k_lp, 2))
    np.testing.assert_allclose(table["k_ld"], np.tile(k_ld, 3))


@pytest.mark.parametrize("vx", [5.0, 10.0, 30.0])
def test_zero_proportional_learning_gain_is_never_string_stable(vx):
    k_ld = np.linspace(-2.0, 2.0, 17)
    table = design.gain_map(P, vx, TABLE_II, np.array([0.0]), k_ld)
    assert not table["string_stable"].any()
    assert np.all(table["peak"] >= 1.0)
    assert design.best(table) is None
    # |H(0)| = |1 + G(0) * 0| = 1 exactly
    for value in k_ld:
        assert lateral_map(vx, TABLE_II, 0.0, value, np.array([0.0]))[0] == pytest.approx(1.0)


def test_positive_proportional_learning_gain_amplifies_at_dc():
    # |H(0)| = 1 + K_LP / k_elat > 1 for K_LP > 0
    row = design.gain_map(P, 10.0, TABLE_II, np.array([0.03]), np.array([-0.3])).iloc[0]
    assert row["peak"] >= 1.0 + 0.03 / TABLE_II.k_p[0] - 1e-9
    assert not row["string_stable"]


def test_best_is_the_least_attenuating_string_stable_design():
    table = design.gain_map(P, 10.0, TABLE_II, np.linspace(-0.1, 0.0, 11),
                            np.linspace(-0.5, 0.0, 11))
    top = design.best(table)
    assert top is not None and top["string_stable"]
    stable = table[table["string_stable"]]
    assert top["attenuation"] == stable["attenuation"].min()
    chosen = table[np.isclose(table["k_lp"], -0.04) & np.isclose(table["k_ld"], -0.3)]
    assert len(chosen) == 1 and top["attenuation"] < chosen["attenuation"].iloc[0]
    # and it is string stable by the independent evaluation
    assert lateral_map(10.0, TABLE_II, top["k_lp"], top["k_ld"]).max() < 1.0


# --- speed sweep --------------------------------------------------------------------------


@pytest.mark.slow
def test_speed_sweep_table_ii_stable_at_10_not_at_35():
    speeds = np.array([5.0, 10.0, 20.0, 30.0, 35.0])
    sweep = design.speed_sweep(P, TABLE_II, speeds, np.linspace(-0.1, 0.0, 6),
                               np.linspace(-0.5, 0.0, 6)).set_index("speed")
    assert sweep.loc[10.0, "string_stable"]
    assert not sweep.loc[35.0, "string_stable"]
    assert sweep["closed_loop_stable"].all()
    for vx in speeds:
        h = lateral_map(vx, TABLE_II, TABLE_II.k_lp[0], TABLE_II.k_ld[0])
        assert sweep.loc[vx, "peak"] == pytest.approx(h.max(), rel=1e-9)
        verdict = analysis.analyze(P, vx, TABLE_II)["cases"]["lfp/e_lat"]["string_stable"]
        assert bool(sweep.loc[vx, "string_stable"]) == verdict, vx
    assert sweep.loc[35.0, "peak"] > 1.0
    # no string-stable point on the grid at 35 m/s: no best gains
    assert np.isnan(sweep.loc[35.0, "best_k_lp"]) and np.isnan(sweep.loc[35.0, "best_attenuation"])
    assert sweep.loc[10.0, "best_attenuation"] <= sweep.loc[10.0, "attenuation"]


def test_speed_sweep_reports_an_unstable_closed_loop():
    unstable = replace(TABLE_II, k_p=(-0.06, 0.96))
    sweep = design.speed_sweep(P, unstable, np.array([10.0]), np.array([-0.04]),
                               np.array([-0.3]))
    assert not sweep["closed_loop_stable"].iloc[0]
    assert not sweep["string_stable"].iloc[0]


def test_with_learning_gains():
    gains = design.with_learning_gains(replace(TABLE_II, output="e", k_lp=(1.0, 2.0),
                                               k_ld=(3.0, 4.0)), -0.05, -0.2)
    assert gains.output == "e_lat" and gains.k_lp == (-0.05,) and gains.k_ld == (-0.2,)
    assert gains.k_p == TABLE_II.k_p
