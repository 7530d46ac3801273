"""Planar dynamic bicycle model with linear tyres, vectorised over vehicles.

State per vehicle, in the global frame of the SUMO network:
``X, Y`` position of the centre of gravity [m], ``psi`` yaw angle [rad, counter-clockwise from
X], ``vy`` lateral velocity in the body frame [m/s, left positive], ``r`` yaw rate [rad/s].
The longitudinal body speed ``vx`` [m/s] is an input, taken from SUMO every step; the input
``delta`` is the front steering angle [rad, left positive].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

X, Y, PSI, VY, R = range(5)


@dataclass(frozen=True)
class BicycleParameters:
    """Vehicle parameters; defaults are the paper's Table I (Lincoln MKZ).

    Attributes
    ----------
    mass : float
        m [kg].
    yaw_inertia : float
        Iz [kg m^2].
    cornering_front, cornering_rear : float
        Cf, Cr: cornering stiffness of the front / rear axle (both tyres) [N/rad].
    cg_to_front_axle, cg_to_rear_axle : float
        a, b: distance of the front / rear axle from the C.G. [m].
    front_overhang : float
        Front bumper ahead of the front axle [m] (SUMO positions the front bumper).
    length, width : float
        Body size for SUMO [m].
    max_steer : float
        Steering angle limit [rad].
    """

    mass: float = 1896.0
    yaw_inertia: float = 3803.0
    cornering_front: float = 400000.0
    cornering_rear: float = 381900.0
    cg_to_front_axle: float = 1.2682
    cg_to_rear_axle: float = 1.5818
    front_overhang: float = 0.9
    length: float = 4.9
    width: float = 1.9
    max_steer: float = 0.6

    def __post_init__(self):
        for name in ("mass", "yaw_inertia", "cornering_front", "cornering_rear",
                     "cg_to_front_axle", "cg_to_rear_axle", "length", "width", "max_steer"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"vehicle.{name} must be positive, got {getattr(self, name)}")
        if self.front_overhang < 0.0:
            raise ValueError("vehicle.front_overhang must not be negative")
        if self.cg_to_front_axle + self.front_overhang > self.length:
            raise ValueError("vehicle.length must cover cg_to_front_axle + front_overhang")

    @property
    def wheelbase(self) -> float:
        """a + b [m]."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def cg_to_front_bumper(self) -> float:
        """Distance from the C.G. to the front bumper [m]."""
        return self.cg_to_front_axle + self.front_overhang

    @property
    def understeer_gradient(self) -> float:
        """K_us = m/L (b/Cf - a/Cr) [rad/(m/s^2)]: steady steer = L/R + K_us * vx^2/R."""
        p = self
        return p.mass / p.wheelbase * (
            p.cg_to_rear_axle / p.cornering_front - p.cg_to_front_axle / p.cornering_rear
        )


MIN_DYNAMIC_SPEED = 1.0
"""Below this speed [m/s] the tyre slip angles are ill-defined; the kinematic model is used."""

FULL_DYNAMIC_SPEED = 3.0
"""From this speed [m/s] up the dynamic model alone is used; between MIN_DYNAMIC_SPEED and
here the lateral velocity and yaw rate blend linearly from kinematic to dynamic, so a vehicle
slowing for a red light changes model without a jump."""


def derivative(state: np.ndarray, delta: np.ndarray, vx: np.ndarray, p: BicycleParameters):
    """Time derivative of the state (n x 5) for steering ``delta`` and speed ``vx`` (n,)."""
    psi, vy, r = state[:, PSI], state[:, VY], state[:, R]
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    v = np.maximum(vx, MIN_DYNAMIC_SPEED)
    force_front = p.cornering_front * (delta - (vy + a * r) / v) * np.cos(delta)
    force_rear = p.cornering_rear * (-(vy - b * r) / v)
    cos, sin = np.cos(psi), np.sin(psi)
    out = np.empty_like(state)
    out[:, X] = vx * cos - vy * sin
    out[:, Y] = vx * sin + vy * cos
    out[:, PSI] = r
    out[:, VY] = (force_front + force_rear) / p.mass - vx * r
    out[:, R] = (a * force_front - b * force_rear) / p.yaw_inertia
    return out


