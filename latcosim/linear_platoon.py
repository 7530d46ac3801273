"""The linear arc-length error model of a whole platoon, driven by a curvature profile.

Each vehicle is the closed loop of :mod:`latcosim.theory` (state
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

from controllers.gains import ControllerGains
from latcosim.analysis import learning_gains
from latcosim.theory import closed_loop
from latcosim.vehicle import BicycleParameters


def simulate(p: BicycleParameters, vx: float, gains: ControllerGains, vehicles: int,
             l: np.ndarray, kappa: np.ndarray, yaw_acceleration: bool = True) -> pd.DataFrame:
    """Errors of every vehicle along ``l`` [m] for the curvature profile ``kappa`` [1/m].

    ``yaw_acceleration`` keeps the path's yaw-acceleration term ``-Iz vx^2 kappa'`` (the
    complete linearisation of the bicycle model); false gives the paper's model.
    Returns the tidy table ``index, l, e_lat, e_heading, u_ext``.
    """
    loop = closed_loop(p, vx, gains)
    dkappa = np.gradient(kappa, l) if yaw_acceleration else np.zeros_like(kappa)
    system = (loop.A, np.column_stack((loop.B_u, loop.B_kappa, loop.B_dkappa)), np.eye(4),
              np.zeros((4, 3)))
    k_lp, k_ld, c_out = learning_gains(gains, gains.output)
    k_lp, k_ld = np.atleast_1d(k_lp), np.atleast_1d(k_ld)
    kp, kd = np.asarray(gains.k_p), np.asarray(gains.k_d)
    frames, previous, learned = [], None, loop.k_ff * kappa
    for index in range(1, vehicles + 1):
        if previous is None:
            u_ext = loop.k_ff * kappa
        elif gains.strategy == "lfp":
            y, dy = previous[:, :2] @ c_out.T, previous[:, 2:] @ c_out.T
            learned = learned + y @ k_lp + dy @ k_ld
            u_ext = learned
        elif gains.strategy == "ff":
            u_ext = (previous[:, :2] @ kp + vx * previous[:, 2:] @ kd
                     + loop.k_ff * (kappa + previous[:, 3]))
        else:
            raise ValueError(f"no linear model for strategy '{gains.strategy}'")
        _, _, state = lsim(system, np.column_stack((u_ext, kappa, dkappa)), l)
        frames.append(pd.DataFrame({"index": index, "l": l, "e_lat": state[:, 0],
                                    "e_heading": state[:, 1], "u_ext": u_ext}))
        previous = state
    return pd.concat(frames, ignore_index=True)
