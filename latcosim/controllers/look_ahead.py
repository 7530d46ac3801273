"""Look-ahead predecessor following: followers steer on the sensed predecessor pose only.

No recorded path, no V2V, no desired path for the followers: each follower keeps a point
``d`` metres ahead of its own C.G. on the straight line through its predecessor's C.G. along
the predecessor's heading, and aligns its yaw with the predecessor's. This is the look-ahead
scheme of vehicle following, where the error is measured at a point ahead of the follower
against the vehicle in front instead of against a lane (R. Rajamani, *Vehicle Dynamics and
Control*, 2nd ed., Springer 2012, Section 3.5 on look-ahead lateral errors; J. Solyom,
A. Idelchi, B. B. Salamah, "Lateral control of vehicle platoons", IEEE SMC 2013;
A. Bayuwindra, E. Lefeber, J. Ploeg, H. Nijmeijer, "Extended look-ahead tracking controller
with orientation-error observer for vehicle platooning", IEEE T-ITS 21(11), 2020, which
discusses the corner cutting of such schemes). With the follower's look-ahead point
``P = (x_i, y_i) + d (cos psi_i, sin psi_i)`` and the sensed predecessor pose
``(x_p, y_p, psi_p)``::

    o       = -(P_x - x_p) sin psi_p + (P_y - y_p) cos psi_p    (P left of the line: o > 0) [m]
    delta_i = -k_y o + k_psi wrap(psi_p - psi_i)                                         [rad]

(the linear law; the gains ``[k_y, k_psi]`` and ``d`` are ``controller.follower_gains`` and
``controller.follower_look_ahead``). On a curve the line through the predecessor is its
tangent, not the path, so the follower cuts the corner; a follower that knew the path's
curvature could compensate, this one does not. Leaders track the desired path with
``controller.leader``: the paper's law ``-K_P e - K_D e_dot + k_ff kappa`` (default), pure
pursuit or Stanley. The sensed pose carries the sensor's noise
(:mod:`latcosim.information.channel`); while the predecessor is hidden the follower keeps the last
pose it saw (``sensing_valid = False``).
"""

from __future__ import annotations

import numpy as np

from latcosim.controllers.base import Chain, Command, Observation, feedback, feedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.pure_pursuit import pure_pursuit_steer, require_path
from latcosim.controllers.stanley import stanley_steer
from latcosim.information.channel import Information, Sensor
from latcosim.road.path import wrap_angle
from latcosim.vehicle.bicycle import BicycleParameters


def look_ahead_offset(x, y, psi, xp, yp, psip, d):
    """Signed offset [m] of the point ``d`` ahead of ``(x, y)`` along ``psi`` from the line
    through ``(xp, yp)`` along ``psip`` (left of the line positive)."""
    px, py = x + d * np.cos(psi), y + d * np.sin(psi)
    return -(px - xp) * np.sin(psip) + (py - yp) * np.cos(psip)


class LookAheadFollower:
    """Look-ahead predecessor following for one or more platoons (``leaders``: mask of the
    vehicles that lead one, or a platoon size)."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters,
                 leaders: np.ndarray | int, spacing: float,
                 information: Information | None = None):
        information = information or Information()
        self.chain = Chain(leaders)
        self.gains = gains
        self.parameters = parameters
        self.path = (require_path(information, f"{gains.leader} leader")
                     if gains.leader != "paper" else None)
        self.sensor = Sensor(information.sensing, self.chain.rows, information.seed)
        self.last = None  # last sensed predecessor pose per follower row, (3, rows)

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` left: its follower now follows its predecessor, starting from
        the pose of it the leaving vehicle last sensed."""
        remove, _ = self.chain.leave(leaving)
        if remove is None:
            return
        if self.last is not None:
            self.last = np.delete(self.last, remove, axis=1)
        self.sensor.rows -= 1

    def _lead(self, obs: Observation, lead) -> np.ndarray:
        g, p = self.gains, self.parameters
        if g.leader == "pure_pursuit":
            return pure_pursuit_steer(self.path, g, p, obs.x[lead], obs.y[lead], obs.psi[lead],
                                      obs.l[lead], obs.vx[lead])[0]
        if g.leader == "stanley":
            return stanley_steer(self.path, g, p, obs.x[lead], obs.y[lead], obs.psi[lead],
                                 obs.l[lead], obs.vx[lead], obs.r[lead])[0]
        k_ff = feedforward(g, p, obs.vx[lead])
        return feedback(g, obs.e_lat[lead], obs.e_heading[lead], obs.e_lat_rate[lead],
                        obs.e_heading_rate[lead]) + k_ff * obs.curvature[lead]

    def steer(self, obs: Observation) -> Command:
        """Leaders on the desired path, followers on their predecessors' sensed poses."""
        g, n, chain = self.gains, len(obs.vx), self.chain
        steer = np.empty(n)
        lead = slice(0, 1) if chain.single else chain.leaders
        steer[lead] = self._lead(obs, lead)
        offset = np.full(n, np.nan)
        sensing = np.ones(n, bool)
        if chain.rows:
            f, p = ((slice(1, None), slice(None, -1)) if chain.single else
                    (chain.followers, chain.predecessors))
            sensed = np.array(self.sensor.sense(obs.x[p], obs.y[p], obs.psi[p]))
            visible = np.ones(chain.rows, bool) if obs.visible is None else obs.visible[f]
            if self.last is None or visible.all():
                self.last = sensed
            else:
                self.last = np.where(visible[None, :], sensed, self.last)
            xp, yp, psip = self.last
            o = look_ahead_offset(obs.x[f], obs.y[f], obs.psi[f], xp, yp, psip,
                                  g.follower_look_ahead)
            k_y, k_psi = g.follower_gains
            steer[f] = -k_y * o + k_psi * wrap_angle(psip - obs.psi[f])
            offset[f] = o
            sensing[f] = visible
        return Command(steer=steer, columns={"e_look_ahead": offset, "sensing_valid": sensing})
