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
from latcosim.history import History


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
        return kernels.project_recorded(h.values, h.count, self.pointer, px, py, psi,
                                        self._back, self._width, self.span, self.local)

    def project(self, px: np.ndarray, py: np.ndarray, psi: np.ndarray) -> ReferenceTracking:
        """Project the followers' C.G. positions ``(px, py)`` on their recorded paths."""
        s, e_lat, e_heading, curvature = self.project_rows(px, py, psi)
        return ReferenceTracking(s=s, e_lat=e_lat, e_heading=e_heading, curvature=curvature)
