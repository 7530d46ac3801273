"""What every lateral control law sees and returns, and the registry of control laws.

Arrays run over the platoon's vehicles, leader first. Frames: global X-Y [m], yaw [rad]
counter-clockwise from X; steering [rad] left positive.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from latcosim import kernels as k
from latcosim.controllers.gains import ControllerGains, feedforward_gain
from latcosim.information.channel import Information
from latcosim.vehicle.bicycle import BicycleParameters


@dataclass(frozen=True)
class Observation:
    """One step's measurements of the platoon.

    Own motion (GNSS/IMU) of every vehicle: ``x, y`` C.G. [m], ``psi`` yaw [rad], ``vx, vy``
    body velocities [m/s], ``r`` yaw rate [rad/s]. Against the desired path (only strategies
    that know the desired path may read these): ``l`` arc length [m], ``e_lat`` [m],
    ``e_heading`` [rad], their time derivatives ``e_lat_rate`` [m/s] and
    ``e_heading_rate`` [rad/s], ``l_rate`` [m/s], and the path ``curvature`` [1/m] at ``l``.
    ``visible[i]``: vehicle ``i``'s onboard sensor sees its predecessor (None: all do).
    ``rows``: the same values packed as rows (:data:`latcosim.kernels.OBS_ROWS` x vehicles,
    rows ``latcosim.kernels.OBS_*``) for the compiled kernels; see :meth:`packed`.
    """

    t: float
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    r: np.ndarray
    l: np.ndarray
    e_lat: np.ndarray
    e_heading: np.ndarray
    e_lat_rate: np.ndarray
    e_heading_rate: np.ndarray
    l_rate: np.ndarray
    curvature: np.ndarray
    visible: np.ndarray | None = None
    rows: np.ndarray | None = None

    @classmethod
    def of_rows(cls, rows: np.ndarray, t: float, visible: np.ndarray | None = None):
        """The observation whose fields are the rows of the packed array ``rows`` (from
        :func:`latcosim.kernels.track`). Built without the dataclass's ``__init__`` (a
        frozen one sets its 16 fields one ``object.__setattr__`` at a time, a cost of every
        control step): the same fields, the rows taken in their packed order."""
        obs = object.__new__(cls)
        fields = obs.__dict__
        fields.update(zip(_ROW_FIELDS, rows))
        fields["t"], fields["visible"], fields["rows"] = t, visible, rows
        return obs

    def packed(self) -> np.ndarray:
        """The values as the kernels' packed rows (built if the observation has none)."""
        if self.rows is not None:
            return self.rows
        rows = np.zeros((k.OBS_ROWS, len(self.vx)))
        for index, value in ((k.OBS_X, self.x), (k.OBS_Y, self.y), (k.OBS_PSI, self.psi),
                             (k.OBS_VX, self.vx), (k.OBS_VY, self.vy), (k.OBS_R, self.r),
                             (k.OBS_L, self.l), (k.OBS_E_LAT, self.e_lat),
                             (k.OBS_E_HEADING, self.e_heading),
                             (k.OBS_E_LAT_RATE, self.e_lat_rate),
                             (k.OBS_E_HEADING_RATE, self.e_heading_rate),
                             (k.OBS_L_RATE, self.l_rate), (k.OBS_CURVATURE, self.curvature)):
            rows[index] = value
        return rows


_ROW_FIELDS = ("x", "y", "psi", "vx", "vy", "r", "l", "e_lat", "e_heading", "e_lat_rate",
               "e_heading_rate", "l_rate", "curvature")
"""The fields of :class:`Observation` that are rows of the packed observation, in the
order of its rows (``latcosim.kernels.OBS_X`` = 0 ... ``OBS_CURVATURE`` = 12)."""


@dataclass(frozen=True)
class Command:
    """A control law's output: ``steer`` [rad] per vehicle, plus named per-vehicle columns
    worth logging (NaN where a column does not apply to a vehicle)."""

    steer: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)


