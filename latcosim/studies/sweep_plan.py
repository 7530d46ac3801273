"""A sweep file (TOML) and its expansion into points: run configs, each with its identity.

A sweep file::

    base = "../paper_lfp.toml"          # the run config every point starts from
    out = "../../results/sweeps/lfp"    # sweep folder
    seeds = [1, 2]                      # optional: simulation.seed values, crossed with all
    [grid]                              # cartesian product over dotted config keys
    "platoon.speed" = [6.0, 8.0]
    "controller.k_lp" = [[-0.1], [0.0]]
    [[points]]                          # explicit points, in addition to the grid's
    "platoon.vehicles" = 4
    [set]                               # fixed overrides of every point
    "output.figures" = false

Each point is ``base`` + ``[set]`` + its own keys (grid values or an explicit point's) +
its seed; the points are the grid's (first key outermost) followed by the explicit ones,
each crossed with ``seeds``. With neither a grid nor points, the sweep is the one point
``base`` + ``[set]``. Relative paths (``base``, ``out`` and the config's file keys such as
``road.net``) resolve against the sweep file. Every point is loaded up front with
:func:`latcosim.config.run_config.load_file`, so a bad key or value fails the whole sweep before
anything runs. A point's identity is :func:`config_hash` of its resolved config; it runs in
``out/runs/<hash>/``. Runs write no figures unless ``[set]`` says ``"output.figures"``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

from latcosim.config import run_config as configuration
from latcosim.exceptions import ConfigError, LatcosimError

KEYS = ("base", "out", "seeds", "grid", "points", "set")
"""The keys of a sweep file."""


@dataclass(frozen=True)
class Sweep:
    """A sweep file, paths made absolute.

    Attributes
    ----------
    file : Path
        The sweep file.
    base : Path
        Run config every point starts from.
    out : Path
        Sweep folder: ``runs/<hash>/`` per point, ``sweep.json``, ``sweep_summary.csv``.
    seeds : tuple of int
        ``simulation.seed`` values crossed with every point; empty: the config's seed.
    grid : tuple of (key, values)
        Dotted config keys and their values; the cartesian product of them.
    points : tuple of tuple of (key, value)
        Explicit points.
    fixed : tuple of (key, value)
        The ``[set]`` table: overrides applied to every point.
    """

    file: Path
    base: Path
    out: Path
    seeds: tuple[int, ...] = ()
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    points: tuple[tuple[tuple[str, Any], ...], ...] = ()
    fixed: tuple[tuple[str, Any], ...] = ()

    @property
    def parameters(self) -> tuple[str, ...]:
        """Swept keys: the grid's in order, then the explicit points' in order of appearance."""
        keys = [key for key, _ in self.grid]
        for point in self.points:
            keys += [key for key, _ in point if key not in keys]
        return tuple(keys)

    def definition(self) -> dict:
        """The sweep as plain data (for ``sweep.json``)."""
        return {
            "file": str(self.file),
            "base": str(self.base),
            "out": str(self.out),
            "seeds": list(self.seeds),
            "grid": {key: _thaw(values) for key, values in self.grid},
            "points": [{key: _thaw(v) for key, v in point} for point in self.points],
            "set": {key: _thaw(v) for key, v in self.fixed},
            "parameters": list(self.parameters),
        }


@dataclass(frozen=True)
class Point:
    """One run of a sweep (plain data, so it pickles to a Dask worker).

    Attributes
    ----------
    hash : str
        :func:`config_hash` of the resolved config: the run's identity.
    base : str
        The run config file (absolute).
    overrides : tuple of str
        ``--set`` overrides of ``latcosim run``, in order: ``[set]``, the point's keys, the seed.
    run_dir : str
        The run's results folder (absolute), ``out/runs/<hash>``.
    params : tuple of (key, value)
        The point's value of every swept key, from its resolved config, for the summary.
    seed : int
        Its ``simulation.seed``.
    """

    hash: str
    base: str
    overrides: tuple[str, ...]
    run_dir: str
    params: tuple[tuple[str, Any], ...]
    seed: int


def toml_literal(value: Any) -> str:
    """``value`` as an inline TOML literal, as ``--set key=LITERAL`` parses it back."""
    if isinstance(value, dict):
        items = (f"{tomli_w.dumps({k: 0}).split(' = ')[0]} = {toml_literal(v)}"
                 for k, v in value.items())
        return "{ " + ", ".join(items) + " }" if value else "{}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    try:
        return tomli_w.dumps({"v": value})[len("v = "):].rstrip("\n")
    except TypeError:
        raise ConfigError(f"sweep value {value!r} is not a TOML value") from None


def render(value: Any) -> Any:
    """A parameter value for a table cell: a one-element list as its element, other lists
    and tables as their TOML text, scalars unchanged."""
    if isinstance(value, list | tuple) and len(value) == 1 and not isinstance(
            value[0], list | tuple | dict):
        return value[0]
    if isinstance(value, list | tuple | dict):
        return toml_literal(value)
    return value


def config_hash(config: configuration.Config) -> str:
    """First 12 hex digits of the sha256 of the canonical JSON of the resolved config, its
    ``output`` section left out (a new results folder is the same run)."""
    data = configuration.to_dict(config)
    data.pop("output", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _freeze(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, dict):
        return {k: _freeze(v) for k, v in value.items()}
    return value


def _thaw(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return [_thaw(v) for v in value]
    if isinstance(value, dict):
        return {k: _thaw(v) for k, v in value.items()}
    return value


def _flatten(table: dict, where: str, prefix: str = "") -> list[tuple[str, Any]]:
    """``{"platoon": {"speed": 6}}`` and ``{"platoon.speed": 6}`` -> ``[("platoon.speed", 6)]``."""
    items = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            items += _flatten(value, where, f"{dotted}.")
            continue
        parts = dotted.split(".")
        if "=" in dotted or any(not p.strip() for p in parts):
            raise ConfigError(f"{where}: '{dotted}' is not a dotted config key "
                              "(section.key, e.g. \"platoon.speed\")")
        if parts[:2] == ["output", "directory"]:
            raise ConfigError(f"{where}: output.directory is chosen by the sweep "
                              "(out/runs/<hash>): use out")
        items.append((dotted, _freeze(value)))
    return items


def _resolve(key: str, value: Any, folder: Path) -> Any:
    """File keys of the run config made absolute against the sweep file's folder."""
    section, _, name = key.partition(".")
    section = "road" if section == "scenario" else section
    if (section, name) in configuration.PATH_KEYS and isinstance(value, str) and value:
        return configuration.resolve_path(value, folder)
    return value


