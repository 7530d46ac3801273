"""The co-simulation loop: SUMO moves the platoon longitudinally, latcosim laterally.

One SUMO step (``simulation.step``), in this order (it keeps SUMO's longitudinal motion
SUMO's):

1. SUMO's longitudinal move (``executeMove``); read each platoon vehicle's new speed vx
   (and, with control steps below the SUMO step, its acceleration);
2. project the C.G.s on the desired path: arc length, errors and their rates;
3. the control law gives the steering angles;
4. the bicycle model integrates one control step (``simulation.control_step``) with SUMO's
   vx; the steering angle ramps over the step with the slope of the last two commands (a
   first-order hold), so the sampled loop follows the paper's continuous-time control law
   to O(dt^2) instead of lagging dt/2;
5. the poses go back to SUMO (front bumper, exact lateral offset); vehicles near a lane
   border have SUMO re-register the lane beside theirs that their body covers
   (:mod:`latcosim.cosim.footprint`), and SUMO ends the step.

Multi-rate (``control_step`` below ``step``): steps 2-4 run ``step / control_step`` times
per SUMO step, each control step recorded, V2V and sensing at control-step times, and the
pose at the end of the SUMO step is written once. The speeds of the control steps follow
SUMO's own position update over the step (:func:`substep_speeds`): with SUMO's default
(semi-implicit Euler) update a vehicle moves its new speed times the step, so the control
steps take a ramp of SUMO's acceleration centred on that speed; with the ballistic update
(``--step-method.ballistic``) it moves the mean of its old and new speeds, so they take
the ramp from the old speed to the new one. Either way the control steps move the
vehicle exactly the distance SUMO moved it, and SUMO's car following sees its own
positions. At ``control_step = step`` the loop is the single-rate loop (under the
ballistic update its one control step takes the mean speed over the step, so that it too
moves SUMO's distance; under Euler it takes SUMO's speed itself, as it always did).

Near a junction (within 5 m of the desired path's crossing of an internal lane) a pose is
matched to lanes of the vehicle's own route, since there it lies on internal lanes of other
connections too; elsewhere it is matched to the nearest lane, whose cost does not grow with
the distance driven (route matching scans the whole route SUMO keeps, passed edges
included). Each vehicle carries a short moving horizon of its planned route in SUMO, so the
matching stays cheap and never jumps to another pass of a lap.

The vehicles move on the drawn road at SUMO's speed. SUMO counts lane positions in units of
a lane's ``length``, which can differ from its drawn shape (all lanes of an edge share one
length, so an inner lane of a curve is drawn shorter; the internal lane of a zero-size
junction is 0.1 m long and has no extent): on such lanes SUMO's lane positions differ from
those of a plain SUMO run by that mismatch, while speeds stay SUMO's car-following speeds.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from latcosim.config.run_config import MAX_GRID_ROWS, Config, type_id
from latcosim.cosim import fates, interrupts
from latcosim.cosim.assembly import assemble
from latcosim.cosim.fleet import group_configs, labels, platoon_count, vehicle_ids
from latcosim.cosim.formation import (
    InsertionRefused,
    add_platoon,
    adopt_platoon,
    adopted_state,
    check_inserted,
    start_simulation,
)
from latcosim.cosim.group import Group
from latcosim.cosim.interrupts import Terminated
from latcosim.cosim.platoon import plan
from latcosim.cosim.sumo import Simulation, VehicleLost, steps_every
from latcosim.cosim.surroundings import add_traffic
from latcosim.exceptions import ConfigError, LatcosimError, NetworkError
from latcosim.information.channel import channel_warnings
from latcosim.results.tables import Results
from latcosim.road.curvature import drivable_curve, max_curvature
from latcosim.road.lanes import plan_lanes
from latcosim.road.network import read_network, route_polyline
from latcosim.road.path import DesiredPath, read_polyline


def build_path(config: Config) -> DesiredPath:
    """The desired path of ``config.road`` (reads the network): drivable by the vehicle
    (:func:`latcosim.road.curvature.drivable_curve`), with its :class:`PathReport` as
    ``path.report`` and its offset from the drawn lane centre as ``path.lane_offset``."""
    road = config.road
    net = read_network(road.net)
    polyline, compressed = lane_polyline(net, config)
    if road.polyline:
        x, y, closed = read_polyline(road.polyline, road.allow_crossing)
    else:
        x, y, closed = polyline.x, polyline.y, polyline.closed
    lane_width = float(np.median([lane.getWidth() for e in road.route
                                  for lane in net.getEdge(e).getLanes()]))
    kappa_max = max_curvature(config.vehicle.max_steer, config.vehicle.wheelbase)
    curve, offset, report = drivable_curve(x, y, closed, kappa_max=kappa_max,
                                           lane_width=lane_width,
                                           smoothing_length=road.smoothing_length)
    path = DesiredPath(curve, closed)
    path.lane_width = lane_width
    path.lane_offset = offset
    path.report = report
    path.lane_changes = [
        {**change, "source": "config" if road.lane_changes else "automatic",
         "compressed": change["edge"] in compressed,
         "l_start": float(path.locate([change["x_start"]], [change["y_start"]])[0]),
         "l_end": float(path.locate([change["x_end"]], [change["y_end"]])[0])}
        for change in (() if road.polyline else polyline.changes)]
    return path


def lane_polyline(net, config: Config):
    """The raw polyline of ``config.road``'s route, on the explicit ``road.lane_changes`` if
    given, else on the lane sequence SUMO's connections allow (:func:`plan_lanes`), and the
    edges whose change had to be compressed (shorter than its full length)."""
    road, vehicle_class = config.road, config.simulation.vehicle_class or "passenger"
    if road.lane_changes:
        return route_polyline(net, list(road.route), int(road.lane), list(road.lane_changes),
                              vehicle_class=vehicle_class), ()
    lanes = plan_lanes(net, list(road.route), road.lane, vehicle_class, config.platoon.speed)
    return route_polyline(net, list(road.route), lanes.start_lane, list(lanes.changes),
                          vehicle_class=vehicle_class, entries=lanes.entries), lanes.compressed


def run(config: Config, progress: bool = True, sumo_log: Path | None = None) -> Results:
    """Run one co-simulation; returns its results, marked incomplete if it was cut short.

    A ``KeyboardInterrupt`` or a :class:`LatcosimError` during the loop ends the run with
    what was recorded so far (``meta["complete"] = False`` and ``meta["message"]``).
    ``sumo_log``: a file for everything SUMO prints (summarised in ``meta["sumo_log"]``).
    """
    wall = time.perf_counter()
    configs = group_configs(config)
    if config.platoon.source == "insert":
        paths = [build_path(g) for g in configs]
        plans = [plan(path, g.platoon, g.vehicle.length, g.simulation.laps)
                 for g, path in zip(configs, paths)]
        check_grid(configs, plans)
    sim = start_simulation(config, configs, log=sumo_log)
    message, complete, steps, groups, warned = "", False, 0, [], []
    try:
        if config.traffic:
            network = read_network(config.road.net)
            for k, flow in enumerate(config.traffic):
                unknown = [e for e in flow.route if not network.hasEdge(e)]
                if unknown:
                    raise NetworkError(f"traffic[{k}].route edge '{unknown[0]}' is not in the "
                                       "network: fix the flow's route (edge ids of road.net)")
            edges = [e.getID() for e in network.getEdges() if e.allows("passenger")]
            horizon = config.simulation.max_time or 3600.0
            add_traffic(sim, config, edges, sim.time() + horizon)
        if config.platoon.source == "insert":
            depart = config.platoon.depart
            if any(flow.initial for flow in config.traffic):
                # The initial vehicles enter the road in SUMO's first step; the platoon
                # one step later at the earliest, so those standing where it goes are
                # on the road to be cleared (formation.clear_insertion_area).
                depart = max(depart, sim.time() + config.simulation.step)
            sim.run_until(depart)
            groups = insert_groups(sim, configs, paths, plans)
        else:
            config, ids = adopt_platoon(sim, config)
            path = build_path(config)
            platoon, plan_ = adopted_state(sim, config, path, ids)
            check_grid([config], [plan_])
            numbers, index = labels(config, 1, len(ids))
            groups = [Group(config, path, plan_, platoon, numbers, index)]
            groups[0].map_junctions(sim)
        warned = _warn_channels(groups, sim.time())
        try:
            steps = loop(sim, groups, progress)
            complete = True
        except KeyboardInterrupt as exc:
            what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
            message = f"{what} at t = {sim.time():.2f} s"
        except VehicleLost as exc:
            message = f"every platoon member left the run by t = {sim.time():.2f} s"
            for group in groups:
                if exc.vehicle in group.platoon.ids:
                    group.platoon.events.append({
                        "t": sim.time(), "l": float("nan"), "vehicle": exc.vehicle,
                        "kind": "member_left", "detail": message})
        except LatcosimError as exc:
            message = str(exc)
        interrupts.defer()  # from here a signal lets the results be written (as incomplete)
        end = sim.time()
        for group in groups:
            group.members = group.roster(end)
        broken = [fates.describe(v, f) for g in groups for v, f in g.members.items()
                  if f["fate"] == "lost"]
        if broken:
            lost_message = "chain broken, no verdict: " + "; ".join(broken)
            message = f"{message}; {lost_message}" if message and not complete else lost_message
            complete = False
        off = [v for g in groups for v, o in zip(g.platoon.ids, g.platoon.off_road) if o]
        if complete and off and config.simulation.stop_off_road:
            complete = False
            message = "stopped: off-road vehicles " + ", ".join(off)
    except InsertionRefused as refused:
        sim.close()
        raise LatcosimError(refused.explained(sim.errors_about(refused.refused))) from None
    finally:
        sumo_version = sim.version()
        sim.close()
    said = sim.log_summary()
    if not groups:
        raise LatcosimError((message or "no platoon was inserted") + (f" ({said})" if said else ""))
    results = assemble(config, groups, complete, message, sumo_version, steps,
                       time.perf_counter() - wall)
    members = {v for g in groups for v in g.platoon.ids} | {v for g in groups
                                                          for v in g.platoon.left}
    results.meta["emergency_insertions"] = [v for v in sim.emergency_insertions()
                                            if v in members]
    if said:
        results.meta["sumo_log"] = said
    if warned:
        results.meta["warnings"] = warned
    return results


def _warn_channels(groups: list[Group], now: float) -> list[str]:
    """Warn (standard error, and returned for ``meta.json``) about V2V settings under which
    no message arrives in the run."""
    import sys

    found = []
    for group in groups:
        if group.config.controller.strategy == "lfp":
            found += channel_warnings(group.config.v2v, group.max_time - now)
    found = list(dict.fromkeys(found))
    for text in found:
        print(f"latcosim: warning: {text}", file=sys.stderr)
    return found


def check_grid(configs: list[Config], plans) -> None:
    """Refuse an arc-length grid whose ``errors.csv`` would exceed
    :data:`latcosim.config.run_config.MAX_GRID_ROWS` rows (before the run, not after it)."""
    rows = sum((p.window[1] - p.window[0]) / g.output.grid_spacing * len(p.l0)
               for g, p in zip(configs, plans))
    if rows > MAX_GRID_ROWS:
        spacing = configs[0].output.grid_spacing * rows / MAX_GRID_ROWS
        raise ConfigError(f"output.grid_spacing = {configs[0].output.grid_spacing:g} m gives "
                          f"{rows:.3g} rows of errors.csv, more than {MAX_GRID_ROWS:g}: "
                          f"use output.grid_spacing >= {spacing:.3g} m")


def insert_groups(sim: Simulation, configs: list[Config], paths: list[DesiredPath],
                  plans) -> list[Group]:
    """Add every group's platoons to SUMO, step once, check they are all on the road."""
    single = platoon_count(configs) == 1
    groups, first = [], 1
    for k, (g, path, plan_) in enumerate(zip(configs, paths, plans)):
        numbers, index = labels(g, first)
        ids = vehicle_ids(numbers, index, single)
        platoon = add_platoon(sim, g, path, plan_, ids, type_id(k))
        groups.append(Group(g, path, plan_, platoon, numbers, index, number=k))
        groups[-1].map_junctions(sim)
        first += g.platoon.count
    sim.step()
    check_inserted(sim, [v for group in groups for v in group.ids], configs[0])
    if len(groups) > 1:
        for group in groups:
            group.watch_others = True   # contacts between groups
            group.peers = [g for g in groups if g is not group]
    return groups


