"""Tests of the control laws (latcosim/controllers/*) without SUMO.

The closed loop mirrors latcosim.cosim.loop.loop step by step: project on the desired path with
the previous arc length as hint, heading error wrapped, exact error rates (written out in
the test), Observation,
steer, clip, bicycle step with the speed held. The steady state on a circle is checked
against the exact steady state of the nonlinear model solved independently.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from scipy.optimize import fsolve

from latcosim import kernels
from latcosim.controllers.base import Observation, feedback, feedforward
from latcosim.controllers.feedback_feedforward import FeedbackFeedforward
from latcosim.controllers.gains import ControllerGains, feedforward_gain
from latcosim.controllers.learn_from_predecessor import LearnFromPredecessor
from latcosim.controllers.registry import STRATEGIES, make_controller
from latcosim.road.path import DesiredPath, wrap_angle
from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import PSI, VY, BicycleParameters, X, Y

P = BicycleParameters()
M, CF, CR = P.mass, P.cornering_front, P.cornering_rear
A, B = P.cg_to_front_axle, P.cg_to_rear_axle
DT = 0.01  # Controller period = SUMO step of the default config [s]
DESIRED_FIELDS = ("l", "e_lat", "e_heading", "e_lat_rate", "e_heading_rate", "l_rate",
                  "curvature")


# -- the feedforward gain --------------------------------------------------------------------
def test_feedforward_gain_table_two():
    k_theta = 0.96
    a, b, m, cf, cr, vx = 1.2682, 1.5818, 1896.0, 400000.0, 381900.0, 10.0
    paper = a + b + m * vx**2 / (a + b) * (b / cf - a / cr + a / cr * k_theta) - b * k_theta
    value = float(feedforward_gain(P, 10.0, k_theta))
    assert value == pytest.approx(paper, rel=1e-12)
    assert round(value, 3) == 1.586


def test_feedforward_gain_from_the_steady_cornering_closed_forms():
    """Zero steady e_lat on curvature kappa needs steer L kappa + K_us vx^2 kappa with
    e_heading = -beta = -(b - m a vx^2 / (Cr L)) kappa, so k_ff = L + K_us vx^2 - k_theta
    (b - m a vx^2 / (Cr L)); vectorised over speed."""
    vx = np.array([5.0, 10.0, 20.0, 30.0])
    k_theta = 0.96
    expected = P.wheelbase + P.understeer_gradient * vx**2 - k_theta * (
        B - M * A * vx**2 / (CR * P.wheelbase))
    np.testing.assert_allclose(feedforward_gain(P, vx, k_theta), expected, rtol=1e-12)


def test_feedforward_uses_the_configured_gain_or_the_speed():
    vx = np.array([10.0, 20.0])
    np.testing.assert_allclose(feedforward(ControllerGains(k_ff=1.59), P, vx), [1.59, 1.59])
    np.testing.assert_allclose(feedforward(ControllerGains(), P, vx),
                               feedforward_gain(P, vx, 0.96))


def test_feedback_signs_and_gains():
    g = ControllerGains(k_p=(0.1, 0.9), k_d=(0.2, 0.05))
    assert feedback(g, 1.0, 0.0, 0.0, 0.0) == pytest.approx(-0.1)  # left of path: steer right
    assert feedback(g, 0.0, 1.0, 0.0, 0.0) == pytest.approx(-0.9)
    assert feedback(g, 0.0, 0.0, 1.0, 0.0) == pytest.approx(-0.2)
    assert feedback(g, 0.0, 0.0, 0.0, 1.0) == pytest.approx(-0.05)


# -- gains validation and registry -----------------------------------------------------------
@pytest.mark.parametrize("kwargs", [
    {"output": "e", "k_lp": (-0.04,), "k_ld": (-0.3, 0.0)},
    {"output": "e", "k_lp": (-0.04, 0.0), "k_ld": (-0.3,)},
    {"output": "e_lat", "k_lp": (-0.04, 0.0)},
    {"output": "y"},
    {"k_p": (0.06,)},
    {"k_d": (0.0, 0.08, 0.0)},
])
def test_controller_gains_validation(kwargs):
    with pytest.raises(ValueError):
        ControllerGains(**kwargs)


NON_NEGATIVE = ("look_ahead", "look_ahead_time", "stanley_gain", "stanley_softening",
                "stanley_yaw_damping", "follower_look_ahead")


@pytest.mark.parametrize(("kwargs", "message"), [
    *[({name: value}, f"controller.{name} must be finite and not negative, got {value}")
      for name in NON_NEGATIVE for value in (-0.5, float("inf"), float("nan"))],
    ({"look_ahead": 0.0, "look_ahead_time": 0.0},
     "controller.look_ahead or controller.look_ahead_time must be positive"),
    ({"follower_gains": (0.1,)}, "controller.follower_gains needs two finite values [k_y, k_psi]"),
    ({"follower_gains": (0.1, 0.2, 0.3)},
     "controller.follower_gains needs two finite values [k_y, k_psi]"),
    ({"follower_gains": (0.1, float("nan"))},
     "controller.follower_gains needs two finite values [k_y, k_psi]"),
    ({"follower_gains": (float("inf"), 0.0)},
     "controller.follower_gains needs two finite values [k_y, k_psi]"),
    ({"leader": "lfp"},
     "controller.leader must be one of ('paper', 'pure_pursuit', 'stanley'), got 'lfp'"),
    ({"output": "y"}, "controller.output must be one of ('e_lat', 'e'), got 'y'"),
    ({"k_p": (0.06,)}, "controller.k_p and controller.k_d need two values [e_lat, e_heading]"),
    ({"k_d": (0.0, 0.08, 0.0)},
     "controller.k_p and controller.k_d need two values [e_lat, e_heading]"),
    ({"k_p": (1000.5, 0.96)}, "controller.k_p[0] must be in [-1000, 1000], got 1000.5"),
    ({"k_p": (0.06, -1001.0)}, "controller.k_p[1] must be in [-1000, 1000], got -1001.0"),
    ({"k_d": (0.0, 2000.0)}, "controller.k_d[1] must be in [-1000, 1000], got 2000.0"),
    ({"k_lp": (-1e4,)}, "controller.k_lp[0] must be in [-1000, 1000], got -10000.0"),
    ({"k_ld": (1e4,)}, "controller.k_ld[0] must be in [-1000, 1000], got 10000.0"),
    ({"k_ff": 1000.5}, "controller.k_ff must be in [-1000, 1000] m, got 1000.5"),
    ({"k_lp": (-0.04, 0.0)}, "controller.k_lp needs 1 value(s) for output 'e_lat'"),
    ({"k_ld": (-0.3, 0.0)}, "controller.k_ld needs 1 value(s) for output 'e_lat'"),
    ({"output": "e", "k_ld": (-0.3, 0.0)}, "controller.k_lp needs 2 value(s) for output 'e'"),
    ({"output": "e", "k_lp": (-0.04, 0.0)}, "controller.k_ld needs 2 value(s) for output 'e'"),
])
def test_controller_gains_errors_say_what_is_wrong(kwargs, message):
    with pytest.raises(ValueError) as raised:
        ControllerGains(**kwargs)
    assert str(raised.value) == message


@pytest.mark.parametrize("kwargs", [
    *[{name: 0.0} for name in NON_NEGATIVE if name not in ("look_ahead", "look_ahead_time")],
    {"look_ahead": 0.0}, {"look_ahead_time": 0.0},
    {"k_p": (1000.0, -1000.0), "k_d": (-1000.0, 1000.0), "k_lp": (1000.0,), "k_ld": (-1000.0,)},
    {"k_ff": -1000.0}, {"k_ff": 0.0}, {"follower_gains": (-5.0, 3.0)},
    {"leader": "pure_pursuit"}, {"leader": "stanley"},
    {"output": "e", "k_lp": (-0.04, 0.0), "k_ld": (-0.3, 0.0)},
])
def test_controller_gains_at_their_limits_are_accepted(kwargs):
    gains = ControllerGains(**kwargs)
    for name, value in kwargs.items():
        assert getattr(gains, name) == value


def test_controller_gains_defaults_are_table_two():
    g = ControllerGains()
    assert (g.k_p, g.k_d, g.k_lp, g.k_ld) == ((0.06, 0.96), (0.0, 0.08), (-0.04,), (-0.3,))
    ControllerGains(output="e", k_lp=(-0.04, 0.0), k_ld=(-0.3, 0.0))  # valid


def test_make_controller():
    assert set(STRATEGIES) == {"ff", "lfp", "pure_pursuit", "stanley", "look_ahead"}
    assert isinstance(make_controller(ControllerGains(strategy="ff"), P, 3, 20.0),
                      FeedbackFeedforward)
    assert isinstance(make_controller(ControllerGains(strategy="lfp"), P, 3, 20.0),
                      LearnFromPredecessor)
    with pytest.raises(ValueError, match="unknown strategy 'pid'"):
        make_controller(ControllerGains(strategy="pid"), P, 3, 20.0)


# -- closed loop on a circle, as cosim.loop does it --------------------------------------------
def observe(path: DesiredPath, state: np.ndarray, l_hint: np.ndarray, vx: np.ndarray,
            t: float):
    """Steps 2 of cosim.loop: projection, errors and rates, the Observation."""
    track = path.project(state[:, X], state[:, Y], l_hint)
    e_heading = wrap_angle(state[:, PSI] - track.heading)
    vy, r = state[:, VY], state[:, vehicle.R]
    # The exact rates, written out here (latcosim.vehicle.tracking has its own test against plane
    # geometry): the closed loop does not lean on the helper it would be checking.
    kappa = track.curvature
    l_rate = (vx * np.cos(e_heading) - vy * np.sin(e_heading)) / (1.0 - kappa * track.e_lat)
    return Observation(
        t=t, x=state[:, X], y=state[:, Y], psi=state[:, PSI], vx=vx, vy=vy, r=r, l=track.l,
        e_lat=track.e_lat, e_heading=e_heading,
        e_lat_rate=vx * np.sin(e_heading) + vy * np.cos(e_heading),
        e_heading_rate=r - kappa * l_rate, l_rate=l_rate, curvature=kappa)


def circle(radius: float) -> DesiredPath:
    n = round(2.0 * np.pi * radius / 0.5)
    angle = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return DesiredPath.from_polyline(radius * np.cos(angle), radius * np.sin(angle), closed=True)


@functools.cache
def leader_on_circle(radius: float, strategy: str, k_ff: float | None, speed: float = 10.0,
                     duration: float = 25.0):
    """A single vehicle on a CCW circle, starting on the path with zero errors.

    Returns arrays over steps: t, e_lat, e_heading, vy, steer.
    """
    path = circle(radius)
    controller = make_controller(ControllerGains(strategy=strategy, k_ff=k_ff), P, 1, 20.0)
    start = path.at(np.array([0.0]))
    state = np.zeros((1, 5))
    state[:, X], state[:, Y], state[:, PSI] = start.x, start.y, start.heading
    l, vx, t = np.array([0.0]), np.array([speed]), 0.0
    log = []
    for _ in range(round(duration / DT)):
        obs = observe(path, state, l, vx, t)
        steer = np.clip(controller.steer(obs).steer, -P.max_steer, P.max_steer)
        log.append((t, obs.e_lat[0], obs.e_heading[0], obs.vy[0], steer[0]))
        l = obs.l
        state = vehicle.step(state, steer, vx, DT, P)
        t += DT
    return tuple(np.array(column) for column in zip(*log))


def exact_steady_state(radius: float, k_ff: float, speed: float = 10.0):
    """Steady (vy, r, e_lat, delta) of the nonlinear bicycle model under the leader's law on a
    circle: the C.G. circles at radius R - e_lat with speed |v|, e_heading = -atan(vy/vx)."""
    g = ControllerGains()
    wheelbase = A + B

    def residual(z):
        vy, r, e_lat, delta = z
        return [
            vy - (B * r - M * speed**2 * r * A / (CR * wheelbase)),  # moment balance, rear
            delta - ((vy + A * r) / speed + M * speed * r * B / (wheelbase * CF * np.cos(delta))),
            delta - (-g.k_p[0] * e_lat + g.k_p[1] * np.arctan(vy / speed) + k_ff / radius),
            r - np.hypot(speed, vy) / (radius - e_lat),
        ]

    return fsolve(residual, [0.1, speed / radius, 0.0, wheelbase / radius], xtol=1e-13)


STEADY = slice(int(15.0 / DT), None)  # t = 15..25 s


@pytest.mark.parametrize("radius", [100.0, 40.0])
def test_leader_has_zero_steady_lateral_error_with_the_feedforward(radius):
    _t, e_lat, _e_heading, vy, steer = leader_on_circle(radius, "ff", None)
    k_ff = float(feedforward_gain(P, 10.0, 0.96))
    assert np.max(np.abs(e_lat[STEADY])) < 1e-3
    # Precisely: the nonlinear steady state (second-order effects, beta^2 and cos delta,
    # leave -5.6e-5 m at R = 100 m and -8.7e-4 m at R = 40 m); 0.2 m path chords add ~1e-4.
    vy_ss, _, e_lat_ss, delta_ss = exact_steady_state(radius, k_ff)
    assert np.mean(e_lat[STEADY]) == pytest.approx(e_lat_ss, abs=1e-4)
    assert np.mean(steer[STEADY]) == pytest.approx(delta_ss, rel=1e-3)
    assert np.mean(vy[STEADY]) == pytest.approx(vy_ss, rel=1e-3)


@pytest.mark.parametrize("radius", [100.0, 40.0])
def test_steady_heading_error_is_minus_the_sideslip(radius):
    _t, _e_lat, e_heading, vy, _steer = leader_on_circle(radius, "ff", None)
    np.testing.assert_allclose(e_heading[STEADY], -np.arctan(vy[STEADY] / 10.0), atol=2e-5)
    beta = B / radius - M * A * 10.0**2 / (CR * (A + B) * radius)  # linear closed form
    assert np.mean(e_heading[STEADY]) == pytest.approx(-beta, rel=0.02)


@pytest.mark.parametrize("radius", [100.0, 40.0])
def test_without_feedforward_the_steady_lateral_error_is_large(radius):
    _t, e_lat, _e_heading, _vy, _steer = leader_on_circle(radius, "ff", 0.0)
    e_ss = np.mean(e_lat[STEADY])
    assert abs(e_ss) > 0.05
    assert np.ptp(e_lat[STEADY]) < 2e-3  # it is a steady state
    # Linear estimate: the missing k_ff kappa must come from -k_elat e_lat.
    k_ff = float(feedforward_gain(P, 10.0, 0.96))
    assert e_ss == pytest.approx(-k_ff / radius / 0.06, rel=0.03)
    assert e_ss == pytest.approx(exact_steady_state(radius, 0.0)[2], abs=2e-4)


def test_ff_and_lfp_leaders_are_the_same_law():
    ff = leader_on_circle(100.0, "ff", None)
    lfp = leader_on_circle(100.0, "lfp", None)
    np.testing.assert_allclose(lfp[4], ff[4], rtol=0, atol=1e-12)


# -- FF followers use only the recorded path -------------------------------------------------
def straight_platoon(offsets, headings, spacing=20.0):
    """States of a platoon on the x axis heading east: leader at x = 0."""
    n = len(offsets)
    state = np.zeros((n, 5))
    state[:, X] = -spacing * np.arange(n)
    state[:, Y] = offsets
    state[:, PSI] = headings
    return state


def test_ff_follower_feedback_on_the_recorded_straight_path():
    """The predecessors drove straight along y = y_pred: a follower offset by d with heading
    error eps (vy = r = 0) steers -k_elat d - k_theta eps (zero recorded curvature)."""
    path = DesiredPath.from_polyline(np.linspace(-200, 400, 601), np.zeros(601), closed=False)
    state = straight_platoon([0.0, 0.3, 0.3 - 0.5], [0.0, 0.0, 0.02])
    controller = FeedbackFeedforward(ControllerGains(strategy="ff"), P, 3, 20.0)
    vx = np.full(3, 10.0)
    obs = observe(path, state, path.locate(state[:, X], state[:, Y]), vx, 0.0)
    cmd = controller.steer(obs)
    np.testing.assert_allclose(cmd.columns["e_lat_ref"][1:], [0.3, -0.5], atol=1e-9)
    np.testing.assert_allclose(cmd.columns["e_heading_ref"][1:], [0.0, 0.02], atol=1e-12)
    np.testing.assert_allclose(cmd.columns["curvature_ref"][1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(cmd.steer[1:], [-0.06 * 0.3, -0.06 * -0.5 - 0.96 * 0.02],
                               atol=1e-9)
    assert np.isnan(cmd.columns["e_lat_ref"][0])
    # The leader follows the desired path (y = 0, on it).
    assert cmd.steer[0] == pytest.approx(0.0, abs=1e-9)


def test_ff_followers_never_read_the_desired_path():
    """Two FF controllers driving the same 3-vehicle platoon; one gets NaN in every
    desired-path field of the followers. The steers must be finite and identical."""
    radius = 100.0
    path = circle(radius)
    l0 = np.array([0.0, -20.0, -40.0]) + path.length
    start = path.at(l0)
    state = np.zeros((3, 5))
    state[:, X], state[:, Y], state[:, PSI] = start.x, start.y, start.heading
    state[1:, Y] += [0.2, -0.3]  # initial errors of the followers
    gains = ControllerGains(strategy="ff")
    real, blind = (FeedbackFeedforward(gains, P, 3, 20.0) for _ in range(2))
    l, vx = l0, np.full(3, 10.0)
    nan = np.full(2, np.nan)
    for k in range(300):
        obs = observe(path, state, l, vx, k * DT)
        hidden = dataclasses.replace(obs, **{
            name: np.concatenate((getattr(obs, name)[:1], nan)) for name in DESIRED_FIELDS})
        a, b = real.steer(obs), blind.steer(hidden)
        assert np.all(np.isfinite(b.steer))
        np.testing.assert_array_equal(b.steer, a.steer)
        l = obs.l
        state = vehicle.step(state, np.clip(a.steer, -P.max_steer, P.max_steer), vx, DT, P)
    # The followers did track something: their reference errors and steers are not trivial.
    assert np.all(np.abs(a.steer[1:]) > 1e-3)


# -- LFP learned term ------------------------------------------------------------------------
def synthetic_obs(l, e_lat, e_heading, l_rate, dlat_dl, dhead_dl, curvature, vx=10.0):
    """An Observation with given desired-path errors and arc-length slopes."""
    n = len(l)
    zeros = np.zeros(n)
    return Observation(
        t=0.0, x=zeros, y=zeros, psi=zeros, vx=np.full(n, vx), vy=zeros, r=zeros,
        l=np.asarray(l, float), e_lat=np.asarray(e_lat, float),
        e_heading=np.asarray(e_heading, float), e_lat_rate=np.asarray(dlat_dl) * l_rate,
        e_heading_rate=np.asarray(dhead_dl) * l_rate, l_rate=np.asarray(l_rate, float),
        curvature=np.asarray(curvature, float))


def leader_signals(l):
    """Leader's e_lat, e_heading, their l-derivatives and the path curvature at l."""
    return (0.1 * np.sin(l / 3.0), 0.02 * np.cos(l / 5.0), 0.1 / 3.0 * np.cos(l / 3.0),
            -0.02 / 5.0 * np.sin(l / 5.0), 0.01 + 0.005 * np.sin(l / 7.0))