def load_sweep(path: Path, out: Path | None = None) -> Sweep:
    """Read and check a sweep file; ``out`` replaces its ``out``."""
    path = Path(path).resolve()
    if not path.is_file():
        raise ConfigError(f"sweep file not found: {path}")
    data = configuration.read_toml(path)
    where = path.name
    for key in data:
        if key not in KEYS:
            raise ConfigError(f"unknown sweep key '{key}' in {where} "
                              f"(known keys: {', '.join(sorted(KEYS))})")
    folder = path.parent
    if not isinstance(data.get("base"), str) or not data["base"]:
        raise ConfigError(f'{where} needs base = "RUN.toml", the config every point starts from')
    if out is None:
        if not isinstance(data.get("out"), str) or not data["out"]:
            raise ConfigError(f'{where} needs out = "FOLDER" for the sweep\'s results '
                              "(or give --out)")
        out = folder / data["out"]
    seeds = data.get("seeds", [])
    if (not isinstance(seeds, list) or not all(type(s) is int for s in seeds)
            or len(set(seeds)) != len(seeds)):
        raise ConfigError(f"{where}: seeds must be a list of distinct integers, got {seeds!r}")
    for name in ("grid", "set"):
        if not isinstance(data.get(name, {}), dict):
            raise ConfigError(f"{where}: [{name}] must be a table of dotted config keys")
    grid = _flatten(data.get("grid", {}), f"{where} [grid]")
    for key, values in grid:
        if not isinstance(values, tuple) or not values:
            raise ConfigError(f"{where} [grid]: '{key}' needs a non-empty list of values "
                              f"(a list value goes in a list: [[-0.1], [0.0]])")
    points = data.get("points", [])
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise ConfigError(f"{where}: points must be an array of tables ([[points]])")
    points = [_flatten(p, f"{where} [[points]]") for p in points]
    fixed = _flatten(data.get("set", {}), f"{where} [set]")
    both = [key for key, _ in grid if key in dict(fixed)]
    if both:
        raise ConfigError(f"{where}: '{both[0]}' is in both [grid] and [set]: keep one")
    keys = {k for k, _ in grid} | {k for k, _ in fixed} | {k for p in points for k, _ in p}
    if seeds and "simulation.seed" in keys:
        raise ConfigError(f"{where}: give simulation.seed either in seeds or as a key, not both")
    return Sweep(
        file=path,
        base=Path(configuration.resolve_path(data["base"], folder)),
        out=Path(out).resolve(),
        seeds=tuple(seeds),
        grid=tuple((k, tuple(_resolve(k, v, folder) for v in values)) for k, values in grid),
        points=tuple(tuple((k, _resolve(k, v, folder)) for k, v in p) for p in points),
        fixed=tuple((k, _resolve(k, v, folder)) for k, v in fixed),
    )


