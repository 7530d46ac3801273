"""The compiled kernels (latcosim/kernels.py) against the numpy code they replaced
(tests/unit/reference): the same results to 1e-12 on the path projection, the bicycle step
and every strategy, output and information channel of the controllers (no SUMO)."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim import kernels
from latcosim.controllers.base import Observation
from latcosim.controllers.feedback_feedforward import FeedbackFeedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.learn_from_predecessor import LearnFromPredecessor
from latcosim.information.channel import ChannelConfig, Information, SensingConfig
from latcosim.road.path import DesiredPath, wrap_angle
from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.tracking import error_rates
from tests.unit.reference import feedback_feedforward as ref_ff
from tests.unit.reference import learn_from_predecessor as ref_lfp
from tests.unit.reference import path as ref_path
from tests.unit.reference import vehicle as ref_vehicle

TOL = 1e-12


def _loop(closed: bool) -> DesiredPath:
    """A test track: an ellipse with a bump (closed) or an S-curve (open)."""
    u = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    if closed:
        x, y = 120.0 * np.cos(u), 60.0 * np.sin(u) + 8.0 * np.sin(3.0 * u)
    else:
        x, y = 60.0 * u, 30.0 * np.sin(u)
    return DesiredPath.from_polyline(x, y, closed)


def _reference(path: DesiredPath) -> ref_path.DesiredPath:
    return ref_path.DesiredPath(path.curve, path.closed)


@pytest.mark.parametrize("closed", [True, False])
def test_path_projection_and_interpolation_match_numpy(closed):
    path = _loop(closed)
    ref = _reference(path)
    rng = np.random.default_rng(3)
    laps = 3.0 if closed else 1.0
    l = rng.uniform(-5.0 if not closed else 0.0, path.length * laps, 500)
    at = ref.at(l)
    px = at.x + rng.normal(0.0, 1.0, l.size)
    py = at.y + rng.normal(0.0, 1.0, l.size)
    hint = l + rng.normal(0.0, 1.0, l.size)
    got, want = path.project(px, py, hint), ref.project(px, py, hint)
    for name in ("l", "e_lat", "heading", "curvature"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0, atol=TOL)
    mine = path.at(l)
    for name in ("x", "y", "heading", "curvature"):
        np.testing.assert_allclose(getattr(mine, name), getattr(at, name), rtol=0, atol=TOL)
    # The packed tracking: projection, heading error and its rates.
    state = np.column_stack((px, py, at.heading + rng.normal(0.0, 0.1, l.size),
                             rng.normal(0.0, 0.3, l.size), rng.normal(0.0, 0.2, l.size)))
    vx = rng.uniform(0.5, 30.0, l.size)
    rows = path.track(state, vx, hint)
    e_heading = wrap_angle(state[:, 2] - want.heading)
    rates = error_rates(want.e_lat, e_heading, want.curvature, vx, state[:, 3], state[:, 4])
    for row, value in ((kernels.OBS_L, want.l), (kernels.OBS_E_LAT, want.e_lat),
                       (kernels.OBS_E_HEADING, e_heading), (kernels.OBS_E_LAT_RATE, rates.e_lat),
                       (kernels.OBS_E_HEADING_RATE, rates.e_heading),
                       (kernels.OBS_L_RATE, rates.l), (kernels.OBS_CURVATURE, want.curvature)):
        np.testing.assert_allclose(rows[row], value, rtol=0, atol=TOL)


def test_bicycle_step_matches_numpy():
    rng = np.random.default_rng(5)
    p = vehicle.BicycleParameters()
    n = 300
    state = np.column_stack((rng.uniform(-100, 100, n), rng.uniform(-100, 100, n),
                             rng.uniform(-4, 4, n), rng.normal(0, 0.5, n), rng.normal(0, 0.3, n)))
    vx = rng.uniform(0.0, 35.0, n)   # low speeds too (fewer sub-steps, blending)
    delta = rng.uniform(-0.5, 0.5, n)
    for rate in (0.0, rng.normal(0.0, 2.0, n)):
        for dt in (0.01, 0.05):
            got = vehicle.step(state, delta, vx, dt, p, rate)
            want = ref_vehicle.step(state, delta, vx, dt, p, rate)
            np.testing.assert_allclose(got, want, rtol=0, atol=TOL)
    fast = vx > 5.0
    got = vehicle.step(state[fast], delta[fast], vx[fast], 0.01, p)
    np.testing.assert_array_equal(got, ref_vehicle.step(state[fast], delta[fast], vx[fast],
                                                        0.01, p))


CASES = [
    ("lfp", "e_lat", Information()),
    ("lfp", "e", Information()),
    ("lfp", "e_lat", Information(v2v=ChannelConfig(delay=0.05, jitter=0.02, loss=0.2,
                                                   rate=20.0))),
    ("lfp", "e", Information(v2v=ChannelConfig(loss=0.3, burst=3.0))),
    ("ff", "e_lat", Information()),
    ("ff", "e_lat", Information(sensing=SensingConfig(position_noise=0.02,
                                                     heading_noise=0.002, range=60.0))),
]


def _gains(strategy: str, output: str) -> ControllerGains:
    if output == "e":
        return ControllerGains(strategy=strategy, output="e", k_lp=(-0.04, -0.1),
                               k_ld=(-0.3, -0.2))
    return ControllerGains(strategy=strategy)


@pytest.mark.slow
@pytest.mark.parametrize("leaders", [6, np.array([1, 0, 0, 1, 0, 0], bool)],
                         ids=["one_platoon", "two_platoons"])
@pytest.mark.parametrize("strategy, output, information", CASES,
                         ids=[f"{s}-{o}-{k}" for k, (s, o, _) in enumerate(CASES)])
def test_controllers_match_numpy_in_a_closed_loop(strategy, output, information, leaders):
    """Both implementations see the same observations for 600 steps (6 s) of a platoon on a
    curved circuit, with a member leaving half-way; their commands and logged columns
    agree to 1e-12."""
    path = _loop(True)
    p = vehicle.BicycleParameters()
    gains = _gains(strategy, output)
    information = Information(v2v=information.v2v, sensing=information.sensing, seed=7,
                              path=path)
    new, old = ((FeedbackFeedforward, ref_ff.FeedbackFeedforward) if strategy == "ff" else
                (LearnFromPredecessor, ref_lfp.LearnFromPredecessor))
    mine, theirs = new(gains, p, leaders, 20.0, information), \
        old(gains, p, leaders, 20.0, information)
    n = 6
    l = 200.0 - 20.0 * np.arange(n)
    at = path.at(l)
    rng = np.random.default_rng(11)
    state = np.column_stack((at.x + rng.normal(0, 0.3, n), at.y + rng.normal(0, 0.3, n),
                             at.heading + rng.normal(0, 0.02, n), np.zeros(n), np.zeros(n)))
    dt, left = 0.01, False
    for k in range(600):
        if k == 300 and not left:
            for c in (mine, theirs):
                c.relink(2)
            state, l = np.delete(state, 2, axis=0), np.delete(l, 2)
            left = True
        vx = np.full(len(l), 10.0) + 0.5 * np.sin(0.01 * k)
        rows = path.track(state, vx, l)
        visible = rng.random(len(l)) > 0.1 if strategy == "ff" else None
        obs = Observation.of_rows(rows, k * dt, visible)
        plain = Observation(**{f: getattr(obs, f) for f in obs.__dataclass_fields__
                               if f != "rows"})
        got, want = mine.steer(obs), theirs.steer(plain)
        np.testing.assert_allclose(got.steer, want.steer, rtol=0, atol=TOL)
        assert set(got.columns) == set(want.columns)
        for name, value in want.columns.items():
            np.testing.assert_allclose(got.columns[name], value, rtol=0, atol=TOL)
        steer = np.clip(got.steer, -p.max_steer, p.max_steer)
        state = vehicle.step(state, steer, vx, dt, p)
        l = rows[kernels.OBS_L]


@pytest.mark.slow
def test_recorded_path_search_from_the_pointer_finds_the_full_searchs_segment():
    """The O(1) search (a few segments from the pointer) and the scan of the whole window
    give the same closest points on noisy recorded paths."""
    from latcosim.information.sensing import RecordedPaths

    rng = np.random.default_rng(2)
    rows = 5
    local, full = RecordedPaths(rows, history_length=100.0), RecordedPaths(rows, history_length=100.0)
    full.local = False
    theta = np.linspace(0.0, 1.5, 4000)
    radius = 80.0 + 10.0 * np.arange(rows)
    for paths in (local, full):
        paths.seed_straight(radius * 1.0, radius * 0.0, np.full(rows, np.pi / 2), 30.0,
                            np.full(rows, 20.0))
    for k in range(1, len(theta)):
        lead = theta[k]
        x, y = radius * np.cos(lead), radius * np.sin(lead)
        psi = lead + np.pi / 2 + rng.normal(0.0, 0.002, rows)
        noise = rng.normal(0.0, 0.01, (2, rows))
        for paths in (local, full):
            paths.record(x + noise[0], y + noise[1], psi)
        back = lead - 20.0 / radius
        fx, fy = (radius + rng.normal(0.0, 0.2, rows)) * np.cos(back), radius * np.sin(back)
        a = local.project_rows(fx, fy, psi)
        b = full.project_rows(fx, fy, psi)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(local.pointer, full.pointer)


def test_the_fused_step_matches_the_numpy_hold_step_and_poses():
    """:func:`latcosim.kernels.advance` (the loop's steps 3-4 in one call) against the
    steering hold, the numpy bicycle step and the pose formulas."""
    rng = np.random.default_rng(8)
    p = vehicle.BicycleParameters()
    n = 50
    state = np.column_stack((rng.uniform(-100, 100, n), rng.uniform(-100, 100, n),
                             rng.uniform(-4, 4, n), rng.normal(0, 0.5, n), rng.normal(0, 0.3, n)))
    vx = rng.uniform(3.0, 35.0, n)
    rows = np.zeros((kernels.OBS_ROWS, n))
    rows[kernels.OBS_E_LAT] = rng.normal(0.0, 2.0, n)
    rows[kernels.OBS_E_HEADING] = rng.normal(0.0, 0.2, n)
    wanted, previous = rng.uniform(-0.7, 0.7, n), rng.uniform(-0.5, 0.5, n)
    limits = np.array([p.max_steer, 3.0, 1.6, p.cg_to_front_bumper, vehicle.MIN_DYNAMIC_SPEED,
                       0.5 * np.pi, 30.0, 10.0])
    off_road = np.zeros(n, bool)
    new, out, wide = np.empty((n, 5)), np.empty((5, n)), np.empty(n, bool)
    sound, fast, slowest = kernels.advance(state, rows, wanted, previous, True, vx, 0.01,
                                           vehicle.vehicle_row(p), limits, off_road, new, out,
                                           wide)
    steer, ramp, poses = out[0], out[1], out[2:]
    clipped = np.clip(wanted, -p.max_steer, p.max_steer)
    end = np.clip(2.0 * clipped - previous, -p.max_steer, p.max_steer)
    np.testing.assert_array_equal(steer, clipped)
    np.testing.assert_allclose(ramp, (end - clipped) / 0.01, rtol=0, atol=TOL)
    want = ref_vehicle.step(state, clipped, vx, 0.01, p, (end - clipped) / 0.01)
    np.testing.assert_allclose(new, want, rtol=0, atol=TOL)
    xf, yf = ref_vehicle.front_bumper(want, p)
    np.testing.assert_allclose(poses[0], xf, rtol=0, atol=TOL)
    np.testing.assert_allclose(poses[1], yf, rtol=0, atol=TOL)
    np.testing.assert_allclose(poses[2], ref_vehicle.sumo_angle(want[:, 2]), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(off_road, np.abs(rows[kernels.OBS_E_LAT]) > 3.0)
    np.testing.assert_array_equal(wide, np.abs(rows[kernels.OBS_E_LAT]) > 1.6)
    assert slowest == vx.min()
    assert fast == bool(np.abs(ramp).max() > 10.0)
    assert sound == bool(np.abs(rows[kernels.OBS_E_HEADING]).max() <= 0.5 * np.pi
                         and (np.abs(want[:, 4]) * np.maximum(vx, 3.0)).max() <= 30.0)
