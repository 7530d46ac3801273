"""Stalls: a platoon that stands still, and why.

A member standing still (slower than :data:`latcosim.cosim.group.STANDING_SPEED`) for
``simulation.stall_time`` seconds gives a ``stalled`` event with SUMO's cause (see
:meth:`latcosim.cosim.sumo.Simulation.stall_cause`) for the frontmost standing member (the ones
behind it wait for it); one still standing after ``simulation.stall_limit`` seconds ends the
run early with that cause instead of letting it run silently to the time limit. The watch is
pure bookkeeping over ``(t, ids, vx)`` samples.
"""

from __future__ import annotations

import numpy as np

from latcosim.exceptions import LatcosimError


class Stalled(LatcosimError):
    """The platoon stood still longer than ``simulation.stall_limit`` (the message names
    SUMO's cause); the run ends early, incomplete."""


class StallWatch:
    """Standing times of a group's members, fed every few steps.

    Parameters
    ----------
    report_after : float
        Standing time [s] after which a stall is reported (once per standing spell).
    limit : float
        Standing time [s] after which the run cannot go on (0: never).
    standing_speed : float
        Below this speed [m/s] a vehicle stands still.
    """

    def __init__(self, report_after: float, limit: float, standing_speed: float):
        self.report_after, self.limit, self.standing_speed = report_after, limit, standing_speed
        self.since: dict[str, float] = {}
        self.reported: set[str] = set()

    def update(self, t: float, ids: list[str], vx: np.ndarray) -> tuple[str | None, float]:
        """Feed the speeds ``vx`` [m/s] of ``ids`` (leader first) at time ``t`` [s]; returns
        the frontmost member standing longer than ``report_after`` (or None) and how long
        it has stood [s]."""
        standing = np.asarray(vx) < self.standing_speed
        for vid, still in zip(ids, standing.tolist()):
            if still:
                self.since.setdefault(vid, t)
            else:
                self.since.pop(vid, None)
                self.reported.discard(vid)
        for vid in ids:
            if vid in self.since and t - self.since[vid] >= self.report_after - 1e-9:
                return vid, t - self.since[vid]
        return None, 0.0

    def new(self, vehicle: str) -> bool:
        """Whether ``vehicle``'s current stall is not reported yet (marks it reported)."""
        if vehicle in self.reported:
            return False
        self.reported.add(vehicle)
        return True

    def over_limit(self, duration: float) -> bool:
        """A stall of ``duration`` [s] ends the run."""
        return self.limit > 0.0 and duration >= self.limit - 1e-9