PROGRESS_INTERVAL = 0.1
"""Time [s] between two updates of the progress bar and two off-road stop checks."""


def substep_speeds(vx: np.ndarray, a: np.ndarray, step: float, n: int,
                   ballistic: bool = False) -> np.ndarray:
    """The speeds [m/s] of ``n`` control steps over one SUMO step of ``step`` [s], as an
    ``(n, vehicles)`` array, from SUMO's speeds ``vx`` [m/s] after its move and its
    accelerations ``a`` [m/s^2] over the step (speed before: ``vx - a step``).

    The speed ramps with slope ``a``, taken at the middle of each control step, so the
    control steps move a vehicle as far as SUMO's position update did: centred on ``vx``
    for SUMO's default Euler update (distance ``vx step``), from the old speed to ``vx``
    for the ballistic one (distance ``(v_old + vx) / 2 step``). A ramp that would dip
    below zero (a vehicle stopping within the step) gives way to the constant ``vx``
    (Euler) or to the mean speed (ballistic): same distance, never backwards. ``n = 1``
    under Euler gives ``vx`` itself, the single-rate loop's speed.
    """
    if n == 1 and not ballistic:
        return vx[None, :].copy()
    middle = (np.arange(n) + 0.5) * (step / n)
    shift = middle - (step if ballistic else 0.5 * step)
    speeds = vx[None, :] + shift[:, None] * a[None, :]
    if speeds.size and speeds.min() < 0.0:
        flat = vx - 0.5 * step * a if ballistic else vx
        backwards = (speeds < 0.0).any(axis=0)
        speeds[:, backwards] = np.maximum(flat[backwards], 0.0)
    return speeds


