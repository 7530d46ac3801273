"""FF: feedback-feedforward control with onboard sensing (the paper, Section II-B).

The leader tracks the desired path: ``u_1 = -K_P e_1 - K_D e_1_dot + k_ff kappa_des``.
Each follower records the path its predecessor actually travelled (sensed poses) and tracks
that reference path: ``u_i = -K_P e_i^ref - K_D e_i^ref_dot + k_ff d theta_ref / ds``, where
``theta_ref`` is the predecessor's recorded yaw. Followers never read the desired path.
The sensed poses carry the sensor's noise (:mod:`latcosim.channel`); while the predecessor is
not visible (out of range, or hidden behind another vehicle) nothing is recorded and the
follower keeps tracking the path recorded so far, extended straight past its end
(``sensing_valid = False``).
"""

from __future__ import annotations

import numpy as np

from controllers.base import Command, Observation, feedback, feedforward, relink_rows
from controllers.gains import ControllerGains
from latcosim.channel import Information, Sensor
from latcosim.sensing import RecordedPaths
from latcosim.tracking import error_rates
from latcosim.vehicle import BicycleParameters


class FeedbackFeedforward:
    """FF control law for a platoon of ``vehicles`` spaced about ``spacing`` [m] apart."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters, vehicles: int,
                 spacing: float, information: Information | None = None):
        information = information or Information()
        self.sensor = Sensor(information.sensing, max(vehicles - 1, 0), information.seed)
        self.gains = gains
        self.parameters = parameters
        self.paths = RecordedPaths(max(vehicles - 1, 0), history_length=4.0 * spacing + 200.0)
        self._seeded = False

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` (index in the platoon, leader 0) left: its follower now follows
        its predecessor, reusing what the leaving vehicle had received about that one."""
        remove, relocate = relink_rows(self.paths.history.rows + 1, leaving)
        self.paths.relink(remove, relocate)
        self.sensor.rows -= 1

    def steer(self, obs: Observation) -> Command:
        """Leader on the desired path, followers on their recorded reference paths."""
        g, n = self.gains, len(obs.vx)
        k_ff = feedforward(g, self.parameters, obs.vx)
        steer = np.empty(n)
        steer[0] = feedback(g, obs.e_lat[0], obs.e_heading[0], obs.e_lat_rate[0],
                            obs.e_heading_rate[0]) + k_ff[0] * obs.curvature[0]
        nan = np.full(n, np.nan)
        columns = {"e_lat_ref": nan, "e_heading_ref": nan.copy(), "curvature_ref": nan.copy()}
        if n > 1:
            x, y, psi = obs.x[:-1], obs.y[:-1], obs.psi[:-1]
            if not self._seeded:
                gap = np.hypot(x - obs.x[1:], y - obs.y[1:])
                self.paths.seed_straight(x, y, psi, float(np.max(gap)) + 20.0, gap)
                self._seeded = True
            visible = np.ones(n - 1, bool) if obs.visible is None else obs.visible[1:]
            self.paths.record(*self.sensor.sense(x, y, psi), visible)
            columns["sensing_valid"] = np.concatenate(([True], visible))
            ref = self.paths.project(obs.x[1:], obs.y[1:], obs.psi[1:])
            rates = error_rates(ref.e_lat, ref.e_heading, ref.curvature, obs.vx[1:], obs.vy[1:],
                                obs.r[1:])
            steer[1:] = feedback(g, ref.e_lat, ref.e_heading, rates.e_lat, rates.e_heading) \
                + k_ff[1:] * ref.curvature
            columns["e_lat_ref"][1:] = ref.e_lat
            columns["e_heading_ref"][1:] = ref.e_heading
            columns["curvature_ref"][1:] = ref.curvature
        return Command(steer=steer, columns=columns)
