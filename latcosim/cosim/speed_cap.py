"""A drivable speed: each platoon vehicle's speed capped by the desired path's curvature.

SUMO's speed limits ignore the curvature of the shapes inside edges and at edge joins, so a
platoon would take a city corner at the street's 13.9 m/s. The cap keeps the lateral
acceleration at most ``a_lat`` (``platoon.max_lateral_acceleration``) and looks ahead: along
the path's arc length l [m]

    v_curve(l) = sqrt(a_lat / |kappa(l)|),
    v_cap(l)   = min over l' >= l of sqrt(v_curve(l')**2 + 2 d (l' - l)),

so a vehicle braking at ``d`` (``platoon.curve_deceleration``) from its cap reaches every
curve at that curve's speed. The profile is computed once per path; each step costs one
interpolation per vehicle, and SUMO is told a vehicle's new maximum speed (its vehicle
``maxSpeed``, which SUMO's car-following model keeps below, braking and accelerating as it
does) only when it changed by more than :data:`CHANGE`. Speeds in m/s.
"""

from __future__ import annotations

import numpy as np

from latcosim import kernels

CHANGE = 0.05
"""A cap that moved less than this [m/s] since it was last sent to SUMO is not sent again."""


def curve_speeds(curvature: np.ndarray, max_lateral_acceleration: float) -> np.ndarray:
    """``sqrt(a_lat / |kappa|)`` [m/s] (infinite where the path is straight)."""
    kappa = np.abs(np.asarray(curvature, dtype=float))
    with np.errstate(divide="ignore"):
        return np.sqrt(max_lateral_acceleration / kappa)


def cap_profile(curvature: np.ndarray, spacing: float, closed: bool,
                max_lateral_acceleration: float, deceleration: float) -> np.ndarray:
    """The speed cap [m/s] at the path samples (``spacing`` [m] apart; one lap of a
    circuit, whose curves ahead include the next lap's): see the module docstring."""
    v = curve_speeds(curvature, max_lateral_acceleration)
    n = len(v)
    square = np.minimum(v, 1e3) ** 2
    if closed:
        square = np.tile(square, 2)
    # Backward pass: v_cap(l)^2 = min(v_curve(l)^2, v_cap(l + h)^2 + 2 d h), written as a
    # running minimum of v_curve(l')^2 + 2 d l' from the end, minus 2 d l.
    ramp = 2.0 * deceleration * spacing * np.arange(len(square))
    ahead = np.minimum.accumulate((square + ramp)[::-1])[::-1] - ramp
    cap = np.sqrt(np.maximum(ahead, 0.0))
    return cap[:n]


class SpeedCap:
    """The cap of one group's vehicles and what SUMO was last told.

    Parameters
    ----------
    l, cap : ndarray
        The profile: arc lengths [m] of the path samples and the cap there [m/s].
    length : float
        Lap length of a circuit [m] (arc lengths wrap), or 0 for an open path.
    """

    def __init__(self, l: np.ndarray, cap: np.ndarray, length: float = 0.0):
        self.l, self.cap, self.length = np.asarray(l, float), np.asarray(cap, float), length
        self.base: np.ndarray | None = None
        self.sent: np.ndarray | None = None

    @classmethod
    def of_path(cls, path, max_lateral_acceleration: float, deceleration: float) -> SpeedCap:
        """The cap of a :class:`latcosim.road.path.DesiredPath`."""
        c = path.curve
        cap = cap_profile(c.curvature, path.spacing, path.closed, max_lateral_acceleration,
                          deceleration)
        if path.closed:
            # One more sample at l = length, equal to the first, so interpolation wraps.
            return cls(np.append(c.l, path.length), np.append(cap, cap[0]), path.length)
        return cls(c.l, cap)

    def at(self, l: np.ndarray) -> np.ndarray:
        """The cap [m/s] at arc lengths ``l`` [m] (not above a vehicle's own maximum speed
        once :meth:`apply` has read it)."""
        l = np.mod(l, self.length) if self.length else l
        return np.interp(l, self.l, self.cap)

    def apply(self, sim, ids: list[str], l: np.ndarray) -> np.ndarray:
        """Send SUMO the caps of vehicles ``ids`` at arc lengths ``l`` where they changed
        materially; returns the caps (limited to each vehicle's own maximum speed)."""
        if self.base is None or len(self.base) != len(ids):
            self.base = sim.max_speeds(ids)
            self.sent = self.base.copy()
        cap, changed = np.empty(len(ids)), np.empty(len(ids), bool)
        # One kernel call (numpy's interpolation and comparisons, in the same arithmetic).
        if kernels.speed_cap(np.ascontiguousarray(l, dtype=float), float(self.length), self.l,
                             self.cap, self.base, self.sent, CHANGE, cap, changed):
            k = np.flatnonzero(changed)
            sim.set_max_speeds([ids[i] for i in k], cap[k])
        return cap

    def remove(self, k: int) -> None:
        """Forget member ``k`` (it left the platoon)."""
        if self.base is not None:
            self.base = np.delete(self.base, k)
            self.sent = np.delete(self.sent, k)
