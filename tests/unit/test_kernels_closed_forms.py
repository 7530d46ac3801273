"""The small kernels of latcosim/kernels.py against closed forms and plain-Python models
(no SUMO): angle wrapping and numpy's modulo, floor division, the error rates on a straight
and on a circle, the feedforward gain of the paper, the steering hold, the sub-step count,
the divergence checks, the junction-map look-up, the ring-buffer append and the poses.

Expected values come from the formulas of the model (written out here) or from numpy's own
functions (``np.mod``, ``np.clip``), never from latcosim.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels

PI = math.pi


@pytest.mark.parametrize("b", [360.0, 2.0 * PI, -3.0, 0.7])
def test_mod_is_numpys_modulo_with_the_sign_of_the_divisor(b):
    a = np.array([-720.0, -360.0, -5.5, -1e-300, -0.0, 0.0, 1e-300, 5.5, 359.9, 360.0,
                  725.25, 3.0, -3.0, 2.1, -2.1])
    for x in a:
        got, want = kernels._mod(float(x), b), float(np.mod(x, b))
        assert got == want, (x, b)
        assert math.copysign(1.0, got) == math.copysign(1.0, want), (x, b)


@pytest.mark.parametrize("angle, wrapped", [
    (0.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (PI, PI), (-PI, PI), (3.0 * PI, PI),
    (-3.0 * PI, PI), (2.0 * PI, 0.0), (-2.0 * PI, 0.0), (7.0, 7.0 - 2.0 * PI),
    (-7.0, -7.0 + 2.0 * PI), (PI + 0.5, -PI + 0.5), (-PI - 0.5, PI - 0.5),
])
def test_wrap_gives_the_angle_in_minus_pi_to_pi(angle, wrapped):
    assert kernels.wrap(angle) == pytest.approx(wrapped, abs=1e-12)
    assert -PI < kernels.wrap(angle) <= PI


@pytest.mark.parametrize("i", [-9, -8, -7, -1, 0, 1, 7, 8, 9, 23])
def test_floor_div_is_pythons(i):
    assert tuple(kernels._floor_div(i, 8)) == (i // 8, i % 8)


def _error_rates(*rows):
    """``kernels._rates`` (the error rates of one vehicle, inlined into ``track`` and
    ``ff_steer``) per vehicle: rows ``(d e_lat/dt, d e_heading/dt, dl/dt)``."""
    return np.array([kernels._rates(*map(float, column)) for column in zip(*rows)]).T


def test_error_rates_on_a_straight_and_on_a_circle():
    # Straight (kappa = 0): d e_lat/dt = vx sin + vy cos, dl/dt = vx cos - vy sin,
    # d e_heading/dt = r.
    e_heading = np.array([0.0, 0.3, -0.2])
    vx, vy, r = np.array([10.0, 8.0, 20.0]), np.array([0.0, 0.5, -0.4]), np.array([0.1, -0.2,
                                                                                  0.05])
    zero = np.zeros(3)
    out = _error_rates(np.array([0.0, 1.0, -2.0]), e_heading, zero, vx, vy, r)
    np.testing.assert_allclose(out[0], vx * np.sin(e_heading) + vy * np.cos(e_heading),
                               rtol=1e-14)
    np.testing.assert_allclose(out[1], r, rtol=1e-14)
    np.testing.assert_allclose(out[2], vx * np.cos(e_heading) - vy * np.sin(e_heading),
                               rtol=1e-14)
    # On a circle of radius R, driving along it at offset e (left positive): the point on
    # the path moves at vx R / (R - e); driving it exactly (r = vx / (R - e)) keeps
    # e_heading constant.
    radius, e = 50.0, np.array([0.0, 2.0, -3.0])
    kappa = np.full(3, 1.0 / radius)
    r = vx / (radius - e)
    out = _error_rates(e, zero, kappa, vx, zero, r)
    np.testing.assert_allclose(out[0], 0.0, atol=1e-14)
    np.testing.assert_allclose(out[2], vx * radius / (radius - e), rtol=1e-14)
    np.testing.assert_allclose(out[1], 0.0, atol=1e-14)


VEHICLE = np.array([1.2, 1.6, 8.0e4, 9.0e4, 1500.0, 2500.0])   # a, b, Cf, Cr, m, Iz


@pytest.mark.parametrize("vx", [0.0, 5.0, 10.0, 30.0])
def test_feedforward_gain_is_the_understeer_closed_form(vx):
    a, b, cf, cr, m, _ = VEHICLE
    length = a + b
    # k_theta = 0: the wheelbase plus the understeer gradient m/L (b/Cf - a/Cr) times vx^2.
    want = length + m / length * (b / cf - a / cr) * vx**2
    got = kernels._k_ff(VEHICLE, vx, 0.0)
    assert got == pytest.approx(want, rel=1e-13)
    # k_theta = 1: the rear axle's term a/Cr cancels, and b leaves the static part.
    want = a + m / length * (b / cf) * vx**2
    got = kernels._k_ff(VEHICLE, vx, 1.0)
    assert got == pytest.approx(want, rel=1e-13)
    # (A finite k_ff is taken as given: tests/unit/test_kernels_laws.py.)


def test_steering_hold_clips_and_ramps_towards_the_extrapolated_command():
    command = np.array([0.1, 0.9, -0.9, 0.2, -0.3])
    previous = np.array([0.0, 0.4, -0.4, 0.5, -0.3])
    max_steer, dt = 0.5, 0.02
    steer, ramp = kernels.steer_hold(command, previous, False, max_steer, dt)
    assert steer.tolist() == np.clip(command, -0.5, 0.5).tolist()
    assert ramp.tolist() == [0.0] * 5
    steer, ramp = kernels.steer_hold(command, previous, True, max_steer, dt)
    # The end of the step: the last two commands extrapolated (2 u_k - u_k-1), clipped.
    end = np.array([0.2, 0.5, -0.5, -0.1, -0.3])
    np.testing.assert_allclose(ramp, (end - steer) / dt, rtol=0, atol=1e-12)
    # Exactly at the limit: kept.
    steer, ramp = kernels.steer_hold(np.array([0.5, -0.5]), np.array([0.5, -0.5]), True, 0.5,
                                     dt)
    assert steer.tolist() == [0.5, -0.5] and ramp.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("speeds", [[10.0], [30.0, 4.0, 12.0], [0.5, 20.0], [2.0]])
@pytest.mark.parametrize("dt", [0.01, 0.05, 0.2])
def test_substeps_keep_the_tyre_eigenvalue_times_h_below_a_half(speeds, dt):
    a, b, cf, cr, m, iz = VEHICLE
    vx = np.array(speeds)
    n, slowest = kernels.substeps_for(vx, dt, VEHICLE, 1.0)
    assert slowest == min(speeds)
    v = max(min(speeds), 1.0)
    rate = max((cf + cr) / (m * v), (a * a * cf + b * b * cr) / (iz * v))
    assert n >= 1 and rate * dt / n <= 0.5
    assert n == 1 or rate * dt / (n - 1) > 0.5    # the fewest that do


def test_substeps_without_vehicles_use_the_minimum_speed():
    n, slowest = kernels.substeps_for(np.zeros(0), 0.05, VEHICLE, 2.0)
    a, b, cf, cr, m, iz = VEHICLE
    rate = max((cf + cr) / (m * 2.0), (a * a * cf + b * b * cr) / (iz * 2.0))
    assert slowest == 2.0 and n == math.ceil(rate * 0.05 / 0.5)


def _divergence(state, e_heading, vx, ramp):
    return kernels.divergence(np.array(state, float), np.array(e_heading, float),
                              np.array(vx, float), np.array(ramp, float), 1.5, 4.0, 2.0)


def test_divergence_flags_each_check_and_its_boundary():
    ok = [[1.0, 2.0, 0.1, 0.0, 0.1]]
    assert tuple(_divergence(ok, [0.2], [10.0], [0.5])) == (True, False)
    assert tuple(_divergence(ok + ok, [0.2, 1.5], [10.0, 10.0], [0.5, 2.0])) == (True, False)
    assert tuple(_divergence(ok + ok, [0.2, 1.51], [10.0, 10.0], [0.5, 0.0])) == (False, False)
    assert tuple(_divergence(ok + ok, [0.2, -1.51], [10.0, 10.0], [0.5, 0.0])) == (False, False)
    assert _divergence(ok, [0.2], [10.0], [-2.01])[1] is True
    assert _divergence(ok, [0.2], [10.0], [2.01])[1] is True
    # |r| max(vx, 3): 0.4 * 10 = 4 is the limit; below 3 m/s the speed counts as 3.
    fast_yaw = [[1.0, 2.0, 0.1, 0.0, 0.4]]
    assert _divergence(fast_yaw, [0.0], [10.0], [0.0])[0] is True
    assert _divergence(fast_yaw, [0.0], [10.01], [0.0])[0] is False
    for vx in (0.0, 1.0, 2.9):   # 1.33 * 3 = 3.99, 1.34 * 3 = 4.02
        assert _divergence([[0.0, 0.0, 0.0, 0.0, -1.33]], [0.0], [vx], [0.0])[0] is True
        assert _divergence([[0.0, 0.0, 0.0, 0.0, -1.34]], [0.0], [vx], [0.0])[0] is False
    # A state that is not finite, in any column or vehicle.
    for c in range(5):
        for bad in (math.nan, math.inf, -math.inf):
            state = np.array(ok + ok)
            state[1, c] = bad
            assert _divergence(state, [0.0, 0.0], [10.0, 10.0], [0.0, 0.0])[0] is False
    assert tuple(_divergence(np.zeros((0, 5)), [], [], [])) == (True, False)


def _route_match(l, closed, junctions, wide, out):
    """The junction-map part of route_match: front bumper 1 m ahead, samples 2 m apart, no
    node exits (and so no speeds)."""
    kernels.route_match(l, 1.0, 2.0, closed, junctions, wide, np.zeros(0), np.zeros(0), 0.01,
                        10.0, 0.0, out)


def test_route_match_looks_up_the_front_bumper_on_a_circuit_and_an_open_path():
    junctions = np.array([False, True, False, False, True])   # samples 2 m apart
    l = np.array([-3.5, 0.0, 0.5, 2.9, 6.0, 8.5, 9.9, 10.1, 13.0, 21.0])
    out = np.empty(l.size, bool)
    _route_match(l, True, junctions, np.zeros(0, bool), out)
    # front at l + 1, sample floor(front / 2) wrapped on the 5 samples of a lap.
    want = [junctions[math.floor((x + 1.0) / 2.0) % 5] for x in l]
    assert out.tolist() == want
    _route_match(l, False, junctions, np.zeros(0, bool), out)
    want = [junctions[min(max(math.floor((x + 1.0) / 2.0), 0), 4)] for x in l]
    assert out.tolist() == want
    wide = np.zeros(l.size, bool)
    wide[[0, 2]] = True
    _route_match(l, False, junctions, wide, out)
    want[0] = want[2] = True
    assert out.tolist() == want
    # One vehicle, far off the path on a stretch without junctions.
    one = np.empty(1, bool)
    _route_match(np.array([5.0]), False, junctions, np.ones(1, bool), one)
    assert one.tolist() == [True]


def test_append_rows_is_a_ring_buffer_per_row():
    capacity, rows = 4, 3
    values = np.zeros((capacity, rows, 2))
    count = np.zeros(rows, np.int64)
    newest = np.zeros((rows, 2))
    model = [[] for _ in range(rows)]
    masks = [[True, False, True], [True, True, False], [False, False, False], [True, True, True],
             [True, False, True], [True, False, True], [False, True, True]]
    for k, mask in enumerate(masks):
        sample = np.array([[10.0 * k + j, -k - 0.5 * j] for j in range(rows)])
        fewest, most = kernels.append_rows(values, count, newest, np.array(mask), sample)
        for j in range(rows):
            if mask[j]:
                model[j].append(sample[j].tolist())
        assert (fewest, most) == (min(map(len, model)), max(map(len, model)))
        for j in range(rows):
            assert count[j] == len(model[j])
            if model[j]:
                assert newest[j].tolist() == model[j][-1]
            for i, kept in enumerate(model[j][-capacity:]):
                sample_number = len(model[j]) - min(len(model[j]), capacity) + i
                assert values[sample_number % capacity, j].tolist() == kept
    empty = np.zeros(0, np.int64)
    assert tuple(kernels.append_rows(np.zeros((4, 0, 2)), empty, np.zeros((0, 2)),
                                     np.zeros(0, bool), np.zeros((0, 2)))) == (0, 0)


@pytest.mark.parametrize("psi, angle", [(0.0, 90.0), (PI / 2, 0.0), (PI, 270.0),
                                        (-PI / 2, 180.0), (3 * PI / 4, 315.0),
                                        (2 * PI + 0.1, 90.0 - math.degrees(0.1))])
def test_poses_are_the_front_bumper_and_sumos_compass_angle(psi, angle):
    state = np.array([[3.0, -4.0, psi, 0.7, 0.1], [0.0, 0.0, psi, 0.0, 0.0]])
    out = kernels.poses(state, 2.5)
    np.testing.assert_allclose(out[0], [3.0 + 2.5 * math.cos(psi), 2.5 * math.cos(psi)],
                               atol=1e-12)
    np.testing.assert_allclose(out[1], [-4.0 + 2.5 * math.sin(psi), 2.5 * math.sin(psi)],
                               atol=1e-12)
    np.testing.assert_allclose(out[2], [angle % 360.0] * 2, atol=1e-9)
    assert (out[2] >= 0.0).all() and (out[2] < 360.0).all()
