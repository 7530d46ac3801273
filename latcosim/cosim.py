"""The co-simulation loop: SUMO moves the platoon longitudinally, latcosim laterally.

One step, in this order (it keeps SUMO's longitudinal motion SUMO's):

1. SUMO's longitudinal move (``executeMove``); read each platoon vehicle's new speed vx;
2. project the C.G.s on the desired path: arc length, errors and their rates;
3. the control law gives the steering angles;
4. the bicycle model integrates one step with SUMO's vx; the steering angle ramps over the
   step with the slope of the last two commands (a first-order hold), so the sampled loop
   follows the paper's continuous-time control law to O(dt^2) instead of lagging dt/2;
5. the poses go back to SUMO (front bumper, exact lateral offset), and SUMO ends the step.

Poses are matched to lanes of the vehicle's own route (at a real junction a pose lies on
internal lanes of other connections too); each vehicle carries a short moving horizon of its
planned route in SUMO, so that matching stays cheap and never jumps to another pass of a
lap.

The vehicles move on the drawn road at SUMO's speed. SUMO counts lane positions in units of
a lane's ``length``, which can differ from its drawn shape (all lanes of an edge share one
length, so an inner lane of a curve is drawn shorter; the internal lane of a zero-size
junction is 0.1 m long and has no extent): on such lanes SUMO's lane positions differ from
those of a plain SUMO run by that mismatch, while speeds stay SUMO's car-following speeds.
"""

from __future__ import annotations

import platform
import time

import numpy as np

from controllers.base import Observation
from controllers.registry import make_controller
from latcosim import __version__, vehicle
from latcosim.channel import Information
from latcosim.config import Config, to_dict
from latcosim.events import counts as event_counts
from latcosim.events import events_table, fallback_time
from latcosim.exceptions import LatcosimError
from latcosim.formation import adopt_platoon, adopted_state, insert_platoon, start_simulation
from latcosim.metrics import on_arc_length_grid, string_stable, summarise
from latcosim.network import read_network, route_polyline
from latcosim.path import DesiredPath, read_polyline, wrap_angle
from latcosim.platoon import Plan, Platoon, plan
from latcosim.recorder import Recorder
from latcosim.results import Results
from latcosim.routes import ROUTE_CHECK_STEPS, keep_routes
from latcosim.sumo import Simulation, VehicleLost
from latcosim.surroundings import Surroundings, add_traffic
from latcosim.tracking import error_rates

TRAJECTORY_COLUMNS = ["x", "y", "heading", "speed", "steer", "l", "e_lat", "e_heading"]


def build_path(config: Config) -> DesiredPath:
    """The desired path of ``config.road`` (reads the network)."""
    road = config.road
    net = read_network(road.net)
    polyline = route_polyline(net, list(road.route), road.lane, list(road.lane_changes),
                              vehicle_class=config.simulation.vehicle_class)
    if road.polyline:
        x, y, closed = read_polyline(road.polyline, road.allow_crossing)
        path = DesiredPath.from_polyline(x, y, closed, smoothing_length=road.smoothing_length)
    else:
        path = DesiredPath.from_polyline(polyline.x, polyline.y, polyline.closed,
                                         smoothing_length=road.smoothing_length)
    path.lane_width = float(np.median([lane.getWidth() for e in road.route
                                       for lane in net.getEdge(e).getLanes()]))
    return path


def run(config: Config, progress: bool = True) -> Results:
    """Run one co-simulation; returns its results, marked incomplete if it was cut short.

    A ``KeyboardInterrupt`` or a :class:`LatcosimError` during the loop ends the run with
    what was recorded so far (``meta["complete"] = False`` and ``meta["message"]``).
    """
    wall = time.perf_counter()
    if config.platoon.source == "insert":
        path = build_path(config)
        plan_ = plan(path, config.platoon, config.vehicle.length)
    sim = start_simulation(config)
    message, complete, steps = "", False, 0
    try:
        if config.traffic:
            edges = [e.getID() for e in read_network(config.road.net).getEdges()
                     if e.allows("passenger")]
            horizon = config.simulation.max_time or 3600.0
            add_traffic(sim, config, edges, sim.time() + horizon)
        if config.platoon.source == "insert":
            sim.run_until(config.platoon.depart)
            platoon = insert_platoon(sim, config, path, plan_)
        else:
            config, ids = adopt_platoon(sim, config)
            path = build_path(config)
            platoon, plan_ = adopted_state(sim, config, path, ids)
        recorder = Recorder(platoon.ids)
        try:
            steps = loop(sim, config, path, plan_, platoon, recorder, progress)
            complete = True
        except KeyboardInterrupt:
            message = f"interrupted at t = {sim.time():.2f} s"
        except VehicleLost as exc:
            message = str(exc)
            platoon.events.append({"t": sim.time(), "l": float("nan"), "vehicle": exc.vehicle,
                                   "kind": "member_left", "detail": message})
        except LatcosimError as exc:
            message = str(exc)
        if complete and platoon.off_road.any() and config.simulation.stop_off_road:
            complete = False
            message = "stopped: off-road vehicles " + ", ".join(
                v for v, off in zip(platoon.ids, platoon.off_road) if off)
    finally:
        sumo_version = sim.version()
        sim.close()
    return assemble(config, path, plan_, platoon, recorder, complete, message, sumo_version,
                    steps, time.perf_counter() - wall)


