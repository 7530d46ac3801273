"""One group of platoons during a run: its desired path, model state, controller, log.

The co-simulation loop (:mod:`latcosim.cosim.loop`) calls, every control step, :meth:`Group.lateral`
for steps 2-4 of the loop (project on the desired path, control law, bicycle model) with the
speeds SUMO gave the group's vehicles, writes the poses it returns for all groups at once
after the last control step of a SUMO step, and then calls :meth:`Group.after_step`.
"""

from __future__ import annotations

import numpy as np

from latcosim import kernels
from latcosim.config.run_config import Config
from latcosim.controllers.base import Observation
from latcosim.controllers.registry import make_controller
from latcosim.cosim import fates
from latcosim.cosim.footprint import CHECK_INTERVAL, Footprints
from latcosim.cosim.platoon import Plan, Platoon
from latcosim.cosim.routes import ROUTE_CHECK_INTERVAL, keep_routes
from latcosim.cosim.speed_cap import SpeedCap
from latcosim.cosim.stall import Stalled, StallWatch
from latcosim.cosim.sumo import RoadPosition, Simulation, VehicleLost, steps_every
from latcosim.cosim.surroundings import NEARBY_RADIUS, Surroundings
from latcosim.exceptions import LatcosimError
from latcosim.information.channel import Information
from latcosim.results.recorder import Recorder
from latcosim.road.path import DesiredPath
from latcosim.vehicle import bicycle as vehicle

HALF_PI = 0.5 * np.pi

NO_WIDE = np.zeros(0, bool)
"""No vehicle is wide (:meth:`Group.on_route` before the first step)."""

NO_SPEED = np.zeros(0)
"""No speed yet (:meth:`Group.on_route` before the first step)."""

TRAJECTORY_COLUMNS = ["x", "y", "heading", "speed", "steer", "l", "e_lat", "e_heading"]

RECORDED_ROWS = ("x", "y", "heading", "speed", "vy", "r", "l", "e_lat", "e_heading")
"""The recorded columns that are the packed observation's rows ``OBS_X`` ... ``OBS_E_HEADING``
(0-8) of :func:`latcosim.kernels.track`, in their order (``speed``: SUMO's speed vx)."""

JUNCTION_STEP = 1.0
"""Arc-length step [m] of the junction map of a desired path."""

JUNCTION_MARGIN = 5.0
"""Distance [m] before and after a junction within which poses are matched to the route."""

NODE_APPROACH = JUNCTION_MARGIN + 1.0
"""Distance [m] before the exit of a node that joins no roads (:func:`node_exits`), its
internal lane included, within which poses are matched to the route."""

STANDING_SPEED = 0.1
"""A vehicle slower than this [m/s] stands still (SUMO's own threshold for waiting)."""

WIDE_FRACTION = 0.5
"""A vehicle whose C.G. is more than this fraction of a lane width off the desired path is
matched to its own route wherever it is: its arc length on the path no longer tells where
it is on SUMO's lanes (an FF follower cutting a hairpin 3 m inside reaches the lane's end
8 m before its arc length reaches the junction), and a pose matched to the nearest lane
there makes SUMO cut its route to that one edge, at whose end it leaves the simulation."""

LATERAL_ACCELERATION_LIMIT = 30.0
"""|r| max(vx, 3 m/s) [m/s^2] beyond which a vehicle has diverged: three times what tyres
can give (about 1 g), so only an unstable loop reaches it."""

STEER_RATE_LIMIT = 10.0
"""Steering rate [rad/s] (road wheels, 25 times a fast actuator's) that, kept up for
:data:`CHATTER_STEPS` steps, is an oscillating (sampled-unstable) loop."""

CHATTER_STEPS = 50
"""Control steps in a row beyond :data:`STEER_RATE_LIMIT` that end the run."""

OFF_LANE_TIME = 1.0
"""A vehicle off every SUMO lane at the lane checks of this long [s] is off the road."""


class Diverged(LatcosimError):
    """A vehicle's state left what a car can do; the run ends before SUMO gets the pose."""


