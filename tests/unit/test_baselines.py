"""Baseline control laws (pure pursuit, Stanley, look-ahead following) and their linear
theory, without SUMO: closed forms of the laws, their linearisation against finite
differences of the code, steady states on a circle against time simulations of the bicycle
model, and the look-ahead map's norm against its closed form and python-control."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from latcosim.controllers.base import Observation
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.look_ahead import LookAheadFollower, look_ahead_offset
from latcosim.controllers.pure_pursuit import pure_pursuit_steer
from latcosim.controllers.registry import STRATEGIES, make_controller
from latcosim.controllers.stanley import stanley_steer
from latcosim.information.channel import Information
from latcosim.road.path import DesiredPath, wrap_angle
from latcosim.theory.baselines import (
    analyze_baseline,
    equivalent_gains,
    follower_map,
    pure_pursuit_gain,
)
from latcosim.theory.model import closed_loop, system_norm
from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import PSI, VY, BicycleParameters, X, Y
from latcosim.vehicle.tracking import error_rates

P = BicycleParameters()
A, B, L = P.cg_to_front_axle, P.cg_to_rear_axle, P.wheelbase
G = ControllerGains()
DT = 0.01


def straight(length: float = 400.0) -> DesiredPath:
    x = np.linspace(0.0, length, 801)  # arc length = x
    return DesiredPath.from_polyline(x, np.zeros_like(x), closed=False)


def circle(radius: float) -> DesiredPath:
    n = round(2.0 * np.pi * radius / 0.5)
    angle = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return DesiredPath.from_polyline(radius * np.cos(angle), radius * np.sin(angle), closed=True)


def observe(path, state, l_hint, vx, t=0.0):
    track = path.project(state[:, X], state[:, Y], l_hint)
    e_heading = wrap_angle(state[:, PSI] - track.heading)
    vy, r = state[:, VY], state[:, vehicle.R]
    rates = error_rates(track.e_lat, e_heading, track.curvature, vx, vy, r)
    return Observation(t=t, x=state[:, X], y=state[:, Y], psi=state[:, PSI], vx=vx, vy=vy, r=r,
                       l=track.l, e_lat=track.e_lat, e_heading=e_heading,
                       e_lat_rate=rates.e_lat, e_heading_rate=rates.e_heading, l_rate=rates.l,
                       curvature=track.curvature)


def test_registry_and_config_know_the_new_laws():
    for name in ("pure_pursuit", "stanley", "look_ahead"):
        assert name in STRATEGIES
    with pytest.raises(ValueError, match="desired path"):
        make_controller(ControllerGains(strategy="pure_pursuit"), P, 3, 20.0)
    with pytest.raises(ValueError, match="follower_gains"):
        ControllerGains(follower_gains=(0.1,))
    with pytest.raises(ValueError, match="leader"):
        ControllerGains(leader="bogus")
    with pytest.raises(ValueError, match="stanley_gain"):
        ControllerGains(stanley_gain=float("nan"))


# -- the laws' closed forms ---------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("e_lat", [-0.8, 0.0, 0.3])
def test_pure_pursuit_on_a_straight_path_is_coulters_arc(e_lat):
    path = straight()
    vx = np.array([10.0])
    ld = G.look_ahead + G.look_ahead_time * 10.0
    steer, rho_y = pure_pursuit_steer(path, G, P, np.array([50.0]), np.array([e_lat]),
                                      np.array([0.0]), np.array([50.0]), vx)
    chord2 = (ld + B) ** 2 + e_lat**2
    assert rho_y[0] == pytest.approx(-e_lat, abs=1e-9)
    assert steer[0] == pytest.approx(np.arctan(L * 2.0 * -e_lat / chord2), abs=1e-9)


def test_pure_pursuit_on_its_own_circle_steers_the_kinematic_angle():
    """Rear axle on the circle and tangent to it: Coulter's arc is the circle, gamma = 1/R."""
    radius = 60.0
    path = circle(radius)
    phi = 0.3  # rear axle's polar angle; heading tangent (CCW)
    psi = phi + np.pi / 2.0
    xr, yr = radius * np.cos(phi), radius * np.sin(phi)
    x, y = xr + B * np.cos(psi), yr + B * np.sin(psi)
    l = path.locate(x, y)
    steer, _ = pure_pursuit_steer(path, G, P, np.array([x]), np.array([y]), np.array([psi]),
                                  l, np.array([10.0]))
    assert steer[0] == pytest.approx(np.arctan(L / radius), rel=2e-4)