def loop(sim: Simulation, config: Config, path: DesiredPath, plan_: Plan, platoon: Platoon,
         recorder: Recorder, progress: bool) -> int:
    """Step until the plan's end; returns the number of steps."""
    p, dt = config.vehicle, config.simulation.step
    controller = make_controller(config.controller, p, config.platoon.vehicles,
                                 config.platoon.spacing,
                                 Information(config.v2v, config.sensing, config.simulation.seed))
    surroundings = Surroundings(config, platoon.ids, path)
    surroundings.events = platoon.events
    surroundings.min_clearance = platoon.clearance
    watch = bool(config.traffic or config.road.sumocfg)
    max_time = config.simulation.max_time or (
        (plan_.finish - float(np.min(plan_.l0))) / config.platoon.speed * 2.0 + 60.0)
    bar = _progress_bar(progress, plan_)
    state, ids, off_limit = platoon.state, platoon.ids, config.simulation.off_road_distance
    steps = 0
    t = sim.time()
    previous = None
    # Match poses to the lanes of the vehicle's own (short) route: at real junctions a pose
    # lies on internal lanes of other connections too.
    on_route = True
    try:
        while True:
            sim.execute_move()
            try:
                vx = sim.speeds(ids)
            except VehicleLost as lost:
                previous = leave(sim, platoon, controller, lost, t, previous)
                state, ids = platoon.state, platoon.ids
                vx = sim.speeds(ids)
            track = path.project(state[:, vehicle.X], state[:, vehicle.Y], platoon.l)
            e_heading = wrap_angle(state[:, vehicle.PSI] - track.heading)
            vy, r = state[:, vehicle.VY], state[:, vehicle.R]
            rates = error_rates(track.e_lat, e_heading, track.curvature, vx, vy, r)
            observation = Observation(
                t=t, x=state[:, vehicle.X], y=state[:, vehicle.Y], psi=state[:, vehicle.PSI],
                vx=vx, vy=vy, r=r, l=track.l, e_lat=track.e_lat, e_heading=e_heading,
                e_lat_rate=rates.e_lat, e_heading_rate=rates.e_heading, l_rate=rates.l,
                curvature=track.curvature,
                visible=surroundings.visible(sim, state[:, vehicle.X], state[:, vehicle.Y]))
            command = controller.steer(observation)
            steer = np.minimum(np.maximum(command.steer, -p.max_steer), p.max_steer)
            platoon.off_road |= np.abs(track.e_lat) > off_limit
            recorder.record(t, {
                "x": observation.x, "y": observation.y, "heading": observation.psi,
                "speed": vx, "steer": steer, "l": track.l, "e_lat": track.e_lat,
                "e_heading": e_heading, "vy": vy, "r": r, "off_road": platoon.off_road,
                **command.columns}, platoon.rows)
            platoon.l = track.l
            ramp = np.zeros_like(steer) if previous is None else (steer - previous) / dt
            end = np.minimum(np.maximum(steer + ramp * dt, -p.max_steer), p.max_steer)
            ramp = (end - steer) / dt
            previous = steer
            state = vehicle.step(state, steer, vx, dt, p, ramp)
            platoon.state = state
            xf, yf = vehicle.front_bumper(state, p)
            sim.move(ids, xf, yf, vehicle.sumo_angle(state[:, vehicle.PSI]), on_route)
            sim.step()
            t = sim.time()
            steps += 1
            surroundings.step(sim, t, platoon.l)
            if steps % 10 == 0:
                surroundings.clearance(sim, p.width, p.length)
                if watch:
                    surroundings.watch_gaps(sim, t, platoon.l)
                lost = np.array([lane == "" for lane in sim.lanes(ids)])
                platoon.off_lane += lost
                # Off SUMO's lanes for a whole second: off the road.
                platoon.off_road |= platoon.off_lane_run(lost) >= 10
                if platoon.off_road.any() and config.simulation.stop_off_road:
                    return steps
                if bar is not None:
                    bar.update(max(float(_progress(plan_, platoon.l)) - bar.n, 0.0))
            if steps % ROUTE_CHECK_STEPS == 0:
                keep_routes(sim, platoon)
            if _finished(plan_, platoon.l):
                return steps
            if t > max_time:
                raise LatcosimError(
                    f"time limit {max_time:.0f} s reached before the platoon finished "
                    "(raise simulation.max_time, or check for a jam)")
    finally:
        if bar is not None:
            bar.close()


