"""``latcosim bench``: the cost of a co-simulation step against SUMO's own.

Every case runs in a fresh process (so its peak memory is its own) and, in that process,
twice over the same number of steps:

1. ``latcosim``: the whole co-simulation step (SUMO's move, reads, errors, controllers, V2V,
   dynamics, recording, pose writes, surroundings checks);
2. the *floor*: plain libsumo stepping the same scenario (same platoon vehicles, same
   background traffic) with the same per-vehicle reads (speeds, lanes every 10 steps), the
   same pose writes (``moveToXY`` of the poses latcosim wrote in run 1, matched to the
   route where latcosim did so), the same footprint registration (lateral offsets every 10
   steps, sublane requests for vehicles near a lane border, :mod:`latcosim.cosim.footprint`) and
   the same route-horizon updates, and nothing else.

The ratio ``latcosim / floor`` is what latcosim adds to SUMO; the real-time factor is
simulated over wall-clock time; peak memory is the process's peak resident set during run 1.

Every case runs at one SUMO step (``sumo_step``) and control step (``control_step``). A
multi-rate case (SUMO at 0.1 s, control at 0.01 s, :mod:`latcosim.cosim.loop`) has a
single-rate twin in the suite, run in the same bench over the same simulated time:
``cost_vs_single_rate`` is its wall time per simulated second over the twin's, and
``norm_max_rel_diff`` the largest relative difference of any vehicle's L2 norms
(``l2_e_lat``, ``l2_e``, over the part of the path the run covered) against the twin's.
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

ROOT = Path(__file__).resolve().parents[2]
HIGHWAY = ROOT / "sumo_nets" / "highway"


def _out() -> str:
    """Where the cases' results and poses go: ``latcosim_bench`` in the temporary folder
    (``TMPDIR``), so a run elsewhere does not meet another's folder."""
    import tempfile

    return str(Path(tempfile.gettempdir()) / "latcosim_bench")


MULTI_RATE = {"step": 0.1, "control_step": 0.01}
"""SUMO step and control step [s] of the multi-rate cases."""


@dataclass(frozen=True)
class Case:
    """One benchmark case: a config (raw TOML data with absolute paths, or ``{"file",
    "overrides"}``) and the number of SUMO steps timed (``quick_steps`` with ``--quick``;
    0 leaves it out); ``floor``: also time the floor; ``twin``: the single-rate case a
    multi-rate case is compared with (empty for a single-rate case)."""

    name: str
    description: str
    data: dict
    steps: int
    quick_steps: int
    background: int = 0
    floor: bool = True
    twin: str = ""


def multi_rate(twin: Case) -> Case:
    """The multi-rate twin of a single-rate case: SUMO and control steps of
    :data:`MULTI_RATE`, over the same simulated time."""
    data = twin.data
    if "file" in data:
        data = {**data, "overrides": [*data["overrides"], *(
            f"simulation.{key}={value}" for key, value in MULTI_RATE.items())]}
    else:
        data = {**data, "simulation": {**data.get("simulation", {}), **MULTI_RATE}}
    single = 0.01  # the single-rate cases' step [s]
    scale = single / MULTI_RATE["step"]
    return Case(f"{twin.name}_multirate", f"{twin.name} with SUMO at {MULTI_RATE['step']:g} s "
                f"and control at {MULTI_RATE['control_step']:g} s", data,
                round(twin.steps * scale), round(twin.quick_steps * scale), twin.background,
                twin.floor, twin=twin.name)


def _highway_route() -> list[str]:
    import tomllib

    return tomllib.loads((HIGHWAY / "desired_path.toml").read_text())["route"]


