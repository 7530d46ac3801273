"""Planar bicycle models, vectorised over vehicles: the dynamic bicycle with linear tyres
(the paper's, the default), the same with Fiala tyres and a friction limit, and the
kinematic bicycle (rolling without slip, for low speed).

State per vehicle, in the global frame of the SUMO network:
``X, Y`` position of the centre of gravity [m], ``psi`` yaw angle [rad, counter-clockwise from
X], ``vy`` lateral velocity in the body frame [m/s, left positive], ``r`` yaw rate [rad/s].
The longitudinal body speed ``vx`` [m/s] is an input, taken from SUMO every step; the input
``delta`` is the front steering angle [rad, left positive].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from latcosim import kernels
from latcosim.ranges import check_range
from latcosim.vehicle import tyres as tyre_models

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
        Largest road-wheel steering angle [rad]: the controller's command is clipped to it,
        and the desired path is never curved more than 0.85 of ``tan(max_steer) / (a + b)``
        (:func:`latcosim.road.curvature.max_curvature`, :data:`latcosim.road.curvature.PATH_FRACTION`). Default 0.5127 rad for the Lincoln MKZ:
        Apollo's calibration of its MKZ (``modules/calibration/data/mkz_example/
        vehicle_param.pb.txt``) gives a steering-wheel limit of 8.203 rad at a steering ratio
        of 16 and, consistently, a minimum turning radius of 5.05 m at its 2.845 m wheelbase;
        with Table I's a + b = 2.85 m the path's tightest radius is 5.06 m.
    model : str
        ``"dynamic"`` (dynamic bicycle, the paper's) or ``"kinematic"`` (rolling without
        slip: ``r = vx tan(delta) / (a + b)``, ``vy = b r``; for low speed).
    tyres : str
        Dynamic model's tyres: ``"linear"`` (the paper's) or ``"fiala"`` (brush model,
        saturating at ``friction`` times the static axle load, :mod:`latcosim.vehicle.tyres`).
    friction : float or None
        Tyre-road friction coefficient mu (about 0.9 dry asphalt, 0.5 wet); needed by Fiala
        tyres. With it the log gets ``tyre_usage`` (share of the friction the more loaded
        axle uses; >= 1: saturated) and ``tyre_saturation`` events; None (default): neither.
    preset : str
        Name of the published parameter set the values came from
        (:mod:`latcosim.vehicle.presets`); explicit keys override it.

    Ranges: mass [1, 100000] kg, yaw_inertia [1, 1e6] kg m^2, cornering stiffnesses
    [100, 1e7] N/rad, axle distances [0.05, 10] m, front_overhang [0, 5] m, length
    [0.5, 30] m, width [0.3, 5] m, max_steer [0.01, 1.2) rad.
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
    max_steer: float = 0.5127
    model: str = "dynamic"
    tyres: str = "linear"
    friction: float | None = None
    preset: str = ""

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"vehicle.model must be one of {MODELS}, got '{self.model}'")
        if self.tyres not in TYRES:
            raise ValueError(f"vehicle.tyres must be one of {TYRES}, got '{self.tyres}'")
        if self.friction is not None and not (math.isfinite(self.friction)
                                              and 0.0 < self.friction <= 2.0):
            raise ValueError(f"vehicle.friction must be in (0, 2], got {self.friction}")
        if self.tyres == "fiala" and self.friction is None:
            raise ValueError("vehicle.tyres = 'fiala' needs vehicle.friction (e.g. 0.9 on dry "
                             "asphalt, 0.5 on a wet road)")
        if self.tyres != "linear" and self.model == "kinematic":
            raise ValueError("vehicle.model = 'kinematic' has no tyres: drop vehicle.tyres")
        for name in ("mass", "yaw_inertia", "cornering_front", "cornering_rear",
                     "cg_to_front_axle", "cg_to_rear_axle", "length", "width", "max_steer"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"vehicle.{name} must be positive, got {getattr(self, name)}")
        if not self.max_steer < 1.2:
            raise ValueError(f"vehicle.max_steer is a road-wheel angle in rad, below 1.2 "
                             f"(69 degrees), got {self.max_steer}")
        if self.front_overhang < 0.0:
            raise ValueError("vehicle.front_overhang must not be negative")
        for name, low, high in (("mass", 1.0, 1e5), ("yaw_inertia", 1.0, 1e6),
                                ("cornering_front", 100.0, 1e7), ("cornering_rear", 100.0, 1e7),
                                ("cg_to_front_axle", 0.05, 10.0),
                                ("cg_to_rear_axle", 0.05, 10.0), ("length", 0.5, 30.0),
                                ("width", 0.3, 5.0)):
            check_range(f"vehicle.{name}", getattr(self, name), low, high)
        check_range("vehicle.max_steer", self.max_steer, 0.01, 1.2, "rad", high_open=True)
        check_range("vehicle.front_overhang", self.front_overhang, 0.0, 5.0, "m")
        if self.cg_to_front_axle + self.front_overhang > self.length:
            raise ValueError("vehicle.length must cover cg_to_front_axle + front_overhang")

    @property
    def axle_loads(self) -> tuple[float, float]:
        """Static normal loads of the front and rear axle [N]."""
        weight = self.mass * tyre_models.GRAVITY
        return weight * self.cg_to_rear_axle / self.wheelbase, \
            weight * self.cg_to_front_axle / self.wheelbase

    @property
    def standard(self) -> bool:
        """The paper's model: dynamic bicycle with linear tyres."""
        return self.model == "dynamic" and self.tyres == "linear"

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