def leave(sim: Simulation, platoon: Platoon, controller, lost: VehicleLost, t: float,
          previous):
    """Close the platoon around members SUMO no longer has (arrived, collided, removed):
    each one's follower now follows its predecessor. Returns ``previous`` without them."""
    present = sim.present()
    for k in reversed([k for k, v in enumerate(platoon.ids) if v not in present]):
        vid = platoon.ids[k]
        platoon.events.append({"t": t, "l": float(platoon.l[k]), "vehicle": vid,
                               "kind": "member_left", "detail": str(lost)})
        platoon.left.append(vid)
        controller.relink(k)
        platoon.remove(k)
        if previous is not None:
            previous = np.delete(previous, k)
    if not platoon.ids:
        raise lost
    return previous


def _finished(plan_: Plan, l: np.ndarray) -> bool:
    return bool(np.min(l) >= plan_.finish) if plan_.closed else bool(l[0] >= plan_.finish)


def _progress(plan_: Plan, l: np.ndarray) -> float:
    return np.min(l) - plan_.l0[-1] if plan_.closed else l[0] - plan_.l0[0]


def _progress_bar(enabled: bool, plan_: Plan):
    if not enabled:
        return None
    from tqdm import tqdm

    total = plan_.finish - (plan_.l0[-1] if plan_.closed else plan_.l0[0])
    return tqdm(total=round(total), unit="m", desc="latcosim", delay=2.0, leave=False,
                mininterval=1.0,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total} m [{elapsed}<{remaining}]")


def assemble(config: Config, path: DesiredPath, plan_: Plan, platoon: Platoon,
             recorder: Recorder, complete: bool, message: str, sumo_version: str,
             steps: int, wall_time: float) -> Results:
    """Turn the log into the result tables and metadata."""
    import numpy
    import pandas
    import scipy

    trajectory = recorder.to_frame(TRAJECTORY_COLUMNS)
    events = events_table(platoon.events, trajectory, getattr(path, "lane_width", 3.2),
                          config.vehicle.width)
    start, end = plan_.window
    meta: dict = {
        "config": to_dict(config),
        "versions": {"latcosim": __version__, "sumo": sumo_version,
                     "python": platform.python_version(), "numpy": numpy.__version__,
                     "scipy": scipy.__version__, "pandas": pandas.__version__},
        "complete": complete,
        "message": message,
        "steps": recorder.steps,
        "wall_time_s": round(wall_time, 3),
        "path": {"closed": path.closed, "length": path.length,
                 "min_abs_radius": float(1.0 / np.max(np.abs(path.curve.curvature))),
                 "curvature_range": [float(path.curve.curvature.min()),
                                     float(path.curve.curvature.max())]},
        "initial_conditions": {
            "l0": [float(v) for v in plan_.l0],
            "description": "C.G.s on the desired path, heading along it, vy = r = 0, "
                           "SUMO speed = platoon.speed; spacing C.G. to C.G. along the path",
        },
        "off_road": [v for v, off in zip(platoon.ids, platoon.off_road) if off],
        "left": list(platoon.left),
        "off_road_rule": "|e_lat| > simulation.off_road_distance, or off SUMO's lanes for 1 s",
        "route_repairs": platoon.route_repairs,
        "events": event_counts(events),
        "fallback_time_s": fallback_time(trajectory, config.simulation.step),
        "off_lane_checks": {v: int(n) for v, n in zip(platoon.ids, platoon.off_lane) if n},
    }
    if recorder.steps == 0:
        meta.update(window={"start": start, "end": start}, string_stable=None)
        empty = trajectory.iloc[0:0]
        return Results(path.to_frame(), trajectory, empty, empty, meta, events)
    finished = trajectory[~trajectory["vehicle"].isin(platoon.left)]
    reached = finished.groupby("index")["l"].max().min()
    end = float(min(end, reached))
    spacing = config.output.grid_spacing
    grid = start + spacing * np.arange(int(np.floor((end - start) / spacing + 1e-9)) + 1)
    errors = on_arc_length_grid(finished, grid) if end > start else trajectory.iloc[0:0]
    summary = summarise(errors) if end > start else errors
    if len(summary):
        summary["min_lateral_clearance"] = summary["vehicle"].map(platoon.clearance)
    meta["window"] = {"start": start, "end": end, "full_lap": bool(plan_.closed and complete)}
    meta["string_stable"] = string_stable(summary) if len(summary) else None
    return Results(path.to_frame(), trajectory, errors, summary, meta, events)
