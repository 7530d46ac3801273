"""Placing a platoon on the desired path and giving every vehicle its SUMO route.

Initial conditions (documented in the README): at ``t = 0`` every vehicle's C.G. is on the
desired path, heading along it, with zero lateral velocity and yaw rate, at SUMO's speed.
On a circuit the leader starts ``start`` metres before the start line (``l = -start``) and the
measurement window is one full lap, ``l = 0 .. lap length``; on an open route the last vehicle
starts near the route's beginning and the window runs from the leader's start to the last
vehicle's position when the leader nears the route's end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from latcosim.config.run_config import PlatoonConfig
from latcosim.exceptions import LatcosimError
from latcosim.road.path import DesiredPath


@dataclass(frozen=True)
class Plan:
    """Where the platoon starts and when a run is over.

    Attributes
    ----------
    l0 : ndarray
        Initial arc length of each vehicle's C.G. [m], leader first.
    window : tuple of float
        Arc-length window of the L2 norms ``(start, end)`` [m].
    finish : float
        The run ends once the last vehicle passed this arc length [m] (closed path), or once
        the leader passed it (open path).
    closed : bool
        The desired path is a circuit.
    """

    l0: np.ndarray
    window: tuple[float, float]
    finish: float
    closed: bool


def offsets(platoon: PlatoonConfig, vehicle_length: float) -> np.ndarray:
    """Distance [m] along the path of every vehicle behind the first leader: ``count``
    platoons of ``vehicles``, their initial spacing apart, ``headway`` from one platoon's
    last vehicle to the next one's leader."""
    n, spacing = platoon.vehicles, platoon.initial_spacing(vehicle_length)
    length = (n - 1) * spacing + platoon.headway
    return (length * np.arange(platoon.count)[:, None]
            + spacing * np.arange(n)[None, :]).reshape(-1)


def plan(path: DesiredPath, platoon: PlatoonConfig, vehicle_length: float,
         laps: int = 1) -> Plan:
    """Initial arc lengths, L2 window and end condition for the ``platoon.count`` platoons of
    ``platoon`` on ``path`` (``laps`` laps of a circuit)."""
    behind = offsets(platoon, vehicle_length)
    margin = 2.0
    if path.closed:
        l0 = -platoon.start - behind
        if behind[-1] + platoon.start > path.length - 20.0:
            many = f"{platoon.count} platoons of " if platoon.count > 1 else ""
            raise LatcosimError(
                f"the platoon ({many}{platoon.vehicles} vehicles, spacing "
                f"{platoon.initial_spacing(vehicle_length):g} m) is longer than the circuit "
                f"({path.length:.0f} m): use fewer vehicles (--vehicles, platoon.vehicles) or "
                "a smaller spacing (--gap, platoon.spacing)"
            )
        return Plan(l0=l0, window=(0.0, laps * path.length),
                    finish=laps * path.length + margin, closed=True)
    if laps > 1:
        raise LatcosimError("simulation.laps > 1 needs a circuit: the route is open")
    return plan_from(path, vehicle_length + platoon.start + behind[::-1], vehicle_length)


def vehicle_route(route: tuple[str, ...], start_edge: str, closed: bool, laps: int) -> list[str]:
    """A vehicle's SUMO route beginning at ``start_edge``: the rest of ``route`` and, on a
    circuit, ``laps`` further laps."""
    if start_edge not in route:
        raise LatcosimError(
            f"vehicle would start on '{start_edge}', which is not on the route: "
            "change platoon.start or the spacing (--gap, platoon.spacing)"
        )
    k = route.index(start_edge)
    if not closed:
        return list(route[k:])
    return list(route[k:]) + list(route) * laps


def laps_needed(plan_: Plan, path_length: float) -> int:
    """Whole laps after the start edge's lap that cover the run on a circuit."""
    distance = plan_.finish - float(np.min(plan_.l0))
    return math.ceil(distance / path_length) + 1


def plan_from(path: DesiredPath, l0: np.ndarray, vehicle_length: float) -> Plan:
    """Window and end of a platoon already on the road at arc lengths ``l0`` (leader first):
    the window starts at the leader's place, so every vehicle has data over all of it."""
    margin = 2.0
    if path.closed:
        start = float(l0[0])
        return Plan(l0=l0, window=(start, start + path.length),
                    finish=start + path.length + margin, closed=True)
    finish = path.length - vehicle_length - margin
    end = finish - float(l0[0] - l0[-1])
    if end <= l0[0] + 10.0:
        raise LatcosimError(
            f"the route ({path.length:.0f} m) is too short for {len(l0)} vehicles spread over "
            f"{l0[0] - l0[-1]:.0f} m from l = {l0[-1]:.0f} m: give a longer route or fewer "
            "vehicles")
    # The window opens 1 m after the leader's start, so every vehicle has recorded data at
    # its first point (the first sample is the projection of the initial pose).
    return Plan(l0=l0, window=(float(l0[0]) + 1.0, float(end)), finish=finish, closed=False)


@dataclass
class Platoon:
    """The platoon's vehicles in SUMO and their model state (arrays, leader first)."""

    ids: list[str]
    state: np.ndarray
    l: np.ndarray
    off_road: np.ndarray
    routes: list[tuple[str, ...]] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    indices: list[int] = field(default_factory=list)
    route_repairs: int = 0
    off_lane: np.ndarray | None = None
    _lost_run: np.ndarray | None = None
    rows: list[int] = field(default_factory=list)
    left: list[str] = field(default_factory=list)
    departures: dict[str, dict] = field(default_factory=dict)
    removed: set[str] = field(default_factory=set)
    clearance: dict[str, float] = field(default_factory=dict)

    def __post_init__(self):
        self.rows = list(range(len(self.ids)))
        self.off_lane = np.zeros(len(self.ids), dtype=int)
        self._lost_run = np.zeros(len(self.ids), dtype=int)

    def remove(self, k: int) -> None:
        """Drop member ``k`` (index in the current platoon) from every array."""
        del self.ids[k], self.rows[k], self.routes[k]
        if self.indices:
            del self.indices[k]
        self.state = np.delete(self.state, k, axis=0)
        self.l = np.delete(self.l, k)
        self.off_road = np.delete(self.off_road, k)
        self.off_lane = np.delete(self.off_lane, k)
        self._lost_run = np.delete(self._lost_run, k)

    def off_lane_run(self, lost: np.ndarray) -> np.ndarray:
        """Consecutive lane checks each vehicle has been off SUMO's lanes."""
        self._lost_run = np.where(lost, self._lost_run + 1, 0)
        return self._lost_run