@pytest.mark.parametrize(("output", "k_lp", "k_ld"), [
    ("e_lat", (-0.04,), (-0.3,)),
    ("e", (-0.04, -0.5), (-0.3, 0.7)),
])
def test_lfp_learned_term_is_the_predecessors_messages_at_own_arc_length(output, k_lp, k_ld):
    gains = ControllerGains(strategy="lfp", output=output, k_lp=k_lp, k_ld=k_ld)
    controller = LearnFromPredecessor(gains, P, 2, 20.0)
    k_ff = float(feedforward_gain(P, 10.0, 0.96))
    l_rate = 8.0  # d l / dt differs from vx: y' must be the arc-length derivative
    sent_l, sent_u = [], []
    sent_y = [[], []]
    sent_dy = [[], []]
    checked = 0
    for k in range(60):
        l_lead, l_follow = 1.0 + 0.37 * k, 0.25 * k
        lat, head, dlat, dhead, kappa = leader_signals(l_lead)
        f_lat, f_head, f_dlat, f_dhead, f_kappa = 0.05, -0.01, 0.0, 0.0, 0.012
        obs = synthetic_obs([l_lead, l_follow], [lat, f_lat], [head, f_head],
                            [l_rate, l_rate], [dlat, f_dlat], [dhead, f_dhead], [kappa, f_kappa])
        cmd = controller.steer(obs)
        u_l = cmd.columns["u_l"]
        assert u_l[0] == pytest.approx(k_ff * kappa, rel=1e-12)
        # Independent: linear interpolation of what the leader sent in earlier steps.
        covered = len(sent_l) >= 2 and sent_l[0] <= l_follow <= sent_l[-1]
        assert bool(cmd.columns["v2v_valid"][1]) == covered
        if covered:
            expected = np.interp(l_follow, sent_l, sent_u)
            for j in range(len(k_lp)):
                expected += k_lp[j] * np.interp(l_follow, sent_l, sent_y[j])
                expected += k_ld[j] * np.interp(l_follow, sent_l, sent_dy[j])
            assert u_l[1] == pytest.approx(expected, rel=1e-10, abs=1e-14)
            checked += 1
        else:
            assert u_l[1] == pytest.approx(k_ff * f_kappa, rel=1e-12)  # fallback
        fb = feedback(gains, obs.e_lat, obs.e_heading, obs.e_lat_rate, obs.e_heading_rate)
        np.testing.assert_allclose(cmd.steer, fb + u_l, rtol=1e-12)
        sent_l.append(l_lead)
        sent_u.append(u_l[0])
        for j, (y, dy) in enumerate(((lat, dlat), (head, dhead))):
            sent_y[j].append(y)
            sent_dy[j].append(dy)
    assert checked > 50


