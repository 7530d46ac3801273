"""The results contract: every results file's exact columns, in order, with types, units and
row order. The single place to add a column (a test checks real results against it, and the
README's results table is generated from it: ``python -m latcosim.results.contract README.md``).

Types as written in the CSV files: ``str``; ``int`` (digits, never empty); ``int?`` (digits or
empty, e.g. ``platoon`` of an event of a vehicle that is not a platoon member); ``float``
(a number or empty for missing, e.g. NaN ratios of leaders); ``bool`` (``true``/``false``,
empty where a column does not apply to a vehicle).

A column's ``when`` says in which runs it is present: ``always``; a strategy (``lfp``, ``ff``,
``pure_pursuit``, ``stanley``, ``look_ahead``: a platoon with that law); ``ff followers`` (an
FF platoon with at least one follower); ``friction`` (``vehicle.friction`` given);
``network path`` (a desired path built from the network, not an explicit polyline);
``speed cap`` (``platoon.max_lateral_acceleration`` on, the default); ``several groups``
(platoons on more than one desired path); alternatives joined by ``|``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Column:
    """One column of a results file."""

    name: str
    type: str
    unit: str = ""
    meaning: str = ""
    when: str = "always"


WHEN = ("always", "lfp", "ff", "pure_pursuit", "stanley", "look_ahead", "ff followers",
        "friction", "speed cap", "network path", "several groups")
STRATEGIES = ("lfp", "ff", "pure_pursuit", "stanley", "look_ahead")
TYPES = ("str", "int", "int?", "float", "bool")

PLATOON = Column("platoon", "int", "", "the vehicle's platoon, numbered from 1")

FILES: dict[str, tuple[Column, ...]] = {
    "errors.csv": (
        Column("vehicle", "str", "", "SUMO id (`v<i>`, or `p<k>.v<i>` with several platoons)"),
        Column("index", "int", "", "place in its platoon, 1 = its leader"),
        Column("l", "float", "m", "arc length of the desired path, the common 0.1 m grid"),
        Column("e_lat", "float", "m", "lateral error, > 0 left of the path"),
        Column("e_heading", "float", "rad", "yaw minus path heading, counter-clockwise"),
        Column("steer", "float", "rad", "front steering angle, > 0 left"),
        Column("speed", "float", "m/s", "longitudinal speed"),
        Column("t", "float", "s", "time at which the vehicle passed l"),
        PLATOON,
    ),
    "trajectory.csv": (
        Column("t", "float", "s", "time"),
        Column("vehicle", "str"),
        Column("index", "int"),
        Column("x", "float", "m", "C.G., network frame"),
        Column("y", "float", "m", "C.G., network frame"),
        Column("heading", "float", "rad", "yaw, counter-clockwise from the x axis"),
        Column("speed", "float", "m/s"),
        Column("steer", "float", "rad"),
        Column("l", "float", "m", "arc length of the closest path point (empty after leaving)"),
        Column("e_lat", "float", "m"),
        Column("e_heading", "float", "rad"),
        Column("vy", "float", "m/s", "lateral body velocity, > 0 left"),
        Column("r", "float", "rad/s", "yaw rate"),
        Column("off_road", "bool", "", "has been off the road (see `meta.json` off_road_rule)"),
        Column("e_lat_ref", "float", "m", "FF follower's lateral error to its recorded path",
               "ff"),
        Column("e_heading_ref", "float", "rad", "FF follower's heading error to it", "ff"),
        Column("curvature_ref", "float", "1/m", "curvature of the recorded path", "ff"),
        Column("sensing_valid", "bool", "", "the follower sees its predecessor",
               "ff followers|look_ahead"),
        Column("u_l", "float", "rad", "LFP learned input", "lfp"),
        Column("v2v_valid", "bool", "", "LFP follower has a message for its arc length", "lfp"),
        Column("goal_offset", "float", "m", "pure pursuit: lateral offset of the goal point",
               "pure_pursuit"),
        Column("e_lat_front", "float", "m", "Stanley: lateral error of the front axle",
               "stanley"),
        Column("e_look_ahead", "float", "m", "look-ahead: lateral offset of the look-ahead "
               "point from the predecessor", "look_ahead"),
        Column("tyre_usage", "float", "", "largest axle's force over mu Fz (>= 1: saturated)",
               "friction"),
        Column("speed_cap", "float", "m/s", "the vehicle's maximum speed in SUMO that step "
               "(curvature speed cap, platoon.max_lateral_acceleration)", "speed cap"),
        PLATOON,
    ),
    "path.csv": (
        Column("l", "float", "m", "arc length"),
        Column("x", "float", "m"),
        Column("y", "float", "m"),
        Column("heading", "float", "rad"),
        Column("curvature", "float", "1/m", "> 0 turning left"),
        Column("lane_offset", "float", "m", "offset from the drawn lane centre, > 0 left",
               "network path"),
        Column("group", "int", "", "desired path of group k (numbered from 1)", "several groups"),
    ),
    "summary.csv": (
        Column("vehicle", "str"),
        Column("index", "int"),
        Column("l2_e_lat", "float", "m^1.5", "L2 norm of e_lat over the window"),
        Column("l2_e", "float", "m^1.5", "L2 norm of (e_lat, e_heading) over the window"),
        Column("max_abs_e_lat", "float", "m"),
        Column("ratio_e_lat", "float", "", "l2_e_lat over its predecessor's (empty: leader)"),
        Column("ratio_e", "float", "", "l2_e over its predecessor's (empty: leader)"),
        Column("min_lateral_clearance", "float", "m",
               "body side to body side, to vehicles alongside (empty: none passed)"),
        PLATOON,
    ),
    "events.csv": (
        Column("t", "float", "s", "start (intervals: the end is in detail)"),
        Column("l", "float", "m", "the vehicle's arc length then (empty if unknown)"),
        Column("vehicle", "str"),
        Column("kind", "str", "", "one of KINDS"),
        Column("detail", "str"),
        Column("platoon", "int?", "", "the vehicle's platoon (empty: not a platoon member)"),
    ),
}

ROW_ORDER = {
    "errors.csv": "vehicle after vehicle (platoon, then index), each in l order",
    "trajectory.csv": "vehicle after vehicle (platoon, then index), each in t order",
    "path.csv": "in l order (with several groups: group after group)",
    "summary.csv": "platoon, then index",
    "events.csv": "in t order, ties by vehicle",
}

KINDS = ("cut_in", "collision", "cleared", "member_left", "teleport", "stalled", "diverged",
         "v2v_fallback", "sensing_fallback", "lane_departure", "tyre_saturation")
"""Values of ``events.csv`` ``kind`` (counts per kind in ``meta.json`` ``events``)."""

META_KEYS = ("config", "versions", "complete", "message", "steps", "window", "string_stable",
             "events", "left", "members", "off_road", "fallback_time_s")
"""Keys every ``meta.json`` holds (others may follow; with several platoons ``platoons``)."""

WHERE = "latcosim/results/contract.py FILES"


def columns(file: str, present: set[str] = frozenset()) -> list[str]:
    """The exact column list of ``file`` in a run where the conditions ``present`` (a subset
    of :data:`WHEN` without ``always``) hold."""
    return [c.name for c in FILES[file]
            if c.when == "always" or set(c.when.split("|")) & set(present)]


def order(file: str, names: list[str]) -> list[str]:
    """``names`` in the contract's order of ``file``; names it does not know go last (the
    contract test then names them)."""
    position = {c.name: k for k, c in enumerate(FILES[file])}
    return sorted(names, key=lambda n: position.get(n, len(position)))


def conditions(strategies: set[str], ff_followers: bool = False,
               several_groups: bool = False, friction: bool = False,
               network_path: bool = False, speed_cap: bool = True) -> set[str]:
    """The conditions of a run with platoons of ``strategies`` (the speed cap is on by
    default)."""
    out = set(strategies) & set(STRATEGIES)
    flags = {"ff followers": ff_followers, "several groups": several_groups,
             "friction": friction, "network path": network_path, "speed cap": speed_cap}
    return out | {name for name, on in flags.items() if on}


def problems(folder: Path, present: set[str]) -> list[str]:
    """Everything in the results ``folder`` that breaks the contract (empty: it holds)."""
    import json
    import re

    import numpy as np
    import pandas as pd

    out = []
    number = re.compile(r"^-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-?inf$|^nan$", re.IGNORECASE)
    for file, spec in FILES.items():
        text = pd.read_csv(folder / file, dtype=str, keep_default_na=False)
        expected = columns(file, present)
        if list(text.columns) != expected:
            extra = [c for c in text.columns if c not in expected]
            out.append(f"{file}: columns {list(text.columns)}, the contract says {expected}"
                       + (f"; add {extra} to {WHERE}[{file!r}] (and regenerate the README "
                          "table: python -m latcosim.results.contract README.md)" if extra else ""))
            continue
        types = {c.name: c.type for c in spec}
        for name in expected:
            values = text[name]
            kind = types[name]
            if kind == "int":
                bad = ~values.str.fullmatch(r"-?\d+")
            elif kind == "int?":
                bad = ~values.str.fullmatch(r"(-?\d+)?")
            elif kind == "float":
                bad = ~values.map(lambda v: v == "" or bool(number.match(v))).astype(bool)
            elif kind == "bool":
                bad = ~values.isin(["true", "false", ""])
            else:
                bad = pd.Series(False, index=values.index)
            if bad.any():
                out.append(f"{file}: {name} should be {kind}, got {values[bad].iloc[0]!r} "
                           f"(row {int(np.flatnonzero(bad)[0]) + 2})")
        out += _row_order(file, pd.read_csv(folder / file, low_memory=False))
    meta = json.loads((folder / "meta.json").read_text())
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        out.append(f"meta.json lacks {missing}")
    events = pd.read_csv(folder / "events.csv")
    unknown = sorted(set(events["kind"]) - set(KINDS))
    if unknown:
        out.append(f"events.csv: kinds {unknown} not in {WHERE.replace('FILES', 'KINDS')}")
    if meta.get("events") != {str(k): int(v) for k, v in
                              events["kind"].value_counts().sort_index().items()}:
        out.append(f"meta.json events {meta.get('events')} do not count events.csv's kinds")
    return out


def _row_order(file: str, frame) -> list[str]:
    """Breaches of :data:`ROW_ORDER` in ``frame``."""
    import numpy as np

    if not len(frame):
        return []
    if file == "events.csv":
        key = list(zip(frame["t"], frame["vehicle"].astype(str)))
        return [] if key == sorted(key) else [f"{file}: rows not {ROW_ORDER[file]}"]
    if file == "path.csv":
        groups = frame["group"] if "group" in frame else np.zeros(len(frame))
        ok = all(np.all(np.diff(part["l"].to_numpy()) > 0)
                 for _, part in frame.groupby(groups, sort=False)) and bool(
            np.all(np.diff(np.asarray(groups)) >= 0))
        return [] if ok else [f"{file}: rows not {ROW_ORDER[file]}"]
    order = list(zip(frame["platoon"], frame["index"]))
    blocks = [k for i, k in enumerate(order) if i == 0 or k != order[i - 1]]
    if blocks != sorted(set(blocks)):
        return [f"{file}: rows not {ROW_ORDER[file]}"]
    if file in ("errors.csv", "trajectory.csv"):
        along = "l" if file == "errors.csv" else "t"
        for _, part in frame.groupby(["platoon", "index"], sort=False):
            if not np.all(np.diff(part[along].to_numpy()) > 0):
                return [f"{file}: rows not {ROW_ORDER[file]} ({part['vehicle'].iloc[0]})"]
    return []


START = "<!-- results-contract: generated by python -m latcosim.results.contract README.md -->"
END = "<!-- end of the generated results table -->"


def markdown() -> str:
    """The README's results table (between :data:`START` and :data:`END`)."""
    lines = [START, "", "| file | columns, in order (type, unit, when present) | rows |",
             "|---|---|---|"]
    for file, spec in FILES.items():
        cells = []
        for c in spec:
            notes = [n for n in (c.type, c.unit, "" if c.when == "always" else c.when) if n]
            cells.append(f"`{c.name}` ({', '.join(notes)})")
        lines.append(f"| `{file}` | {', '.join(cells)} | {ROW_ORDER[file]} |")
    kinds = ", ".join(f"`{k}`" for k in KINDS)
    keys = ", ".join(f"`{k}`" for k in META_KEYS)
    lines += ["", f"`events.csv` kinds: {kinds}.", f"`meta.json` holds at least {keys}.",
              "", END]
    return "\n".join(lines)


def update_readme(readme: Path) -> bool:
    """Replace the generated table in ``readme``; returns whether it changed."""
    text = readme.read_text()
    start, end = text.index(START), text.index(END) + len(END)
    new = text[:start] + markdown() + text[end:]
    readme.write_text(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    """Regenerate the results table in a README (``README.md`` by default)."""
    parser = argparse.ArgumentParser(prog="python -m latcosim.results.contract",
                                     description="Regenerate the README's results table "
                                     "from the written schema.")
    parser.add_argument("readme", nargs="?", type=Path, default=Path("README.md"),
                        help="the README holding the generated table (default: README.md)")
    target = parser.parse_args(argv).readme
    try:
        changed = update_readme(target)
    except (OSError, ValueError) as error:
        print(f"error: {target}: cannot update the results table ({error}); give the "
              f"README that holds the {START} ... {END} markers", file=sys.stderr)
        return 2
    print(f"{target}: {'updated' if changed else 'already up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