MODELS = ("dynamic", "kinematic")
TYRES = ("linear", "fiala")

MIN_DYNAMIC_SPEED = 1.0
"""Below this speed [m/s] the tyre slip angles are ill-defined; the kinematic model is used."""

FULL_DYNAMIC_SPEED = 3.0
"""From this speed [m/s] up the dynamic model alone is used; between MIN_DYNAMIC_SPEED and
here the lateral velocity and yaw rate blend linearly from kinematic to dynamic, so a vehicle
slowing for a red light changes model without a jump."""


def tyre_forces(vy, r, delta, vx, p: BicycleParameters):
    """Lateral axle forces ``(front, rear)`` [N] (front in the wheel frame) and slip angles
    ``(alpha_f, alpha_r)`` [rad]. Linear tyres use the small-angle slips of the paper's
    model; Fiala tyres the exact ones, ``alpha_f = delta - atan((vy + a r)/vx)``."""
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    v = np.maximum(vx, MIN_DYNAMIC_SPEED)
    if p.tyres == "linear":
        alpha_f, alpha_r = delta - (vy + a * r) / v, -(vy - b * r) / v
        return p.cornering_front * alpha_f, p.cornering_rear * alpha_r, alpha_f, alpha_r
    alpha_f = delta - np.arctan((vy + a * r) / v)
    alpha_r = -np.arctan((vy - b * r) / v)
    load_f, load_r = p.axle_loads
    return (tyre_models.fiala_force(alpha_f, p.cornering_front, p.friction, load_f),
            tyre_models.fiala_force(alpha_r, p.cornering_rear, p.friction, load_r),
            alpha_f, alpha_r)


def tyre_usage(state: np.ndarray, delta: np.ndarray, vx: np.ndarray, p: BicycleParameters):
    """Share of the friction ``p.friction`` the more used axle takes [-] (>= 1: saturated;
    see :func:`latcosim.vehicle.tyres.usage`). The kinematic model's forces are those its motion
    needs: ``m vx r`` split over the axles by the static loads; below
    :data:`FULL_DYNAMIC_SPEED`, where the dynamic model blends into the kinematic one, the
    usage blends the same way (a standing vehicle uses no friction, whatever its steer)."""
    load_f, load_r = p.axle_loads
    vy, r = state[:, VY], state[:, R]
    total = p.mass * vx * r
    front = total * p.cg_to_rear_axle / p.wheelbase / np.cos(delta)
    rear = total * p.cg_to_front_axle / p.wheelbase
    kinematic = np.maximum(np.abs(front) / (p.friction * load_f),
                           np.abs(rear) / (p.friction * load_r))
    if p.model == "kinematic":
        return kinematic
    front, rear, alpha_f, alpha_r = tyre_forces(vy, r, delta, vx, p)
    kind = p.tyres
    dynamic = np.maximum(
        tyre_models.usage(front, alpha_f, p.cornering_front, p.friction, load_f, kind),
        tyre_models.usage(rear, alpha_r, p.cornering_rear, p.friction, load_r, kind))
    w = np.clip((vx - MIN_DYNAMIC_SPEED) / (FULL_DYNAMIC_SPEED - MIN_DYNAMIC_SPEED), 0.0, 1.0)
    return w * dynamic + (1.0 - w) * kinematic


def derivative(state: np.ndarray, delta: np.ndarray, vx: np.ndarray, p: BicycleParameters):
    """Time derivative of the state (n x 5) for steering ``delta`` and speed ``vx`` (n,)."""
    psi, vy, r = state[:, PSI], state[:, VY], state[:, R]
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    force_front, force_rear, _, _ = tyre_forces(vy, r, delta, vx, p)
    force_front = force_front * np.cos(delta)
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
    return _substeps(float(vx.min()) if len(vx) else MIN_DYNAMIC_SPEED, dt, p)


