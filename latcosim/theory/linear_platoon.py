"""The linear arc-length error model of a whole platoon, driven by a curvature profile.

Each vehicle is the closed loop of :mod:`latcosim.theory.model` (state
``[e_lat, e_heading, e_lat', e_heading']``, prime = d/dl), simulated with ``scipy.signal.lsim``
over arc length ``l`` [m] from zero initial conditions; vehicle ``i`` gets its external input
from vehicle ``i - 1`` exactly as the control law prescribes:

- leader: ``u_ext = k_ff kappa``;
- LFP: ``u_ext,i = u_l,i = u_l,i-1 + K_LP y_i-1 + K_LD y_i-1'`` (``y = C_out e``);
- FF: ``u_ext,i = K_P e_i-1 + vx K_D e_i-1' + k_ff (kappa + e_heading,i-1')`` (the reference
  relations ``e_ref = e_i - e_i-1`` and ``theta_ref' = kappa + e_heading,i-1'``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.signal import lsim

from latcosim.controllers.gains import ControllerGains
from latcosim.theory.analysis import learning_gains
from latcosim.theory.model import closed_loop
from latcosim.vehicle.bicycle import BicycleParameters


def simulate(p: BicycleParameters, vx: float, gains: ControllerGains, vehicles: int,
             l: np.ndarray, kappa: np.ndarray, yaw_acceleration: bool = True,
             predecessors: dict[int, np.ndarray] | None = None) -> pd.DataFrame:
    """Errors of every vehicle along ``l`` [m] for the curvature profile ``kappa`` [1/m].

    ``yaw_acceleration`` keeps the path's yaw-acceleration term ``-Iz vx^2 kappa'`` (the
    complete linearisation of the bicycle model); false gives the paper's model.
    ``predecessors`` maps a follower's index to the index of its predecessor at each point
    of ``l`` (default ``index - 1`` everywhere): a member that left re-links its follower to
    the member before it, as the co-simulation does (see :func:`predecessors_after_leaving`).
    Returns the tidy table ``index, l, e_lat, e_heading, u_ext``.
    """
    loop = closed_loop(p, vx, gains)
    dkappa = np.gradient(kappa, l) if yaw_acceleration else np.zeros_like(kappa)
    system = (loop.A, np.column_stack((loop.B_u, loop.B_kappa, loop.B_dkappa)), np.eye(4),
              np.zeros((4, 3)))
    k_lp, k_ld, c_out = learning_gains(gains, gains.output)
    k_lp, k_ld = np.atleast_1d(k_lp), np.atleast_1d(k_ld)
    kp, kd = np.asarray(gains.k_p), np.asarray(gains.k_d)
    predecessors = predecessors or {}
    frames, states, inputs = [], {}, {}
    for index in range(1, vehicles + 1):
        if index == 1:
            u_ext = loop.k_ff * kappa
        else:
            before = np.broadcast_to(predecessors.get(index, index - 1), l.shape)
            u_ext = np.empty_like(kappa)
            for j in np.unique(before):
                at = before == j
                previous = states[int(j)][at]
                if gains.strategy == "lfp":
                    y, dy = previous[:, :2] @ c_out.T, previous[:, 2:] @ c_out.T
                    u_ext[at] = inputs[int(j)][at] + y @ k_lp + dy @ k_ld
                elif gains.strategy == "ff":
                    u_ext[at] = (previous[:, :2] @ kp + vx * previous[:, 2:] @ kd
                                 + loop.k_ff * (kappa[at] + previous[:, 3]))
                else:
                    raise ValueError(f"no linear model for strategy '{gains.strategy}'")
        _, _, state = lsim(system, np.column_stack((u_ext, kappa, dkappa)), l)
        frames.append(pd.DataFrame({"index": index, "l": l, "e_lat": state[:, 0],
                                    "e_heading": state[:, 1], "u_ext": u_ext}))
        states[index], inputs[index] = state, u_ext
    return pd.concat(frames, ignore_index=True)


def predecessors_after_leaving(vehicles: int, left_at: dict[int, float],
                               arc_length_at) -> dict[int, np.ndarray]:
    """Each follower's predecessor along its arc length when members leave.

    ``left_at`` maps a member's index to the time [s] it left; ``arc_length_at(index, t)``
    gives member ``index``'s arc length [m] at time ``t`` (NaN if unknown). Returns, for
    every follower whose chain changes, a function of ``l`` as ``(switch_l, predecessor)``
    steps: a dict ``index -> list of (l_from, predecessor index)`` sorted by ``l_from``.
    """
    steps: dict[int, list[tuple[float, int]]] = {}
    for index in range(2, vehicles + 1):
        events = sorted((t, j) for j, t in left_at.items() if j < index)
        if not events:
            continue
        gone, chain = set(), [(-np.inf, index - 1)]
        for t, j in events:
            gone.add(j)
            alive = [k for k in range(index - 1, 0, -1) if k not in gone]
            new = alive[0] if alive else 0
            if new != chain[-1][1] and new > 0:
                chain.append((float(arc_length_at(index, t)), new))
        if len(chain) > 1:
            steps[index] = chain
    return steps


def predecessor_arrays(steps: dict[int, list[tuple[float, int]]], l: np.ndarray
                       ) -> dict[int, np.ndarray]:
    """The ``(l_from, predecessor)`` steps of :func:`predecessors_after_leaving` sampled on
    ``l`` (a switch at an unknown arc length, NaN: the follower had gone by then, is
    dropped)."""
    out = {}
    for index, chain in steps.items():
        before = np.full(l.shape, chain[0][1], dtype=int)
        for l_from, j in chain[1:]:
            if np.isfinite(l_from):
                before[l >= l_from] = j
        out[index] = before
    return out
