"""Typed, frozen run configuration, loaded from TOML; unknown keys and bad values raise.

A config file has the sections ``[road]`` (alias ``[scenario]``), ``[platoon]``, ``[vehicle]``, ``[controller]``,
``[simulation]`` and ``[output]``; every key has a default except ``road.net``. Relative paths
resolve against the directory of the config file. ``--set section.key=value`` overrides take
TOML values (``--set controller.k_lp=[-0.05]``).
"""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from controllers.gains import ControllerGains
from latcosim.channel import ChannelConfig, SensingConfig
from latcosim.config_tables import CutIn, Flow, PlatoonEntry, Removal
from latcosim.exceptions import ConfigError
from latcosim.network import LaneChange
from latcosim.vehicle import BicycleParameters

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
        Optional TOML file with ``route``, ``lane`` and ``lane_changes`` (as below); its
        values replace the ones given here.
    route : tuple of str
        Edges of the desired path; a route whose last edge leads back to its first is a
        circuit, driven lap after lap.
    lane : int
        Lane index at the start of the route (0 = rightmost).
    lane_changes : tuple of LaneChange
        Lane changes of the desired path: ``{edge, pos, length, to_lane}`` or
        ``{at, length, to_lane}`` with ``at`` the distance along the route [m].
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
        path to the drawn network). The adaptive one (:mod:`latcosim.curvature`) is the
        longest of 1 .. 43 m that keeps the path within 0.15 m of the shape points; 1 m is
        what the paper's finely drawn test track is made for. Either way, where the lanes
        are drawn tighter than the vehicle can steer (``vehicle.max_steer``), the path
        rounds them.
    """

    net: str = ""
    path_file: str = ""
    route: tuple[str, ...] = ()
    lane: int = 0
    lane_changes: tuple[LaneChange, ...] = ()
    polyline: str = ""
    allow_crossing: bool = False
    sumocfg: str = ""
    smoothing_length: float | None = None

    def __post_init__(self):
        if self.smoothing_length is not None and not 0.0 < self.smoothing_length <= 200.0:
            raise ValueError("road.smoothing_length must be in (0, 200] m (leave it out to "
                             "adapt it to the network)")


CAR_FOLLOWING = ("Krauss", "IDM", "ACC", "CACC")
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
        Number of vehicles, leader included.
    speed : float
        Desired speed [m/s] (SUMO's maximum speed of the platoon's vehicle type).
    spacing : float
        Initial C.G.-to-C.G. distance between consecutive vehicles [m].
    start : float
        Distance of the leader before the start of the measurement window [m].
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
    car_following : str
        SUMO car-following model of an inserted platoon: Krauss, IDM, ACC or CACC.
    time_gap : float
        Its desired time gap ``tau`` [s].
    count : int
        Number of such platoons one after another on the route (``platoon_1`` leads).
    headway : float
        Distance [m] along the path from a platoon's last C.G. to the next platoon's leader.
    """

    vehicles: int = 6
    speed: float = 10.0
    spacing: float = 20.0
    start: float = 10.0
    source: str = "insert"
    vehicle_type: str = ""
    ids: tuple[str, ...] = ()
    depart: float = 0.0
    car_following: str = "Krauss"
    time_gap: float = 1.0
    count: int = 1
    headway: float = 60.0

    def __post_init__(self):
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
        if not self.spacing > 0.0:
            raise ValueError(f"platoon.spacing must be positive [m], got {self.spacing}")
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


