"""LFP: learn-from-predecessor control over V2V (the paper, Section II-B).

Every vehicle tracks the desired path: ``u_i = -K_P e_i - K_D e_i_dot + u_l,i``, with the
learned term ``u_l,1 = k_ff kappa_des`` for the leader and, for followers,
``u_l,i(l) = u_l,i-1(l) + K_LP y_i-1(l) + K_LD y_i-1'(l)``, evaluated at the follower's own
arc length ``l`` from the messages its predecessor sent. ``y = e_lat`` or ``y = e`` and
``y' = dy/dl`` is the arc-length derivative. Where no message covers ``l`` yet, the follower
falls back to ``u_l = k_ff kappa_des`` and logs ``v2v_valid = False``. Messages go through
the V2V channel (delay, loss, rate: :mod:`latcosim.information.channel`).
"""

from __future__ import annotations

import numpy as np

from latcosim.controllers.base import Chain, Command, Observation, feedback, feedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.information.channel import Channel, Information
from latcosim.vehicle.bicycle import BicycleParameters
from tests.unit.reference.v2v import MessageBuffers


class LearnFromPredecessor:
    """LFP control law for one or more platoons (``leaders``: mask of the vehicles that lead
    one, or a platoon size) spaced about ``spacing`` [m] apart."""

    def __init__(self, gains: ControllerGains, parameters: BicycleParameters,
                 leaders: np.ndarray | int, spacing: float,
                 information: Information | None = None):
        information = information or Information()
        self.chain = Chain(leaders)
        rows = self.chain.rows
        self.channel = (None if information.v2v.ideal else
                        Channel(information.v2v, rows, information.seed, information.horizon))
        self.gains = gains
        self.parameters = parameters
        self.width = len(gains.k_lp)
        names = [f"y{j}" for j in range(self.width)] + [f"dy{j}" for j in range(self.width)]
        self.messages = MessageBuffers(rows, (*names, "u_l"),
                                       history_length=4.0 * spacing + 200.0)

    def relink(self, leaving: int) -> None:
        """Vehicle ``leaving`` (index among the vehicles) left: its follower now follows
        its predecessor, reusing what the leaving vehicle had received about that one."""
        remove, relocate = self.chain.leave(leaving)
        if remove is None:
            return
        self.messages.relink(remove, relocate)
        if self.channel is not None:
            self.channel.remove_row(remove)

    def steer(self, obs: Observation) -> Command:
        """Feedback on the desired-path errors plus the learned term."""
        g, n = self.gains, len(obs.vx)
        u_l = feedforward(g, self.parameters, obs.vx) * obs.curvature
        valid = np.ones(n, dtype=bool)
        if self.chain.rows:
            # One platoon: slices (views) instead of index arrays.
            chain = self.chain
            follower = slice(1, None) if chain.single else chain.followers
            sender = slice(None, -1) if chain.single else chain.predecessors
            if self.channel is not None:
                self.channel.deliver(obs.t, self.messages)
            msg, ok = self.messages.receive(obs.l[follower])
            learned = msg["u_l"]
            for j in range(self.width):
                learned = learned + (g.k_lp[j] * msg[f"y{j}"] + g.k_ld[j] * msg[f"dy{j}"])
            u_l[follower] = learned if ok.all() else np.where(ok, learned, u_l[follower])
            valid[follower] = ok
            # The senders' y and y' = dy/dl (zero where the path point stands still).
            l_rate = obs.l_rate[sender]
            l_rate = np.where(np.abs(l_rate) > 1e-6, l_rate, np.inf)
            outgoing = {"u_l": u_l[sender]}
            ys = (obs.e_lat, obs.e_heading)
            rates = (obs.e_lat_rate, obs.e_heading_rate)
            for j in range(self.width):
                outgoing[f"y{j}"] = ys[j][sender]
                outgoing[f"dy{j}"] = rates[j][sender] / l_rate
            if self.channel is None:
                self.messages.send(obs.l[sender], outgoing)
            else:
                self.channel.transmit(obs.t, obs.l[sender], outgoing)
        steer = feedback(g, obs.e_lat, obs.e_heading, obs.e_lat_rate, obs.e_heading_rate) + u_l
        return Command(steer=steer, columns={"u_l": u_l, "v2v_valid": valid})