def loop(sim: Simulation, groups: list[Group], progress: bool = False,
         max_steps: int | None = None) -> int:
    """Step until every group reached its plan's end (or for ``max_steps`` SUMO steps);
    returns the number of SUMO steps.

    SUMO is read and written once per SUMO step for the vehicles of all groups; each
    group's lateral work runs vectorised over its vehicles, once per control step
    (``simulation.control_step``, see the module's notes on multi-rate).
    """
    config = groups[0].config
    s = config.simulation
    bar = _progress_bar(progress)
    max_time = max(g.max_time for g in groups)
    stop_off_road = s.stop_off_road
    n, h = s.substeps, s.control_period
    ballistic = sim.ballistic()
    every = steps_every(PROGRESS_INTERVAL, s.step)
    active = list(groups)
    ids, bounds = _batch(active)
    steps, t = 0, sim.time()
    try:
        while True:
            sim.execute_move()
            try:
                vx = sim.speeds(ids)
            except VehicleLost as lost:
                present = sim.present()
                for group in active:
                    group.leave(sim, lost, t, present)
                active = [g for g in active if g.ids]
                if not active:
                    raise
                ids, bounds = _batch(active)
                vx = sim.speeds(ids)
            if n == 1 and not ballistic:
                speeds = vx
            else:
                speeds = substep_speeds(vx, sim.accelerations(ids), s.step, n, ballistic)
                if n == 1:
                    speeds = speeds[0]
            if len(active) == 1:
                xf, yf, angle = _over_step(active[0], sim, speeds, vx, t, n, h)
                on_route = active[0].on_route()
            else:
                poses = [_over_step(g, sim, speeds[..., a:b], vx[a:b], t, n, h)
                         for g, (a, b) in zip(active, bounds)]
                xf, yf, angle = (np.concatenate(c) for c in zip(*poses))
                on_route = np.concatenate([np.broadcast_to(g.on_route(), (len(g.ids),))
                                           for g in active])
            sim.move(ids, xf, yf, angle, on_route=on_route)
            for group in active:
                group.footprints.register(sim)
            sim.step()
            t = sim.time()
            steps += 1
            for group in active:
                group.after_step(sim, t, steps)
            if steps == max_steps:
                return steps
            if steps % every == 0:
                if stop_off_road and any(g.platoon.off_road.any() for g in active):
                    return steps
                if bar is not None:
                    bar.update(max(100.0 * min(g.progress() for g in active) - bar.n, 0.0))
            done = [g for g in active if g.finished()]
            if done:
                for g in done:
                    g.end_time = t
                # A finished group is left to SUMO (its vehicles drive on in their lanes).
                active = [g for g in active if g not in done]
                if not active:
                    return steps
                ids, bounds = _batch(active)
            if t > max_time:
                stalled = "; ".join(g.stall_cause for g in active if g.stall_cause)
                raise LatcosimError(
                    f"time limit {max_time:.0f} s reached before the platoon finished "
                    + (f"(stalled: {stalled})" if stalled else
                       "(raise simulation.max_time, or check for a jam)"))
    finally:
        if bar is not None:
            bar.close()


