"""Cost of SUMO's moveToXY against the length of the vehicle's route.

latcosim matches poses to the vehicle's own route (keepRoute bit 0), whose cost SUMO pays
per remaining route edge; it therefore keeps only a 4-edge horizon of the planned route in
SUMO. This measures one vehicle on the test track moved to its own pose after every
``executeMove`` with keepRoute 2 (free matching) and 3 (route matching), for routes of the
horizon's length and of 1, 10 and 50 laps. Prints microseconds per call and writes JSON
(default ``benchmarks/results/route_length.json``). Usage::

    python benchmarks/route_length.py [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAP = ["start_straight", "turn_1", "turn_2", "back_straight", "s_bend", "hairpin_approach",
       "hairpin", "main_straight"]


def cost(edges: list[str], keep_route: int, steps: int = 1500) -> float:
    """Mean microseconds of one moveToXY call over ``steps`` steps."""
    import libsumo

    libsumo.start(["sumo", "-n", str(ROOT / "sumo_nets/test_track/test_track.net.xml"),
                   "--step-length", "0.01", "--no-step-log", "true", "--no-warnings", "true"])
    try:
        libsumo.route.add("r", edges)
        libsumo.vehicle.add("v", "r", departPos="5", departSpeed="10")
        libsumo.simulation.step()
        total = 0.0
        for _ in range(steps):
            libsumo.simulation.executeMove()
            x, y = libsumo.vehicle.getPosition("v")
            angle = libsumo.vehicle.getAngle("v")
            start = time.perf_counter()
            libsumo.vehicle.moveToXY("v", "", -1, x, y, angle, keep_route)
            total += time.perf_counter() - start
            libsumo.simulation.step()
        return total / steps * 1e6
    finally:
        libsumo.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=ROOT / "benchmarks" / "results" / "route_length.json")
    args = parser.parse_args(argv)
    routes = {"horizon (4 edges)": LAP[:4], "1 lap": LAP, "10 laps": LAP * 10, "50 laps": LAP * 50}
    figures = {}
    for name, edges in routes.items():
        figures[name] = {"edges": len(edges), "keep_route_2_us": cost(edges, 2),
                         "keep_route_3_us": cost(edges, 3)}
        row = figures[name]
        print(f"{name:>18}: {row['edges']:4d} edges  keepRoute 2: {row['keep_route_2_us']:6.1f} us"
              f"  keepRoute 3: {row['keep_route_3_us']:6.1f} us")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