def _traffic(count: int) -> list[dict]:
    """``count`` background vehicles placed over the second half of the highway (ahead of
    the platoons, which start on the first half), plus a thin flow."""
    route = _highway_route()
    return [{"route": route[len(route) // 2:], "initial": count, "vehicles_per_hour": 1.0,
             "speed_factor": 1.0}] if count else []


def _paper(laps: int = 1, strategy: str = "lfp") -> dict:
    """The paper's experiment file, with ``laps`` laps."""
    return {"file": str(ROOT / "experiments" / f"paper_{strategy}_12.toml"),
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
    paper = Case("paper_12", "the paper's scenario: 12 LFP vehicles on the test track",
                 _paper(), 6000, 2000)
    paper_ff = Case("paper_ff_12", "the paper's scenario: 12 FF vehicles on the test track",
                    _paper(strategy="ff"), 6000, 0)
    highway = Case("highway_12_background", "12 LFP vehicles on the highway in 500 "
                   "background vehicles", _highway((1,), 12, 500), 3000, 1000, 500)
    return [
        paper, multi_rate(paper), paper_ff, multi_rate(paper_ff), highway, multi_rate(highway),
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
    from latcosim.config import run_config as configuration

    if "file" in case.data:
        return configuration.load_file(Path(case.data["file"]), case.data["overrides"])
    return configuration.load(case.data, ROOT)


def _start(case: Case):
    """SUMO started for ``case`` with its background traffic and platoons on the road:
    ``(config, sim, groups)``."""
    from latcosim.cosim import loop as cosim
    from latcosim.cosim.fleet import group_configs
    from latcosim.cosim.formation import start_simulation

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
    """Time latcosim for ``steps`` SUMO steps of ``case`` in this process; saves the poses
    it wrote for the floor."""
    from latcosim.cosim import loop as cosim
    from latcosim.cosim.assembly import assemble
    from latcosim.vehicle import bicycle as vehicle

    warm_up()  # loaded from the cache (or compiled) before the timing starts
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
    s = config.simulation
    row = {
        "name": case.name, "description": case.description,
        "vehicles": int(sum(len(g.recorder.ids) for g in groups)),
        "background": case.background, "present_at_start": present, "steps": done,
        "sumo_step": s.step, "control_step": s.control_period,
        "latcosim_us_per_step": round(us, 1), "floor_us_per_step": None, "ratio": None,
        "realtime_factor": round(s.step / (us * 1e-6), 2),
        "wall_s_per_simulated_s": round(us * 1e-6 / s.step, 5),
        "peak_rss_mb": round(rss, 1), "peak_rss_loop_mb": round(loop_rss, 1),
        "export_rows": rows, "export_s": round(export_seconds, 2),
    }
    if case.twin or any(c.twin == case.name for c in cases()):
        file = Path(config.output.directory) / f"{case.name}_errors.npz"
        np.savez(file, **{f"{v}:{c}": g.recorder.column(c)[:, k]
                          for g in groups for k, v in enumerate(g.recorder.ids)
                          for c in ("l", "e_lat", "e_heading")})
        row["errors"] = str(file)
    if not case.floor:
        return row
    # The poses latcosim wrote, SUMO step by SUMO step, as SUMO front-bumper poses: the
    # state at the start of the next SUMO step (its first control step's row).
    n = s.substeps
    p = config.vehicle
    poses = []
    for g in groups:
        x, y, psi = (g.recorder.column(c)[n::n][: done - 1] for c in ("x", "y", "heading"))
        # Route matching as the loop chose it: near junctions, from the arc length of each
        # SUMO step's last control step.
        l = g.recorder.column("l")[n - 1::n][: len(x)]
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
    """Seconds plain SUMO takes for the same steps with the same reads and writes (the
    accelerations too, at multi-rate)."""
    from latcosim.cosim.footprint import CHECK_INTERVAL
    from latcosim.cosim.routes import ROUTE_CHECK_INTERVAL, keep_routes
    from latcosim.cosim.sumo import steps_every

    try:
        ids = [v for g in fresh for v in g.ids]
        s = fresh[0].config.simulation
        check_every = steps_every(CHECK_INTERVAL, s.step)
        route_every = steps_every(ROUTE_CHECK_INTERVAL, s.step)
        accelerations = s.substeps > 1
        start = time.perf_counter()
        for k in range(len(xf)):
            sim.execute_move()
            sim.speeds(ids)
            if accelerations:
                sim.accelerations(ids)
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


def norm_difference(file: Path, twin: Path, spacing: float = 0.1) -> float | None:
    """The largest relative difference of any vehicle's L2 norms (``l2_e_lat`` and ``l2_e``,
    :mod:`latcosim.results.metrics`) against its twin's, both over the arc length [m] both runs
    covered, on a grid of ``spacing`` [m] (from the recorded ``l, e_lat, e_heading`` of
    :func:`run_case`); None without a vehicle in common."""
    from latcosim.results.metrics import l2_norm

    mine, theirs = np.load(file), np.load(twin)
    worst = None
    for vid in sorted({key.split(":")[0] for key in mine.files} & {
            key.split(":")[0] for key in theirs.files}):
        logs = []
        for data in (mine, theirs):
            l, e_lat, e_heading = (data[f"{vid}:{c}"] for c in ("l", "e_lat", "e_heading"))
            keep = np.isfinite(l)
            keep[keep] &= np.concatenate(([True], np.diff(l[keep]) > 0.0))
            logs.append((l[keep], e_lat[keep], e_heading[keep]))
        low = max(log[0][0] for log in logs if len(log[0]))
        high = min(log[0][-1] for log in logs if len(log[0]))
        if not all(len(log[0]) for log in logs) or high - low < 10.0 * spacing:
            continue
        grid = np.arange(low, high, spacing)
        norms = []
        for l, e_lat, e_heading in logs:
            lat, heading = np.interp(grid, l, e_lat), np.interp(grid, l, e_heading)
            norms.append(np.array([l2_norm(lat, grid),
                                   np.hypot(l2_norm(lat, grid), l2_norm(heading, grid))]))
        with np.errstate(divide="ignore", invalid="ignore"):
            relative = np.abs(norms[0] - norms[1]) / np.abs(norms[1])
        if np.isfinite(relative).any():
            worst = max(worst or 0.0, float(np.nanmax(relative)))
    return worst


def machine() -> dict:
    """What the figures were measured on."""
    from latcosim.cosim.sumo import Simulation

    return {"python": platform.python_version(), "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "sumo": Simulation.version()}


def compile_seconds() -> dict:
    """Seconds the kernels took to get ready in this process, ``{"kernels_ready_s": s}``:
    each one loaded from the on-disk cache, or compiled (the first time on a machine) and
    cached. Calls each kernel once on tiny inputs."""
    start = time.perf_counter()
    warm_up()
    return {"kernels_ready_s": round(time.perf_counter() - start, 3)}


def warm_up() -> None:
    """Run each kernel once as a step of the product calls it (a small circuit, LFP and FF
    platoons of three, 3 steps): compiles them, or loads them from the cache, for the
    argument types the product passes."""
    from latcosim.controllers.base import Observation
    from latcosim.controllers.gains import ControllerGains
    from latcosim.controllers.registry import make_controller
    from latcosim.information.channel import Information
    from latcosim.kernels import (
        OBS_E_HEADING,
        OBS_L,
        advance,
        divergence,
        pair_contacts,
        poses,
        route_match,
        speed_cap,
        steer_hold,
    )
    from latcosim.road.geometry import Curve
    from latcosim.road.path import DesiredPath
    from latcosim.vehicle import bicycle as vehicle

    l = np.arange(0.0, 100.0 * np.pi, 0.2)
    u = l / 50.0
    path = DesiredPath(Curve(l, 50.0 * np.cos(u), 50.0 * np.sin(u), u + 0.5 * np.pi,
                             np.full(len(l), 0.02)), True)
    p = vehicle.BicycleParameters()
    path.at(np.array([1.0]))
    path.project(np.array([50.0]), np.array([0.0]), np.array([0.0]))
    for strategy in ("lfp", "ff"):
        controller = make_controller(ControllerGains(strategy=strategy), p, 3, 10.0,
                                     Information(path=path))
        l = np.array([20.0, 10.0, 0.0])
        at = path.at(l)
        state = np.column_stack((at.x, at.y, at.heading, np.zeros(3), np.zeros(3)))
        vx, previous = np.full(3, 10.0), None
        for k in range(3):
            rows = path.track(state, vx, l)
            command = controller.steer(Observation.of_rows(rows, 0.01 * k, None))
            steer, ramp = steer_hold(command.steer, command.steer if previous is None
                                     else previous, previous is not None, p.max_steer, 0.01)
            previous = steer
            state = vehicle.step(state, steer, vx, 0.01, p, ramp)
            divergence(state, rows[OBS_E_HEADING], vx, ramp, 1.5, 30.0, 10.0)
            poses(state, p.cg_to_front_bumper)
            limits = np.array([p.max_steer, 10.0, 1.6, p.cg_to_front_bumper, 1.0, 1.5, 30.0,
                               10.0])
            advance(state, rows, command.steer, steer, True, vx, 0.01, vehicle.vehicle_row(p),
                    limits, np.zeros(3, np.bool_), np.empty((3, 5)), np.empty((5, 3)),
                    np.empty(3, np.bool_))
            l = rows[OBS_L]
    for wide in (np.zeros(0, np.bool_), np.zeros(3, np.bool_)):
        for exits in (np.zeros(0), np.array([1.0])):
            for speeds in (np.zeros(0), l):
                route_match(l, 1.0, 1.0, True, np.zeros(4, np.bool_), wide, exits, speeds,
                            0.01, 4.0, 6.0, np.empty(3, np.bool_))
    pair_contacts(l, l, l, l, 4.5, 1.8, 10.0, np.empty(3))
    for length in (0.0, 100.0):
        speed_cap(l, length, np.arange(3.0), np.ones(3), np.ones(3), np.ones(3), 0.05,
                  np.empty(3), np.empty(3, np.bool_))


def kernel_seconds() -> dict:
    """What the compiled kernels (:mod:`latcosim.kernels`) cost a fresh process to get ready
    [s]: ``kernel_compile_s`` from an empty cache (paid once per machine: the machine code
    is cached), ``kernel_load_s`` from that cache (every later process)."""
    import tempfile

    code = ("import json; from latcosim.studies import bench; "
            "print(json.dumps(bench.compile_seconds()))")
    figures = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for name in ("kernel_compile_s", "kernel_load_s"):
            done = subprocess.run([sys.executable, "-c", code], env=env, check=False,
                                  capture_output=True, text=True)
            lines = done.stdout.strip().splitlines()
            figures[name] = (json.loads(lines[-1])["kernels_ready_s"]
                             if done.returncode == 0 and lines else None)
    return figures


def run_suite(quick: bool, out: Path | None, only: list[str] | None = None) -> dict:
    """Run every case in its own process; prints the table, returns (and writes) the JSON.
    A multi-rate case chosen by ``only`` brings its single-rate twin along."""
    suite = cases()
    wanted = set(only or [])
    wanted |= {c.twin for c in suite if c.name in wanted and c.twin}
    chosen = [c for c in suite if (c.quick_steps if quick else c.steps)
              and (not only or c.name in wanted)]
    figures = {"machine": machine(), "quick": quick, **kernel_seconds(), "cases": []}
    print(f"kernels: compiled in {figures['kernel_compile_s']} s once per machine, "
          f"loaded from the cache in {figures['kernel_load_s']} s per process")
    print(f"{'case':<33}{'vehicles':>9}{'backgr.':>8}{'SUMO/ctrl [s]':>15}{'latcosim':>11}"
          f"{'floor':>9}{'ratio':>7}{'x real':>8}{'vs single':>10}{'norm diff':>10}"
          f"{'peak MB':>9}")
    done: dict[str, dict] = {}
    for case in chosen:
        steps = case.quick_steps if quick else case.steps
        result = subprocess.run([sys.executable, "-m", "latcosim.studies.bench", case.name,
                                 str(steps)], check=False, capture_output=True, text=True)
        if result.returncode != 0:
            tail = (result.stderr.strip().splitlines() or ["no output"])[-1]
            print(f"{case.name:<33} failed: {tail}")
            figures["cases"].append({"name": case.name, "error": tail})
            continue
        row = json.loads(result.stdout.strip().splitlines()[-1])
        poses = row.pop("poses", None)
        if poses:
            result = subprocess.run([sys.executable, "-m", "latcosim.studies.bench", case.name,
                                     "floor", poses], check=False, capture_output=True, text=True)
            if result.returncode != 0:
                tail = (result.stderr.strip().splitlines() or ["no output"])[-1]
                print(f"{case.name:<33} floor failed: {tail}")
                figures["cases"].append({"name": case.name, "error": tail})
                continue
            row.update(json.loads(result.stdout.strip().splitlines()[-1]))
            row["ratio"] = round(row["latcosim_us_per_step"] / row["floor_us_per_step"], 3)
            Path(poses).unlink(missing_ok=True)
        errors = row.pop("errors", None)
        done[case.name] = {"row": row, "errors": errors}
        if case.twin:
            twin = done.get(case.twin)
            row["single_rate_case"] = case.twin
            row["cost_vs_single_rate"] = None if twin is None else round(
                row["wall_s_per_simulated_s"] / twin["row"]["wall_s_per_simulated_s"], 3)
            difference = None if twin is None or not (errors and twin["errors"]) else \
                norm_difference(Path(errors), Path(twin["errors"]))
            row["norm_max_rel_diff"] = None if difference is None else float(
                f"{difference:.3g}")
        figures["cases"].append(row)
        floor = (f"{row['floor_us_per_step']:>7.0f}us{row['ratio']:>7.2f}"
                 if row["ratio"] is not None else f"{'-':>9}{'-':>7}")
        cost = row.get("cost_vs_single_rate")
        difference = row.get("norm_max_rel_diff")
        rates = f"{row['sumo_step']:g}/{row['control_step']:g}"
        print(f"{row['name']:<33}{row['vehicles']:>9}{row['background']:>8}{rates:>15}"
              f"{row['latcosim_us_per_step']:>9.0f}us{floor}"
              f"{row['realtime_factor']:>8.1f}"
              f"{('-' if cost is None else f'{cost:.3f}'):>10}"
              f"{('-' if difference is None else f'{difference:.1e}'):>10}"
              f"{row['peak_rss_mb']:>9.0f}")
    for entry in done.values():
        if entry["errors"]:
            Path(entry["errors"]).unlink(missing_ok=True)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"written: {out}")
    return figures


def main(argv: list[str]) -> int:
    """``python -m latcosim.studies.bench CASE STEPS`` (latcosim) or ``CASE floor POSES.npz`` (the
    floor): one case in this process, JSON on stdout."""
    case = next(c for c in cases() if c.name == argv[0])
    if argv[1] == "floor":
        print(json.dumps(run_floor(case, Path(argv[2]))))
    else:
        print(json.dumps(run_case(case, int(argv[1]))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