def rk4(func, state: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``d state/dt = func(state, tau)``, ``tau`` the time
    since the start of the step [s]."""
    k1 = func(state, 0.0)
    k2 = func(state + 0.5 * dt * k1, 0.5 * dt)
    k3 = func(state + 0.5 * dt * k2, 0.5 * dt)
    k4 = func(state + dt * k3, dt)
    return state + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def substeps(vx: np.ndarray, dt: float, p: BicycleParameters) -> int:
    """Number of RK4 sub-steps keeping ``|lambda| dt`` of the tyre dynamics below 0.5."""
    v = max(float(np.min(vx)) if len(vx) else MIN_DYNAMIC_SPEED, MIN_DYNAMIC_SPEED)
    rate = max(
        (p.cornering_front + p.cornering_rear) / (p.mass * v),
        (p.cg_to_front_axle**2 * p.cornering_front + p.cg_to_rear_axle**2 * p.cornering_rear)
        / (p.yaw_inertia * v),
    )
    return max(1, int(np.ceil(rate * dt / 0.5)))


def kinematic_velocities(delta: np.ndarray, vx: np.ndarray, p: BicycleParameters):
    """Lateral velocity and yaw rate of rolling without slip: ``(vy, r)`` [m/s, rad/s]."""
    r = vx * np.tan(delta) / p.wheelbase
    return p.cg_to_rear_axle * r, r


def step(state: np.ndarray, delta: np.ndarray, vx: np.ndarray, dt: float, p: BicycleParameters,
         steer_rate: np.ndarray | float = 0.0):
    """Advance the state by ``dt`` [s] at constant speed; the steering angle starts at
    ``delta`` [rad] and changes at ``steer_rate`` [rad/s] over the step.

    Below :data:`FULL_DYNAMIC_SPEED` the step of the kinematic model (rolling without slip)
    is blended in, alone below :data:`MIN_DYNAMIC_SPEED`: a standing vehicle does not move.
    """
    start_state = state
    n = substeps(vx, dt, p)
    h = dt / n
    for k in range(n):
        start = delta + steer_rate * (k * h)
        state = rk4(lambda s, tau, d0=start: derivative(s, d0 + steer_rate * tau, vx, p), state, h)
    slow = vx < FULL_DYNAMIC_SPEED
    if np.any(slow):
        rate = np.broadcast_to(steer_rate, delta.shape)[slow]
        kinematic = _kinematic_step(start_state[slow], delta[slow], rate, vx[slow], dt, p)
        w = np.clip((vx[slow] - MIN_DYNAMIC_SPEED) / (FULL_DYNAMIC_SPEED - MIN_DYNAMIC_SPEED),
                    0.0, 1.0)[:, None]
        state[slow] = w * state[slow] + (1.0 - w) * kinematic
    return state


def _kinematic_step(state, delta, steer_rate, vx, dt: float, p: BicycleParameters):
    """One midpoint step of the kinematic bicycle model; ``vy, r`` end at their kinematic
    values for the end-of-step steering."""
    vy_mid, r_mid = kinematic_velocities(delta + 0.5 * dt * steer_rate, vx, p)
    psi_mid = state[:, PSI] + 0.5 * dt * r_mid
    out = state.copy()
    out[:, X] += dt * (vx * np.cos(psi_mid) - vy_mid * np.sin(psi_mid))
    out[:, Y] += dt * (vx * np.sin(psi_mid) + vy_mid * np.cos(psi_mid))
    out[:, PSI] += dt * r_mid
    out[:, VY], out[:, R] = kinematic_velocities(delta + dt * steer_rate, vx, p)
    return out


def front_bumper(state: np.ndarray, p: BicycleParameters):
    """Front-bumper centre ``(x, y)`` [m] of each vehicle, the point SUMO positions."""
    d = p.cg_to_front_bumper
    return state[:, X] + d * np.cos(state[:, PSI]), state[:, Y] + d * np.sin(state[:, PSI])


def centre_of_gravity(x_front, y_front, psi, p: BicycleParameters):
    """C.G. position from SUMO's front-bumper position and yaw ``psi`` [rad]."""
    d = p.cg_to_front_bumper
    return x_front - d * np.cos(psi), y_front - d * np.sin(psi)


def sumo_angle(psi):
    """SUMO angle [deg, clockwise from north] of yaw ``psi`` [rad, counter-clockwise from X]."""
    return np.mod(90.0 - np.degrees(psi), 360.0)


def yaw_from_sumo(angle_deg):
    """Yaw [rad, counter-clockwise from X] of a SUMO angle [deg, clockwise from north]."""
    return np.radians(90.0 - np.asarray(angle_deg, dtype=float))
