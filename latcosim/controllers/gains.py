"""Controller gains (the paper's Table II) and the feedforward gain k_ff."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcosim.ranges import check_range
from latcosim.vehicle.bicycle import BicycleParameters

OUTPUTS = ("e_lat", "e")
LEADER_LAWS = ("paper", "pure_pursuit", "stanley")

MAX_GAIN = 1000.0
"""Largest magnitude of a controller gain."""


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the lateral controllers; defaults are the paper's Table II.

    Attributes
    ----------
    strategy : str
        Control law name in the registry: ``"ff"``, ``"lfp"`` (the paper's),
        ``"pure_pursuit"``, ``"stanley"`` (every vehicle tracks the desired path) or
        ``"look_ahead"`` (followers steer on the sensed predecessor pose only).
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
    look_ahead : float
        Pure pursuit: look-ahead distance at standstill [m]; the goal point lies
        ``look_ahead + look_ahead_time vx`` along the desired path ahead of the C.G.
    look_ahead_time : float
        Pure pursuit: look-ahead time [s] (the speed-proportional part of the distance).
    stanley_gain : float
        Stanley: gain k [1/s] of ``atan(k e_front / (k_soft + vx))``.
    stanley_softening : float
        Stanley: softening speed k_soft [m/s].
    stanley_yaw_damping : float
        Stanley: yaw-rate damping k_yaw [s] on ``r - vx kappa`` (Hoffmann et al. 2007).
    follower_look_ahead : float
        Look-ahead follower: distance d [m] ahead of the follower's C.G. of the point kept
        on the predecessor's heading line. The default, half the default spacing, cancels
        the chord's corner cutting to first order (see :mod:`latcosim.theory.baselines`).
    follower_gains : tuple of float
        Look-ahead follower: ``[k_y [rad/m], k_psi [-]]`` on the look-ahead point's offset
        from the predecessor's heading line and on the relative yaw.
    leader : str
        Look-ahead follower strategy: the leader's law on the desired path, ``"paper"``
        (``-K_P e - K_D e_dot + k_ff kappa``, as FF and LFP leaders), ``"pure_pursuit"``
        or ``"stanley"``.

    k_p, k_d, k_lp, k_ld and k_ff are finite, in [-1000, 1000].
    """

    strategy: str = "lfp"
    output: str = "e_lat"
    k_p: tuple[float, ...] = (0.06, 0.96)
    k_d: tuple[float, ...] = (0.0, 0.08)
    k_lp: tuple[float, ...] = (-0.04,)
    k_ld: tuple[float, ...] = (-0.3,)
    k_ff: float | None = None
    look_ahead: float = 4.0
    look_ahead_time: float = 0.6
    stanley_gain: float = 2.5
    stanley_softening: float = 1.0
    stanley_yaw_damping: float = 0.1
    follower_look_ahead: float = 10.0
    follower_gains: tuple[float, ...] = (0.1, 0.0)
    leader: str = "paper"

    def __post_init__(self):
        import math

        for name in ("look_ahead", "look_ahead_time", "stanley_gain", "stanley_softening",
                     "stanley_yaw_damping", "follower_look_ahead"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"controller.{name} must be finite and not negative, got {value}")
        if self.look_ahead + self.look_ahead_time <= 0.0:
            raise ValueError("controller.look_ahead or controller.look_ahead_time must be positive")
        if len(self.follower_gains) != 2 or not all(math.isfinite(g) for g in self.follower_gains):
            raise ValueError("controller.follower_gains needs two finite values [k_y, k_psi]")
        if self.leader not in LEADER_LAWS:
            raise ValueError(f"controller.leader must be one of {LEADER_LAWS}, got '{self.leader}'")
        if self.output not in OUTPUTS:
            raise ValueError(f"controller.output must be one of {OUTPUTS}, got '{self.output}'")
        if len(self.k_p) != 2 or len(self.k_d) != 2:
            raise ValueError("controller.k_p and controller.k_d need two values [e_lat, e_heading]")
        for name in ("k_p", "k_d", "k_lp", "k_ld"):
            for i, value in enumerate(getattr(self, name)):
                check_range(f"controller.{name}[{i}]", value, -MAX_GAIN, MAX_GAIN)
        if self.k_ff is not None:
            check_range("controller.k_ff", self.k_ff, -MAX_GAIN, MAX_GAIN, "m")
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