class LateralController(Protocol):
    """A lateral control law for a whole platoon."""

    def steer(self, observation: Observation) -> Command:
        """Steering angles for this step."""
        ...

    def relink(self, leaving: int) -> None:
        """Platoon member ``leaving`` (leader 0) left; the chain closes around it."""
        ...


Factory = Callable[[ControllerGains, BicycleParameters, "np.ndarray | int", float, Information],
                   LateralController]
"""Builds a controller from gains, vehicle parameters, the chain (``leaders`` mask, or a
platoon size), spacing [m] and the information channels."""


def leader_mask(leaders: np.ndarray | int) -> np.ndarray:
    """The chain of vehicles a controller steers, as a bool mask over them (leader first):
    ``True`` where a platoon begins. Each other vehicle follows the one before it. An int
    ``n`` means one platoon of ``n`` vehicles."""
    if isinstance(leaders, (int, np.integer)):
        mask = np.zeros(int(leaders), dtype=bool)
        mask[:1] = True
        return mask
    mask = np.asarray(leaders, dtype=bool).copy()
    if len(mask) and not mask[0]:
        raise ValueError("the first vehicle of a chain must lead a platoon")
    return mask


class Chain:
    """Who follows whom among a controller's vehicles (several platoons one after another in
    one array): ``followers`` are the indices of vehicles with a predecessor, in order (row
    ``j`` of a controller's buffers belongs to follower ``followers[j]``), and
    ``predecessors = followers - 1``."""

    def __init__(self, leaders: np.ndarray | int):
        self.leaders = leader_mask(leaders)
        self._index()

    def _index(self) -> None:
        self.followers = np.flatnonzero(~self.leaders)
        self.predecessors = self.followers - 1
        self.single = bool(len(self.leaders) and self.leaders.sum() == 1)

    @property
    def rows(self) -> int:
        """Number of followers (buffer rows)."""
        return len(self.followers)

    def leave(self, leaving: int) -> tuple[int | None, int | None]:
        """Vehicle ``leaving`` left: its follower in the same platoon now follows its
        predecessor, inheriting the row of what the leaving vehicle knew of that one (or, if
        the leader left, leads). Returns ``(remove, relocate)``: the buffer row to drop (None:
        none) and the row, numbered after the drop, whose follower is now farther back from
        its predecessor (None: none)."""
        row = {int(f): j for j, f in enumerate(self.followers)}
        has_follower = leaving + 1 < len(self.leaders) and not self.leaders[leaving + 1]
        remove = relocate = None
        if self.leaders[leaving]:
            if has_follower:
                remove = row[leaving + 1]
                self.leaders[leaving + 1] = True
        elif has_follower:
            remove, relocate = row[leaving + 1], row[leaving]
        else:
            remove = row[leaving]
        self.leaders = np.delete(self.leaders, leaving)
        self._index()
        return remove, relocate


def feedback(gains: ControllerGains, e_lat, e_heading, e_lat_rate, e_heading_rate):
    """``-K_P e - K_D e_dot`` [rad] for errors against whatever path is tracked (a zero
    derivative gain skips its term)."""
    kp, kd = gains.k_p, gains.k_d
    total = kp[0] * e_lat + kp[1] * e_heading
    if kd[0]:
        total = total + kd[0] * e_lat_rate
    if kd[1]:
        total = total + kd[1] * e_heading_rate
    return -total


def feedforward(gains: ControllerGains, p: BicycleParameters, vx):
    """k_ff [m] per vehicle: the configured value, or computed from the current speed."""
    if gains.k_ff is not None:
        return np.full(np.shape(vx), gains.k_ff)
    return feedforward_gain(p, vx, gains.k_p[1])


def kernel_gains(gains: ControllerGains) -> np.ndarray:
    """The gains as the kernels take them: ``k_p[0], k_p[1], k_d[0], k_d[1]``, then ``k_lp``
    and ``k_ld`` (:mod:`latcosim.kernels`)."""
    return np.array([*gains.k_p, *gains.k_d, *gains.k_lp, *gains.k_ld], dtype=float)