@dataclass(frozen=True)
class SimulationConfig:
    """SUMO and integration settings.

    Attributes
    ----------
    step : float
        SUMO step and controller period [s].
    seed : int
        SUMO's random seed.
    lateral_resolution : float
        Sublane width of SUMO's sublane model [m], so that others see lateral offsets.
    sigma : float
        Krauss driver imperfection of the platoon vehicles (0 = deterministic).
    off_road_distance : float
        A vehicle farther than this from the desired path [m], or off every SUMO lane, is
        flagged off-road.
    stop_off_road : bool
        End the run (as incomplete) when a vehicle goes off-road, instead of continuing.
    laps : int
        Laps of a circuit to drive (the L2 window spans all of them); long runs stream their
        log to disk, so their memory stays bounded.
    max_time : float
        Time limit [s]; 0 derives it from the path length and speed.
    gui : bool
        Run in sumo-gui through TraCI (needs a display); the platoon is drawn at its true
        pose, off-centre where its errors say so.
    vehicle_class : str
        SUMO vehicle class of an inserted platoon (the lanes of the route must allow it).
    sumo_options : tuple of str
        Further SUMO command-line options, e.g. ``["--tls.all-off", "true"]``.
    """

    step: float = 0.01
    seed: int = 42
    lateral_resolution: float = 0.4
    sigma: float = 0.0
    off_road_distance: float = 4.0
    stop_off_road: bool = False
    laps: int = 1
    max_time: float = 0.0
    gui: bool = False
    vehicle_class: str = "passenger"
    sumo_options: tuple[str, ...] = ()

    def __post_init__(self):
        if not 0.0 < self.step <= 1.0:
            raise ValueError(f"simulation.step must be in (0, 1] s, got {self.step}")
        if not 0.0 <= self.sigma <= 1.0:
            raise ValueError(f"simulation.sigma must be in [0, 1], got {self.sigma}")
        if self.laps < 1:
            raise ValueError(f"simulation.laps must be at least 1, got {self.laps}")
        if self.max_time < 0.0:
            raise ValueError("simulation.max_time must not be negative")


@dataclass(frozen=True)
class OutputConfig:
    """Where and how results are written.

    Attributes
    ----------
    directory : str
        Results folder.
    grid_spacing : float
        Spacing of the common arc-length grid of ``errors.csv`` [m].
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
        if not self.grid_spacing > 0.0:
            raise ValueError("output.grid_spacing must be positive [m]")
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


PATH_KEYS = {("road", "net"), ("road", "path_file"), ("road", "polyline"),
             ("road", "sumocfg"), ("output", "directory")}


def _convert(value, hint, where: str):
    """Check and convert a TOML value to the annotated type ``hint``."""
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a table")
        return build(hint, value, where)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        return _convert(value, next(o for o in options if o is not type(None)), where)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where} must be a list")
        item = typing.get_args(hint)[0]
        return tuple(_convert(v, item, f"{where}[{i}]") for i, v in enumerate(value))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {value!r}")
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
    """SUMO's installation folder: ``SUMO_HOME``, else the eclipse-sumo wheel's."""
    import os

    if os.environ.get("SUMO_HOME"):
        return Path(os.environ["SUMO_HOME"])
    try:
        import sumo
    except ImportError:
        raise ConfigError("a 'sumo:' path needs SUMO_HOME or the eclipse-sumo package") from None
    return Path(getattr(sumo, "SUMO_HOME", Path(sumo.__file__).parent))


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
        road.update(extra)
    return data


def load(data: dict, base: Path, overrides: list[str] = (), require_road: bool = True) -> Config:
    """Build a :class:`Config` from raw TOML data, paths relative to ``base``.

    ``require_road=False`` accepts a config without a network (for the theory commands).
    """
    data = apply_overrides(data, list(overrides))
    if "scenario" in data:
        if "road" in data:
            raise ConfigError("give [road] or its alias [scenario], not both")
        data["road"] = data.pop("scenario")
    data.setdefault("output", {}).setdefault("directory", OutputConfig.directory)
    data = resolve_paths(data, Path(base))
    vehicle_table = data.get("vehicle")
    if isinstance(vehicle_table, dict) and vehicle_table.get("preset"):
        from latcosim.vehicle_presets import PRESETS

        name = vehicle_table["preset"]
        if name not in PRESETS:
            raise ConfigError(f"unknown vehicle.preset '{name}' (choose one of "
                              f"{', '.join(PRESETS)})")
        data["vehicle"] = {**PRESETS[name], **vehicle_table}
    road = data.get("road", {})
    if road.get("sumocfg") and not road.get("net"):
        from latcosim.network import net_of_sumocfg

        road["net"] = str(net_of_sumocfg(Path(road["sumocfg"])))
    config = build(Config, data)
    if require_road and not config.road.net:
        raise ConfigError("road.net is missing: give the SUMO network file (or road.sumocfg)")
    if require_road and not config.road.route and config.platoon.source == "insert":
        raise ConfigError("road.route is missing: give the route's edges (or road.path_file)")
    from controllers.registry import STRATEGIES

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
