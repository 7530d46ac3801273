"""Several platoons in one run: groups of platoons that share a desired path and a control law.

A run's ``[[platoons]]`` entries (or its single ``[platoon]``) each become a *group*: its own
desired path (route, lane, lane changes), control law, and ``count`` platoons one after
another on that path. The vehicles of a group are steered in one set of arrays (one
projection, one controller call, one integration step for all of them), so many platoons on
a route cost little more than one long platoon; SUMO is read and written once per step for
the vehicles of all groups.

Vehicle ids: ``v1 .. vn`` for a run with one platoon; ``p<k>.v<i>`` otherwise (platoon
``k`` counted over the whole run from 1, member ``i`` from 1 = its leader).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from latcosim.config.run_config import Config
from latcosim.exceptions import ConfigError


def group_configs(config: Config) -> list[Config]:
    """One config per group: ``[[platoons]]`` entries filled in from ``[platoon]``,
    ``[road]`` and ``[controller]`` (or the config itself when it has none). Scripted cut-ins
    and removals act on the first group."""
    if not config.platoons:
        return [config]
    groups = []
    for k, entry in enumerate(config.platoons):
        own_route = bool(entry.route) and tuple(entry.route) != tuple(config.road.route)
        road = replace(
            config.road,
            route=tuple(entry.route) or config.road.route,
            lane=config.road.lane if entry.lane is None else entry.lane,
            lane_changes=(entry.lane_changes if entry.lane_changes is not None
                          else (() if own_route else config.road.lane_changes)))
        fields = {name: getattr(entry, name) for name in
                  ("vehicles", "count", "spacing", "headway", "start", "speed")
                  if getattr(entry, name) is not None}
        try:
            platoon = replace(config.platoon, **fields)
        except ValueError as exc:
            raise ConfigError(f"platoons[{k}]: {exc}") from None
        controller = replace(config.controller,
                             strategy=entry.strategy or config.controller.strategy)
        groups.append(replace(config, road=road, platoon=platoon, controller=controller,
                              platoons=(), cut_ins=config.cut_ins if k == 0 else (),
                              removals=config.removals if k == 0 else ()))
    return groups


def platoon_count(groups: list[Config]) -> int:
    """Platoons in the whole run."""
    return sum(g.platoon.count for g in groups)


def labels(config: Config, first: int, vehicles: int | None = None):
    """``(platoon, index)`` per vehicle of a group whose first platoon is number ``first``:
    arrays over its vehicles, leader first (``index`` 1 = a platoon's leader)."""
    n = config.platoon.vehicles if vehicles is None else vehicles
    count = config.platoon.count if vehicles is None else 1
    return first + np.repeat(np.arange(count), n), np.tile(np.arange(1, n + 1), count)


def vehicle_ids(platoon: np.ndarray, index: np.ndarray, single: bool) -> list[str]:
    """SUMO ids of a group's vehicles (see the module docstring)."""
    if single:
        return [f"v{i}" for i in index]
    return [f"p{k}.v{i}" for k, i in zip(platoon, index)]
