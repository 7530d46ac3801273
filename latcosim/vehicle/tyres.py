"""Lateral tyre forces of an axle: linear, and the Fiala brush model with a friction limit.

Slip angle ``alpha`` [rad] of an axle (positive when the force it makes points left):
front ``alpha_f = delta - atan((vy + a r)/vx)``, rear ``alpha_r = -atan((vy - b r)/vx)``.
``C`` [N/rad] is the axle's cornering stiffness, ``Fz`` [N] its normal load, ``mu`` the
tyre-road friction coefficient.

Fiala brush model (E. Fiala, 1954; in the form of H. B. Pacejka, *Tire and Vehicle
Dynamics*, 3rd ed., 2012, Section 3.2, and of J. C. Kegelman / R. Y. Hindiyeh and
J. C. Gerdes' vehicle-dynamics work): with ``t = tan(alpha)`` and the sliding slip angle
``alpha_sl = atan(3 mu Fz / C)``::

    F = C t - C^2 / (3 mu Fz) |t| t + C^3 / (27 mu^2 Fz^2) t^3     for |alpha| < alpha_sl
    F = mu Fz sign(alpha)                                          otherwise

Its slope at zero slip is ``C`` (the linear tyre) and it reaches ``mu Fz`` at ``alpha_sl``
with zero slope: the axle slides.
"""

from __future__ import annotations

import numpy as np

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2]."""


def sliding_slip(cornering: float, friction: float, load) -> np.ndarray:
    """``alpha_sl = atan(3 mu Fz / C)`` [rad], where the Fiala tyre starts to slide."""
    return np.arctan(3.0 * friction * np.asarray(load, float) / cornering)


def fiala_force(alpha, cornering: float, friction: float, load):
    """Fiala lateral force [N] of an axle at slip angle ``alpha`` [rad]."""
    alpha = np.asarray(alpha, float)
    limit = friction * np.asarray(load, float)
    t = np.tan(np.clip(alpha, -1.5, 1.5))
    ratio = cornering / (3.0 * limit)
    force = cornering * t * (1.0 - ratio * np.abs(t) + ratio * ratio * t * t / 3.0)
    sliding = np.abs(t) >= 1.0 / ratio
    return np.where(sliding, limit * np.sign(alpha), force)


def usage(force, alpha, cornering: float, friction: float, load, tyres: str):
    """How much of its friction an axle uses [-]: ``|F| / (mu Fz)`` below the limit; beyond
    it (a Fiala tyre sliding) ``|alpha| / alpha_sl``, and for linear tyres simply
    ``|F| / (mu Fz)``, which exceeds 1 where the linear tyre gives more than friction could.
    At least 1 means saturated, for either model."""
    limit = friction * np.asarray(load, float)
    used = np.abs(force) / limit
    if tyres == "linear":
        return used
    beyond = np.abs(alpha) / sliding_slip(cornering, friction, load)
    return np.where(beyond >= 1.0, beyond, np.minimum(used, 1.0))
