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

import numpy as np

from latcosim.controllers import feedback_feedforward as product_ff
from latcosim.controllers.base import Chain, Command, Observation, feedback, feedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.information.channel import Information, Sensor
from latcosim.vehicle.bicycle import BicycleParameters
from latcosim.vehicle.tracking import error_rates
from tests.unit.reference.sensing import RecordedPaths


class FeedbackFeedforward:
    """FF control law for one or more platoons (``leaders``: mask of the vehicles that lead
    one, or a platoon size) spaced about ``spacing`` [m] apart."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters,
                 leaders: np.ndarray | int, spacing: float,
                 information: Information | None = None):
        information = information or Information()
        self.chain = Chain(leaders)
        self.sensor = Sensor(information.sensing, self.chain.rows, information.seed)
        self.gains = gains
        self.parameters = parameters
        self.paths = RecordedPaths(self.chain.rows, history_length=4.0 * spacing + 200.0)
        self._seeded = False

    _seed = product_ff.FeedbackFeedforward._seed

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` (index among the vehicles) left: its follower now follows
        its predecessor, reusing what the leaving vehicle had recorded of that one."""
        remove, relocate = self.chain.leave(leaving)
        if remove is None:
            return
        self.paths.relink(remove, relocate)
        self.sensor.rows -= 1

    def steer(self, obs: Observation) -> Command:
        """Leaders on the desired path, followers on their recorded reference paths."""
        g, n, chain = self.gains, len(obs.vx), self.chain
        k_ff = feedforward(g, self.parameters, obs.vx)
        # One platoon: slices (views) instead of index arrays.
        lead = slice(0, 1) if chain.single else chain.leaders
        steer = np.empty(n)
        steer[lead] = feedback(g, obs.e_lat[lead], obs.e_heading[lead], obs.e_lat_rate[lead],
                               obs.e_heading_rate[lead]) + k_ff[lead] * obs.curvature[lead]
        nan = np.full(n, np.nan)
        columns = {"e_lat_ref": nan, "e_heading_ref": nan.copy(), "curvature_ref": nan.copy()}
        if chain.rows:
            f, p = ((slice(1, None), slice(None, -1)) if chain.single else
                    (chain.followers, chain.predecessors))
            x, y, psi = obs.x[p], obs.y[p], obs.psi[p]
            if not self._seeded:   # the product's start seed (straight, or along a curve)
                self._seed(x, y, psi, obs.x[f], obs.y[f], obs.psi[f])
            visible = np.ones(chain.rows, bool) if obs.visible is None else obs.visible[f]
            self.paths.record(*self.sensor.sense(x, y, psi), visible)
            sensing = np.ones(n, bool)
            sensing[f] = visible
            columns["sensing_valid"] = sensing
            ref = self.paths.project(obs.x[f], obs.y[f], obs.psi[f])
            rates = error_rates(ref.e_lat, ref.e_heading, ref.curvature, obs.vx[f], obs.vy[f],
                                obs.r[f])
            steer[f] = feedback(g, ref.e_lat, ref.e_heading, rates.e_lat, rates.e_heading) \
                + k_ff[f] * ref.curvature
            columns["e_lat_ref"][f] = ref.e_lat
            columns["e_heading_ref"][f] = ref.e_heading
            columns["curvature_ref"][f] = ref.curvature
        return Command(steer=steer, columns=columns)
