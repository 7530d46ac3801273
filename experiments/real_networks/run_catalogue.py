"""Run the real-network catalogue (see catalogue.py) and write its table.

    python experiments/real_networks/run_catalogue.py [--out results/real_networks] [--ff]

Every route runs with latcosim's quick form only (``latcosim run --net NET --route-file FILE
--route-id ID --strategy lfp --vehicles 3 --speed V``, with ``--no-traffic-lights`` on the
game networks), LFP on every route and, with
``--ff``, FF on the first route(s) of each network. Writes ``catalogue.csv`` and
``catalogue.md`` into the output folder and prints the Markdown table.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

import catalogue

COLUMNS = ["network", "kind", "route", "strategy", "exit", "complete", "lost",
           "route_length_m", "min_radius_drawn_m", "min_radius_path_m", "speed_min",
           "speed_max", "leader_max_abs_e_lat", "verdict_e_lat", "wall_s", "message"]


def run_one(route: catalogue.Route, route_file: Path, strategy: str, out: Path,
            extra: tuple[str, ...] = (), traffic_lights: bool | None = None) -> dict:
    """One quick-form run in this process (the CLI's ``main``), with ``extra`` arguments
    and ``traffic_lights`` (see :func:`catalogue.command`); its table row."""
    from latcosim.cli import main

    start = time.perf_counter()
    stderr = io.StringIO()
    args = catalogue.command(route, route_file, strategy, out, traffic_lights) + list(extra)
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
        status = main(args)
    wall = time.perf_counter() - start
    row = {"network": route.network.name, "kind": route.network.kind, "route": route.id,
           "strategy": strategy, "exit": status, "wall_s": round(wall, 1),
           "message": stderr.getvalue().strip().splitlines()[-1:] or [""]}
    row["message"] = row["message"][0]
    if not (out / "meta.json").is_file():
        return row
    meta = json.loads((out / "meta.json").read_text())
    path = meta.get("path", {})
    trajectory = pd.read_csv(out / "trajectory.csv",
                             usecols=["vehicle", "index", "speed", "e_lat"])
    leader = trajectory[trajectory["index"] == 1]
    verdict = meta.get("string_stable")
    row.update({
        "complete": meta.get("complete"),
        "lost": ",".join(lost_members(meta)),
        "route_length_m": round(float(path.get("length", float("nan"))), 1),
        "min_radius_drawn_m": path.get("min_radius_drawn"),
        "min_radius_path_m": path.get("min_radius", path.get("min_abs_radius")),
        "speed_min": round(float(trajectory["speed"].min()), 2),
        "speed_max": round(float(trajectory["speed"].max()), 2),
        "leader_max_abs_e_lat": round(float(leader["e_lat"].abs().max()), 4),
        "verdict_e_lat": None if verdict is None else verdict.get("e_lat"),
        "message": meta.get("message", "") or row["message"],
    })
    return row


def lost_members(meta: dict) -> list[str]:
    """Members whose fate (``meta["members"]``) is ``lost``, and any that left the run
    (``meta["left"]``)."""
    members = meta.get("members") or {}
    lost = [v for v, fate in members.items() if fate.get("fate") == "lost"]
    return lost + [v for v in meta.get("left", []) if v not in lost]


def runs(ff: bool):
    """``(route, route file, strategy)`` of every catalogue run."""
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="latcosim_catalogue_"))
    for network in catalogue.NETWORKS:
        file, found = catalogue.routes(network, folder)
        for k, route in enumerate(found):
            yield route, file, "lfp"
            if ff and k < network.ff_routes:
                yield route, file, "ff"


def markdown(table: pd.DataFrame) -> str:
    """The README table."""
    lines = [("| network | route | strategy | route length [m] | min radius drawn / path [m] "
             "| speed [m/s] | leader max abs(e_lat) [m] | verdict e_lat | complete | lost "
             "| wall [s] |"), "|" + "---|" * 11]
    for _, r in table.iterrows():
        def num(v, fmt="{:.1f}"):
            return "-" if v is None or pd.isna(v) else fmt.format(v)
        lines.append(
            f"| {r['network']} | {r['route']} | {r['strategy']} | {num(r.get('route_length_m'), '{:.0f}')} "
            f"| {num(r.get('min_radius_drawn_m'))} / {num(r.get('min_radius_path_m'))} "
            f"| {num(r.get('speed_min'))}-{num(r.get('speed_max'))} "
            f"| {num(r.get('leader_max_abs_e_lat'), '{:.3f}')} | {r.get('verdict_e_lat')} "
            f"| {r.get('complete')} | {r.get('lost') or '-'} | {num(r['wall_s'])} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/real_networks"))
    parser.add_argument("--ff", action="store_true", help="also FF on the first routes")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for route, file, strategy in runs(args.ff):
        row = run_one(route, file, strategy, args.out / f"{route.id}_{strategy}")
        rows.append(row)
        print(f"{row['network']:15s} {row['route']:20s} {strategy:3s} exit {row['exit']} "
              f"{row.get('leader_max_abs_e_lat', '-')} {row.get('verdict_e_lat', '-')} "
              f"{row['wall_s']} s {row['message'][:100]}", flush=True)
    table = pd.DataFrame(rows).reindex(columns=COLUMNS)
    table.to_csv(args.out / "catalogue.csv", index=False)
    text = markdown(table)
    (args.out / "catalogue.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
