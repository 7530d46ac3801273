"""Onboard sensing: each follower records the path its predecessor actually travelled.

The follower senses its predecessor's pose (C.G. position [m] and yaw [rad]) relative to its
own GNSS pose, which gives the predecessor's global pose; the sequence of these poses is the
follower's reference path. Arc length ``s`` [m] of a recorded path counts from the first
recorded sample. No desired path is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcosim.information import sensing as product_sensing
from latcosim.road.geometry import project_on_windows
from latcosim.road.path import wrap_angle
from tests.unit.reference.history import History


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
        self._ends = np.array([-self.span, self.span])

    # The start seed on a curve is the product's (it fills the history before the first
    # step; not part of the per-step work the kernels replace).
    seed_between = product_sensing.RecordedPaths.seed_between
    _hermite = product_sensing.RecordedPaths._hermite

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
        mask = moved >= self.min_spacing
        s = h.last("s") + moved
        if not h.filled:
            empty = h.count == 0
            mask |= empty
            s = np.where(empty, 0.0, s)
        if visible is not None:
            mask &= visible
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
            samples, stored = h.stored(row)
            d2 = (stored[:, 0] - px[row]) ** 2 + (stored[:, 1] - py[row]) ** 2
            self.pointer[row] = samples[int(np.argmin(d2))]
        self._relocate = set()
        samples = h.window(self.pointer - self._back, self._width)
        window = h.take_all(samples)  # (rows, width, (x, y, psi, s))
        proj = project_on_windows(px, py, window[:, :, 0], window[:, :, 1])
        rows = h.row_numbers
        i1 = np.minimum(proj.index + 1, self._width - 1)
        k0, k1 = samples[rows, proj.index], samples[rows, i1]
        # psi and s at the closest point.
        first = window[rows, proj.index, 2:]
        psi_ref, s_ref = (first + proj.fraction[:, None] * (window[rows, i1, 2:] - first)).T
        self.pointer = k0
        # d theta_ref / ds by a central difference over span samples each way.
        ends = h.take_all(h.clip(k0[:, None] + self._ends))
        ds = ends[:, 1, 3] - ends[:, 0, 3]
        ahead = ds > 0
        curvature = np.where(ahead, (ends[:, 1, 2] - ends[:, 0, 2]) / np.where(ahead, ds, 1), 0)
        e_lat = proj.offset
        # Past the newest sample (the predecessor unseen for a while), the recorded path goes
        # on straight along the last recorded yaw.
        newest = h.count - 1
        past = k1 == newest
        if past.any():
            past &= (k0 == k1) | (proj.fraction >= 1.0 - 1e-12)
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