def _combinations(sweep: Sweep) -> list[tuple[tuple[str, Any], ...]]:
    """The points' own keys: the grid's product, then the explicit points."""
    combos = []
    if sweep.grid:
        keys = [key for key, _ in sweep.grid]
        combos += [tuple(zip(keys, values))
                   for values in itertools.product(*(v for _, v in sweep.grid))]
    combos += list(sweep.points)
    return combos or [()]


def _lookup(data: dict, key: str) -> Any:
    """Value of a dotted key in ``to_dict(config)`` (None if absent)."""
    parts = key.split(".")
    parts[0] = "road" if parts[0] == "scenario" else parts[0]
    for part in parts:
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def expand(sweep: Sweep) -> list[Point]:
    """Every point of the sweep, each loaded (validated) and hashed; raises a one-line
    :class:`ConfigError` naming the point if one is invalid or two are the same run."""
    if not sweep.base.is_file():
        raise ConfigError(f"{sweep.file.name}: base config not found: {sweep.base}")
    fixed = [f"{k}={toml_literal(v)}" for k, v in sweep.fixed]
    if "output.figures" not in dict(sweep.fixed):
        fixed.insert(0, "output.figures=false")
    points, seen = [], {}
    for combo in _combinations(sweep):
        for seed in sweep.seeds or (None,):
            overrides = fixed + [f"{k}={toml_literal(v)}" for k, v in combo]
            if seed is not None:
                overrides.append(f"simulation.seed={seed}")
            label = ", ".join(f"{k}={toml_literal(v)}" for k, v in combo) or "base"
            label += "" if seed is None else f", seed {seed}"
            try:
                config = configuration.load_file(sweep.base, overrides)
            except LatcosimError as exc:
                raise ConfigError(f"sweep point {label}: {exc}") from None
            digest = config_hash(config)
            if digest in seen:
                raise ConfigError(f"sweep points {seen[digest]} and {label} are the same run "
                                  f"(config hash {digest}): remove one")
            seen[digest] = label
            data = configuration.to_dict(config)
            points.append(Point(
                hash=digest,
                base=str(sweep.base),
                overrides=tuple(overrides),
                run_dir=str(sweep.out / "runs" / digest),
                params=tuple((key, _lookup(data, key)) for key in sweep.parameters),
                seed=config.simulation.seed,
            ))
    return points
