"""Cost of a co-simulation step against plain SUMO stepping the same vehicles.

Runs the paper's 12-vehicle LFP scenario (``experiments/paper_lfp_12.toml``) three ways in one
process, one after the other, on the same machine:

1. ``latcosim``: the full co-simulation loop (reads, errors, controllers, dynamics, writes);
2. ``sumo_coupled``: plain SUMO with the same reads (speeds, lanes, routes) and the same pose
   writes (``moveToXY`` of the poses latcosim produced in run 1, matched to the route) and
   route-horizon updates, but no latcosim computation;
3. ``sumo_step``: plain SUMO stepping the same vehicles, no reads or writes.

Prints microseconds per step and the ratios, and writes them as JSON
(default ``benchmarks/results/step_cost.json``). Usage::

    python benchmarks/step_cost.py [--out FILE] [--vehicles N]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from latcosim import config as configuration
from latcosim import cosim, vehicle
from latcosim.platoon import plan
from latcosim.recorder import Recorder
from latcosim.routes import ROUTE_CHECK_STEPS, keep_routes
from latcosim.sumo import Simulation

ROOT = Path(__file__).resolve().parents[1]


def _start(config) -> Simulation:
    s = config.simulation
    return Simulation(config.road.net, s.step, s.seed, s.lateral_resolution)


def run_latcosim(config, path, plan_):
    """Time the co-simulation loop; returns (seconds, steps, recorder)."""
    sim = _start(config)
    try:
        platoon = cosim.insert_platoon(sim, config, path, plan_)
        recorder = Recorder(platoon.ids)
        start = time.perf_counter()
        steps = cosim.loop(sim, config, path, plan_, platoon, recorder, progress=False)
        return time.perf_counter() - start, steps, recorder, platoon.ids
    finally:
        sim.close()


def run_sumo(config, path, plan_, poses, coupled: bool):
    """Time plain SUMO over the same steps; ``coupled`` adds latcosim's reads and writes."""
    x, y, angle = poses
    sim = _start(config)
    try:
        platoon = cosim.insert_platoon(sim, config, path, plan_)
        ids = platoon.ids
        steps = len(x)
        start = time.perf_counter()
        for k in range(steps):
            if coupled:
                sim.execute_move()
                sim.speeds(ids)
                sim.move(ids, x[k], y[k], angle[k], on_route=True)
            sim.step()
            # The route horizon is moved in both runs (plain SUMO needs it, or the vehicles
            # would arrive at the end of their 4-edge routes).
            if (k + 1) % ROUTE_CHECK_STEPS == 0:
                if coupled:
                    sim.lanes(ids)
                keep_routes(sim, platoon)
        return time.perf_counter() - start
    finally:
        sim.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "step_cost.json")
    parser.add_argument("--vehicles", type=int, default=12)
    args = parser.parse_args(argv)
    config = configuration.load_file(ROOT / "experiments" / "paper_lfp_12.toml",
                                     [f"platoon.vehicles={args.vehicles}"])
    path = cosim.build_path(config)
    plan_ = plan(path, config.platoon, config.vehicle.length)

    seconds, steps, recorder, ids = run_latcosim(config, path, plan_)
    # The poses latcosim wrote: the state after each step, as SUMO front-bumper poses.
    state = np.stack([recorder.column(c) for c in ("x", "y", "heading")], axis=-1)
    p = config.vehicle
    after = np.roll(state, -1, axis=0)[: steps - 1]
    xf = after[..., 0] + p.cg_to_front_bumper * np.cos(after[..., 2])
    yf = after[..., 1] + p.cg_to_front_bumper * np.sin(after[..., 2])
    poses = (xf, yf, vehicle.sumo_angle(after[..., 2]))
    coupled = run_sumo(config, path, plan_, poses, coupled=True)
    plain = run_sumo(config, path, plan_, poses, coupled=False)

    n = steps - 1
    figures = {
        "scenario": "paper_lfp_12",
        "vehicles": len(ids),
        "steps": n,
        "us_per_step": {
            "latcosim": seconds / steps * 1e6,
            "sumo_coupled": coupled / n * 1e6,
            "sumo_step": plain / n * 1e6,
        },
    }
    us = figures["us_per_step"]
    figures["ratio"] = {
        "latcosim_over_sumo_coupled": us["latcosim"] / us["sumo_coupled"],
        "latcosim_over_sumo_step": us["latcosim"] / us["sumo_step"],
    }
    figures["us_per_vehicle_step_latcosim_overhead"] = (us["latcosim"] - us["sumo_coupled"]) / len(ids)
    figures["real_time_factor"] = config.simulation.step / (us["latcosim"] * 1e-6)
    figures["machine"] = {"python": platform.python_version(), "processor": platform.processor(),
                          "sumo": Simulation.version()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(figures, indent=2) + "\n")
    for name, value in us.items():
        print(f"{name:>14}: {value:8.1f} us/step")
    for name, value in figures["ratio"].items():
        print(f"{name:>28}: {value:6.2f}")
    print(f"latcosim's own work: {figures['us_per_vehicle_step_latcosim_overhead']:.1f} us per "
          f"vehicle and step; {figures['real_time_factor']:.1f}x real time")
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
