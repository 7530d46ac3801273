"""Pure pursuit on the desired path (Coulter 1992), for every vehicle.

R. C. Coulter, "Implementation of the Pure Pursuit Path Tracking Algorithm", CMU-RI-TR-92-01,
Carnegie Mellon University, 1992. The vehicle steers onto the circular arc through its rear
axle, tangent to its heading, that passes through a goal point on the path a look-ahead
distance ahead. With the goal point at ``(rho_x, rho_y)`` in the body frame of the rear axle
(``rho_y`` left positive) and the chord ``l_c^2 = rho_x^2 + rho_y^2``::

    gamma = 2 rho_y / l_c^2              (curvature of the arc [1/m], Coulter's eq. 1)
    delta = atan((a + b) gamma)          (front steer of a kinematic bicycle [rad])

The goal point is the desired path's point at arc length ``l + L_d`` with ``l`` the C.G.'s
closest point and ``L_d = look_ahead + look_ahead_time vx`` [m] (a speed-scheduled look-ahead,
as is usual since Coulter's report). Every vehicle tracks the same desired path independently:
no vehicle reads its predecessor (see :mod:`latcosim.theory.baselines` for the linearisation,
``K_P = 2 (a + b) / (L_d + b)^2 [1, L_d]``).
"""

from __future__ import annotations

import numpy as np

from latcosim.controllers.base import Chain, Command, Observation
from latcosim.controllers.gains import ControllerGains
from latcosim.information.channel import Information
from latcosim.vehicle.bicycle import BicycleParameters


def look_ahead_distance(gains: ControllerGains, vx):
    """``L_d = look_ahead + look_ahead_time vx`` [m]."""
    return gains.look_ahead + gains.look_ahead_time * np.asarray(vx, dtype=float)


def pure_pursuit_steer(path, gains: ControllerGains, p: BicycleParameters, x, y, psi, l, vx):
    """Pure-pursuit steering [rad] and the goal point's lateral offset ``rho_y`` [m] for C.G.
    positions ``x, y`` [m], yaw ``psi`` [rad], closest-point arc length ``l`` [m] and speed
    ``vx`` [m/s] (arrays over the vehicles steered)."""
    goal = path.at(l + look_ahead_distance(gains, vx))
    cos, sin = np.cos(psi), np.sin(psi)
    dx = goal.x - (x - p.cg_to_rear_axle * cos)
    dy = goal.y - (y - p.cg_to_rear_axle * sin)
    rho_x, rho_y = cos * dx + sin * dy, -sin * dx + cos * dy
    gamma = 2.0 * rho_y / np.maximum(rho_x * rho_x + rho_y * rho_y, 1e-6)
    return np.arctan(p.wheelbase * gamma), rho_y


def require_path(information: Information, name: str):
    """The desired path from ``information``, or a ValueError naming the law."""
    if information.path is None:
        raise ValueError(f"the {name} law needs the desired path (Information.path)")
    return information.path


class PurePursuit:
    """Pure pursuit on the desired path for every vehicle (``leaders``: mask of platoon
    leaders, or a platoon size; the chain is kept for re-linking only)."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters,
                 leaders: np.ndarray | int, spacing: float,
                 information: Information | None = None):
        information = information or Information()
        self.path = require_path(information, "pure pursuit")
        self.chain = Chain(leaders)
        self.gains = gains
        self.parameters = parameters

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` left; no vehicle reads another, so nothing else changes."""
        self.chain.leave(leaving)

    def steer(self, obs: Observation) -> Command:
        """Each vehicle onto its arc through the goal point."""
        steer, rho_y = pure_pursuit_steer(self.path, self.gains, self.parameters, obs.x, obs.y,
                                          obs.psi, obs.l, obs.vx)
        return Command(steer=steer, columns={"goal_offset": rho_y})
