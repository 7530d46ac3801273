"""The paper's bicycle step as numpy code (latcosim.vehicle.bicycle.step before the compiled
kernels, 05efa48): classical RK4 written out on the rows of the state. The reference of
``tests/unit/test_kernels.py`` for ``kernels.bicycle_step``; the parts the kernels did not
replace (parameters, sub-step count, the kinematic blend, poses) are latcosim.vehicle.bicycle's own.
"""

from __future__ import annotations

import numpy as np

from latcosim.vehicle.bicycle import (  # noqa: F401 (front_bumper, sumo_angle: used by the tests)
    FULL_DYNAMIC_SPEED,
    MIN_DYNAMIC_SPEED,
    PSI,
    VY,
    BicycleParameters,
    R,
    X,
    Y,
    _kinematic_step,
    _substeps,
    front_bumper,
    general_step,
    sumo_angle,
)


def step(state: np.ndarray, delta: np.ndarray, vx: np.ndarray, dt: float, p: BicycleParameters,
         steer_rate: np.ndarray | float = 0.0):
    """Advance the state by ``dt`` [s] at constant speed; the steering angle starts at
    ``delta`` [rad] and changes at ``steer_rate`` [rad/s] over the step.

    Classical RK4 (:func:`rk4` of :func:`derivative`) in :func:`substeps` sub-steps, written
    out on the rows of the state: ``X, Y`` do not enter the derivative, so only ``psi, vy, r``
    have intermediate stages; stages 2 and 3 share their steering angle (the middle of the
    sub-step). Below :data:`FULL_DYNAMIC_SPEED` the step of the kinematic model (rolling
    without slip) is blended in, alone below :data:`MIN_DYNAMIC_SPEED`: a standing vehicle
    does not move. Other models than the paper's (``p.standard`` false) take
    :func:`general_step`.
    """
    if not p.standard:
        return general_step(state, delta, vx, dt, p, steer_rate)
    start_state = state
    slowest = float(vx.min()) if len(vx) else MIN_DYNAMIC_SPEED
    n = _substeps(slowest, dt, p)
    h = dt / n
    a, b, cf, cr, m, iz, whole, half, sixth, two, v_min = _constants(p, h)
    v = np.maximum(vx, v_min)
    s = state.T  # rows X, Y, psi, vy, r
    k = np.empty((4, 5, len(vx)))  # the four stages' derivatives
    stage = np.empty((4, 3, len(vx)))  # the four stages' psi, vy, r
    to_middle, to_end = steer_rate * half, steer_rate * whole
    for j in range(n):
        start = delta + steer_rate * (j * h) if j else delta
        middle = start + to_middle
        end = start + to_end
        steering = ((start, np.cos(start)), (middle, np.cos(middle)))
        steering += (steering[1], (end, np.cos(end)))
        # psi, vy, r do not depend on X, Y: their four stages first, then X, Y at once.
        stage[0] = s[PSI:]
        for i, (d, cos_d) in enumerate(steering):
            if i:
                # Stage i: from the start along stage i-1's derivative.
                np.add(s[PSI:], (whole if i == 3 else half) * k[i - 1, PSI:], out=stage[i])
            vy, r = stage[i, 1], stage[i, 2]
            # Tyre forces [N]: front Cf (delta - (vy + a r)/vx) cos(delta), rear Cr (vy - b r)/vx
            # (the rear force is minus this).
            front = cf * (d - (vy + a * r) / v) * cos_d
            rear = cr * ((vy - b * r) / v)
            k[i, PSI] = r
            np.subtract((front - rear) / m, vx * r, out=k[i, VY])
            np.divide(a * front + b * rear, iz, out=k[i, R])
        psi, vy = stage[:, 0], stage[:, 1]
        cos, sin = np.cos(psi), np.sin(psi)
        k[:, X] = vx * cos - vy * sin
        k[:, Y] = vx * sin + vy * cos
        s = s + sixth * (k[0] + two * k[1] + two * k[2] + k[3])
    state = s.T
    if slowest < FULL_DYNAMIC_SPEED:
        slow = vx < FULL_DYNAMIC_SPEED
        rate = np.broadcast_to(steer_rate, delta.shape)[slow]
        kinematic = _kinematic_step(start_state[slow], delta[slow], rate, vx[slow], dt, p)
        w = np.clip((vx[slow] - MIN_DYNAMIC_SPEED) / (FULL_DYNAMIC_SPEED - MIN_DYNAMIC_SPEED),
                    0.0, 1.0)[:, None]
        state[slow] = w * state[slow] + (1.0 - w) * kinematic
    return state


_cached: tuple = (None, None, None)


def _constants(p: BicycleParameters, h: float) -> tuple:
    """``a, b, Cf, Cr, m, Iz, h, h/2, h/6, 2, MIN_DYNAMIC_SPEED`` for sub-steps of ``h`` [s], as
    0-d arrays: numpy combines an array with a 0-d array faster than with a Python float,
    and to the same result. The last parameters' constants are kept."""
    global _cached
    if _cached[0] is not p or _cached[1] != h:
        values = (p.cg_to_front_axle, p.cg_to_rear_axle, p.cornering_front, p.cornering_rear,
                  p.mass, p.yaw_inertia, h, 0.5 * h, h / 6.0, 2.0, MIN_DYNAMIC_SPEED)
        _cached = (p, h, tuple(np.array(value) for value in values))
    return _cached[2]
