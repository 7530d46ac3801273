"""``latcosim bench``: the cost of a co-simulation step against SUMO's own.

Every case runs in a fresh process (so its peak memory is its own) and, in that process,
twice over the same number of steps:

1. ``latcosim``: the whole co-simulation step (SUMO's move, reads, errors, controllers, V2V,
   dynamics, recording, pose writes, surroundings checks);
2. the *floor*: plain libsumo stepping the same scenario (same platoon vehicles, same
   background traffic) with the same per-vehicle reads (speeds, lanes every 10 steps), the
   same pose writes (``moveToXY`` of the poses latcosim wrote in run 1, matched to the
   route where latcosim did so), the same footprint registration (lateral offsets every 10
   steps, sublane requests for vehicles near a lane border, :mod:`latcosim.footprint`) and
   the same route-horizon updates, and nothing else.

The ratio ``latcosim / floor`` is what latcosim adds to SUMO; the real-time factor is
simulated over wall-clock time; peak memory is the process's peak resident set during run 1.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HIGHWAY = ROOT / "sumo_nets" / "highway"


def _out() -> str:
    """Where the cases' results and poses go: ``latcosim_bench`` in the temporary folder
    (``TMPDIR``), so a run elsewhere does not meet another's folder."""
    import tempfile

    return str(Path(tempfile.gettempdir()) / "latcosim_bench")


@dataclass(frozen=True)
class Case:
    """One benchmark case: a config (raw TOML data with absolute paths, or ``{"file",
    "overrides"}``) and the number of steps timed (``quick_steps`` with ``--quick``; 0
    leaves it out); ``floor``: also time the floor."""

    name: str
    description: str
    data: dict
    steps: int
    quick_steps: int
    background: int = 0
    floor: bool = True


def _highway_route() -> list[str]:
    import tomllib

    return tomllib.loads((HIGHWAY / "desired_path.toml").read_text())["route"]