@pytest.mark.parametrize("e_lat,theta", [(0.5, 0.0), (-0.2, 0.05), (0.0, -0.1)])
def test_stanley_closed_form_on_a_straight_path(e_lat, theta):
    path = straight()
    vx, r = 10.0, 0.2
    steer, e_front = stanley_steer(path, G, P, np.array([10.0]), np.array([e_lat]),
                                   np.array([theta]), np.array([10.0]), np.array([vx]),
                                   np.array([r]))
    e_f = e_lat + A * np.sin(theta)
    assert e_front[0] == pytest.approx(e_f, abs=1e-9)
    expected = (-theta - np.arctan(G.stanley_gain * e_f / (G.stanley_softening + vx))
                - G.stanley_yaw_damping * r)
    assert steer[0] == pytest.approx(expected, abs=1e-9)


def test_look_ahead_offset_closed_form():
    # Predecessor at (20, 1) heading along X; follower at the origin heading 0.1 rad.
    o = look_ahead_offset(np.array([0.0]), np.array([0.0]), np.array([0.1]), np.array([20.0]),
                          np.array([1.0]), np.array([0.0]), 10.0)
    assert o[0] == pytest.approx(10.0 * np.sin(0.1) - 1.0, abs=1e-12)


# -- linearisation: the theory's gains against finite differences of the code -----------------
def _steer_of_errors(strategy, e_lat, theta, path, d_spacing=20.0):
    x = np.array([50.0])
    y, psi = np.array([e_lat]), np.array([theta])
    if strategy == "pure_pursuit":
        return pure_pursuit_steer(path, G, P, x, y, psi, x, np.array([10.0]))[0][0]
    if strategy == "stanley":
        return stanley_steer(path, G, P, x, y, psi, x, np.array([10.0]),
                             np.array([0.0]))[0][0]
    k_y, k_psi = G.follower_gains
    o = look_ahead_offset(x, y, psi, x + d_spacing, np.zeros(1), np.zeros(1),
                          G.follower_look_ahead)
    return (-k_y * o + k_psi * wrap_angle(0.0 - psi))[0]


@pytest.mark.parametrize("strategy", ["pure_pursuit", "stanley", "look_ahead"])
def test_equivalent_gains_are_the_laws_derivatives(strategy):
    path, h = straight(), 1e-6
    k_p = equivalent_gains(strategy, P, G, 10.0).k_p
    d_lat = (_steer_of_errors(strategy, h, 0.0, path) - _steer_of_errors(strategy, -h, 0.0,
                                                                          path)) / (2 * h)
    d_head = (_steer_of_errors(strategy, 0.0, h, path) - _steer_of_errors(strategy, 0.0, -h,
                                                                           path)) / (2 * h)
    assert -d_lat == pytest.approx(k_p[0], rel=1e-5)
    assert -d_head == pytest.approx(k_p[1], rel=1e-5)


def test_pure_pursuit_gain_closed_form():
    ld = G.look_ahead + G.look_ahead_time * 10.0
    assert pure_pursuit_gain(P, G, 10.0) == pytest.approx(2.0 * L / (ld + B) ** 2)


# -- steady states on a circle: linear theory against a time simulation -----------------------
def _single_on_circle(strategy, radius, duration=30.0):
    path = circle(radius)
    gains = ControllerGains(strategy=strategy)
    controller = make_controller(gains, P, 1, 20.0, Information(path=path))
    start = path.at(np.array([0.0]))
    state = np.zeros((1, 5))
    state[:, X], state[:, Y], state[:, PSI] = start.x, start.y, start.heading
    l, vx = np.array([0.0]), np.array([10.0])
    for k in range(round(duration / DT)):
        obs = observe(path, state, l, vx, k * DT)
        steer = np.clip(controller.steer(obs).steer, -P.max_steer, P.max_steer)
        l = obs.l
        state = vehicle.step(state, steer, vx, DT, P)
    return obs