def path_places(sim: Simulation, path: DesiredPath) -> list[RoadPosition]:
    """SUMO's nearest lane position (internal lanes included) of the desired path at
    ``l = 0, 1, 2, ... m`` (:data:`JUNCTION_STEP`)."""
    points = path.at(np.arange(0.0, path.length, JUNCTION_STEP))
    return [sim.road_position(x, y) for x, y in zip(points.x.tolist(), points.y.tolist())]


def _edge_at(sim: Simulation, path: DesiredPath, l: float) -> str:
    point = path.at(np.array([l % path.length if path.closed else l]))
    return sim.road_position(float(point.x[0]), float(point.y[0])).edge


def _leaves(sim: Simulation, path: DesiredPath, edge: str, lo: float, hi: float,
            tolerance: float = 1e-3) -> tuple[float, str]:
    """The first arc length [m] in ``(lo, hi]`` (to ``tolerance``) off ``edge``, given that
    ``lo`` is on it and ``hi`` is not, and the edge there."""
    after = _edge_at(sim, path, hi)
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        there = _edge_at(sim, path, mid)
        if there == edge:
            lo = mid
        else:
            hi, after = mid, there
    return hi, after


def node_exits(sim: Simulation, path: DesiredPath,
               places: list[RoadPosition] | None = None) -> np.ndarray:
    """Arc lengths [m] where the desired path leaves the internal lane of a node that joins
    no roads (:meth:`Simulation.crosses_roads` false), found to 1 mm (internal lanes
    shorter than :data:`JUNCTION_STEP` included).

    Poses up to there are matched to the route: matched to the nearest lane, a pose on the
    internal lane can cut the vehicle's route to the edge before it (SUMO then removes the
    vehicle at that edge's end). Poses past it are matched to the nearest lane: matched to
    the route, a pose on the first 1.35 m of the test track's main straight is held at the
    end of the hairpin before it, as SUMO's own nearest-lane look-up (convertRoad) puts it
    there too, while moveToXY's nearest-lane matching, which weighs the heading, places it
    right). :func:`junction_map` leaves such nodes out."""
    places = path_places(sim, path) if places is None else places
    edges = [place.edge for place in places]
    n = len(edges)
    exits: list[float] = []
    for k in range(n if path.closed else n - 1):
        before, after = edges[k], edges[(k + 1) % n]
        if before == after or after.startswith(":"):
            continue
        lo, hi = k * JUNCTION_STEP, (k + 1) * JUNCTION_STEP
        if not path.closed:
            hi = min(hi, path.length)
        internal = before
        if not before.startswith(":"):           # an internal lane between the samples?
            lo, internal = _leaves(sim, path, before, lo, hi)
            if not internal.startswith(":"):
                continue
        if sim.crosses_roads(internal):
            continue
        exit_, _ = _leaves(sim, path, internal, lo, hi)
        exit_ = exit_ % path.length if path.closed else exit_
        if not exits or abs(exits[-1] - exit_) > 0.01:
            exits.append(exit_)
    return np.array(sorted(exits), dtype=float)


