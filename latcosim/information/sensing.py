"""Onboard sensing: each follower records the path its predecessor actually travelled.

The follower senses its predecessor's pose (C.G. position [m] and yaw [rad]) relative to its
own GNSS pose, which gives the predecessor's global pose; the sequence of these poses is the
follower's reference path. Arc length ``s`` [m] of a recorded path counts from the first
recorded sample. No desired path is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcosim import kernels
from latcosim.information.history import History


@dataclass(frozen=True)
class ReferenceTracking:
    """Followers' closest points on their recorded reference paths.

    Attributes
    ----------
    s : ndarray
        Arc length of the closest point along the recorded path [m].
    e_lat : ndarray
        Signed lateral distance from the recorded path [m], left positive.
    e_heading : ndarray
        Yaw minus the predecessor's recorded yaw at the closest point [rad].
    curvature : ndarray
        Arc-length derivative of the recorded yaw, d theta_ref / ds [1/m].
    """

    s: np.ndarray
    e_lat: np.ndarray
    e_heading: np.ndarray
    curvature: np.ndarray


class RecordedPaths:
    """Recorded predecessor paths of ``followers`` vehicles.

    Parameters
    ----------
    followers : int
        Number of followers (row ``j`` is follower ``j + 1``, recording vehicle ``j``).
    min_spacing : float
        A new pose is recorded once the predecessor moved this far [m].
    history_length : float
        Length of path kept [m]; must exceed the spacing between vehicles.
    derivative_span : float
        Half-span of the central difference giving the reference curvature [m].
    """

    def __init__(self, followers: int, min_spacing: float = 0.05, history_length: float = 400.0,
                 derivative_span: float = 1.0):
        capacity = int(2 ** np.ceil(np.log2(history_length / min_spacing + 1)))
        self.history = History(followers, ("x", "y", "psi", "s"), capacity)
        self.min_spacing = min_spacing
        self.span = max(round(derivative_span / min_spacing), 1)
        self.pointer = np.zeros(followers, dtype=np.int64)
        self._back = 20
        self._width = 120
        self.local = True
        """Search from the pointer towards the closest segment (False: every segment of the
        window, the reference the tests compare with)."""

    def seed_straight(self, x, y, psi, length: float, follower_distance: np.ndarray) -> None:
        """Fill each path with the straight line of ``length`` [m] ending at the predecessor's
        pose ``(x, y, psi)``: before the start, the platoon is assumed to have driven straight.
        ``follower_distance`` [m] is how far behind the predecessor each follower is."""
        n = int(np.ceil(length / self.min_spacing))
        for k in range(n, -1, -1):
            back = k * self.min_spacing
            self.history.append(np.ones(len(x), bool), {
                "x": x - back * np.cos(psi), "y": y - back * np.sin(psi), "psi": psi,
                "s": np.full(len(x), length - back)})
        behind = np.round(np.asarray(follower_distance) / self.min_spacing).astype(np.int64)
        self.pointer = np.maximum(self.history.count - 1 - behind, 0)

    def seed_between(self, x, y, psi, fx, fy, fpsi, back: float = 20.0) -> None:
        """Fill each path with what the predecessor drove before the start, as far as the
        follower can tell from the two poses: the cubic Hermite curve from the follower's
        C.G. pose ``(fx, fy, fpsi)`` to the predecessor's ``(x, y, psi)``, its tangents scaled
        so that poses on a circular arc give that arc (within 0.1 % of the radius up to a
        110 degree turn), and behind the follower the straight line along its heading (at
        least ``back`` [m]). On a route that starts in a curve this places each follower on
        its recorded path (the straight seed, :meth:`seed_straight`, would put it metres
        off). Samples are ``min_spacing`` apart counted back from each predecessor, so a
        row's path does not depend on the other rows; each pointer is at its follower."""
        x, y, psi = (np.asarray(a, dtype=float) for a in (x, y, psi))
        fx, fy, fpsi = (np.asarray(a, dtype=float) for a in (fx, fy, fpsi))
        rows = len(x)
        curves = [self._hermite(x[r], y[r], psi[r], fx[r], fy[r], fpsi[r]) for r in range(rows)]
        lengths = np.array([arc[-1] for arc, *_ in curves])
        n = int(np.ceil((float(np.max(lengths, initial=0.0)) + back) / self.min_spacing))
        behind = self.min_spacing * np.arange(n, -1, -1)   # distance back from the predecessor
        columns = np.empty((4, rows, n + 1))
        for r, (arc, cx, cy, yaw) in enumerate(curves):
            on_curve = arc[-1] - behind
            inside = on_curve >= 0.0
            straight = np.minimum(on_curve, 0.0)
            columns[0, r] = np.where(inside, np.interp(on_curve, arc, cx),
                                     fx[r] + straight * np.cos(yaw[0]))
            columns[1, r] = np.where(inside, np.interp(on_curve, arc, cy),
                                     fy[r] + straight * np.sin(yaw[0]))
            columns[2, r] = np.where(inside, np.interp(on_curve, arc, yaw), yaw[0])
            columns[3, r] = behind[0] - behind
        for k in range(n + 1):
            self.history.append(np.ones(rows, bool), {
                "x": columns[0, :, k], "y": columns[1, :, k], "psi": columns[2, :, k],
                "s": columns[3, :, k]})
        start = self.history.count - 1 - n
        self.pointer = start + n - np.round(lengths / self.min_spacing).astype(np.int64)

    def _hermite(self, x: float, y: float, psi: float, fx: float, fy: float, fpsi: float):
        """``(arc, x, y, yaw)`` of the Hermite curve of :meth:`seed_between`, finely sampled;
        yaw unwrapped and ending exactly at ``psi``."""
        chord = float(np.hypot(x - fx, y - fy))
        # Tangent length: the chord, scaled so that poses on a circular arc of turn theta
        # give (almost) that arc: 4 R tan(theta / 4) = chord 2 tan(theta / 4) / sin(theta / 2).
        theta = abs(float(np.angle(np.exp(1j * (psi - fpsi)))))
        d = chord * (2 * np.tan(theta / 4) / np.sin(theta / 2) if theta > 1e-9 else 1.0)
        u = np.linspace(0.0, 1.0, int(np.ceil(4.0 * chord / self.min_spacing)) + 2)
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, \
            -2 * u**3 + 3 * u**2, u**3 - u**2
        g00, g10, g01, g11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, \
            3 * u**2 - 2 * u
        c0, s0, c1, s1 = np.cos(fpsi), np.sin(fpsi), np.cos(psi), np.sin(psi)
        cx = h00 * fx + h10 * d * c0 + h01 * x + h11 * d * c1
        cy = h00 * fy + h10 * d * s0 + h01 * y + h11 * d * s1
        tx = g00 * fx + g10 * d * c0 + g01 * x + g11 * d * c1
        ty = g00 * fy + g10 * d * s0 + g01 * y + g11 * d * s1
        yaw = np.unwrap(np.arctan2(ty, tx))
        yaw += 2 * np.pi * np.round((psi - yaw[-1]) / (2 * np.pi))
        yaw[-1] = psi
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(cx), np.diff(cy)))])
        return arc, cx, cy, yaw

    def record(self, x: np.ndarray, y: np.ndarray, psi: np.ndarray,
               visible: np.ndarray | None = None) -> None:
        """Record the predecessors' sensed poses (arrays over followers), where ``visible``
        (:func:`latcosim.kernels.record_poses`)."""
        h = self.history
        if visible is None:
            visible = np.ones(h.rows, bool)
        x, y, psi = (np.ascontiguousarray(a, dtype=float) for a in (x, y, psi))
        h.counted(*kernels.record_poses(h.values, h.count, h.newest, x, y, psi, visible,
                                        self.min_spacing))

    def relink(self, remove: int, relocate: int | None) -> None:
        """Drop row ``remove``; row ``relocate`` now serves a follower farther back, so its
        closest point is found again among all its stored samples."""
        self.history.remove_row(remove)
        self.pointer = np.delete(self.pointer, remove)
        self._relocate = {r - (r > remove) for r in getattr(self, "_relocate", set())
                          if r != remove}
        if relocate is not None:
            self._relocate.add(relocate)

    def locate(self, px: np.ndarray, py: np.ndarray) -> None:
        """Find the pointers of rows marked by :meth:`relink` among all their samples."""
        h = self.history
        for row in getattr(self, "_relocate", ()):
            samples, stored = h.stored(row)
            d2 = (stored[:, 0] - px[row]) ** 2 + (stored[:, 1] - py[row]) ** 2
            self.pointer[row] = samples[int(np.argmin(d2))]
        self._relocate = set()

    def project_rows(self, px: np.ndarray, py: np.ndarray, psi: np.ndarray) -> np.ndarray:
        """:meth:`project` as the rows ``(s, e_lat, e_heading, curvature)`` (4, followers)
        (:func:`latcosim.kernels.project_recorded`: O(1) per follower, from its pointer)."""
        self.locate(px, py)
        px, py, psi = (np.ascontiguousarray(a, dtype=float) for a in (px, py, psi))
        h = self.history
        out = np.empty((4, len(px)))
        kernels.project_recorded(h.values, h.count, self.pointer, px, py, psi, self._back,
                                 self._width, self.span, self.local, out)
        return out

    def project(self, px: np.ndarray, py: np.ndarray, psi: np.ndarray) -> ReferenceTracking:
        """Project the followers' C.G. positions ``(px, py)`` on their recorded paths."""
        s, e_lat, e_heading, curvature = self.project_rows(px, py, psi)
        return ReferenceTracking(s=s, e_lat=e_lat, e_heading=e_heading, curvature=curvature)