@pytest.mark.parametrize("strategy", ["pure_pursuit", "stanley"])
def test_path_tracker_steady_error_matches_the_linear_theory(strategy):
    radius = 150.0
    obs = _single_on_circle(strategy, radius)
    steady = analyze_baseline(strategy, P, 10.0, G)["steady_error_per_curvature"]
    assert abs(steady["e_lat"]) > 0.5  # the laws have no feedforward: a real offset
    assert obs.e_lat[0] == pytest.approx(steady["e_lat"] / radius, rel=0.03)
    assert obs.e_heading[0] == pytest.approx(steady["e_heading"] / radius, rel=0.03)


def test_look_ahead_corner_cutting_matches_the_linear_theory():
    """A predecessor driven exactly on a circle (zero errors), kept ``spacing`` ahead of its
    follower along the path; the follower's steady offset is the theory's corner-cutting
    term W(0) kappa."""
    radius, spacing, vx = 200.0, 20.0, 10.0
    gains = ControllerGains(strategy="look_ahead", follower_look_ahead=15.0,
                            follower_gains=(0.08, 0.1))
    controller = LookAheadFollower(gains, P, 2, spacing)
    path = circle(radius)
    state = np.zeros((2, 5))
    phi0 = spacing / radius
    for k, phi in enumerate((phi0, 0.0)):
        state[k, X], state[k, Y], state[k, PSI] = (radius * np.cos(phi), radius * np.sin(phi),
                                                   phi + np.pi / 2)
    l, v = path.locate(state[:, X], state[:, Y]), np.full(2, vx)
    for step in range(round(40.0 / DT)):
        obs = observe(path, state, l, v, step * DT)
        steer = controller.steer(obs).steer
        l = obs.l
        follower = vehicle.step(state[1:], steer[1:], v[1:], DT, P)
        phi = phi0 + np.arctan2(follower[0, Y], follower[0, X])
        state[0, X], state[0, Y], state[0, PSI] = (radius * np.cos(phi), radius * np.sin(phi),
                                                   phi + np.pi / 2)
        state[1:] = follower
    corner = analyze_baseline("look_ahead", P, vx, gains, spacing)["cases"]["look_ahead/e"][
        "corner_cutting_per_curvature"]
    assert abs(corner[0] / radius) > 0.1
    assert obs.e_lat[1] == pytest.approx(corner[0] / radius, rel=0.03)
    assert obs.e_heading[1] == pytest.approx(corner[1] / radius, rel=0.05)


# -- the look-ahead map's norm ----------------------------------------------------------------
def test_look_ahead_map_dc_and_norm_closed_form():
    """H(0) = [[1, k_psi/k_y - (D - d)], [0, 0]]: the predecessor's lateral offset is copied,
    its heading error becomes a lateral offset over the line's lever; with the default
    gains ||H|| is its DC value."""
    spacing = 20.0
    k_y, k_psi = G.follower_gains
    loop = closed_loop(P, 10.0, equivalent_gains("look_ahead", P, G, 10.0))
    h = follower_map(loop, G, spacing)
    lever = k_psi / k_y - (spacing - G.follower_look_ahead)
    np.testing.assert_allclose(h.response(np.array([0.0]))[0].real, [[1.0, lever], [0.0, 0.0]],
                               atol=1e-9)
    norm = system_norm(h)
    assert norm.value == pytest.approx(np.hypot(1.0, lever), rel=1e-6)
    result = analyze_baseline("look_ahead", P, 10.0, G, spacing)
    assert result["cases"]["look_ahead/e"]["string_stable"] is False
    assert result["cases"]["look_ahead/e_lat"]["string_stable"] is False


