"""FF: feedback-feedforward control with onboard sensing (the paper, Section II-B).

The leader tracks the desired path: ``u_1 = -K_P e_1 - K_D e_1_dot + k_ff kappa_des``.
Each follower records the path its predecessor actually travelled (sensed poses) and tracks
that reference path: ``u_i = -K_P e_i^ref - K_D e_i^ref_dot + k_ff d theta_ref / ds``, where
``theta_ref`` is the predecessor's recorded yaw. Followers never read the desired path.
The sensed poses carry the sensor's noise (:mod:`latcosim.information.channel`); while the
predecessor is not visible (out of range, or hidden behind another vehicle) nothing is recorded and
the follower keeps tracking the path recorded so far, extended straight past its end
(``sensing_valid = False``).
"""

from __future__ import annotations

import math

import numpy as np

from latcosim import kernels
from latcosim.controllers.base import Chain, Command, Observation, kernel_gains
from latcosim.controllers.gains import ControllerGains
from latcosim.information.channel import Information, Sensor
from latcosim.information.sensing import RecordedPaths
from latcosim.vehicle.bicycle import BicycleParameters, vehicle_row

STRAIGHT_SIDE = 1.0
"""The platoon counts as starting on a straight while every follower is less than this
lateral offset [m] off the straight behind its predecessor (see
:meth:`FeedbackFeedforward._seed`); a 20 m gap on a curve of R 200 m gives 1 m."""

STRAIGHT_TURN = 0.1
"""... and turned by less than this heading difference [rad] from its predecessor (20 m on
R 200 m)."""


class FeedbackFeedforward:
    """FF control law for one or more platoons (``leaders``: mask of the vehicles that lead
    one, or a platoon size) spaced about ``spacing`` [m] apart."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters,
                 leaders: np.ndarray | int, spacing: float,
                 information: Information | None = None):
        information = information or Information()
        self.chain = Chain(leaders)
        self.sensor = Sensor(information.sensing, self.chain.rows, information.seed)
        self.parameters = parameters
        self.paths = RecordedPaths(self.chain.rows, history_length=4.0 * spacing + 200.0)
        self._seeded = False
        self._gains = kernel_gains(gains)
        self._k_ff = math.nan if gains.k_ff is None else float(gains.k_ff)
        self._leaders = np.flatnonzero(self.chain.leaders)

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` (index among the vehicles) left: its follower now follows
        its predecessor, reusing what the leaving vehicle had recorded of that one."""
        remove, relocate = self.chain.leave(leaving)
        self._leaders = np.flatnonzero(self.chain.leaders)
        if remove is None:
            return
        self.paths.relink(remove, relocate)
        self.sensor.rows -= 1

    def _seed(self, x, y, psi, fx, fy, fpsi) -> None:
        """The followers' recorded paths before the start: the straight line behind each
        predecessor (:meth:`RecordedPaths.seed_straight`: a follower's offset and heading
        error from that line are its initial errors) where every follower stands within
        :data:`STRAIGHT_SIDE` and :data:`STRAIGHT_TURN` of it (the paper's start: 8 mm and
        0.7 mrad); else the road curves under the platoon and each path is seeded along the
        curve from the follower's pose to its predecessor's
        (:meth:`RecordedPaths.seed_between`; FF A10KW_7: 10.4 m and 31.5 m off the straight)."""
        side = -(fx - x) * np.sin(psi) + (fy - y) * np.cos(psi)
        turn = np.angle(np.exp(1j * (fpsi - psi)))
        if np.all(np.abs(side) < STRAIGHT_SIDE) and np.all(np.abs(turn) < STRAIGHT_TURN):
            gap = np.hypot(x - fx, y - fy)
            self.paths.seed_straight(x, y, psi, float(np.max(gap)) + 20.0, gap)
        else:
            self.paths.seed_between(x, y, psi, fx, fy, fpsi)
        self._seeded = True

    def steer(self, obs: Observation) -> Command:
        """Leaders on the desired path, followers on their recorded reference paths
        (:func:`latcosim.kernels.ff_steer`)."""
        n, chain = len(obs.vx), self.chain
        nan = np.full(n, np.nan)
        columns = {"e_lat_ref": nan, "e_heading_ref": nan.copy(), "curvature_ref": nan.copy()}
        f, p = chain.followers, chain.predecessors
        if chain.rows:
            x, y, psi = obs.x[p], obs.y[p], obs.psi[p]
            if not self._seeded:
                self._seed(x, y, psi, obs.x[f], obs.y[f], obs.psi[f])
            visible = np.full(chain.rows, True) if obs.visible is None else obs.visible[f]
            self.paths.record(*self.sensor.sense(x, y, psi), visible)
            sensing = np.full(n, True)
            sensing[f] = visible
            columns["sensing_valid"] = sensing
            reference = self.paths.project_rows(obs.x[f], obs.y[f], obs.psi[f])
            columns["e_lat_ref"][f] = reference[1]
            columns["e_heading_ref"][f] = reference[2]
            columns["curvature_ref"][f] = reference[3]
        else:
            reference = np.zeros((4, 0))
        steer = np.empty(n)
        kernels.ff_steer(obs.packed(), self._leaders, f, p, self._gains,
                         vehicle_row(self.parameters), self._k_ff, reference, steer)
        return Command(steer=steer, columns=columns)