def _over_step(group: Group, sim: Simulation, speeds: np.ndarray, vx: np.ndarray, t: float,
               n: int, h: float):
    """A group's lateral loop over one SUMO step from time ``t`` [s]: ``n`` control steps
    of ``h`` [s] at ``speeds`` (one speed per vehicle when ``n == 1``: ``vx`` itself under
    SUMO's Euler update; else one row per control step); the front-bumper poses at the end
    of the SUMO step. The group keeps SUMO's speeds ``vx`` [m/s] after the step (for the
    stall watch and departures)."""
    if n == 1:
        pose = group.lateral(sim, speeds, t)
        if speeds is not vx:
            group.vx = vx
        return pose
    for k in range(n - 1):
        group.lateral(sim, speeds[k], t + k * h, dt=h)
    pose = group.lateral(sim, speeds[n - 1], t + (n - 1) * h, dt=h)
    group.vx = vx
    return pose


def _batch(groups: list[Group]) -> tuple[list[str], list[tuple[int, int]]]:
    """All groups' vehicle ids in one list, and each group's slice bounds in it."""
    ids, bounds = [], []
    for g in groups:
        bounds.append((len(ids), len(ids) + len(g.ids)))
        ids.extend(g.ids)
    return ids, bounds


def _progress_bar(enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=100, unit="%", desc="latcosim", delay=2.0, leave=False, mininterval=1.0,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]")