@pytest.mark.slow
def test_look_ahead_map_norm_against_python_control():
    pytest.importorskip("control")
    gains = dataclasses.replace(G, follower_look_ahead=20.0, follower_gains=(0.05, 0.3))
    loop = closed_loop(P, 10.0, equivalent_gains("look_ahead", P, gains, 10.0))
    h = follower_map(loop, gains, 20.0)
    omega = np.logspace(-4, 2, 20000)
    fresp = np.asarray(h.to_control()(1j * omega))  # (outputs, inputs, omega)
    sigma = np.linalg.svd(np.moveaxis(fresp, -1, 0), compute_uv=False)[:, 0]
    assert system_norm(h).value == pytest.approx(sigma.max(), rel=1e-4)
    assert system_norm(h).value > 1.0


@pytest.mark.parametrize("strategy", ["pure_pursuit", "stanley"])
def test_path_trackers_have_no_predecessor_map(strategy):
    result = analyze_baseline(strategy, P, 10.0, G)
    assert result["closed_loop"]["stable"]
    for case in result["cases"].values():
        assert case["predecessor_map"] == "none"
        assert case["hinf"] is None and case["string_stable"] is None


# -- the chain: groups of platoons and re-linking ---------------------------------------------
def test_look_ahead_follower_chain_with_two_platoons_and_relink():
    path = straight()
    leaders = np.array([True, False, False, True, False])
    controller = make_controller(ControllerGains(strategy="look_ahead"), P, leaders, 20.0,
                                 Information(path=path))
    x = np.array([100.0, 80.0, 60.0, 20.0, 0.0])
    state = np.zeros((5, 5))
    state[:, X] = x
    state[:, Y] = [0.0, 0.0, 0.0, 0.5, 0.0]  # platoon 2's leader off the path
    obs = observe(path, state, x, np.full(5, 10.0))
    command = controller.steer(obs)
    # Vehicle 2 (first of the 1st platoon's followers) steers on vehicle 1; 5 on 4 (offset).
    assert np.isnan(command.columns["e_look_ahead"][[0, 3]]).all()
    np.testing.assert_allclose(command.columns["e_look_ahead"][[1, 2]], 0.0, atol=1e-12)
    assert command.columns["e_look_ahead"][4] == pytest.approx(-0.5)
    assert command.steer[4] == pytest.approx(0.1 * 0.5)
    # Vehicle 4 (platoon 2's leader) leaves: 5 leads; vehicle 2 leaves: 3 follows 1.
    controller.relink(3)
    controller.relink(1)
    keep = [0, 2, 4]
    obs = observe(path, state[keep], x[keep], np.full(3, 10.0))
    command = controller.steer(obs)
    assert np.isnan(command.columns["e_look_ahead"][[0, 2]]).all()
    assert command.columns["e_look_ahead"][1] == pytest.approx(0.0, abs=1e-12)


def test_look_ahead_map_is_rank_one_so_its_powers_scale_with_its_trace():
    loop = closed_loop(P, 10.0, equivalent_gains("look_ahead", P, G, 10.0))
    h = follower_map(loop, G, 20.0).response(np.array([0.03, 0.3, 3.0]))
    trace = np.trace(h, axis1=1, axis2=2)
    np.testing.assert_allclose(h @ h, trace[:, None, None] * h, atol=1e-12)
    growth = analyze_baseline("look_ahead", P, 10.0, G)["cases"]["look_ahead/e"]["growth_factor"]
    assert growth >= np.abs(trace).max() - 1e-12 and growth >= 1.0 - 1e-9


def test_analyze_command_covers_the_baselines(capsys, tmp_path):
    import json

    from latcosim.cli import main

    assert main(["analyze", "--strategy", "look_ahead", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["cases"]["look_ahead/e"]["string_stable"] is False
    assert result["closed_loop"]["stable"] is True
    assert main(["analyze", "--strategy", "stanley"]) == 0
    assert "no predecessor-to-follower map" in capsys.readouterr().out
    assert main(["analyze", "--strategy", "pure_pursuit", "--bode", str(tmp_path / "b.png")]) == 2
    assert "--bode" in capsys.readouterr().err