def junction_map(sim: Simulation, path: DesiredPath,
                 places: list[RoadPosition] | None = None) -> np.ndarray:
    """Where the desired path crosses SUMO junctions: for ``l = 0, 1, 2, ... m`` (one lap
    of a circuit) whether the point lies on a junction's internal lane or within
    :data:`JUNCTION_MARGIN` of a normal lane's end or start, widened by
    :data:`JUNCTION_MARGIN` on both sides. The lane ends count because on wide lanes
    (the Spreewaldring's 9.6 m) the nearest lane of a point already inside the junction is
    still the normal one, while SUMO places a vehicle there on an internal lane: matched to
    the nearest lane, a follower took the branch's internal lane and SUMO gave it the
    branch as its route (off SUMO's lanes 1.8 s later).

    Only junctions that join or split roads count (:meth:`Simulation.crosses_roads`): at a
    node where one road's geometry changes a pose lies on that road's lanes only, and
    matched to the route just past some such nodes SUMO 1.28 holds the vehicle at the end
    of the edge before (the test track's hairpin exit: up to 2.2 m to the side of its pose
    for 13 steps, braked to 9.64 m/s). Those are matched to the route up to their
    internal lane's end only (:func:`node_exits`)."""
    places = path_places(sim, path) if places is None else places
    lengths: dict[tuple[str, int], float] = {}
    crossing: dict[tuple[str, bool], bool] = {}

    def crosses(edge: str, end: bool) -> bool:
        if (edge, end) not in crossing:
            crossing[edge, end] = sim.crosses_roads(edge, end)
        return crossing[edge, end]

    def near_junction(place: RoadPosition) -> bool:
        if place.edge.startswith(":"):
            return crosses(place.edge, False)
        key = (place.edge, place.lane)
        if key not in lengths:
            lengths[key] = sim.lane_length(*key)
        return (place.pos < JUNCTION_MARGIN and crosses(place.edge, False)) or \
            (place.pos > lengths[key] - JUNCTION_MARGIN and crosses(place.edge, True))

    inside = np.array([near_junction(place) for place in places], dtype=bool)
    reach = int(np.ceil(JUNCTION_MARGIN / JUNCTION_STEP))
    padded = np.concatenate((inside[-reach:], inside, inside[:reach])) if path.closed else \
        np.concatenate((np.zeros(reach, bool), inside, np.zeros(reach, bool)))
    window = np.convolve(padded.astype(float), np.ones(2 * reach + 1), "same") > 0.0
    return window[reach:reach + len(inside)]


