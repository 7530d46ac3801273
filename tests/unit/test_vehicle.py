"""Tests of latcosim.vehicle.bicycle: the planar dynamic bicycle model with linear tyres.

Closed forms (derived for this model, front force ``Cf cos(delta) alpha_f``): in steady
cornering with yaw rate r and R := vx / r, the rear axle balances ``Fr = m vx r a / L`` and
the front ``Ff = m vx r b / L``; with ``Fr = Cr (b r - vy) / vx`` this gives

    beta = vy / vx = b / R - m a vx^2 / (Cr L R),
    delta = L / R + m vx^2 / (L R) (b / (Cf cos delta) - a / Cr)
          ~ L / R + K_us vx^2 / R,  K_us = m / L (b / Cf - a / Cr).

With constant steer and speed, (vy, r, psi) obey a linear ODE solved by a matrix exponential.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import PSI, VY, BicycleParameters, R, X, Y

P = BicycleParameters()
M, IZ = P.mass, P.yaw_inertia
CF, CR = P.cornering_front, P.cornering_rear
A, B = P.cg_to_front_axle, P.cg_to_rear_axle
L = A + B


def drive(delta: float, vx: float, duration: float, dt: float = 0.01, state=None):
    """Integrate one vehicle with constant steer and speed; returns the final state."""
    state = np.zeros((1, 5)) if state is None else state.copy()
    for _ in range(round(duration / dt)):
        state = vehicle.step(state, np.array([delta]), np.array([vx]), dt, P)
    return state[0]


def exact_lateral(delta: float, vx: float, t: float) -> np.ndarray:
    """Exact (vy, r, psi) at time t from rest (vy = r = psi = 0), constant delta and vx."""
    c = np.cos(delta)
    cf = CF * c
    system = np.array([
        [-(cf + CR) / (M * vx), (-A * cf + B * CR) / (M * vx) - vx, 0.0, cf * delta / M],
        [-(A * cf - B * CR) / (IZ * vx), -(A**2 * cf + B**2 * CR) / (IZ * vx), 0.0,
         A * cf * delta / IZ],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
    ])
    return (expm(system * t) @ np.array([0.0, 0.0, 0.0, 1.0]))[:3]


def test_table_one_defaults_and_understeer_gradient():
    assert (M, IZ, CF, CR, A, B) == (1896.0, 3803.0, 400000.0, 381900.0, 1.2682, 1.5818)
    assert P.wheelbase == pytest.approx(2.85)
    k_us = M / L * (B / CF - A / CR)
    assert P.understeer_gradient == pytest.approx(k_us, rel=1e-12)
    assert P.understeer_gradient == pytest.approx(4.2159e-4, rel=1e-4)  # understeering
    assert P.cg_to_front_bumper == pytest.approx(A + P.front_overhang)


@pytest.mark.parametrize("vx", [10.0, 20.0, 30.0])
@pytest.mark.parametrize("delta", [0.01, 0.02])
def test_steady_state_cornering_radius(vx, delta):
    final = drive(delta, vx, 4.0)
    earlier = drive(delta, vx, 3.0)
    assert final[R] == pytest.approx(earlier[R], rel=1e-7)  # steady
    radius = vx / final[R]
    linear = (L + P.understeer_gradient * vx**2) / delta
    assert radius == pytest.approx(linear, rel=0.01)
    exact = (L + M * vx**2 / L * (B / (CF * np.cos(delta)) - A / CR)) / delta
    assert radius == pytest.approx(exact, rel=1e-6)
    # Negative control: the understeer term matters at these speeds (1.5 % at 10 m/s).
    assert abs(radius - L / delta) > 0.01 * radius


@pytest.mark.parametrize("vx", [10.0, 20.0, 30.0])
def test_steady_state_sideslip(vx):
    delta = 0.015
    final = drive(delta, vx, 4.0)
    radius = vx / final[R]
    beta = B / radius - M * A * vx**2 / (CR * L * radius)
    assert final[VY] / vx == pytest.approx(beta, rel=0.02)
    assert final[VY] / vx == pytest.approx(beta, rel=1e-6)
    # The slip changes sign at vx = sqrt(b Cr L / (m a)) = 26.8 m/s.
    critical = np.sqrt(B * CR * L / (M * A))
    assert np.sign(final[VY]) == np.sign(critical - vx)


def test_steady_cornering_cg_moves_on_a_circle_of_radius_speed_over_yaw_rate():
    vx, delta, dt = 20.0, 0.02, 0.01
    state = drive(delta, vx, 4.0)[None, :]
    points = []
    for _ in range(3):
        points.append(state[0, [X, Y]].copy())
        state = drive(delta, vx, 1.0, dt, state)[None, :]
    (ax, ay), (bx, by), (cx, cy) = points
    # Circumradius of the three positions.
    ab, bc, ca = np.hypot(ax - bx, ay - by), np.hypot(bx - cx, by - cy), np.hypot(cx - ax, cy - ay)
    area = 0.5 * abs((bx - ax) * (cy - ay) - (cx - ax) * (by - ay))
    radius = ab * bc * ca / (4.0 * area)
    assert radius == pytest.approx(np.hypot(vx, state[0, VY]) / state[0, R], rel=1e-6)


@pytest.mark.parametrize(("vx", "delta"), [(10.0, 0.02), (20.0, -0.01), (3.0, 0.05)])
def test_rk4_matches_the_exact_linear_solution(vx, delta):
    """Constant steer from rest: (vy, r, psi) after 5 s equal the matrix-exponential
    solution (vx = 3 m/s, the lowest purely dynamic speed, needs the sub-steps:
    |lambda| dt = 1.4 with dt = 0.01 s)."""
    final = drive(delta, vx, 5.0)
    exact = exact_lateral(delta, vx, 5.0)
    np.testing.assert_allclose(final[[VY, R, PSI]], exact, rtol=1e-8, atol=1e-12)
    # And in the transient (after 0.05 s), where RK4 with |lambda| h ~ 0.4 has a relative
    # error of order (|lambda| h)^5 / 120 per step, about 1e-4.
    early = drive(delta, vx, 0.05)
    np.testing.assert_allclose(early[[VY, R, PSI]], exact_lateral(delta, vx, 0.05), rtol=1e-3)


def test_halving_dt_changes_the_state_negligibly():
    a = drive(0.02, 10.0, 5.0, dt=0.01)
    b = drive(0.02, 10.0, 5.0, dt=0.005)
    scale = np.array([50.0, 50.0, 1.0, 0.1, 0.1])  # typical magnitude of each component
    assert np.max(np.abs(a - b) / scale) < 1e-6


@pytest.mark.parametrize("vx", [1.0, 2.0, 10.0, 40.0])
def test_substeps_keep_the_tyre_eigenvalue_step_below_one_half(vx):
    dt = 0.01
    n = vehicle.substeps(np.array([vx, 2.0 * vx]), dt, P)
    rate = max((CF + CR) / (M * vx), (A**2 * CF + B**2 * CR) / (IZ * vx))
    assert rate * dt / n <= 0.5
    assert n == 1 or rate * dt / (n - 1) > 0.5  # and no more sub-steps than needed


@pytest.mark.parametrize("psi0", [0.0, 0.7, -2.5])
def test_straight_driving_with_zero_steer(psi0):
    vx, dt, steps = 12.0, 0.01, 300
    state = np.zeros((1, 5))
    state[0, PSI] = psi0
    for _ in range(steps):
        state = vehicle.step(state, np.zeros(1), np.array([vx]), dt, P)
    t = steps * dt
    assert state[0, PSI] == psi0
    assert state[0, VY] == 0.0
    assert state[0, R] == 0.0
    assert state[0, X] == pytest.approx(vx * t * np.cos(psi0), rel=1e-12, abs=1e-9)
    assert state[0, Y] == pytest.approx(vx * t * np.sin(psi0), rel=1e-12, abs=1e-9)
    if psi0 == 0.0:
        assert state[0, Y] == 0.0


def test_vehicles_are_independent_in_a_vectorised_step():
    delta = np.array([0.02, -0.01, 0.0])
    vx = np.array([10.0, 15.0, 20.0])
    together = np.zeros((3, 5))
    for _ in range(100):
        together = vehicle.step(together, delta, vx, 0.01, P)
    for i in range(3):
        alone = drive(delta[i], vx[i], 1.0)
        np.testing.assert_allclose(together[i], alone, rtol=1e-9, atol=1e-12)


def test_kinematic_fallback_below_min_dynamic_speed():
    delta = np.array([0.3, 0.3])
    vx = np.array([0.5, 5.0])
    assert vx[0] < vehicle.MIN_DYNAMIC_SPEED < vx[1]
    state = vehicle.step(np.zeros((2, 5)), delta, vx, 0.01, P)
    r_kin = vx * np.tan(delta) / L
    assert state[0, R] == pytest.approx(r_kin[0], rel=1e-12)
    assert state[0, VY] == pytest.approx(B * r_kin[0], rel=1e-12)  # rear axle without slip
    # The fast vehicle keeps its dynamic state (tyres still building up force after 0.01 s).
    assert state[1, R] < 0.9 * r_kin[1]
    vy, r = vehicle.kinematic_velocities(delta, vx, P)
    np.testing.assert_allclose(r, r_kin)
    np.testing.assert_allclose(vy, B * r_kin)


def test_front_bumper_and_centre_of_gravity_are_inverse():
    rng = np.random.default_rng(1)
    state = np.zeros((20, 5))
    state[:, X] = rng.uniform(-500, 500, 20)
    state[:, Y] = rng.uniform(-500, 500, 20)
    state[:, PSI] = rng.uniform(-10, 10, 20)
    xf, yf = vehicle.front_bumper(state, P)
    np.testing.assert_allclose(np.hypot(xf - state[:, X], yf - state[:, Y]),
                               P.cg_to_front_bumper)
    # The bumper is ahead along the heading.
    ahead = (xf - state[:, X]) * np.cos(state[:, PSI]) + (yf - state[:, Y]) * np.sin(
        state[:, PSI])
    np.testing.assert_allclose(ahead, P.cg_to_front_bumper)
    x, y = vehicle.centre_of_gravity(xf, yf, state[:, PSI], P)
    np.testing.assert_allclose(x, state[:, X], atol=1e-9)
    np.testing.assert_allclose(y, state[:, Y], atol=1e-9)


@pytest.mark.parametrize(("psi", "angle"), [(0.0, 90.0), (np.pi / 2, 0.0), (np.pi, 270.0),
                                            (-np.pi / 2, 180.0), (np.pi / 4, 45.0),
                                            (2 * np.pi + 0.1, 90.0 - np.degrees(0.1))])
def test_sumo_angle(psi, angle):
    assert vehicle.sumo_angle(psi) == pytest.approx(angle, abs=1e-9)
    assert 0.0 <= vehicle.sumo_angle(psi) < 360.0
    back = vehicle.yaw_from_sumo(vehicle.sumo_angle(psi))
    assert np.mod(back - psi + np.pi, 2 * np.pi) - np.pi == pytest.approx(0.0, abs=1e-12)


def test_yaw_from_sumo_cardinal_directions():
    np.testing.assert_allclose(vehicle.yaw_from_sumo([0.0, 90.0, 180.0, 270.0]),
                               [np.pi / 2, 0.0, -np.pi / 2, -np.pi])


@pytest.mark.parametrize(("name", "value"), [
    ("mass", 0.0), ("mass", -1.0), ("mass", float("nan")), ("yaw_inertia", 0.0),
    ("cornering_front", -1.0), ("cornering_rear", 0.0), ("cg_to_front_axle", 0.0),
    ("cg_to_rear_axle", -1.5), ("length", 0.0), ("width", -1.0), ("max_steer", 0.0),
    ("front_overhang", -0.1), ("length", 2.0),
])
def test_bicycle_parameters_reject_invalid_values(name, value):
    with pytest.raises(ValueError, match="vehicle"):
        BicycleParameters(**{name: value})


@pytest.mark.slow
def test_model_blends_smoothly_from_kinematic_to_dynamic():
    """Across the blend band the steady yaw rate changes continuously with speed: from the
    kinematic vx tan(delta)/L below MIN_DYNAMIC_SPEED to the dynamic steady state above
    FULL_DYNAMIC_SPEED, with no jump between neighbouring speeds."""
    delta = 0.05
    speeds = np.linspace(0.5, 4.0, 36)
    r = np.array([drive(delta, v, 4.0)[R] for v in speeds])
    kinematic = speeds * np.tan(delta) / L
    below = speeds < vehicle.MIN_DYNAMIC_SPEED
    np.testing.assert_allclose(r[below], kinematic[below], rtol=1e-9)
    # Steady dynamic yaw rate from the understeer closed form (small delta).
    dynamic = speeds * delta / (L + P.understeer_gradient * speeds**2)
    above = speeds >= vehicle.FULL_DYNAMIC_SPEED
    np.testing.assert_allclose(r[above], dynamic[above], rtol=2e-3)
    # Continuity: neighbouring speeds 0.1 m/s apart differ by at most the local slope.
    assert np.max(np.abs(np.diff(r))) < 1.5 * np.max(np.abs(np.diff(kinematic)))


def test_standing_vehicle_does_not_drift():
    state = np.array([[5.0, -2.0, 0.7, 0.0, 0.0]])
    for _ in range(500):
        state = vehicle.step(state, np.array([0.3]), np.array([0.0]), 0.01, P)
    np.testing.assert_allclose(state[0], [5.0, -2.0, 0.7, 0.0, 0.0], atol=1e-12)


def bicycle_rates(t, y, delta0, steer_rate, vx):
    """The model's equations written out independently of latcosim (state X, Y, psi, vy, r;
    front force Cf (delta - (vy + a r)/vx) cos(delta), rear Cr (b r - vy)/vx)."""
    _, _, psi, vy, r = y
    d = delta0 + steer_rate * t
    front = CF * (d - (vy + A * r) / vx) * np.cos(d)
    rear = CR * (B * r - vy) / vx
    return [vx * np.cos(psi) - vy * np.sin(psi), vx * np.sin(psi) + vy * np.cos(psi), r,
            (front + rear) / M - vx * r, (A * front - B * rear) / IZ]


@pytest.mark.parametrize(("vx", "delta0", "steer_rate"),
                         [(15.0, 0.0, 0.5), (25.0, 0.05, -0.8), (3.0, -0.02, 0.3)])
def test_steering_ramp_matches_a_fine_step_reference(vx, delta0, steer_rate):
    """Steering that changes at ``steer_rate`` within the step: 0.1 s of latcosim's RK4
    (steps of 0.01 s, the angle ramping within each) against an adaptive DOP853 solution of
    the same equations at rtol 1e-12. RK4 on the ramp is O(h^4) per unit time; a stage that
    used a wrong angle within the step (e.g. the last stage at the mid-step angle, an error
    of rate h / 2 = 2.5e-3 rad) is O(h) and shows as a relative error of ~1e-2."""
    from scipy.integrate import solve_ivp

    dt, steps = 0.01, 10
    state = np.zeros((1, 5))
    state[0, PSI] = 0.3
    start = state[0].copy()
    for j in range(steps):
        state = vehicle.step(state, np.array([delta0 + steer_rate * j * dt]), np.array([vx]),
                             dt, P, steer_rate=np.array([steer_rate]))
    reference = solve_ivp(bicycle_rates, (0.0, steps * dt), start, method="DOP853",
                          rtol=1e-12, atol=1e-14, args=(delta0, steer_rate, vx)).y[:, -1]
    # RK4's own error here is below 1e-5 of the values (1e-6 m, 1e-7 rad in pose); a wrong
    # stage angle makes it 1e-2 (1e-4 m, 1e-4 rad).
    scale = np.maximum(np.abs(reference[[VY, R]]), 0.01)
    assert np.max(np.abs(state[0, [VY, R]] - reference[[VY, R]]) / scale) < 1e-3
    np.testing.assert_allclose(state[0, [X, Y, PSI]], reference[[X, Y, PSI]], rtol=0, atol=1e-6)


def test_derivative_is_the_bicycle_model():
    """vehicle.derivative (the model as one readable function) against the equations written
    out above, over random states, steering angles and speeds (the kinematic floor of the
    slip angles, MIN_DYNAMIC_SPEED, included)."""
    rng = np.random.default_rng(3)
    n = 50
    state = np.column_stack((rng.uniform(-100, 100, n), rng.uniform(-100, 100, n),
                             rng.uniform(-4, 4, n), rng.uniform(-2, 2, n),
                             rng.uniform(-1, 1, n)))
    delta, vx = rng.uniform(-0.5, 0.5, n), rng.uniform(0.2, 40.0, n)
    got = vehicle.derivative(state, delta, vx, P)
    for i in range(n):
        v = max(vx[i], vehicle.MIN_DYNAMIC_SPEED)
        _, _, psi, vy, r = state[i]
        front = CF * (delta[i] - (vy + A * r) / v) * np.cos(delta[i])
        rear = CR * (B * r - vy) / v
        expected = [vx[i] * np.cos(psi) - vy * np.sin(psi), vx[i] * np.sin(psi) + vy * np.cos(psi),
                    r, (front + rear) / M - vx[i] * r, (A * front - B * rear) / IZ]
        np.testing.assert_allclose(got[i], expected, rtol=1e-12, atol=1e-12)


def test_rk4_is_fourth_order_and_passes_the_stage_times():
    """y' = -2 y + cos(3 tau) over one step: the error of classical RK4 against the exact
    solution falls 16-fold per halving of the step, and the stages see tau = 0, h/2, h/2, h."""
    def exact(t):  # y(0) = 1
        c = 1.0 - 2.0 / 13.0
        return c * np.exp(-2.0 * t) + (2.0 * np.cos(3.0 * t) + 3.0 * np.sin(3.0 * t)) / 13.0

    errors = []
    for h in (0.2, 0.1, 0.05):
        y = vehicle.rk4(lambda s, tau: -2.0 * s + np.cos(3.0 * tau), np.array([1.0]), h)
        errors.append(abs(y[0] - exact(h)))
    assert 24.0 < errors[0] / errors[1] < 40.0 and 24.0 < errors[1] / errors[2] < 40.0
    taus = []
    vehicle.rk4(lambda s, tau: taus.append(tau) or np.zeros_like(s), np.zeros(1), 0.3)
    assert taus == [0.0, 0.15, 0.15, 0.3]
    # A single step of y' = y is the degree-4 Taylor polynomial of e^h.
    h = 0.1
    assert vehicle.rk4(lambda s, tau: s, np.array([1.0]), h)[0] == pytest.approx(
        1 + h + h**2 / 2 + h**3 / 6 + h**4 / 24, rel=1e-15)


@pytest.mark.parametrize("steer_rate", [0.0, 0.4])
def test_step_is_rk4_of_the_derivative(steer_rate):
    """The written-out step equals RK4 of vehicle.derivative with the steering ramping at
    steer_rate within the step (in sub-steps of dt / substeps)."""
    state = np.array([[1.0, 2.0, 0.4, 0.3, 0.1], [0.0, 0.0, -1.0, -0.2, 0.05]])
    delta, vx, dt = np.array([0.03, -0.05]), np.array([4.0, 25.0]), 0.02
    n = vehicle.substeps(vx, dt, P)
    h, reference = dt / n, state.copy()
    for j in range(n):
        start = delta + steer_rate * j * h
        reference = vehicle.rk4(
            lambda s, tau, start=start: vehicle.derivative(s, start + steer_rate * tau, vx, P),
            reference, h)
    got = vehicle.step(state, delta, vx, dt, P, steer_rate)
    np.testing.assert_allclose(got, reference, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("tyres", ["linear", "fiala"])
@pytest.mark.parametrize("vx", [0.2, 0.8])
def test_kinematic_step_below_the_dynamic_speed_rolls_on_the_exact_circle(vx, tyres):
    """Below MIN_DYNAMIC_SPEED the vehicle rolls without slip, whatever its tyres:
    r = vx tan(delta) / L, vy = b r, so the C.G. moves on a circle; after 2 s of steps its
    pose is the exact pose of constant body velocities (within the midpoint rule's
    O(dt^2))."""
    p = P if tyres == "linear" else dataclasses.replace(P, tyres="fiala", friction=0.9)
    delta, dt, steps = 0.3, 0.01, 200
    state = np.array([[3.0, -1.0, 0.5, 0.0, 0.0]])
    for _ in range(steps):
        state = vehicle.step(state, np.array([delta]), np.array([vx]), dt, p)
    r = vx * np.tan(delta) / L
    vy = B * r
    t, psi0 = steps * dt, 0.5
    psi = psi0 + r * t
    x = 3.0 + (vx * (np.sin(psi) - np.sin(psi0)) + vy * (np.cos(psi) - np.cos(psi0))) / r
    y = -1.0 + (-vx * (np.cos(psi) - np.cos(psi0)) + vy * (np.sin(psi) - np.sin(psi0))) / r
    np.testing.assert_allclose(state[0], [x, y, psi, vy, r], rtol=0, atol=1e-7)


def test_kinematic_step_with_a_steering_ramp_ends_at_the_end_angle():
    """Steering ramping at 0.5 rad/s over a step of 0.1 s at 0.5 m/s: vy and r end at their
    kinematic values for the end angle; the pose moves with the mid-step angle."""
    delta, rate, dt, vx = 0.1, 0.5, 0.1, 0.5
    state = vehicle.step(np.zeros((1, 5)), np.array([delta]), np.array([vx]), dt, P,
                         np.array([rate]))
    end, mid = delta + rate * dt, delta + 0.5 * rate * dt
    r_end, r_mid = vx * np.tan(end) / L, vx * np.tan(mid) / L
    assert state[0, R] == pytest.approx(r_end, rel=1e-12)
    assert state[0, VY] == pytest.approx(B * r_end, rel=1e-12)
    assert state[0, PSI] == pytest.approx(dt * r_mid, rel=1e-12)
    psi_mid = 0.5 * dt * r_mid
    assert state[0, X] == pytest.approx(
        dt * (vx * np.cos(psi_mid) - B * r_mid * np.sin(psi_mid)), rel=1e-12)
    assert state[0, Y] == pytest.approx(
        dt * (vx * np.sin(psi_mid) + B * r_mid * np.cos(psi_mid)), rel=1e-12)


def test_parameter_limits_are_inclusive_and_messages_name_the_key():
    """A zero overhang and a body exactly as long as C.G.-to-front plus overhang are valid;
    beyond them the error names the key and the rule."""
    assert BicycleParameters(front_overhang=0.0).cg_to_front_bumper == pytest.approx(A)
    exact = BicycleParameters(length=A + 0.9, front_overhang=0.9)
    assert exact.length == pytest.approx(exact.cg_to_front_bumper)
    with pytest.raises(ValueError, match=r"^vehicle.front_overhang must not be negative$"):
        BicycleParameters(front_overhang=-0.01)
    with pytest.raises(ValueError, match=r"^vehicle.length must cover cg_to_front_axle \+ "
                                         r"front_overhang$"):
        BicycleParameters(length=A + 0.9 - 1e-6, front_overhang=0.9)
    with pytest.raises(ValueError, match=r"^vehicle.mass must be positive, got 0.0$"):
        BicycleParameters(mass=0.0)


def test_no_vehicles_is_an_empty_step():
    empty = np.zeros((0, 5))
    assert vehicle.substeps(np.zeros(0), 0.01, P) == vehicle.substeps(
        np.array([vehicle.MIN_DYNAMIC_SPEED]), 0.01, P)
    assert vehicle.step(empty, np.zeros(0), np.zeros(0), 0.01, P).shape == (0, 5)


@pytest.mark.parametrize("vx", [1.5, 2.0, 2.5])
def test_blend_band_mixes_the_two_models_linearly(vx):
    """Between MIN_DYNAMIC_SPEED (1 m/s) and FULL_DYNAMIC_SPEED (3 m/s) one step is
    w * dynamic + (1 - w) * kinematic with w = (vx - 1) / 2: the dynamic part from RK4 of
    the derivative (tested above), the kinematic part the midpoint step of rolling without
    slip, written out here."""
    state = np.array([[2.0, 1.0, 0.3, 0.05, 0.02]])
    delta, dt, rate = 0.1, 0.01, 0.2
    n = vehicle.substeps(np.array([vx]), dt, P)
    dynamic = state.copy()
    for j in range(n):
        start = delta + rate * j * dt / n
        dynamic = vehicle.rk4(lambda s, tau, start=start: vehicle.derivative(
            s, np.array([start + rate * tau]), np.array([vx]), P), dynamic, dt / n)
    r_mid = vx * np.tan(delta + 0.5 * dt * rate) / L
    psi_mid = 0.3 + 0.5 * dt * r_mid
    r_end = vx * np.tan(delta + dt * rate) / L
    kinematic = np.array([
        2.0 + dt * (vx * np.cos(psi_mid) - B * r_mid * np.sin(psi_mid)),
        1.0 + dt * (vx * np.sin(psi_mid) + B * r_mid * np.cos(psi_mid)),
        0.3 + dt * r_mid, B * r_end, r_end])
    w = (vx - 1.0) / 2.0
    got = vehicle.step(state, np.array([delta]), np.array([vx]), dt, P, np.array([rate]))
    np.testing.assert_allclose(got[0], w * dynamic[0] + (1 - w) * kinematic, rtol=1e-12,
                               atol=1e-14)
