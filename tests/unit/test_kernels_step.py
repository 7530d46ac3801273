"""The bicycle step's kernels (``bicycle_step``, ``bicycle_step_into``) and the fused step
``advance`` called directly on a few hand-made vehicles, against closed forms and
independent computations (no path, no SUMO):

- a straight-line step (no steering, no slip) moves ``vx dt`` along the heading;
- steady-state cornering: from the steady ``(vy, r)`` of the linear tyres (a 2 x 2 linear
  system solved here) the state stays steady and the C.G. runs along the circular arc;
  for a small steering angle the radius is the feedforward gain's ``L + K_us vx^2``;
- a ramping steering: the textbook RK4 of the model's ODE written out here (steering
  ``delta + rate t`` at the stages' times), the numpy RK4 of tests/unit/reference/vehicle.py,
  and a fine-step integration (20 sub-steps agree with 200 of the textbook's to 1e-6);
- ``advance``: the command clipped and ramped, the step with the ``v_min`` of ``limits[4]``,
  the off-road / wide flags at their exact boundary (strictly farther only), the heading,
  yaw-rate and steering-rate checks on their own limits, the poses ``to_front`` ahead.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels as K
from latcosim.vehicle import bicycle as vehicle
from tests.unit.reference import vehicle as ref_vehicle

VEHICLE = np.array([1.2, 1.6, 8.0e4, 9.0e4, 1500.0, 2500.0])   # a, b, Cf, Cr, m, Iz


def _derivative(state, delta, u, v):
    """d/dt of (X, Y, psi, vy, r) of the paper's model with linear tyres (slip with the
    speed ``v``, kinematics with ``u``)."""
    a, b, cf, cr, m, iz = VEHICLE
    _, _, psi, vy, r = state
    front = cf * (delta - (vy + a * r) / v) * math.cos(delta)
    rear = cr * (vy - b * r) / v
    return np.array([u * math.cos(psi) - vy * math.sin(psi), u * math.sin(psi) + vy * math.cos(psi),
                     r, (front - rear) / m - u * r, (a * front + b * rear) / iz])


def _rk4(state, delta, rate, u, v, dt, n):
    """Classical RK4 in ``n`` sub-steps, the steering ``delta + rate t``."""
    s, h = np.array(state, float), dt / n
    for k in range(n):
        t = k * h
        k1 = _derivative(s, delta + rate * t, u, v)
        k2 = _derivative(s + 0.5 * h * k1, delta + rate * (t + 0.5 * h), u, v)
        k3 = _derivative(s + 0.5 * h * k2, delta + rate * (t + 0.5 * h), u, v)
        k4 = _derivative(s + h * k3, delta + rate * (t + h), u, v)
        s = s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return s


def _steady(delta, u):
    """The steady lateral velocity and yaw rate at steering ``delta`` and speed ``u``:
    d vy/dt = 0 and d r/dt = 0, linear in (vy, r)."""
    a, b, cf, cr, m, _ = VEHICLE
    c = math.cos(delta)
    # front = cf c (delta - (vy + a r)/u), rear = cr (vy - b r)/u
    matrix = np.array([[-(cf * c + cr) / u, -(cf * c * a - cr * b) / u - m * u],
                       [(-a * cf * c + b * cr) / u, -(a * a * cf * c + b * b * cr) / u]])
    vy, r = np.linalg.solve(matrix, [-cf * c * delta, -a * cf * c * delta])
    return vy, r


def _step(state, delta, rate, vx, substeps, dt, v_min=1.0):
    return K.bicycle_step(np.array(state, float), np.array(delta, float),
                          np.array(rate, float), np.array(vx, float), substeps, dt / substeps,
                          v_min, VEHICLE)


def test_a_straight_line_step_moves_vx_dt_along_the_heading():
    psi = np.array([0.0, 0.7, -2.5, math.pi])
    vx = np.array([10.0, 3.0, 25.0, 7.5])
    state = np.column_stack((np.array([1.0, -2.0, 30.0, 0.0]), np.array([5.0, 0.0, -1.0, 2.0]),
                             psi, np.zeros(4), np.zeros(4)))
    for substeps in (1, 3):
        got = _step(state, np.zeros(4), np.zeros(4), vx, substeps, 0.05)
        assert got.shape == (4, 5)
        np.testing.assert_allclose(got[:, 0], state[:, 0] + vx * 0.05 * np.cos(psi), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(got[:, 1], state[:, 1] + vx * 0.05 * np.sin(psi), rtol=0,
                                   atol=1e-12)
        assert got[:, 2].tolist() == psi.tolist()
        assert got[:, 3].tolist() == [0.0] * 4 and got[:, 4].tolist() == [0.0] * 4


@pytest.mark.parametrize("delta, u", [(0.01, 10.0), (0.05, 20.0), (-0.03, 5.0)])
def test_steady_state_cornering_stays_steady_on_the_circle(delta, u):
    vy, r = _steady(delta, u)
    psi0, dt = 0.3, 0.05
    state = [[2.0, -1.0, psi0, vy, r]]
    got = _step(state, [delta], [0.0], [u], 2, dt)[0]
    assert got[3] == pytest.approx(vy, rel=1e-10, abs=1e-13)
    assert got[4] == pytest.approx(r, rel=1e-10)
    assert got[2] == pytest.approx(psi0 + r * dt, rel=1e-13)
    psi1 = psi0 + r * dt
    # X' = u cos psi - vy sin psi with psi = psi0 + r t, integrated exactly.
    x = 2.0 + (u * (math.sin(psi1) - math.sin(psi0)) + vy * (math.cos(psi1) - math.cos(psi0))) / r
    y = -1.0 + (u * (math.cos(psi0) - math.cos(psi1)) + vy * (math.sin(psi1) - math.sin(psi0))) / r
    assert got[0] == pytest.approx(x, abs=1e-10)
    assert got[1] == pytest.approx(y, abs=1e-10)
    # The feedforward gain is this steering over the path curvature r / u (cos delta ~ 1).
    a, b, cf, cr, m, _ = VEHICLE
    k_ff = a + b + m * u * u / (a + b) * (b / cf - a / cr)
    assert delta == pytest.approx(k_ff * r / u, rel=2e-3)


CASES = [  # X, Y, psi, vy, r; delta, rate, vx
    ([0.0, 0.0, 0.0, 0.0, 0.0], 0.05, 2.0, 10.0),
    ([5.0, -3.0, 1.2, 0.3, -0.2], -0.1, -1.5, 25.0),
    ([-40.0, 7.0, -2.9, -0.5, 0.4], 0.3, 4.0, 4.0),
    ([1.0, 1.0, 3.0, 0.1, 0.05], -0.4, 0.5, 33.0),
]


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_a_ramping_steering_is_the_textbook_rk4_and_the_numpy_step(dt):
    p = vehicle.BicycleParameters()
    row = vehicle.vehicle_row(p)
    state = np.array([c[0] for c in CASES])
    delta = np.array([c[1] for c in CASES])
    rate = np.array([c[2] for c in CASES])
    vx = np.array([c[3] for c in CASES])
    n = vehicle._substeps(vx.min(), dt, p)
    got = K.bicycle_step(state, delta, rate, vx, n, dt / n, 1.0, row)
    want = ref_vehicle.step(state, delta, vx, dt, p, rate)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    out = np.full((4, 5), np.nan)
    K.bicycle_step_into(state, delta, rate, vx, n, dt / n, 1.0, row, out)
    assert out.tolist() == got.tolist()
    # The textbook RK4 (with this module's vehicle), more sub-steps than one.
    for j in range(len(vx)):
        mine = _step(state[j:j + 1], delta[j:j + 1], rate[j:j + 1], vx[j:j + 1], 3, dt)[0]
        textbook = _rk4(state[j], delta[j], rate[j], vx[j], vx[j], dt, 3)
        np.testing.assert_allclose(mine, textbook, rtol=1e-12, atol=1e-12)
        # Converged: 20 sub-steps against 200 of the textbook RK4.
        many = _step(state[j:j + 1], delta[j:j + 1], rate[j:j + 1], vx[j:j + 1], 20, dt)[0]
        fine = _rk4(state[j], delta[j], rate[j], vx[j], vx[j], dt, 200)
        np.testing.assert_allclose(many, fine, rtol=0, atol=1e-6)


def test_the_slip_speed_is_at_least_v_min():
    state = [[0.0, 0.0, 0.2, 0.1, 0.05]]
    for u in (0.4, 1.5):
        got = _step(state, [0.1], [1.0], [u], 4, 0.05, v_min=2.0)[0]
        want = _rk4(state[0], 0.1, 1.0, u, 2.0, 0.05, 4)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        other = _rk4(state[0], 0.1, 1.0, u, u, 0.05, 4)
        assert np.abs(got - other).max() > 1e-6


# max_steer, off-road distance, wide distance, C.G. to front bumper, v_min, half_pi,
# lateral-acceleration limit, steering-rate limit: all different.
LIMITS = np.array([0.45, 2.0, 1.0, 2.5, 1.0, 1.5, 30.0, 10.0])


def _advance(state, e_lat, e_heading, wanted, previous, vx, off_road=None, limits=LIMITS,
             has_previous=True, dt=0.02):
    n = len(vx)
    obs = np.zeros((K.OBS_ROWS, n))
    obs[K.OBS_E_LAT], obs[K.OBS_E_HEADING] = e_lat, e_heading
    off_road = np.zeros(n, bool) if off_road is None else np.array(off_road)
    new, out, wide = np.full((n, 5), np.nan), np.full((5, n), np.nan), np.zeros(n, bool)
    sound, fast, slowest = K.advance(np.array(state, float), obs, np.array(wanted, float),
                                     np.array(previous, float), has_previous,
                                     np.array(vx, float), dt, VEHICLE, limits, off_road, new,
                                     out, wide)
    return sound, fast, slowest, new, out, wide, off_road


def _substeps(v, dt):
    a, b, cf, cr, m, iz = VEHICLE
    rate = max((cf + cr) / (m * v), (a * a * cf + b * b * cr) / (iz * v))
    return max(1, math.ceil(rate * dt / 0.5))


def test_advance_holds_the_steering_steps_and_writes_the_poses():
    state = [[0.0, 0.0, 0.1, 0.0, 0.0], [10.0, 2.0, -0.4, 0.2, 0.1], [3.0, -8.0, 2.0, 0.0, 0.0]]
    wanted, previous = [0.6, -0.1, 0.05], [0.3, -0.2, 0.05]
    vx = [1.2, 12.0, 20.0]
    sound, fast, slowest, new, out, _, _ = _advance(state, [0.0] * 3, [0.0] * 3, wanted,
                                                    previous, vx)
    # Clipped to 0.45; the end 2 u - u_prev clipped too; ramp (end - start) / dt.
    steer = [0.45, -0.1, 0.05]
    end = [0.45, 0.0, 0.05]
    assert out[0].tolist() == steer
    np.testing.assert_allclose(out[1], [(e - s) / 0.02 for e, s in zip(end, steer)], rtol=0,
                               atol=1e-12)
    assert slowest == 1.2
    # The slowest (1.2 m/s, above v_min = 1.0) sets the sub-steps of every vehicle.
    n = _substeps(1.2, 0.02)
    for j in range(3):
        want = _rk4(state[j], steer[j], out[1, j], vx[j], max(vx[j], 1.0), 0.02, n)
        np.testing.assert_allclose(new[j], want, rtol=1e-12, atol=1e-12)
        psi = new[j, 2]
        assert out[2, j] == pytest.approx(new[j, 0] + 2.5 * math.cos(psi), abs=1e-12)
        assert out[3, j] == pytest.approx(new[j, 1] + 2.5 * math.sin(psi), abs=1e-12)
        assert out[4, j] == pytest.approx((90.0 - math.degrees(psi)) % 360.0, abs=1e-9)
    assert (sound, fast) == (True, False)     # ramps 0, 5 and 0 rad/s: below 10
    assert out[1, 1] == pytest.approx(5.0)
    # Without a previous command the ramp is zero.
    *_, out, _, _ = _advance(state, [0.0] * 3, [0.0] * 3, wanted, previous, vx,
                             has_previous=False)
    assert out[1].tolist() == [0.0] * 3


def test_advance_flags_off_road_and_wide_only_strictly_beyond_their_distance():
    state = [[0.0, 0.0, 0.0, 0.0, 0.0]] * 6
    e_lat = [2.0, -2.0, 2.0 + 1e-9, 1.0, -1.0 - 1e-9, 0.1]
    _, _, _, _, _, wide, off_road = _advance(state, e_lat, [0.0] * 6, [0.0] * 6, [0.0] * 6,
                                             [10.0] * 6,
                                             off_road=[False, False, False, False, False, True])
    assert off_road.tolist() == [False, False, True, False, False, True]   # it stays set
    assert wide.tolist() == [True, True, True, False, True, False]


def test_advance_checks_each_on_its_own_limit():
    state = [[0.0, 0.0, 0.0, 0.0, 0.0]]
    # |e_heading| above half_pi = 1.5 (below the other limits, 10 and 30).
    assert _advance(state, [0.0], [1.6], [0.0], [0.0], [10.0])[0] is False
    assert _advance(state, [0.0], [-1.5], [0.0], [0.0], [10.0])[0] is True
    # A steering rate of (0.35 - 0.1) / 0.02 = 12.5 rad/s: above 10, below 30.
    sound, fast = _advance(state, [0.0], [0.0], [0.1], [-0.15], [10.0])[:2]
    assert (sound, fast) == (True, True)
    sound, fast = _advance(state, [0.0], [0.0], [0.1], [0.0], [10.0])[:2]   # 5 rad/s
    assert (sound, fast) == (True, False)
    # |r| vx above 30 m/s^2 after the step (r from 2.0 at 20 m/s), below from r = 1.2.
    assert _advance([[0.0, 0.0, 0.0, 0.0, 2.0]], [0.0], [0.0], [0.0], [0.0], [20.0])[0] is False
    assert _advance([[0.0, 0.0, 0.0, 0.0, 1.2]], [0.0], [0.0], [0.0], [0.0], [20.0])[0] is True


def test_poses_are_the_front_bumpers_and_sumos_compass_angles():
    # East (psi 0) is SUMO's 90 deg, north 0, west 270, south 180; clockwise from north.
    state = np.array([[1.0, 2.0, 0.0, 0.3, 0.1], [0.0, 0.0, 0.5 * math.pi, 0.0, 0.0],
                      [-3.0, 4.0, math.pi, 0.0, 0.0], [5.0, 5.0, -0.5 * math.pi, 0.0, 0.0],
                      [0.0, 0.0, 0.25 * math.pi, 0.0, 0.0]])
    out = K.poses(state, 2.0)
    assert out.shape == (3, 5)
    h = math.sqrt(2.0)
    np.testing.assert_allclose(out[0], [3.0, 0.0, -5.0, 5.0, h], atol=1e-12)
    np.testing.assert_allclose(out[1], [2.0, 2.0, 4.0, 3.0, h], atol=1e-12)
    np.testing.assert_allclose(out[2], [90.0, 0.0, 270.0, 180.0, 45.0], atol=1e-12)


def test_substeps_with_the_lateral_mode_the_fastest():
    # A long yaw inertia: (Cf + Cr) / (m v) = 113 / v exceeds (a^2 Cf + b^2 Cr) / (Iz v).
    row = np.array([1.2, 1.6, 8.0e4, 9.0e4, 1500.0, 9000.0])
    for v, dt in ((10.0, 0.05), (2.0, 0.05), (30.0, 0.2)):
        n, slowest = K.substeps_for(np.array([v, v + 5.0]), dt, row, 1.0)
        assert slowest == v
        assert n == max(1, math.ceil(1.7e5 / (1500.0 * v) * dt / 0.5))
