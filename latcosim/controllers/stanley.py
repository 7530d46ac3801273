"""Stanley on the desired path (Thrun et al. 2006; Hoffmann et al. 2007), for every vehicle.

S. Thrun et al., "Stanley: The robot that won the DARPA Grand Challenge", J. Field Robotics
23(9), 2006; G. M. Hoffmann, C. J. Tomlin, M. Montemerlo, S. Thrun, "Autonomous Automobile
Trajectory Tracking for Off-Road Driving: Controller Design, Experimental Validation and
Racing", American Control Conference 2007. With ``e_f`` [m] the signed distance of the
front axle's centre from the path (left positive), ``theta_f = psi - theta_path`` [rad] the
heading error at the front axle's closest point, ``kappa_f`` that point's curvature [1/m]
and ``r`` the yaw rate [rad/s]::

    delta = -theta_f - atan(k e_f / (k_soft + vx)) - k_yaw (r - vx kappa_f)

(Hoffmann et al.'s eq. with the path-heading term written as an error, the softening speed
``k_soft`` and their yaw-rate damping on the trajectory's yaw rate ``vx kappa``; their
steer-servo damping is left out, the steering here has no actuator dynamics). Every vehicle
tracks the same desired path independently. Linearised (small errors, see
:mod:`latcosim.theory.baselines`): ``K_P = [k/(k_soft+vx), 1 + a k/(k_soft+vx)]`` and a
time-derivative gain ``k_yaw`` on the heading error.
"""

from __future__ import annotations

import numpy as np

from latcosim.controllers.base import Chain, Command, Observation
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.pure_pursuit import require_path
from latcosim.information.channel import Information
from latcosim.road.path import wrap_angle
from latcosim.vehicle.bicycle import BicycleParameters


def stanley_steer(path, gains: ControllerGains, p: BicycleParameters, x, y, psi, l, vx, r):
    """Stanley steering [rad] and the front axle's lateral error ``e_f`` [m] for C.G.
    positions ``x, y`` [m], yaw ``psi`` [rad], C.G. arc length ``l`` [m] (the hint of the
    front axle's projection), speed ``vx`` [m/s] and yaw rate ``r`` [rad/s]."""
    a = p.cg_to_front_axle
    front = path.project(x + a * np.cos(psi), y + a * np.sin(psi), l + a)
    theta = wrap_angle(psi - front.heading)
    steer = -theta - np.arctan(gains.stanley_gain * front.e_lat
                               / (gains.stanley_softening + vx))
    if gains.stanley_yaw_damping:
        steer = steer - gains.stanley_yaw_damping * (r - vx * front.curvature)
    return steer, front.e_lat


class Stanley:
    """Stanley on the desired path for every vehicle (``leaders``: mask of platoon leaders,
    or a platoon size; the chain is kept for re-linking only)."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters,
                 leaders: np.ndarray | int, spacing: float,
                 information: Information | None = None):
        information = information or Information()
        self.path = require_path(information, "Stanley")
        self.chain = Chain(leaders)
        self.gains = gains
        self.parameters = parameters

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` left; no vehicle reads another, so nothing else changes."""
        self.chain.leave(leaving)

    def steer(self, obs: Observation) -> Command:
        """Each vehicle's front axle onto the path."""
        steer, e_front = stanley_steer(self.path, self.gains, self.parameters, obs.x, obs.y,
                                       obs.psi, obs.l, obs.vx, obs.r)
        return Command(steer=steer, columns={"e_lat_front": e_front})