def test_lfp_vector_output_uses_the_heading_component():
    """With y = e, changing only the leader's heading error changes the follower's u_l by
    K_LP[1] times the change."""
    results = []
    for head in (0.0, 0.03):
        gains = ControllerGains(strategy="lfp", output="e", k_lp=(-0.04, -0.5), k_ld=(-0.3, 0.7))
        controller = LearnFromPredecessor(gains, P, 2, 20.0)
        for k in range(10):
            obs = synthetic_obs([0.5 * k, 0.5 * k - 1.0], [0.1, 0.0], [head, 0.0], [10.0, 10.0],
                                [0.0, 0.0], [0.0, 0.0], [0.02, 0.02])
            cmd = controller.steer(obs)
        results.append(cmd.columns["u_l"][1])
    assert results[1] - results[0] == pytest.approx(-0.5 * 0.03, rel=1e-10)


def test_an_observation_of_packed_rows_has_each_row_in_its_field():
    """``Observation.of_rows`` fills the fields from the rows in their packed order: each
    field is the row its ``OBS_*`` index names, and the observation equals the one built
    field by field."""
    rows = np.arange(kernels.OBS_ROWS * 3, dtype=float).reshape(kernels.OBS_ROWS, 3)
    visible = np.array([True, False, True])
    obs = Observation.of_rows(rows, 2.5, visible)
    names = [f for f in Observation.__dataclass_fields__ if f not in ("t", "visible", "rows")]
    for name in names:
        np.testing.assert_array_equal(getattr(obs, name),
                                      rows[getattr(kernels, f"OBS_{name.upper()}")])
    assert obs.t == 2.5 and obs.visible is visible and obs.packed() is rows
    plain = Observation(2.5, *(rows[getattr(kernels, f"OBS_{n.upper()}")] for n in names),
                        visible, rows)
    assert repr(plain) == repr(obs)
