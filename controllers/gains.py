"""Controller gains (the paper's Table II) and the feedforward gain k_ff."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcosim.vehicle import BicycleParameters

OUTPUTS = ("e_lat", "e")


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the lateral controllers; defaults are the paper's Table II.

    Attributes
    ----------
    strategy : str
        Control law name in the registry (``"ff"`` or ``"lfp"``).
    output : str
        LFP output ``y``: ``"e_lat"`` (y = e_lat, scalar gains) or ``"e"`` (y = [e_lat,
        e_heading], gains of length 2).
    k_p : tuple of float
        [k_elat [rad/m], k_theta [-]] on [e_lat, e_heading].
    k_d : tuple of float
        [k_elat_dot [rad s/m], k_theta_dot [s]] on the *time* derivatives of the errors.
    k_lp : tuple of float
        K_LP on y (LFP).
    k_ld : tuple of float
        K_LD on y' = dy/dl, the *arc-length* derivative (LFP).
    k_ff : float or None
        Feedforward gain on the path curvature [m]; ``None`` computes it every step from the
        vehicle parameters and the current speed (:func:`feedforward_gain`).
    """

    strategy: str = "lfp"
    output: str = "e_lat"
    k_p: tuple[float, ...] = (0.06, 0.96)
    k_d: tuple[float, ...] = (0.0, 0.08)
    k_lp: tuple[float, ...] = (-0.04,)
    k_ld: tuple[float, ...] = (-0.3,)
    k_ff: float | None = None

    def __post_init__(self):
        if self.output not in OUTPUTS:
            raise ValueError(f"controller.output must be one of {OUTPUTS}, got '{self.output}'")
        if len(self.k_p) != 2 or len(self.k_d) != 2:
            raise ValueError("controller.k_p and controller.k_d need two values [e_lat, e_heading]")
        width = 1 if self.output == "e_lat" else 2
        for name in ("k_lp", "k_ld"):
            if len(getattr(self, name)) != width:
                raise ValueError(
                    f"controller.{name} needs {width} value(s) for output '{self.output}'"
                )


def feedforward_gain(p: BicycleParameters, vx, k_theta: float):
    """Feedforward gain k_ff [m] that cancels the steady-state error on a constant curvature.

    ``k_ff = a + b + m vx^2/(a+b) (b/Cf - a/Cr + a/Cr k_theta) - b k_theta`` (the paper,
    Section II-B); 1.586 m for Table I at 10 m/s with k_theta = 0.96.
    """
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    cf, cr = p.cornering_front, p.cornering_rear
    vx = np.asarray(vx, dtype=float)
    return a + b + p.mass * vx**2 / (a + b) * (b / cf - a / cr + a / cr * k_theta) - b * k_theta