def _traffic(count: int) -> list[dict]:
    """``count`` background vehicles placed over the second half of the highway (ahead of
    the platoons, which start on the first half), plus a thin flow."""
    route = _highway_route()
    return [{"route": route[len(route) // 2:], "initial": count, "vehicles_per_hour": 1.0,
             "speed_factor": 1.0}] if count else []


def _paper(laps: int = 1) -> dict:
    """The paper's experiment file, with ``laps`` laps."""
    return {"file": str(ROOT / "experiments" / "paper_lfp_12.toml"),
            "overrides": [f"simulation.laps={laps}", f"output.directory='{_out()}'"]}


def _highway(vehicles_per_lane: tuple[int, ...], platoon_size: int, background: int) -> dict:
    lanes = (1, 0, 2)
    platoons = [{"lane": lane, "count": count} for lane, count in zip(lanes, vehicles_per_lane)
                if count]
    return {
        "road": {"net": str(HIGHWAY / "highway.net.xml"), "route": _highway_route(), "lane": 1},
        "platoon": {"vehicles": platoon_size, "speed": 15.0, "spacing": 25.0, "start": 5.0,
                    "headway": 60.0, "depart": 1.0},
        "controller": {"strategy": "lfp"},
        "simulation": {"max_time": 3600.0},
        "platoons": platoons,
        "traffic": _traffic(background),
        "output": {"directory": _out()},
    }


def cases() -> list[Case]:
    """The suite."""
    return [
        Case("paper_12", "the paper's scenario: 12 LFP vehicles on the test track",
             _paper(), 6000, 2000),
        Case("highway_12_background", "12 LFP vehicles on the highway in 500 background "
             "vehicles", _highway((1,), 12, 500), 3000, 1000, 500),
        Case("highway_200", "20 platoons of 10 LFP vehicles on the highway's three lanes",
             _highway((7, 7, 6), 10, 0), 3000, 1000),
        Case("highway_200_background", "20 platoons of 10 in 500 background vehicles",
             _highway((7, 7, 6), 10, 500), 3000, 1000, 500),
        Case("long_run_1min", "the paper's 12 vehicles, 1 minute simulated (memory reference)",
             _paper(), 6000, 0, floor=False),
        Case("long_run_1h", "the paper's 12 vehicles, one hour simulated (28 laps)",
             _paper(laps=28), 360000, 0, floor=False),
    ]


def peak_rss_mb() -> float:
    """Peak resident set of this process so far [MB]."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _load(case: Case):
    from latcosim import config as configuration

    if "file" in case.data:
        return configuration.load_file(Path(case.data["file"]), case.data["overrides"])
    return configuration.load(case.data, ROOT)


def _start(case: Case):
    """SUMO started for ``case`` with its background traffic and platoons on the road:
    ``(config, sim, groups)``."""
    from latcosim import cosim
    from latcosim.fleet import group_configs
    from latcosim.formation import start_simulation

    config = _load(case)
    configs = group_configs(config)
    paths = [cosim.build_path(g) for g in configs]
    plans = [cosim.plan(p, g.platoon, g.vehicle.length, g.simulation.laps)
             for g, p in zip(configs, paths)]
    sim = start_simulation(config, configs)
    if config.traffic:
        cosim.add_traffic(sim, config, [], 3600.0)
    sim.run_until(config.platoon.depart)
    return config, sim, cosim.insert_groups(sim, configs, paths, plans)


def run_case(case: Case, steps: int) -> dict:
    """Time latcosim for ``steps`` steps of ``case`` in this process; saves the poses it
    wrote for the floor."""
    from latcosim import cosim, kernels, vehicle
    from latcosim.assembly import assemble

    kernels.warm_up()  # loaded from the cache (or compiled) before the timing starts
    config, sim, groups = _start(case)
    try:
        present = len(sim.present())
        start = time.perf_counter()
        done = cosim.loop(sim, groups, max_steps=steps)
        seconds = time.perf_counter() - start
    finally:
        sim.close()
    loop_rss = peak_rss_mb()
    wall = time.perf_counter()
    results = assemble(config, groups, True, "", "", done, seconds)
    results.export(Path(config.output.directory) / case.name)
    export_seconds = time.perf_counter() - wall
    rss = peak_rss_mb()
    rows = sum(g.recorder.steps * len(g.recorder.ids) for g in groups) + sum(
        len(part) for part in results._errors.parts())
    us = seconds / done * 1e6
    row = {
        "name": case.name, "description": case.description,
        "vehicles": int(sum(len(g.recorder.ids) for g in groups)),
        "background": case.background, "present_at_start": present, "steps": done,
        "latcosim_us_per_step": round(us, 1), "floor_us_per_step": None, "ratio": None,
        "realtime_factor": round(config.simulation.step / (us * 1e-6), 2),
        "peak_rss_mb": round(rss, 1), "peak_rss_loop_mb": round(loop_rss, 1),
        "export_rows": rows, "export_s": round(export_seconds, 2),
        "sumo_step": config.simulation.step,
        "control_step": getattr(config.simulation, "control_step", None) or config.simulation.step,
    }
    if not case.floor:
        return row
    # The poses latcosim wrote, step by step, as SUMO front-bumper poses.
    p = config.vehicle
    poses = []
    for g in groups:
        x, y, psi = (g.recorder.column(c) for c in ("x", "y", "heading"))
        x, y, psi = (np.roll(a, -1, axis=0)[: done - 1] for a in (x, y, psi))
        # Route matching as the loop chose it: near junctions, from each step's arc length.
        l = g.recorder.column("l")[: done - 1]
        rows = []
        for step_l in l:
            g.platoon.l = step_l
            rows.append(np.broadcast_to(g.on_route(), step_l.shape))
        route = np.array(rows, dtype=bool).reshape(l.shape)
        poses.append((x + p.cg_to_front_bumper * np.cos(psi),
                      y + p.cg_to_front_bumper * np.sin(psi), vehicle.sumo_angle(psi), route))
    xf, yf, angle, route = (np.concatenate(c, axis=1) for c in zip(*poses))
    file = Path(config.output.directory) / f"{case.name}_poses.npz"
    np.savez(file, x=xf, y=yf, angle=angle, route=route)
    row["poses"] = str(file)
    return row


def run_floor(case: Case, file: Path) -> dict:
    """Time the floor in this (fresh) process with the poses latcosim wrote."""
    _, sim, groups = _start(case)
    poses = np.load(file)
    seconds = time_floor(sim, groups, poses["x"], poses["y"], poses["angle"], poses["route"])
    return {"floor_us_per_step": round(seconds / len(poses["x"]) * 1e6, 1)}


def time_floor(sim, fresh, xf, yf, angle, route) -> float:
    """Seconds plain SUMO takes for the same steps with the same reads and writes."""
    from latcosim.footprint import CHECK_INTERVAL
    from latcosim.routes import ROUTE_CHECK_INTERVAL, keep_routes
    from latcosim.sumo import steps_every

    try:
        ids = [v for g in fresh for v in g.ids]
        step = fresh[0].config.simulation.step
        check_every = steps_every(CHECK_INTERVAL, step)
        route_every = steps_every(ROUTE_CHECK_INTERVAL, step)
        start = time.perf_counter()
        for k in range(len(xf)):
            sim.execute_move()
            sim.speeds(ids)
            sim.move(ids, xf[k], yf[k], angle[k], on_route=route[k])
            for g in fresh:
                g.footprints.register(sim)
            sim.step()
            if (k + 1) % check_every == 0:
                for g in fresh:
                    g.footprints.check(sim, g.ids, sim.lanes(g.ids))
            if (k + 1) % route_every == 0:
                for g in fresh:
                    keep_routes(sim, g.platoon)
        return time.perf_counter() - start
    finally:
        sim.close()


def machine() -> dict:
    """What the figures were measured on."""
    from latcosim.sumo import Simulation

    return {"python": platform.python_version(), "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "sumo": Simulation.version()}


def kernel_seconds() -> dict:
    """What the compiled kernels (:mod:`latcosim.kernels`) cost a fresh process to get ready
    [s]: ``kernel_compile_s`` from an empty cache (paid once per machine: the machine code
    is cached), ``kernel_load_s`` from the cache (every later process)."""
    import tempfile

    code = ("import json; from latcosim import kernels; "
            "print(json.dumps(kernels.compile_seconds()))")
    figures = {}
    with tempfile.TemporaryDirectory() as empty:
        for name, env in (("kernel_compile_s", {**os.environ, "NUMBA_CACHE_DIR": empty}),
                          ("kernel_load_s", dict(os.environ))):
            done = subprocess.run([sys.executable, "-c", code], env=env, check=False,
                                  capture_output=True, text=True)
            lines = done.stdout.strip().splitlines()
            figures[name] = (json.loads(lines[-1])["kernels_ready_s"]
                             if done.returncode == 0 and lines else None)
    return figures


def run_suite(quick: bool, out: Path | None, only: list[str] | None = None) -> dict:
    """Run every case in its own process; prints the table, returns (and writes) the JSON."""
    chosen = [c for c in cases() if (c.quick_steps if quick else c.steps)
              and (not only or c.name in only)]
    figures = {"machine": machine(), "quick": quick, **kernel_seconds(), "cases": []}
    print(f"kernels: compiled in {figures['kernel_compile_s']} s once per machine, "
          f"loaded from the cache in {figures['kernel_load_s']} s per process")
    print(f"{'case':<24}{'vehicles':>9}{'backgr.':>8}{'latcosim':>11}{'floor':>9}"
          f"{'ratio':>7}{'x real':>8}{'peak MB':>9}")
    for case in chosen:
        steps = case.quick_steps if quick else case.steps
        result = subprocess.run([sys.executable, "-m", "latcosim.bench", case.name, str(steps)],
                                check=False, capture_output=True, text=True)
        if result.returncode != 0:
            tail = (result.stderr.strip().splitlines() or ["no output"])[-1]
            print(f"{case.name:<24} failed: {tail}")
            figures["cases"].append({"name": case.name, "error": tail})
            continue
        row = json.loads(result.stdout.strip().splitlines()[-1])
        poses = row.pop("poses", None)
        if poses:
            result = subprocess.run([sys.executable, "-m", "latcosim.bench", case.name, "floor",
                                     poses], check=False, capture_output=True, text=True)
            if result.returncode != 0:
                tail = (result.stderr.strip().splitlines() or ["no output"])[-1]
                print(f"{case.name:<24} floor failed: {tail}")
                figures["cases"].append({"name": case.name, "error": tail})
                continue
            row.update(json.loads(result.stdout.strip().splitlines()[-1]))
            row["ratio"] = round(row["latcosim_us_per_step"] / row["floor_us_per_step"], 3)
            Path(poses).unlink(missing_ok=True)
        figures["cases"].append(row)
        floor = (f"{row['floor_us_per_step']:>7.0f}us{row['ratio']:>7.2f}"
                 if row["ratio"] is not None else f"{'-':>9}{'-':>7}")
        print(f"{row['name']:<24}{row['vehicles']:>9}{row['background']:>8}"
              f"{row['latcosim_us_per_step']:>9.0f}us{floor}"
              f"{row['realtime_factor']:>8.1f}{row['peak_rss_mb']:>9.0f}")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"written: {out}")
    return figures


def main(argv: list[str]) -> int:
    """``python -m latcosim.bench CASE STEPS`` (latcosim) or ``CASE floor POSES.npz`` (the
    floor): one case in this process, JSON on stdout."""
    case = next(c for c in cases() if c.name == argv[0])
    if argv[1] == "floor":
        print(json.dumps(run_floor(case, Path(argv[2]))))
    else:
        print(json.dumps(run_case(case, int(argv[1]))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
