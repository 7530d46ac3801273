"""Arrays of tables in a run config: ``[[platoons]]``, ``[[cut_ins]]``, ``[[removals]]`` and
``[[traffic]]`` (typed, frozen; unknown keys are rejected by
:func:`latcosim.config.run_config.build`)."""

from __future__ import annotations

from dataclasses import dataclass

from latcosim.ranges import check_range
from latcosim.road.network import LaneChange


@dataclass(frozen=True)
class PlatoonEntry:
    """One of several platoons (``[[platoons]]``); what it leaves out comes from
    ``[platoon]``, ``[road]`` and ``[controller]``.

    Attributes
    ----------
    route : tuple of str
        Its desired path's edges (empty: ``road.route``).
    lane : int, str or None
        Its preferred lane, as ``road.lane`` (None: ``road.lane``).
    lane_changes : tuple of LaneChange or None
        Its lane changes (None: ``road.lane_changes`` on ``road.route``, none on its own
        route).
    strategy : str
        Its control law (empty: ``controller.strategy``), with ``[controller]``'s gains.
    vehicles, count, spacing, headway, start, speed : optional
        As in ``[platoon]`` (``count`` such platoons one after another).
    """

    route: tuple[str, ...] = ()
    lane: int | str | None = None
    lane_changes: tuple[LaneChange, ...] | None = None
    strategy: str = ""
    vehicles: int | None = None
    count: int | None = None
    spacing: float | None = None
    headway: float | None = None
    start: float | None = None
    speed: float | None = None


@dataclass(frozen=True)
class CutIn:
    """A scripted cut-in ([[cut_ins]]).

    Attributes
    ----------
    time : float
        When the manoeuvre starts [s], [0, 1e6].
    at : float or None
        Alternatively, start when the gap's follower reaches this arc length [m].
    behind : int
        The gap behind platoon member ``behind`` (1 = leader) is cut into.
    vehicle : str
        An existing scenario vehicle that cuts in; empty: latcosim adds a car on the
        neighbouring lane beside the gap's middle, at the follower's speed.
    duration : float
        Duration of its lane change [s], (0, 1000].
    """

    time: float = 0.0
    behind: int = 1
    vehicle: str = ""
    duration: float = 3.0
    at: float | None = None

    def __post_init__(self):
        if self.time < 0.0 or self.duration <= 0.0:
            raise ValueError("cut_ins: time must not be negative and duration must be positive")
        if self.behind < 1:
            raise ValueError("cut_ins.behind counts platoon members from 1 (the leader)")
        check_range("cut_ins.time", self.time, 0.0, 1e6, "s")
        check_range("cut_ins.duration", self.duration, 0.0, 1000.0, "s", low_open=True)
        if self.at is not None:
            check_range("cut_ins.at", self.at, 0.0, 1e7, "m")


@dataclass(frozen=True)
class Flow:
    """Background traffic on one route ([[traffic]]), driven by SUMO's own models.

    Attributes
    ----------
    route : tuple of str
        Edges; empty for random trips between random edges of the network.
    vehicles_per_hour : float
        Mean rate, (0, 36000]; departures are a Poisson process seeded by
        ``simulation.seed``.
    begin, end : float
        Time span of the departures [s]; ``end`` 0 means the run's time limit.
    lane : str
        SUMO's departLane ("random", "best", "free" or an index).
    speed_factor : float
        Mean desired speed relative to the speed limits (SUMO's speedFactor).
    initial : int
        Vehicles already on the road at ``begin``: SUMO puts them at random free places
        along the route (random lanes), so a run starts in traffic instead of waiting for
        the flow to fill the road. Needs a ``route``. 0 .. 10000.
    """

    route: tuple[str, ...] = ()
    vehicles_per_hour: float = 600.0
    begin: float = 0.0
    end: float = 0.0
    lane: str = "best"
    speed_factor: float = 1.0
    initial: int = 0

    def __post_init__(self):
        if self.initial < 0:
            raise ValueError("traffic.initial must not be negative")
        if self.initial and not self.route:
            raise ValueError("traffic.initial needs a traffic.route to place the vehicles on")
        if not self.vehicles_per_hour > 0.0:
            raise ValueError("traffic.vehicles_per_hour must be positive")
        if self.begin < 0.0 or (self.end and self.end < self.begin):
            raise ValueError("traffic: need 0 <= begin <= end")
        if not self.speed_factor > 0.0:
            raise ValueError("traffic.speed_factor must be positive")
        check_range("traffic.vehicles_per_hour", self.vehicles_per_hour, 0.0, 36000.0,
                    "vehicles/h", low_open=True)
        check_range("traffic.begin", self.begin, 0.0, 1e6, "s")
        check_range("traffic.end", self.end, 0.0, 1e6, "s")
        check_range("traffic.speed_factor", self.speed_factor, 0.0, 10.0, low_open=True)
        check_range("traffic.initial", self.initial, 0, 10000)


@dataclass(frozen=True)
class Removal:
    """A platoon member taken out of the simulation ([[removals]]): its follower then follows
    its predecessor.

    Attributes
    ----------
    time : float
        When [s].
    member : int
        Which member, counted from 1 (the leader) in the platoon as it started.
    """

    time: float = 0.0
    member: int = 1

    def __post_init__(self):
        if self.time < 0.0 or self.member < 1:
            raise ValueError("removals: time must not be negative and member counts from 1")
        check_range("removals.time", self.time, 0.0, 1e6, "s")
