"""What every lateral control law sees and returns, and the registry of control laws.

Arrays run over the platoon's vehicles, leader first. Frames: global X-Y [m], yaw [rad]
counter-clockwise from X; steering [rad] left positive.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from controllers.gains import ControllerGains, feedforward_gain
from latcosim.channel import Information
from latcosim.vehicle import BicycleParameters


@dataclass(frozen=True)
class Observation:
    """One step's measurements of the platoon.

    Own motion (GNSS/IMU) of every vehicle: ``x, y`` C.G. [m], ``psi`` yaw [rad], ``vx, vy``
    body velocities [m/s], ``r`` yaw rate [rad/s]. Against the desired path (only strategies
    that know the desired path may read these): ``l`` arc length [m], ``e_lat`` [m],
    ``e_heading`` [rad], their time derivatives ``e_lat_rate`` [m/s] and
    ``e_heading_rate`` [rad/s], ``l_rate`` [m/s], and the path ``curvature`` [1/m] at ``l``.
    ``visible[i]``: vehicle ``i``'s onboard sensor sees its predecessor (None: all do).
    """

    t: float
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    r: np.ndarray
    l: np.ndarray
    e_lat: np.ndarray
    e_heading: np.ndarray
    e_lat_rate: np.ndarray
    e_heading_rate: np.ndarray
    l_rate: np.ndarray
    curvature: np.ndarray
    visible: np.ndarray | None = None


@dataclass(frozen=True)
class Command:
    """A control law's output: ``steer`` [rad] per vehicle, plus named per-vehicle columns
    worth logging (NaN where a column does not apply to a vehicle)."""

    steer: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)


class LateralController(Protocol):
    """A lateral control law for a whole platoon."""

    def steer(self, observation: Observation) -> Command:
        """Steering angles for this step."""
        ...

    def relink(self, leaving: int) -> None:
        """Platoon member ``leaving`` (leader 0) left; the chain closes around it."""
        ...


Factory = Callable[[ControllerGains, BicycleParameters, int, float, Information],
                   LateralController]
"""Builds a controller from gains, vehicle parameters, platoon size, spacing [m] and the
information channels."""


def relink_rows(vehicles: int, leaving: int) -> tuple[int, int | None]:
    """Which follower row to drop and which to re-locate when member ``leaving`` (leader 0)
    of a platoon of ``vehicles`` leaves. Row ``j`` holds what follower ``j + 1`` knows of
    vehicle ``j``: the leaving vehicle's follower inherits the leaving vehicle's row (what it
    knew of its own predecessor), found again because that follower is farther back."""
    remove = leaving if leaving < vehicles - 1 else leaving - 1
    relocate = leaving - 1 if 0 < leaving < vehicles - 1 else None
    return remove, relocate


def feedback(gains: ControllerGains, e_lat, e_heading, e_lat_rate, e_heading_rate):
    """``-K_P e - K_D e_dot`` [rad] for errors against whatever path is tracked."""
    kp, kd = gains.k_p, gains.k_d
    return -(kp[0] * e_lat + kp[1] * e_heading + kd[0] * e_lat_rate + kd[1] * e_heading_rate)


def feedforward(gains: ControllerGains, p: BicycleParameters, vx):
    """k_ff [m] per vehicle: the configured value, or computed from the current speed."""
    if gains.k_ff is not None:
        return np.full(np.shape(vx), gains.k_ff)
    return feedforward_gain(p, vx, gains.k_p[1])
