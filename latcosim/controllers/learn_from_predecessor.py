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

import math

import numpy as np

from latcosim import kernels
from latcosim.controllers.base import Chain, Command, Observation, kernel_gains
from latcosim.controllers.gains import ControllerGains
from latcosim.information.channel import Channel, Information
from latcosim.information.v2v import MessageBuffers
from latcosim.vehicle.bicycle import BicycleParameters, vehicle_row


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
        self.parameters = parameters
        self.width = len(gains.k_lp)
        names = [f"y{j}" for j in range(self.width)] + [f"dy{j}" for j in range(self.width)]
        self.messages = MessageBuffers(rows, (*names, "u_l"),
                                       history_length=4.0 * spacing + 200.0)
        self._gains = kernel_gains(gains)
        self._k_ff = math.nan if gains.k_ff is None else float(gains.k_ff)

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
        """Feedback on the desired-path errors plus the learned term
        (:func:`latcosim.kernels.lfp_steer`)."""
        chain, messages = self.chain, self.messages
        if chain.rows:
            if self.channel is not None:
                self.channel.deliver(obs.t, messages)
            if messages.relocating:
                messages.locate(obs.l[chain.followers])
        h, n = messages.history, len(obs.vx)
        out, valid = np.empty((2, n)), np.empty(n, bool)
        outgoing = np.empty((chain.rows, len(h.channels)))  # l, y, y', u_l
        if chain.rows and self.channel is None:
            # The ideal channel: the law and the V2V append in one kernel call.
            h.counted(*kernels.lfp_steer_send(
                obs.packed(), chain.followers, chain.predecessors, self._gains,
                vehicle_row(self.parameters), self._k_ff, self.width, h.values, h.count,
                messages.pointer, messages.width, out, valid, outgoing, h.newest,
                messages.min_spacing, messages.everyone()))
        else:
            kernels.lfp_steer(obs.packed(), chain.followers, chain.predecessors, self._gains,
                              vehicle_row(self.parameters), self._k_ff, self.width, h.values,
                              h.count, messages.pointer, messages.width, out, valid, outgoing)
            if chain.rows:
                names = messages.channels
                self.channel.transmit(obs.t, outgoing[:, 0],
                                      {name: outgoing[:, k] for k, name in enumerate(names, 1)})
        steer, u_l = out
        return Command(steer=steer, columns={"u_l": u_l, "v2v_valid": valid})
