"""Vehicle bodies as oriented rectangles: overlap by the separating-axis test.

A body is its centre ``(x, y)`` [m], heading ``psi`` [rad, counter-clockwise from the x
axis], ``length`` and ``width`` [m]. All functions broadcast over arrays of bodies.
"""

from __future__ import annotations

import numpy as np


def body_centre(x_front, y_front, psi, length):
    """Centre of a body [m] from its front-bumper centre and heading."""
    return x_front - 0.5 * length * np.cos(psi), y_front - 0.5 * length * np.sin(psi)


def overlap_depth(xa, ya, psia, la, wa, xb, yb, psib, lb, wb):
    """Penetration depth [m] of two oriented rectangles: the shortest distance one must move
    to separate them (positive when they overlap), by the separating-axis test over the four
    edge normals. Zero when they touch; negative when apart (then ``-depth`` is the largest
    gap along one of the four axes, a lower bound on their distance)."""
    dx, dy = np.subtract(xb, xa), np.subtract(yb, ya)
    ca, sa, cb, sb = np.cos(psia), np.sin(psia), np.cos(psib), np.sin(psib)
    hla, hwa, hlb, hwb = 0.5 * la, 0.5 * wa, 0.5 * lb, 0.5 * wb
    depth = None
    for ux, uy in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = hla * np.abs(ux * ca + uy * sa) + hwa * np.abs(-ux * sa + uy * ca)
        rb = hlb * np.abs(ux * cb + uy * sb) + hwb * np.abs(-ux * sb + uy * cb)
        gap = ra + rb - np.abs(ux * dx + uy * dy)
        depth = gap if depth is None else np.minimum(depth, gap)
    return depth


def reach(length, width):
    """Half diagonal of a body [m]: two bodies whose centres are farther apart than the sum
    of their reaches cannot overlap."""
    return 0.5 * np.hypot(length, width)