def _substeps(slowest: float, dt: float, p: BicycleParameters) -> int:
    """:func:`substeps` for the slowest speed ``slowest`` [m/s]."""
    v = max(slowest, MIN_DYNAMIC_SPEED)
    rate = max(
        (p.cornering_front + p.cornering_rear) / (p.mass * v),
        (p.cg_to_front_axle**2 * p.cornering_front + p.cg_to_rear_axle**2 * p.cornering_rear)
        / (p.yaw_inertia * v),
    )
    return max(1, math.ceil(rate * dt / 0.5))


def kinematic_velocities(delta: np.ndarray, vx: np.ndarray, p: BicycleParameters):
    """Lateral velocity and yaw rate of rolling without slip: ``(vy, r)`` [m/s, rad/s]."""
    r = vx * np.tan(delta) / p.wheelbase
    return p.cg_to_rear_axle * r, r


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
    rate = np.broadcast_to(np.asarray(steer_rate, dtype=float), vx.shape)
    state = kernels.bicycle_step(state, np.asarray(delta, dtype=float), rate, vx, n, dt / n,
                                 MIN_DYNAMIC_SPEED, vehicle_row(p))
    if slowest < FULL_DYNAMIC_SPEED:
        state = blend_slow(state, start_state, delta, steer_rate, vx, dt, p)
    return state


def blend_slow(state: np.ndarray, start_state: np.ndarray, delta: np.ndarray, steer_rate,
               vx: np.ndarray, dt: float, p: BicycleParameters) -> np.ndarray:
    """:func:`step`'s low-speed part: below :data:`FULL_DYNAMIC_SPEED` the new ``state`` of
    the dynamic model blends into the kinematic model's step from ``start_state`` (alone
    below :data:`MIN_DYNAMIC_SPEED`); modifies and returns ``state``."""
    slow = vx < FULL_DYNAMIC_SPEED
    rate = np.broadcast_to(steer_rate, delta.shape)[slow]
    kinematic = _kinematic_step(start_state[slow], delta[slow], rate, vx[slow], dt, p)
    w = np.clip((vx[slow] - MIN_DYNAMIC_SPEED) / (FULL_DYNAMIC_SPEED - MIN_DYNAMIC_SPEED),
                0.0, 1.0)[:, None]
    state[slow] = w * state[slow] + (1.0 - w) * kinematic
    return state


def general_step(state: np.ndarray, delta: np.ndarray, vx: np.ndarray, dt: float,
                 p: BicycleParameters, steer_rate: np.ndarray | float = 0.0):
    """:func:`step` for any model: the kinematic model's midpoint steps (sub-stepped like
    the dynamic model), or RK4 of :func:`derivative` (Fiala tyres) with the same sub-steps
    and low-speed blending as the paper's model."""
    slowest = float(vx.min()) if len(vx) else MIN_DYNAMIC_SPEED
    n = _substeps(slowest, dt, p)
    h = dt / n
    rate = np.broadcast_to(np.asarray(steer_rate, float), delta.shape)
    if p.model == "kinematic":
        out = state
        for j in range(n):
            out = _kinematic_step(out, delta + rate * (j * h), rate, vx, h, p)
        return out
    out = state
    for j in range(n):
        start = delta + rate * (j * h)
        out = rk4(lambda s, tau, start=start: derivative(s, start + rate * tau, vx, p), out, h)
    if slowest < FULL_DYNAMIC_SPEED:
        slow = vx < FULL_DYNAMIC_SPEED
        kinematic = _kinematic_step(state[slow], delta[slow], rate[slow], vx[slow], dt, p)
        w = np.clip((vx[slow] - MIN_DYNAMIC_SPEED) / (FULL_DYNAMIC_SPEED - MIN_DYNAMIC_SPEED),
                    0.0, 1.0)[:, None]
        out[slow] = w * out[slow] + (1.0 - w) * kinematic
    return out


_cached: tuple = (None, None)


def vehicle_row(p: BicycleParameters) -> np.ndarray:
    """``a, b, Cf, Cr, m, Iz`` of ``p`` as the kernels take them (the last one is kept)."""
    global _cached
    if _cached[0] is not p:
        _cached = (p, np.array([p.cg_to_front_axle, p.cg_to_rear_axle, p.cornering_front,
                                p.cornering_rear, p.mass, p.yaw_inertia]))
    return _cached[1]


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
