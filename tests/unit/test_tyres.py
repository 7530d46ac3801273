"""Vehicle models beyond the paper's, without SUMO: the Fiala tyre against its closed forms,
steady cornering of the dynamic model (understeer closed form, friction-limited lateral
acceleration), the kinematic model's circle, presets and the tyre_saturation event."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from latcosim.config import run_config as configuration
from latcosim.exceptions import ConfigError
from latcosim.results.events import VehicleEvents
from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import PSI, VY, BicycleParameters, X, Y
from latcosim.vehicle.presets import PRESETS
from latcosim.vehicle.tyres import GRAVITY, fiala_force, sliding_slip, usage

P = BicycleParameters()
C, LOAD, MU = 80000.0, 4000.0, 0.9


def test_fiala_small_slip_slope_is_the_cornering_stiffness():
    h = 1e-8
    slope = (fiala_force(h, C, MU, LOAD) - fiala_force(-h, C, MU, LOAD)) / (2 * h)
    assert slope == pytest.approx(C, rel=1e-6)


def test_fiala_saturates_at_mu_fz_with_zero_slope():
    alpha_sl = sliding_slip(C, MU, LOAD)
    assert np.tan(alpha_sl) == pytest.approx(3 * MU * LOAD / C)
    assert fiala_force(alpha_sl * (1 - 1e-9), C, MU, LOAD) == pytest.approx(MU * LOAD, rel=1e-6)
    for alpha in (alpha_sl, 0.5, 1.2):
        assert fiala_force(alpha, C, MU, LOAD) == pytest.approx(MU * LOAD)
        assert fiala_force(-alpha, C, MU, LOAD) == pytest.approx(-MU * LOAD)
    h = 1e-5
    below = fiala_force(alpha_sl - h, C, MU, LOAD)
    assert (MU * LOAD - below) / h < 1e-3 * C  # slope ~ 0 at the limit
    alphas = np.linspace(0.0, alpha_sl, 200)
    assert np.all(np.diff(fiala_force(alphas, C, MU, LOAD)) > 0.0)  # monotone up to it


def test_usage_is_one_at_saturation_for_both_models():
    alpha_sl = sliding_slip(C, MU, LOAD)
    force = fiala_force(2 * alpha_sl, C, MU, LOAD)
    assert usage(force, 2 * alpha_sl, C, MU, LOAD, "fiala") == pytest.approx(2.0)
    assert usage(fiala_force(0.01, C, MU, LOAD), 0.01, C, MU, LOAD, "fiala") < 1.0
    linear = C * 0.1
    assert usage(linear, 0.1, C, MU, LOAD, "linear") == pytest.approx(linear / (MU * LOAD))


def _steady(p: BicycleParameters, delta: float, vx: float = 10.0, duration: float = 8.0):
    state = np.zeros((1, 5))
    d, v = np.array([delta]), np.array([vx])
    for _ in range(round(duration / 0.01)):
        state = vehicle.step(state, d, v, 0.01, p)
    return state[0]


@pytest.mark.parametrize("tyres", ["linear", "fiala"])
def test_steady_cornering_matches_the_understeer_closed_form(tyres):
    """Small steer: r = vx delta / (L + K_us vx^2) (linear tyres, and Fiala's small slip)."""
    p = dataclasses.replace(P, tyres=tyres, friction=0.9)
    delta, vx = 0.01, 10.0
    r = _steady(p, delta, vx)[vehicle.R]
    expected = vx * delta / (P.wheelbase + P.understeer_gradient * vx**2)
    assert r == pytest.approx(expected, rel=2e-3 if tyres == "linear" else 1e-2)


@pytest.mark.parametrize("friction", [0.9, 0.5])
def test_fiala_lateral_acceleration_is_friction_limited(friction):
    """The paper's hairpin steer (0.4 rad at 10 m/s): linear tyres give more than mu g,
    Fiala tyres at most mu g (steady: a_y = vx r)."""
    delta, vx = 0.4, 10.0
    linear = _steady(P, delta, vx)
    assert vx * linear[vehicle.R] > 1.2 * GRAVITY
    fiala = _steady(dataclasses.replace(P, tyres="fiala", friction=friction), delta, vx)
    a_y = vx * fiala[vehicle.R]
    assert a_y <= friction * GRAVITY * 1.001
    assert a_y >= 0.85 * friction * GRAVITY
    usage_now = vehicle.tyre_usage(fiala[None], np.array([delta]), np.array([vx]),
                                   dataclasses.replace(P, tyres="fiala", friction=friction))
    assert usage_now[0] >= 1.0


def test_kinematic_model_drives_the_circle_of_radius_l_over_tan_delta():
    p = dataclasses.replace(P, model="kinematic")
    delta, vx = 0.2, 5.0
    state = np.zeros((1, 5))
    points = []
    for _ in range(600):
        state = vehicle.step(state, np.array([delta]), np.array([vx]), 0.01, p)
        # Rear axle position.
        points.append((state[0, X] - p.cg_to_rear_axle * np.cos(state[0, PSI]),
                       state[0, Y] - p.cg_to_rear_axle * np.sin(state[0, PSI])))
    xy = np.array(points)
    # Fit a circle (algebraic least squares): x^2 + y^2 + D x + E y + F = 0.
    design = np.column_stack((xy[:, 0], xy[:, 1], np.ones(len(xy))))
    coef = np.linalg.lstsq(design, -(xy**2).sum(axis=1), rcond=None)[0]
    radius = np.sqrt(coef[0] ** 2 / 4 + coef[1] ** 2 / 4 - coef[2])
    assert radius == pytest.approx(p.wheelbase / np.tan(delta), rel=1e-6)
    assert state[0, VY] == pytest.approx(p.cg_to_rear_axle * vx * np.tan(delta) / p.wheelbase)


def test_general_step_equals_the_written_out_step_for_the_paper_model():
    rng = np.random.default_rng(3)
    state = np.column_stack((rng.normal(size=4), rng.normal(size=4), rng.normal(size=4),
                             0.3 * rng.normal(size=4), 0.2 * rng.normal(size=4)))
    delta, vx = 0.05 * rng.normal(size=4), np.array([2.0, 8.0, 12.0, 30.0])
    np.testing.assert_allclose(vehicle.general_step(state, delta, vx, 0.01, P, 0.3),
                               vehicle.step(state, delta, vx, 0.01, P, 0.3), atol=1e-12)


def test_vehicle_config_validation():
    with pytest.raises(ValueError, match="needs vehicle.friction"):
        BicycleParameters(tyres="fiala")
    with pytest.raises(ValueError, match="vehicle.model"):
        BicycleParameters(model="unicycle")
    with pytest.raises(ValueError, match="friction"):
        BicycleParameters(friction=float("inf"))
    assert P.standard and not BicycleParameters(tyres="fiala", friction=0.9).standard


def test_presets_load_and_explicit_keys_win(tmp_path: Path):
    config = configuration.load({"vehicle": {"preset": "rajamani_sedan", "mass": 1600.0}},
                                tmp_path, require_road=False)
    assert config.vehicle.mass == 1600.0
    assert config.vehicle.cornering_front == 160000.0
    assert config.vehicle.yaw_inertia == 2873.0
    for name, values in PRESETS.items():
        BicycleParameters(**values, preset=name)  # every preset is a valid vehicle
    bmw = PRESETS["commonroad_bmw_320i"]
    # CommonRoad's mu C_S Fz at the static front load.
    front_load = 1093.295 * GRAVITY * 1.422717 / (1.156195 + 1.422717)
    assert bmw["cornering_front"] == pytest.approx(1.0489 * 20.898084 * front_load)
    with pytest.raises(ConfigError, match="unknown vehicle.preset"):
        configuration.load({"vehicle": {"preset": "trabant"}}, tmp_path, require_road=False)


def test_tyre_saturation_events_are_intervals_with_their_peak():
    t = np.arange(10) * 0.01
    log = pd.DataFrame({"t": t, "index": 1, "l": 10 * t, "e_lat": 0.0,
                        "tyre_usage": [0.5, 0.9, 1.0, 1.4, 1.2, 0.8, 0.7, 1.1, 1.0, 0.2]})
    events = VehicleEvents("v1", 3.2, 1.9, 0.01)
    events.feed(log.iloc[:4])
    events.feed(log.iloc[4:])
    rows, _ = events.finish()
    saturation = [r for r in rows if r["kind"] == "tyre_saturation"]
    assert [r["t"] for r in saturation] == [pytest.approx(0.02), pytest.approx(0.07)]
    assert "peak tyre usage 1.40" in saturation[0]["detail"]
    assert "until t = 0.04 s" in saturation[0]["detail"]
    assert "peak tyre usage 1.10" in saturation[1]["detail"]


def test_a_standing_vehicle_uses_no_friction():
    p = dataclasses.replace(P, tyres="fiala", friction=0.9)
    state = np.zeros((2, 5))
    state[1, vehicle.R] = 0.5
    used = vehicle.tyre_usage(state, np.array([0.5, 0.5]), np.array([0.0, 20.0]), p)
    assert used[0] == 0.0 and used[1] > 1.0
