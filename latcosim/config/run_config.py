"""Typed, frozen run configuration, loaded from TOML; unknown keys and bad values raise.

A config file has the sections ``[road]`` (alias ``[scenario]``), ``[platoon]``, ``[vehicle]``, ``[controller]``,
``[simulation]`` and ``[output]``; every key has a default except ``road.net``. Relative paths
resolve against the directory of the config file. ``--set section.key=value`` overrides take
TOML values (``--set controller.k_lp=[-0.05]``).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from latcosim.config.tables import CutIn, Flow, PlatoonEntry, Removal
from latcosim.controllers.gains import ControllerGains
from latcosim.exceptions import ConfigError, LatcosimError
from latcosim.information.channel import ChannelConfig, SensingConfig
from latcosim.ranges import MAX_INTEGER, MAX_NUMBER, check_range
from latcosim.road.lanes import parse_lane
from latcosim.road.network import LaneChange
from latcosim.vehicle.bicycle import BicycleParameters

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass(frozen=True)
class RoadConfig:
    """Network and desired path.

    Attributes
    ----------
    net : str
        SUMO ``.net.xml`` file.
    path_file : str
        Optional TOML file with ``route``, ``lane`` and ``lane_changes`` (as below); it
        fills the ones not given here (a key given in the config or by ``--set`` wins).
    route : tuple of str
        Edges of the desired path; a route whose last edge leads back to its first is a
        circuit, driven lap after lap.
    route_file, route_id : str
        Alternatively, a SUMO route file and the id of a route, vehicle, flow or trip in it
        whose edges are the route (a trip is routed by SUMO's router).
    from_edge, to_edge : str
        Alternatively, the route's first and last edge: SUMO's router (sumolib, the fastest
        route for ``simulation.vehicle_class``) finds the edges between.
    lane : int or str
        Preferred lane: an index (0 = rightmost), or ``"right"`` / ``"left"`` (the outermost
        lane allowing the vehicle class). Without ``lane_changes`` the path follows the lane
        sequence that SUMO's connections allow the class, as near this lane as the route
        permits, with lane changes placed automatically (see :mod:`latcosim.road.lanes`); with
        ``lane_changes``, an index: the lane at the start of the route.
    lane_changes : tuple of LaneChange
        Lane changes of the desired path: ``{edge, pos, length, to_lane}`` or
        ``{at, length, to_lane}`` with ``at`` the distance along the route [m]. Given, they
        replace the automatic ones.
    polyline : str
        Optional CSV file with columns ``x, y`` [m, network frame]: an explicit desired path
        that replaces the lane-following one (the route still carries the vehicles in SUMO).
        Closed when its ends are less than 2 m apart.
    allow_crossing : bool
        Accept an explicit polyline that crosses itself (a figure eight); rejected otherwise.
    sumocfg : str
        Optional SUMO configuration (``.sumocfg``): its network, demand and options run
        untouched around the platoon; ``net`` defaults to its network.
    smoothing_length : float or None
        A fixed length scale [m] of the lane-shape smoothing (left out: adapted along the
        path to the drawn network). The adaptive one (:mod:`latcosim.road.curvature`) is the
        longest of 1 .. 43 m that keeps the path within 0.15 m of the shape points; 1 m is
        what the paper's finely drawn test track is made for. Either way, where the lanes
        are drawn tighter than the vehicle can steer (``vehicle.max_steer``), the path
        rounds them. Range [0.01, 200] m.
    """

    net: str = ""
    path_file: str = ""
    route: tuple[str, ...] = ()
    route_file: str = ""
    route_id: str = ""
    from_edge: str = ""
    to_edge: str = ""
    lane: int | str = 0
    lane_changes: tuple[LaneChange, ...] = ()
    polyline: str = ""
    allow_crossing: bool = False
    sumocfg: str = ""
    smoothing_length: float | None = None

    def __post_init__(self):
        if self.smoothing_length is not None and not 0.01 <= self.smoothing_length <= 200.0:
            raise ValueError("road.smoothing_length must be in [0.01, 200] m (leave it out to "
                             "adapt it to the network)")
        parse_lane(self.lane)
        if bool(self.route_file) != bool(self.route_id):
            raise ValueError("road.route_file and road.route_id go together (--route-file "
                             "FILE --route-id ID): give both")
        if bool(self.from_edge) != bool(self.to_edge):
            raise ValueError("road.from_edge and road.to_edge go together (--from EDGE --to "
                             "EDGE): give both")
        if self.route_file and self.from_edge:
            raise ValueError("give road.route_file or road.from_edge/to_edge, not both")
        if isinstance(self.lane, str) and self.lane_changes:
            raise ValueError("road.lane_changes need road.lane as an index (the start lane)")


CAR_CLASSES = ("passenger", "private", "vip", "taxi", "evehicle", "authority", "emergency",
               "custom1", "custom2")
"""SUMO vehicle classes of cars, in the order ``simulation.vehicle_class = ""`` tries them."""

SPACING_MINIMUM = 20.0
"""Smallest default initial spacing [m] (the paper's)."""

SUMO_MIN_GAP = 2.5
"""SUMO's default minimum gap of a passenger car [m] (vType minGap)."""

SPACING_MARGIN = 1.25
"""Factor on the secure gap ``time_gap * speed`` in the default spacing."""

CAR_FOLLOWING = ("Krauss", "IDM", "ACC", "CACC")

TYPE_ID = "latcosim_platoon"
"""SUMO vehicle type of an inserted platoon (of the first group)."""


def type_id(group: int) -> str:
    """SUMO vehicle type of the platoons of group ``group`` (0 first)."""
    return TYPE_ID if group == 0 else f"{TYPE_ID}_{group}"


MAX_VEHICLES = 10000
"""Platoon vehicles of one ``[platoon]`` (``vehicles * count``)."""

MAX_DEPART = 86400.0
"""Latest ``platoon.depart`` [s] (a day of the scenario before the platoon starts)."""

MAX_TIME = 1e6
"""Largest ``simulation.max_time`` [s] (about 11.6 days simulated)."""

MAX_LAP_EDGES = 1_000_000
"""Largest ``simulation.laps`` times the route's edges (each vehicle's SUMO route holds them)."""
"""SUMO car-following models an inserted platoon can use."""


@dataclass(frozen=True)
class PlatoonConfig:
    """The platoon and its initial conditions.

    At ``t = 0`` all vehicles stand on the desired path with zero errors, heading along it,
    driving at ``speed``; the leader's C.G. is ``start`` metres before ``l = 0`` (on a
    circuit: before the start line) and each follower ``spacing`` metres (C.G. to C.G., along
    the path) behind its predecessor.

    Attributes
    ----------
    vehicles : int
        Number of vehicles, leader included, 1 .. 1000 (``vehicles * count`` at most
        :data:`MAX_VEHICLES`).
    speed : float
        Desired speed [m/s] (SUMO's maximum speed of the platoon's vehicle type), (0, 100].
    spacing : float or None
        Initial C.G.-to-C.G. distance between consecutive vehicles [m] (``--gap``), (0,
        10000]. Not given: :meth:`initial_spacing`, 20 m or more at speed, so that SUMO can
        insert the platoon.
    start : float
        Distance of the leader before the start of the measurement window [m], [0, 100000].
    source : str
        Where the platoon comes from: ``"insert"`` (latcosim inserts it on the route at
        ``depart``), ``"type"`` (the first ``vehicles`` vehicles of ``vehicle_type`` in the
        scenario's own demand) or ``"ids"`` (the scenario's vehicles ``ids``). Adopted
        vehicles are taken over once all of them are on the road.
    vehicle_type : str
        Vehicle type of the platoon for ``source = "type"``.
    ids : tuple of str
        Vehicle ids, leader first, for ``source = "ids"``.
    depart : float
        Insertion time [s] for ``source = "insert"``; the scenario runs until then.
        [0, 86400] (and below ``simulation.max_time`` when that is set). With
        ``traffic.initial`` vehicles the platoon enters one SUMO step after them at the
        earliest, so those standing where it goes are cleared first.
    car_following : str
        SUMO car-following model of an inserted platoon: Krauss, IDM, ACC or CACC.
    time_gap : float
        Its desired time gap ``tau`` [s], (0, 100].
    count : int
        Number of such platoons one after another on the route (``platoon_1`` leads),
        1 .. 1000.
    headway : float
        Distance [m] along the path from a platoon's last C.G. to the next platoon's leader,
        (0, 100000].
    emergency_insert : bool
        Insert the platoon even where SUMO's insertion checks would refuse a vehicle (no
        secure gap, an unprioritised junction within its braking distance, common on city
        networks): SUMO's ``--emergency-insert``, so SUMO inserts it and brakes it if it
        must; ``meta.json`` lists such vehicles under ``emergency_insertions``. Applies to
        inserted platoons without ``road.sumocfg`` (it would change a scenario's own
        demand); false keeps SUMO's refusals, and the run stops with SUMO's reason.
    max_lateral_acceleration : float or false
        Curvature speed cap [m/s^2]: each vehicle's maximum speed in SUMO is capped to
        ``sqrt(a / |kappa|)`` of the desired path, with preview (:mod:`latcosim.cosim.speed_cap`);
        ``false`` turns it off (the paper's constant-speed runs). Default 2.5 m/s^2: a
        comfortable value for passenger cars (drivers' chosen lateral accelerations in
        ordinary curves lie around 2-4 m/s^2, lower at higher speeds), half of what SUMO's
        netconvert allows for turns (5.5 m/s^2) and well inside the linear-tyre range of
        Table I's model (a dry road saturates at about 9 m/s^2).
    curve_deceleration : float
        Deceleration [m/s^2] the cap's preview assumes before a curve (comfortable braking;
        SUMO's default vehicle brakes at up to 4.5 m/s^2).
    """

    vehicles: int = 6
    speed: float = 10.0
    spacing: float | None = None
    start: float = 10.0
    source: str = "insert"
    vehicle_type: str = ""
    ids: tuple[str, ...] = ()
    depart: float = 0.0
    car_following: str = "Krauss"
    time_gap: float = 1.0
    count: int = 1
    headway: float = 60.0
    emergency_insert: bool = True
    max_lateral_acceleration: float | bool = 2.5
    curve_deceleration: float = 2.0

    def __post_init__(self):
        cap = self.max_lateral_acceleration
        if cap is True or (cap is not False and not 0.0 < cap <= 20.0):
            raise ValueError("platoon.max_lateral_acceleration must be in (0, 20] m/s^2, or "
                             f"false to turn the speed cap off, got {cap!r}")
        if not 0.0 < self.curve_deceleration <= 10.0:
            raise ValueError("platoon.curve_deceleration must be in (0, 10] m/s^2, got "
                             f"{self.curve_deceleration}")
        if self.count < 1:
            raise ValueError(f"platoon.count must be at least 1, got {self.count}")
        if not self.headway > 0.0:
            raise ValueError(f"platoon.headway must be positive [m], got {self.headway}")
        if self.count > 1 and self.source != "insert":
            raise ValueError("platoon.count > 1 needs platoon.source = 'insert'")
        if self.vehicles < 1:
            raise ValueError(f"platoon.vehicles must be at least 1, got {self.vehicles}")
        if not self.speed > 0.0:
            raise ValueError(f"platoon.speed must be positive [m/s], got {self.speed}")
        if self.spacing is not None and not self.spacing > 0.0:
            raise ValueError(f"platoon.spacing (--gap) must be positive [m], got {self.spacing}")
        if self.start < 0.0:
            raise ValueError(f"platoon.start must not be negative [m], got {self.start}")
        if self.source not in ("insert", "type", "ids"):
            raise ValueError(f"platoon.source must be insert, type or ids, got '{self.source}'")
        if self.source == "type" and not self.vehicle_type:
            raise ValueError("platoon.source = 'type' needs platoon.vehicle_type")
        if self.source == "ids" and len(self.ids) != self.vehicles:
            raise ValueError(f"platoon.ids lists {len(self.ids)} vehicles but "
                             f"platoon.vehicles = {self.vehicles}: make them agree")
        if self.depart < 0.0:
            raise ValueError("platoon.depart must not be negative [s]")
        if self.car_following not in CAR_FOLLOWING:
            raise ValueError(f"unknown platoon.car_following '{self.car_following}' "
                             f"(choose one of {', '.join(CAR_FOLLOWING)})")
        if not self.time_gap > 0.0:
            raise ValueError("platoon.time_gap must be positive [s]")
        check_range("platoon.count", self.count, 1, 1000)
        check_range("platoon.vehicles", self.vehicles, 1, 1000)
        if self.vehicles * self.count > MAX_VEHICLES:
            raise ValueError(f"platoon.vehicles x platoon.count = {self.vehicles * self.count} "
                             f"vehicles, more than {MAX_VEHICLES}: use fewer or smaller "
                             "platoons")
        check_range("platoon.speed", self.speed, 0.0, 100.0, "m/s", low_open=True)
        if self.spacing is not None:
            check_range("platoon.spacing", self.spacing, 0.0, 1e4, "m", low_open=True)
        check_range("platoon.start", self.start, 0.0, 1e5, "m")
        check_range("platoon.headway", self.headway, 0.0, 1e5, "m", low_open=True)
        check_range("platoon.depart", self.depart, 0.0, MAX_DEPART, "s")
        check_range("platoon.time_gap", self.time_gap, 0.0, 100.0, "s", low_open=True)

    def initial_spacing(self, vehicle_length: float) -> float:
        """The initial C.G.-to-C.G. spacing [m]: ``spacing`` if given, else
        ``max(20 m, vehicle_length + 2.5 m + 1.25 * time_gap * speed)``.

        SUMO inserts a vehicle at ``speed`` behind another at the same speed only if the
        gap between them is at least its minimum gap (2.5 m) plus ``time_gap * speed``
        (Krauss' secure gap at equal speeds); the default keeps 25 % more, and the paper's
        20 m at its 10 m/s (which the rule gives up to 10 m/s).
        """
        if self.spacing is not None:
            return self.spacing
        return max(SPACING_MINIMUM, vehicle_length + SUMO_MIN_GAP
                   + SPACING_MARGIN * self.time_gap * self.speed)


@dataclass(frozen=True)
class SimulationConfig:
    """SUMO and integration settings.

    Attributes
    ----------
    step : float
        SUMO's step [s], [0.001, 0.1]: SUMO's longitudinal move, the pose writes and the
        surroundings checks happen once a step; SUMO counts time in milliseconds.
    control_step : float
        Step [s] of the bicycle model, sensing, V2V and the controllers (the control laws
        are continuous-time laws sampled every control step), [0.001, 0.1], and
        ``simulation.step`` a whole multiple of it; 0 (the default): ``simulation.step``,
        single rate. Below the step (multi-rate, e.g. SUMO at 0.1 s and control at 0.01 s)
        latcosim integrates the lateral loop over each SUMO step in control steps, with the
        speed profile of SUMO's own position update, records every control step and writes
        the pose once per SUMO step (:mod:`latcosim.cosim.loop`).
    seed : int
        SUMO's random seed, 0 .. 2147483647.
    lateral_resolution : float
        Sublane width of SUMO's sublane model [m], so that others see lateral offsets,
        (0, 10].
    sigma : float
        Krauss driver imperfection of the platoon vehicles (0 = deterministic), [0, 1].
    off_road_distance : float
        A vehicle farther than this from the desired path [m], or off every SUMO lane, is
        flagged off-road, (0, 1000].
    stop_off_road : bool
        End the run (as incomplete) when a vehicle goes off-road, instead of continuing.
    laps : int
        Laps of a circuit to drive (the L2 window spans all of them); long runs stream their
        log to disk, so their memory stays bounded. 1 .. 10000, and ``laps`` times the
        route's edges at most :data:`MAX_LAP_EDGES`.
    max_time : float
        Time limit [s]; 0 derives it from the path length and speed. [0, 1e6].
    gui : bool
        Run in sumo-gui through TraCI (needs a display); the platoon is drawn at its true
        pose, off-centre where its errors say so.
    vehicle_class : str
        SUMO vehicle class of an inserted platoon (the lanes of the route must allow it).
        Empty (the default): ``passenger``, unless some edge of the route has no lane for
        passenger cars (a race track open to ``vip`` only), then the first of
        :data:`CAR_CLASSES` that every route edge allows; the resolved config says which.
    sumo_options : tuple of str
        Further SUMO command-line options, e.g. ``["--tls.all-off", "true"]``.
    traffic_lights : str
        ``"on"`` (SUMO's programs) or ``"off"``: every traffic light switched off (SUMO's
        ``--tls.all-off``; junctions then follow their right of way). Many shipped game
        networks hold a light red for 1000-10000 s by design. CLI: ``--no-traffic-lights``.
    stall_time : float
        A member standing still (below 0.1 m/s) this long [s] gives a ``stalled`` event
        with SUMO's cause (a red light and its phase, a blocking vehicle, a lane end).
    stall_limit : float
        A member still standing after this long [s] ends the run early (incomplete, with
        the cause); 0 never ends it.
    """

    step: float = 0.01
    control_step: float = 0.0
    seed: int = 42
    lateral_resolution: float = 0.4
    sigma: float = 0.0
    off_road_distance: float = 4.0
    stop_off_road: bool = False
    laps: int = 1
    max_time: float = 0.0
    gui: bool = False
    vehicle_class: str = ""
    sumo_options: tuple[str, ...] = ()
    traffic_lights: str = "on"
    stall_time: float = 60.0
    stall_limit: float = 300.0

    def __post_init__(self):
        if self.traffic_lights not in ("on", "off"):
            raise ValueError(f"simulation.traffic_lights must be \"on\" or \"off\", got "
                             f"{self.traffic_lights!r}")
        if not 0.0 < self.stall_time < float("inf"):
            raise ValueError(f"simulation.stall_time must be positive [s], got {self.stall_time}")
        if not 0.0 <= self.stall_limit < float("inf") or (
                self.stall_limit and self.stall_limit < self.stall_time):
            raise ValueError("simulation.stall_limit must be 0 (never) or at least "
                             f"simulation.stall_time [s], got {self.stall_limit}")
        if not 0.001 <= self.step <= 0.1:
            raise ValueError(f"simulation.step must be in [0.001, 0.1] s, got {self.step} (the "
                             "control laws are sampled every step; the paper uses 0.01 s)")
        if self.control_step:
            check_range("simulation.control_step", self.control_step, 0.001, 0.1,
                        "s (0: simulation.step)")
            n = self.step / self.control_step
            if round(n) < 1 or abs(n - round(n)) > 1e-6 * n:
                # The longest control step below the one given that divides the step and
                # prints exactly in six decimals.
                first = max(math.ceil(n - 1e-6), 1)
                whole = next((m for m in range(first, first + 1000)
                              if abs(self.step / m - round(self.step / m, 6)) < 1e-12), first)
                raise ValueError(
                    f"simulation.step = {self.step:g} s must be a whole multiple of "
                    f"simulation.control_step = {self.control_step:g} s: set control_step to "
                    f"step / n for a whole number n (e.g. {self.step / whole:g} s), or to 0 "
                    "(single rate)")
        check_range("simulation.seed", self.seed, 0, MAX_INTEGER)
        check_range("simulation.lateral_resolution", self.lateral_resolution, 0.0, 10.0, "m",
                    low_open=True)
        check_range("simulation.off_road_distance", self.off_road_distance, 0.0, 1000.0, "m",
                    low_open=True)
        check_range("simulation.laps", self.laps, 1, 10000)
        if not 0.0 <= self.sigma <= 1.0:
            raise ValueError(f"simulation.sigma must be in [0, 1], got {self.sigma}")
        if self.laps < 1:
            raise ValueError(f"simulation.laps must be at least 1, got {self.laps}")
        if self.max_time < 0.0:
            raise ValueError("simulation.max_time must not be negative")
        check_range("simulation.max_time", self.max_time, 0.0, MAX_TIME, "s (0: derived)")

    @property
    def control_period(self) -> float:
        """The control step in effect [s]: ``control_step``, or ``step`` when it is 0."""
        return self.control_step or self.step

    @property
    def substeps(self) -> int:
        """Control steps per SUMO step (1: single rate)."""
        return max(round(self.step / self.control_period), 1)


MAX_GRID_ROWS = 100_000_000
"""Most rows of ``errors.csv`` (vehicles times grid points of the window)."""


@dataclass(frozen=True)
class OutputConfig:
    """Where and how results are written.

    Attributes
    ----------
    directory : str
        Results folder.
    grid_spacing : float
        Spacing of the common arc-length grid of ``errors.csv`` [m], [0.001, 100] (and at
        most :data:`MAX_GRID_ROWS` rows of ``errors.csv``).
    figures : bool
        Also write the figures (``latcosim plot``) into ``directory/figures``.
    format : str
        Table files: ``"csv"`` (the contract) or ``"parquet"`` (the same tables and
        columns, typed, as ``.parquet`` files).
    fcd : bool
        Also write ``fcd.xml``: the platoon vehicles in SUMO's fcd-export format (front
        bumper, angle, lane, lane position, plus latcosim's columns) for SUMO's tools.
    """

    directory: str = "results/run"
    grid_spacing: float = 0.1
    figures: bool = False
    format: str = "csv"
    fcd: bool = False

    def __post_init__(self):
        check_range("output.grid_spacing", self.grid_spacing, 0.001, 100.0, "m")
        if self.format not in ("csv", "parquet"):
            raise ValueError(f"output.format must be csv or parquet, got '{self.format}'")


@dataclass(frozen=True)
class Config:
    """A whole run."""

    road: RoadConfig = field(default_factory=RoadConfig)
    platoon: PlatoonConfig = field(default_factory=PlatoonConfig)
    vehicle: BicycleParameters = field(default_factory=BicycleParameters)
    controller: ControllerGains = field(default_factory=ControllerGains)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    v2v: ChannelConfig = field(default_factory=ChannelConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    cut_ins: tuple[CutIn, ...] = ()
    removals: tuple[Removal, ...] = ()
    traffic: tuple[Flow, ...] = ()
    platoons: tuple[PlatoonEntry, ...] = ()



PATH_KEYS = {("road", "net"), ("road", "path_file"), ("road", "polyline"), ("road", "route_file"),
             ("road", "sumocfg"), ("output", "directory")}


def _convert(value, hint, where: str):
    """Check and convert a TOML value to the annotated type ``hint``."""
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a table")
        return build(hint, value, where)
    if origin in (typing.Union, types.UnionType):
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        if value is None and len(options) < len(typing.get_args(hint)):
            return None
        for option in options[:-1]:
            try:
                return _convert(value, option, where)
            except ConfigError:
                pass
        return _convert(value, options[-1], where)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where} must be a list")
        item = typing.get_args(hint)[0]
        return tuple(_convert(v, item, f"{where}[{i}]") for i, v in enumerate(value))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        if not math.isfinite(value) or abs(value) > MAX_NUMBER:
            raise ConfigError(f"{where} must be a finite number, got {value!r}: give a value "
                              "within its range (see the config reference)")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {value!r}")
        if abs(value) > MAX_INTEGER:
            raise ConfigError(f"{where} = {value} is far out of range: give a value within "
                              "its range (see the config reference)")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported type {hint}")  # pragma: no cover


def build(cls, data: dict, where: str = ""):
    """Build dataclass ``cls`` from a dict, rejecting unknown keys and invalid values."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            known = ", ".join(sorted(names))
            raise ConfigError(f"unknown config key '{where + '.' if where else ''}{key}' "
                              f"(known keys: {known})")
    kwargs = {k: _convert(v, hints[k], f"{where + '.' if where else ''}{k}") for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def parse_override(text: str) -> tuple[list[str], object]:
    """Split ``section.key=value`` into its key path and TOML value (bare words are strings)."""
    if "=" not in text:
        raise ConfigError(f"--set needs section.key=value, got '{text}'")
    key, raw = text.split("=", 1)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.strip().split("."), value


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Return a copy of raw config ``data`` with ``--set`` overrides applied."""
    import copy

    data = copy.deepcopy(data)
    for text in overrides:
        keys, value = parse_override(text)
        target = data
        for k in keys[:-1]:
            target = target.setdefault(k, {})
            if not isinstance(target, dict):
                raise ConfigError(f"--set {text}: '{k}' is not a section")
        target[keys[-1]] = value
    return data


def read_toml(path: Path) -> dict:
    """Parse a TOML file, turning every failure into a one-line :class:`ConfigError`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"malformed TOML in {path}: {exc}") from None


SUMO_PREFIX = "sumo:"
"""Paths starting with ``sumo:`` are inside the installed SUMO (``SUMO_HOME``), e.g.
``sumo:tools/game/racing/spreewaldring.net.xml`` for the networks the eclipse-sumo wheel
ships."""


def sumo_home() -> Path:
    """SUMO's installation folder: the one holding SUMO's ``tools``.

    Candidates in order: ``SUMO_HOME``, then the eclipse-sumo wheel's folder. ``import
    libsumo`` sets ``SUMO_HOME`` to the ``sumo_data`` package, which holds SUMO's ``data``
    only, so a candidate without ``tools`` gives way to the next one.
    """
    import os

    candidates = []
    if os.environ.get("SUMO_HOME"):
        candidates.append(Path(os.environ["SUMO_HOME"]))
    try:
        import sumo

        candidates.append(Path(getattr(sumo, "SUMO_HOME", Path(sumo.__file__).parent)))
    except ImportError:
        pass
    if not candidates:
        raise ConfigError("a 'sumo:' path needs SUMO_HOME or the eclipse-sumo package")
    return next((c for c in candidates if (c / "tools").is_dir()), candidates[0])


def resolve_path(value: str, base: Path) -> str:
    """A config path made absolute: ``sumo:`` paths in SUMO_HOME, others against ``base``."""
    if value.startswith(SUMO_PREFIX):
        return str((sumo_home() / value[len(SUMO_PREFIX):]).resolve())
    return str((base / value).resolve())


def resolve_paths(data: dict, base: Path) -> dict:
    """Make the file paths in raw config ``data`` absolute, relative to ``base``."""
    for section, key in PATH_KEYS:
        value = data.get(section, {}).get(key)
        if isinstance(value, str) and value:
            data[section][key] = resolve_path(value, base)
    road = data.get("road", {})
    if road.get("path_file"):
        extra = read_toml(Path(road["path_file"]))
        for key in extra:
            if key not in ("route", "lane", "lane_changes"):
                raise ConfigError(f"unknown key '{key}' in path file {road['path_file']} "
                                  "(known: route, lane, lane_changes)")
        for key, value in extra.items():
            road.setdefault(key, value)  # the config and --set win over the path file
    return data


def _check_sections(data: dict) -> None:
    """Sections are tables and arrays of tables are lists of tables (before paths resolve)."""
    for name, value in data.items():
        hint = typing.get_type_hints(Config).get("road" if name == "scenario" else name)
        if hint is None:
            continue  # unknown keys are named by build()
        if dataclasses.is_dataclass(hint) and not isinstance(value, dict):
            raise ConfigError(f"{name} must be a table ([{name}] with keys), got {value!r}")
        if typing.get_origin(hint) is tuple and not (
                isinstance(value, list) and all(isinstance(v, dict) for v in value)):
            raise ConfigError(f"{name} must be an array of tables ([[{name}]]), got {value!r}")


def load(data: dict, base: Path, overrides: list[str] = (), require_road: bool = True) -> Config:
    """Build a :class:`Config` from raw TOML data, paths relative to ``base``.

    ``require_road=False`` accepts a config without a network (for the theory commands).
    """
    data = apply_overrides(data, list(overrides))
    _check_sections(data)
    if "scenario" in data:
        if "road" in data:
            raise ConfigError("give [road] or its alias [scenario], not both")
        data["road"] = data.pop("scenario")
    data.setdefault("output", {}).setdefault("directory", OutputConfig.directory)
    data = resolve_paths(data, Path(base))
    vehicle_table = data.get("vehicle")
    if isinstance(vehicle_table, dict) and vehicle_table.get("preset"):
        from latcosim.vehicle.presets import PRESETS

        name = vehicle_table["preset"]
        if name not in PRESETS:
            raise ConfigError(f"unknown vehicle.preset '{name}' (choose one of "
                              f"{', '.join(PRESETS)})")
        data["vehicle"] = {**PRESETS[name], **vehicle_table}
    road = data.get("road", {})
    if road.get("sumocfg") and not road.get("net"):
        from latcosim.road.network import net_of_sumocfg

        road["net"] = str(net_of_sumocfg(Path(road["sumocfg"])))
    config = build(Config, data)
    if require_road and not config.road.net:
        raise ConfigError("road.net is missing: give the SUMO network file (or road.sumocfg)")
    if not config.simulation.vehicle_class:
        config = dataclasses.replace(config, simulation=dataclasses.replace(
            config.simulation, vehicle_class=_vehicle_class(config)))
    if config.road.route_file or config.road.from_edge:
        config = dataclasses.replace(config, road=dataclasses.replace(
            config.road, route=_route_of(config)))
    if require_road and not config.road.route and config.platoon.source == "insert":
        raise ConfigError("road.route is missing: give the route's edges (--route, or "
                          "--route-file/--route-id, or --from/--to; or road.path_file)")
    s = config.simulation
    if s.max_time and config.platoon.depart >= s.max_time:
        raise ConfigError(f"platoon.depart = {config.platoon.depart:g} s is not before "
                          f"simulation.max_time = {s.max_time:g} s: raise max_time or depart "
                          "earlier")
    routes = [config.road.route] + [entry.route for entry in config.platoons]
    longest = max(len(route) for route in routes)
    if s.laps * longest > MAX_LAP_EDGES:
        raise ConfigError(f"simulation.laps = {s.laps} on a route of {longest} edges gives "
                          f"routes of {s.laps * longest} edges, more than {MAX_LAP_EDGES}: "
                          "drive fewer laps")
    from latcosim.controllers.registry import STRATEGIES

    if config.controller.strategy not in STRATEGIES:
        raise ConfigError(f"unknown controller.strategy '{config.controller.strategy}' "
                          f"(choose one of {', '.join(STRATEGIES)})")
    for k, entry in enumerate(config.platoons):
        if entry.strategy and entry.strategy not in STRATEGIES:
            raise ConfigError(f"unknown platoons[{k}].strategy '{entry.strategy}' "
                              f"(choose one of {', '.join(STRATEGIES)})")
        if config.platoon.source != "insert":
            raise ConfigError("[[platoons]] needs platoon.source = 'insert' (adopted vehicles "
                              "form one platoon)")
        if entry.route and config.road.polyline:
            raise ConfigError(f"platoons[{k}].route cannot be combined with road.polyline "
                              "(one explicit desired path): drop one of them")
    return config


def _vehicle_class(config: Config) -> str:
    """``passenger``, or where the route's edges (edges given, or the route file's or the
    ``from_edge``'s) lack a lane for it, the first of :data:`CAR_CLASSES` they all allow."""
    road = config.road
    edges = list(road.route) or [e for e in (road.from_edge, road.to_edge) if e]
    if not road.net or not Path(road.net).is_file() or not (edges or road.route_file):
        return CAR_CLASSES[0]
    from latcosim.road.network import read_network
    from latcosim.road.route_sources import route_from_file

    try:
        net = read_network(Path(road.net))
    except LatcosimError:
        return CAR_CLASSES[0]  # the run reports the unreadable network when it reads it
    if road.route_file and not edges:
        try:
            edges = list(route_from_file(Path(road.route_file), road.route_id))
        except LatcosimError:
            return CAR_CLASSES[0]
    edges = [net.getEdge(e) for e in edges if net.hasEdge(e)]
    for name in CAR_CLASSES:
        if all(any(lane.allows(name) for lane in e.getLanes()) for e in edges):
            return name
    return CAR_CLASSES[0]


def _route_of(config: Config) -> tuple[str, ...]:
    """The edges of a route given by a route file or by its first and last edge; a route
    also given as edges must agree."""
    from latcosim.road.network import read_network
    from latcosim.road.route_sources import route_between, route_from_file

    road, vehicle_class = config.road, config.simulation.vehicle_class
    net = read_network(Path(road.net))
    if road.route_file:
        edges = route_from_file(Path(road.route_file), road.route_id, net, vehicle_class)
        given = f"road.route_file's '{road.route_id}'"
    else:
        edges = route_between(net, road.from_edge, road.to_edge, vehicle_class)
        given = f"the route from '{road.from_edge}' to '{road.to_edge}'"
    if road.route and tuple(road.route) != tuple(edges):
        raise ConfigError(f"road.route differs from {given}: give one of them")
    return tuple(edges)


def load_file(path: Path, overrides: list[str] = (), require_road: bool = True) -> Config:
    """Load a config file with overrides; relative paths resolve against its directory."""
    path = Path(path)
    return load(read_toml(path), path.resolve().parent, overrides, require_road)


def to_dict(config: Config) -> dict:
    """Plain nested dict of a config (lists for tuples, ``None`` values left out)."""

    def clean(value):
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items() if v is not None}
        if isinstance(value, list | tuple):
            return [clean(v) for v in value]
        return value

    return clean(dataclasses.asdict(config))