class Group:
    """Platoons on one desired path under one control law, steered in one set of arrays.

    Parameters
    ----------
    config : Config
        The group's config (see :func:`latcosim.cosim.fleet.group_configs`).
    path, plan_, platoon :
        Its desired path, plan and vehicles in SUMO.
    platoon_numbers, index : ndarray
        Per vehicle (leader first): the platoon it belongs to and its place in it (1 = its
        leader).
    number : int
        The group's number in the run (0 first); it offsets the information channels' seed.
    recorder : Recorder, optional
        Where the per-step values go (default: an in-memory recorder).
    """

    def __init__(self, config: Config, path: DesiredPath, plan_: Plan, platoon: Platoon,
                 platoon_numbers: np.ndarray, index: np.ndarray, number: int = 0,
                 recorder: Recorder | None = None):
        self.config, self.path, self.plan, self.platoon = config, path, plan_, platoon
        self.number = number
        p = config.vehicle
        seed = config.simulation.seed + 1000 * number
        self.max_time = config.simulation.max_time or (
            (plan_.finish - float(np.min(plan_.l0))) / config.platoon.speed * 2.0 + 60.0)
        self.controller = make_controller(config.controller, p, index == 1,
                                          config.platoon.initial_spacing(p.length),
                                          Information(config.v2v, config.sensing, seed, path,
                                                      horizon=self.max_time))
        self.recorder = recorder or Recorder(platoon.ids, labels={"platoon": platoon_numbers,
                                                                  "index": index})
        self.surroundings = Surroundings(config, platoon.ids, path)
        self.surroundings.events = platoon.events
        self.surroundings.min_clearance = platoon.clearance
        self.surroundings.removed = platoon.removed
        self.end_time: float | None = None
        self.members: dict[str, dict] = {}
        self.vx: np.ndarray | None = None
        s = config.simulation
        self.stall = StallWatch(s.stall_time, s.stall_limit, STANDING_SPEED)
        self.stall_cause = ""
        self.watch = bool(config.traffic or config.road.sumocfg)
        self.neighbours = self.watch or bool(config.cut_ins)
        self.footprints = Footprints(config.vehicle.width)
        self._watch_others = self.neighbours
        self._watching = False
        self.peers: list[Group] = []
        """The run's other groups (set by :func:`latcosim.cosim.loop.insert_groups`)."""
        self.previous: np.ndarray | None = None
        self.chatter = 0
        self.junctions: np.ndarray | None = None
        self.node_exits = np.zeros(0)
        """Where the path leaves nodes that join no roads (:func:`node_exits`) [m]."""
        cap = config.platoon.max_lateral_acceleration
        self.speed_cap = None if cap is False else SpeedCap.of_path(
            path, float(cap), config.platoon.curve_deceleration)
        """The curvature speed cap (:mod:`latcosim.cosim.speed_cap`), None when it is off."""
        self.wide: np.ndarray | bool = False
        self._limits = np.array([p.max_steer, s.off_road_distance,
                                 WIDE_FRACTION * path.lane_width, p.cg_to_front_bumper,
                                 vehicle.MIN_DYNAMIC_SPEED, HALF_PI,
                                 LATERAL_ACCELERATION_LIMIT, STEER_RATE_LIMIT])
        """The limits :func:`latcosim.kernels.advance` takes."""
        self.check_every = steps_every(CHECK_INTERVAL, s.step)
        """SUMO steps between two lane, footprint, clearance and stall checks."""
        self.route_every = steps_every(ROUTE_CHECK_INTERVAL, s.step)
        """SUMO steps between two route-horizon updates."""
        self.off_lane_checks = max(1, int(np.ceil(OFF_LANE_TIME / (self.check_every * s.step)
                                                  - 1e-9)))
        """Lane checks in a row off SUMO's lanes that make a vehicle off the road."""

    @property
    def watch_others(self) -> bool:
        """Check contacts with vehicles outside the group too (traffic, cut-ins, other
        groups); set, it also tells the surroundings that such vehicles exist (an FF
        follower's predecessor can then be hidden)."""
        return self._watch_others

    @watch_others.setter
    def watch_others(self, value: bool) -> None:
        self._watch_others = bool(value)
        self.surroundings.outsiders |= self._watch_others

    def map_junctions(self, sim: Simulation) -> None:
        """Find where the group's desired path crosses junctions (see :meth:`on_route`)."""
        places = path_places(sim, self.path)
        self.junctions = junction_map(sim, self.path, places)
        self.node_exits = node_exits(sim, self.path, places)

    def on_route(self) -> np.ndarray | bool:
        """Per vehicle: match its pose to its own route (near a junction, where a pose lies
        on internal lanes of other connections too, and wherever it is far off the desired
        path, :data:`WIDE_FRACTION`); elsewhere the pose is matched to the nearest lane,
        which costs SUMO the same however long the vehicle has driven."""
        junctions = self.junctions
        if junctions is None:
            return True
        l = self.platoon.l
        out = np.empty(len(l), bool)
        wide = self.wide
        # The pose being written is a step ahead of the arc length read before it.
        kernels.route_match(l, self.config.vehicle.cg_to_front_bumper, JUNCTION_STEP,
                            self.path.closed, junctions,
                            wide if isinstance(wide, np.ndarray) and wide.ndim else NO_WIDE,
                            self.node_exits, NO_SPEED if self.vx is None else self.vx,
                            self.config.simulation.step, self.path.length, NODE_APPROACH, out)
        return out

    @property
    def ids(self) -> list[str]:
        """SUMO ids of the group's vehicles still in the run, leader first."""
        return self.platoon.ids

    def lateral(self, sim: Simulation, vx: np.ndarray, t: float, dt: float | None = None):
        """Steps 2-4 of the loop for the speeds ``vx`` [m/s] SUMO gives over the control step
        from time ``t`` [s]: errors, steering, one control step ``dt`` [s] (default
        ``simulation.control_step``) of the bicycle model; records the step and returns the
        new front-bumper poses ``(x, y, SUMO angle)``. The per-vehicle arithmetic runs in the
        compiled kernels of :mod:`latcosim.kernels`."""
        p, dt = self.config.vehicle, dt or self.config.simulation.control_period
        platoon = self.platoon
        self.vx = vx
        state = platoon.state
        rows = self.path.track(state, vx, platoon.l)
        x, y = rows[kernels.OBS_X], rows[kernels.OBS_Y]
        l, e_lat = rows[kernels.OBS_L], rows[kernels.OBS_E_LAT]
        e_heading = rows[kernels.OBS_E_HEADING]
        visible = self.surroundings.visible(sim, x, y)
        command = self.controller.steer(Observation.of_rows(rows, t, visible))
        previous = self.previous
        if p.standard:
            n = len(vx)
            new, out, self.wide = np.empty((n, 5)), np.empty((5, n)), np.empty(n, bool)
            sound, fast, slowest = kernels.advance(
                state, rows, command.steer, command.steer if previous is None else previous,
                previous is not None, vx, dt, vehicle.vehicle_row(p), self._limits,
                platoon.off_road, new, out, self.wide)
            steer, ramp, poses = out[0], out[1], out[2:]
            if slowest < vehicle.FULL_DYNAMIC_SPEED:
                new = vehicle.blend_slow(new, state, steer, ramp, vx, dt, p)
                poses = None
        else:
            steer, ramp = kernels.steer_hold(command.steer, command.steer if previous is None
                                             else previous, previous is not None,
                                             p.max_steer, dt)
            distance = np.abs(e_lat)
            platoon.off_road |= distance > self.config.simulation.off_road_distance
            self.wide = distance > WIDE_FRACTION * self.path.lane_width
            new, poses = vehicle.step(state, steer, vx, dt, p, ramp), None
        columns = {"steer": steer, "off_road": platoon.off_road, **command.columns}
        if p.friction is not None:
            columns["tyre_usage"] = vehicle.tyre_usage(state, steer, vx, p)
        if self.speed_cap is not None:
            # Takes effect in SUMO's next longitudinal move.
            columns["speed_cap"] = self.speed_cap.apply(sim, platoon.ids, l)
        # x, y, heading, speed, vy, r, l, e_lat, e_heading: the observation's first rows.
        self.recorder.record(t, columns, platoon.rows,
                             (RECORDED_ROWS, rows[:len(RECORDED_ROWS)]))
        platoon.l = l
        # First-order hold: the steering ramps over the step with the slope of the last two
        # commands (clipped at the end of the step to the steering limit).
        self.previous = steer
        if poses is None:
            self._check(new, e_heading, vx, ramp, t)
            poses = kernels.poses(new, p.cg_to_front_bumper)
        else:
            self._checked(new, e_heading, vx, ramp, t, sound, fast)
        platoon.state = new
        return poses

    def _check(self, state: np.ndarray, e_heading: np.ndarray, vx: np.ndarray, ramp,
               t: float) -> None:
        """End the run (:class:`Diverged`) if the new state is not finite, a vehicle has
        turned around (|e_heading| > pi/2) or yaws beyond
        :data:`LATERAL_ACCELERATION_LIMIT`, or the steering has chattered beyond
        :data:`STEER_RATE_LIMIT` for :data:`CHATTER_STEPS` steps. One kernel call per
        step (:func:`latcosim.kernels.divergence`); the reason is worked out only when it
        fails."""
        if not len(vx):
            return
        ramp = np.broadcast_to(np.asarray(ramp, dtype=float), vx.shape)
        sound, fast = kernels.divergence(state, e_heading, vx, ramp, HALF_PI,
                                         LATERAL_ACCELERATION_LIMIT, STEER_RATE_LIMIT)
        self._checked(state, e_heading, vx, ramp, t, sound, fast)

    def _checked(self, state: np.ndarray, e_heading: np.ndarray, vx: np.ndarray,
                 ramp: np.ndarray, t: float, sound: bool, fast: bool) -> None:
        """:meth:`_check` given the kernel's verdicts ``sound`` and ``fast``."""
        if not len(vx):
            return
        if not sound:
            r = state[:, vehicle.R]
            finite = np.isfinite(state).all(axis=1)
            lateral = np.abs(r) * np.maximum(vx, 3.0)
            if not finite.all():
                k, reason = int(np.argmin(finite)), "its state is not finite"
            elif not np.abs(e_heading).max() <= HALF_PI:
                k = int(np.argmax(np.abs(e_heading)))
                reason = f"it has turned around: heading error {e_heading[k]:.2f} rad"
            else:
                k = int(np.argmax(lateral))
                reason = (f"yaw rate {r[k]:.2f} rad/s at {vx[k]:.1f} m/s: a lateral "
                          f"acceleration of {lateral[k]:.0f} m/s^2, over 3 g, beyond what "
                          "tyres can give")
            self._diverged(k, t, reason)
        if fast:
            self.chatter += 1
            if self.chatter >= CHATTER_STEPS:
                k = int(np.argmax(np.abs(ramp)))
                self._diverged(k, t, f"its steering has oscillated faster than "
                                     f"{STEER_RATE_LIMIT:g} rad/s for {CHATTER_STEPS} steps")
        elif self.chatter:
            self.chatter = 0

    def _diverged(self, k: int, t: float, reason: str) -> None:
        vid = self.platoon.ids[k]
        self.platoon.events.append({"t": t, "l": float(self.platoon.l[k]), "vehicle": vid,
                                    "kind": "diverged", "detail": reason})
        raise Diverged(f"vehicle {vid} diverged at t = {t:.2f} s ({reason}); the run stops "
                       "before SUMO gets the pose: check the speed against the path's "
                       "curvature, the controller gains (controller.k_p, k_d, k_lp, k_ld) and "
                       "simulation.control_step")

    def after_step(self, sim: Simulation, t: float, steps: int) -> None:
        """Checks after SUMO's step (``steps`` SUMO steps so far): surroundings every step;
        contacts every :data:`latcosim.cosim.surroundings.CONTACT_INTERVAL`; clearance (with
        traffic or cut-ins), cut-ins from the traffic, vehicles off SUMO's lanes, vehicles
        near a lane border (:mod:`latcosim.cosim.footprint`) and stalls every
        :data:`latcosim.cosim.footprint.CHECK_INTERVAL`; the route horizon every
        :data:`latcosim.cosim.routes.ROUTE_CHECK_INTERVAL` (each every SUMO step if it is
        longer)."""
        platoon = self.platoon
        self.surroundings.step(sim, t, platoon.l)
        if steps % self.surroundings.contact_steps == 0:
            by_sumo = self._others_by_sumo(sim, steps)
            xf, yf = vehicle.front_bumper(platoon.state, self.config.vehicle)
            peers = self.peer_bodies() if self.watch_others and not by_sumo else None
            self.surroundings.check_contacts(sim, t, platoon.l, xf, yf,
                                             platoon.state[:, vehicle.PSI], by_sumo, peers)
        if steps % self.check_every == 0:
            if self.neighbours:
                self.surroundings.clearance(sim, self.config.vehicle.width,
                                            self.config.vehicle.length)
            if self.watch:
                self.surroundings.watch_gaps(sim, t, platoon.l)
            lanes = sim.lanes(platoon.ids)
            self.footprints.check(sim, platoon.ids, lanes)
            lost = np.array([lane == "" for lane in lanes])
            platoon.off_lane += lost
            # Off SUMO's lanes for a whole second: off the road.
            platoon.off_road |= platoon.off_lane_run(lost) >= self.off_lane_checks
            if self.vx is not None:
                self.check_stall(sim, t)
        if steps % self.route_every == 0:
            keep_routes(sim, platoon)

    def _others_by_sumo(self, sim: Simulation, steps: int) -> bool:
        """Whether this contact check asks SUMO for the vehicles around the group (a context
        subscription, :meth:`Simulation.watch_nearby`): with traffic, cut-ins or a
        scenario's demand, and once another group has finished (SUMO drives its vehicles
        on). Other groups that latcosim still moves are checked from their own poses
        (:meth:`peer_bodies`), which costs SUMO nothing."""
        if not self.watch_others:
            return False
        if not self.neighbours and not self._watching:
            if all(g.end_time is None for g in self.peers):
                return False
            # From the next check on (the subscription reports after SUMO's next step).
            sim.watch_nearby(self.platoon.ids, NEARBY_RADIUS)
            self._watching = True
            return False
        if not self._watching:
            sim.watch_nearby(self.platoon.ids, NEARBY_RADIUS)
            self._watching = True
        return True

    def peer_bodies(self):
        """The bodies of the other groups' vehicles (:attr:`peers`): ``(ids, x_front,
        y_front, psi, length, width)``, arrays over them [m, rad]."""
        ids, parts = [], []
        for g in self.peers:
            if not g.ids:
                continue
            p = g.config.vehicle
            xf, yf = vehicle.front_bumper(g.platoon.state, p)
            ids += g.ids
            parts.append((xf, yf, g.platoon.state[:, vehicle.PSI], np.full(len(xf), p.length),
                          np.full(len(xf), p.width)))
        if not parts:
            return None
        return (ids, *(np.concatenate(c) for c in zip(*parts)))

    def check_stall(self, sim: Simulation, t: float) -> None:
        """A ``stalled`` event with SUMO's cause when a member has stood still for
        ``simulation.stall_time``; raises :class:`Stalled` when it still stands after
        ``simulation.stall_limit`` (:mod:`latcosim.cosim.stall`)."""
        platoon = self.platoon
        vid, duration = self.stall.update(t, platoon.ids, self.vx)
        if vid is None:
            self.stall_cause = ""
            return
        over = self.stall.over_limit(duration)
        if self.stall.new(vid) or over:
            kind, text = sim.stall_cause(vid, set(platoon.ids))
            self.stall_cause = f"{vid} stands still since t = {t - duration:.1f} s: {text}"
            if not over:
                k = platoon.ids.index(vid)
                platoon.events.append({"t": t, "l": float(platoon.l[k]), "vehicle": vid,
                                       "kind": "stalled", "detail": f"{kind}: {text}"})
        if over:
            raise Stalled(f"stalled: {self.stall_cause}; it did not move on within "
                          f"simulation.stall_limit = {self.stall.limit:g} s")

    def leave(self, sim: Simulation, lost: VehicleLost, t: float, present: set[str]) -> None:
        """Close the platoons around members SUMO no longer has: each one's follower now
        follows its predecessor. Each gets its fate (:mod:`latcosim.cosim.fates`): ``removed``
        by the config, or ``lost`` with SUMO's reason."""
        platoon = self.platoon
        collided, teleported, arrived = sim.loss_facts()
        collided |= self.surroundings.collided
        teleported |= self.surroundings.teleported
        standing = set() if self.vx is None else {
            v for v, speed in zip(platoon.ids, self.vx.tolist()) if speed < STANDING_SPEED}
        for k in reversed([k for k, v in enumerate(platoon.ids) if v not in present]):
            vid = platoon.ids[k]
            fate = fates.departure(vid, t, float(platoon.l[k]), platoon.removed, collided,
                                   teleported, arrived, standing)
            platoon.departures[vid] = fate
            detail = (f"removed by the config at t = {t:.2f} s" if fate["fate"] == "removed"
                      else f"lost at t = {t:.2f} s: {fate['detail']} ({fate['reason']})")
            platoon.events.append({"t": t, "l": float(platoon.l[k]), "vehicle": vid,
                                   "kind": "member_left", "detail": detail})
            platoon.left.append(vid)
            self.footprints.drop(vid)
            self.controller.relink(k)
            platoon.remove(k)
            if self.previous is not None:
                self.previous = np.delete(self.previous, k)
            if self.speed_cap is not None:
                self.speed_cap.remove(k)
        if np.ndim(self.wide):
            self.wide = False

    def roster(self, t: float) -> dict[str, dict]:
        """Every member's fate at the end of the run (time ``t`` [s] unless the group
        finished earlier)."""
        end = self.end_time if self.end_time is not None else t
        present = {v: (end, float(l)) for v, l in zip(self.platoon.ids, self.platoon.l)}
        roster = fates.roster(list(self.recorder.ids), self.platoon.departures, present,
                              self.finished())
        labels = self.recorder.labels
        for k, fate in enumerate(roster.values()):
            fate["index"] = int(labels["index"][k])
            fate["platoon"] = int(labels.get("platoon", np.ones(len(roster), int))[k])
        return roster

    def finished(self) -> bool:
        """The group reached its plan's end."""
        l = self.platoon.l
        if not len(l):
            return True
        # np.minimum.reduce is l.min() without its Python layer (numpy's _methods._amin).
        return bool(np.minimum.reduce(l) >= self.plan.finish) if self.plan.closed else \
            bool(l[0] >= self.plan.finish)

    def progress(self) -> float:
        """Fraction of the plan done, 0 .. 1."""
        plan_, l = self.plan, self.platoon.l
        if not len(l):
            return 1.0
        begin = plan_.l0[-1] if plan_.closed else plan_.l0[0]
        done = (np.min(l) if plan_.closed else l[0]) - begin
        return float(np.clip(done / max(plan_.finish - begin, 1e-9), 0.0, 1.0))
