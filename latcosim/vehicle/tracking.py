"""Tracking errors of vehicles against a path, and their exact time and arc-length rates.

Conventions: ``e_lat`` [m] positive when the C.G. is left of the path; ``e_heading`` [rad] is
the vehicle's yaw minus the path heading (counter-clockwise positive); ``l`` [m] arc length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ErrorRates:
    """Rates of the tracking errors (arrays over vehicles).

    Attributes
    ----------
    e_lat : ndarray
        d e_lat / dt [m/s].
    e_heading : ndarray
        d e_heading / dt [rad/s].
    l : ndarray
        d l / dt, the speed of the closest point along the path [m/s].
    """

    e_lat: np.ndarray
    e_heading: np.ndarray
    l: np.ndarray

    def per_arc_length(self):
        """``(d e_lat/dl [-], d e_heading/dl [rad/m])``; zero where the path point stands still."""
        safe = np.where(np.abs(self.l) > 1e-6, self.l, np.inf)
        return self.e_lat / safe, self.e_heading / safe


def error_rates(e_lat, e_heading, curvature, vx, vy, r) -> ErrorRates:
    """Exact kinematic rates of the errors of a rigid body against a curve.

    With the C.G. at signed distance ``e_lat`` from a path of curvature ``curvature`` and the
    body at angle ``e_heading`` to its tangent, moving with body velocities ``vx, vy`` [m/s]
    and yaw rate ``r`` [rad/s]::

        d e_lat/dt     = vx sin(e_heading) + vy cos(e_heading)
        d l/dt         = (vx cos(e_heading) - vy sin(e_heading)) / (1 - curvature e_lat)
        d e_heading/dt = r - curvature dl/dt
    """
    cos, sin = np.cos(e_heading), np.sin(e_heading)
    l_rate = (vx * cos - vy * sin) / (1.0 - curvature * e_lat)
    return ErrorRates(
        e_lat=vx * sin + vy * cos,
        e_heading=r - curvature * l_rate,
        l=l_rate,
    )
