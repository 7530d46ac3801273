"""Onboard sensing: each follower records the path its predecessor actually travelled.

The follower senses its predecessor's pose (C.G. position [m] and yaw [rad]) relative to its
own GNSS pose, which gives the predecessor's global pose; the sequence of these poses is the
follower's reference path. Arc length ``s`` [m] of a recorded path counts from the first
recorded sample. No desired path is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcosim.geometry import project_on_windows
from latcosim.history import History
from latcosim.path import wrap_angle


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
        """Record the predecessors' sensed poses (arrays over followers), where ``visible``."""
        h = self.history
        dx, dy = x - h.last("x"), y - h.last("y")
        moved = np.hypot(dx, dy)
        mask = (moved >= self.min_spacing) | (h.count == 0)
        if visible is not None:
            mask &= visible
        s = np.where(h.count == 0, 0.0, h.last("s") + moved)
        h.append(mask, {"x": x, "y": y, "psi": psi, "s": s})

    def relink(self, remove: int, relocate: int | None) -> None:
        """Drop row ``remove``; row ``relocate`` now serves a follower farther back, so its
        closest point is found again among all its stored samples."""
        self.history.remove_row(remove)
        self.pointer = np.delete(self.pointer, remove)
        self._relocate = {r - (r > remove) for r in getattr(self, "_relocate", set())
                          if r != remove}
        if relocate is not None:
            self._relocate.add(relocate)

    def project(self, px: np.ndarray, py: np.ndarray, psi: np.ndarray) -> ReferenceTracking:
        """Project the followers' C.G. positions ``(px, py)`` on their recorded paths."""
        h = self.history
        for row in getattr(self, "_relocate", ()):
            n = int(min(h.count[row], h.capacity))
            samples = np.arange(h.count[row] - n, h.count[row])
            d2 = ((h.values[row, samples % h.capacity, 0] - px[row]) ** 2
                  + (h.values[row, samples % h.capacity, 1] - py[row]) ** 2)
            self.pointer[row] = samples[int(np.argmin(d2))]
        self._relocate = set()
        samples = h.window(self.pointer - self._back, self._width)
        proj = project_on_windows(px, py, h.take("x", samples), h.take("y", samples))
        rows = np.arange(h.rows)
        k0 = samples[rows, proj.index]
        k1 = samples[rows, np.minimum(proj.index + 1, self._width - 1)]
        f = proj.fraction[:, None]
        pair = np.stack((k0, k1), axis=1)
        s0, s1 = h.take("s", pair).T
        p0, p1 = h.take("psi", pair).T
        self.pointer = k0
        lo = h.window(k0 - self.span, 1)[:, 0]
        hi = h.window(k0 + self.span, 1)[:, 0]
        ends = np.stack((lo, hi), axis=1)
        s_ends, psi_ends = h.take("s", ends), h.take("psi", ends)
        ds = s_ends[:, 1] - s_ends[:, 0]
        curvature = np.where(ds > 0, (psi_ends[:, 1] - psi_ends[:, 0]) / np.where(ds > 0, ds, 1), 0)
        psi_ref = p0 + f[:, 0] * (p1 - p0)
        s_ref = s0 + f[:, 0] * (s1 - s0)
        e_lat = proj.offset
        # Past the newest sample (the predecessor unseen for a while), the recorded path goes
        # on straight along the last recorded yaw.
        newest = h.count - 1
        past = (k1 == newest) & ((k0 == k1) | (proj.fraction >= 1.0 - 1e-12))
        if past.any():
            last = h.take_all(newest[:, None])[:, 0]
            x, y, yaw, s_last = last[:, 0], last[:, 1], last[:, 2], last[:, 3]
            dx, dy = px - x, py - y
            along = dx * np.cos(yaw) + dy * np.sin(yaw)
            past &= along > 0.0
            e_lat = np.where(past, -dx * np.sin(yaw) + dy * np.cos(yaw), e_lat)
            s_ref = np.where(past, s_last + along, s_ref)
            psi_ref = np.where(past, yaw, psi_ref)
            curvature = np.where(past, 0.0, curvature)
        return ReferenceTracking(
            s=s_ref,
            e_lat=e_lat,
            e_heading=wrap_angle(psi - psi_ref),
            curvature=curvature,
        )
