"""The one adapter to SUMO: everything that calls libsumo lives here (camelCase stays here).

SUMO's conventions are kept at this boundary: positions are the *front bumper centre* [m] in
the network frame, angles are degrees clockwise from north. Callers convert with
:func:`latcosim.vehicle.bicycle.front_bumper` and :func:`latcosim.vehicle.bicycle.sumo_angle`.
"""

from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latcosim.exceptions import LatcosimError, NetworkError

KEEP_POSE = 2
"""moveToXY keepRoute bit: place the vehicle exactly, lateral offset included."""

ON_ROUTE = 1
"""moveToXY keepRoute bit: match the pose to lanes of the vehicle's route only. Needed at
real junctions, where a pose inside the junction lies on internal lanes of other
connections too. SUMO then scans the vehicle's route, passed edges included (setRoute keeps
them), so its cost grows with the distance driven: latcosim sets it only near junctions."""


SUBLANE_NUDGE = 1e-4
"""Lateral distance [m] of the sublane request that registers a platoon vehicle's footprint.

moveToXY writes the lateral offset of a vehicle that stays on its lane straight into SUMO's
state, without updating the *shadow lane* (the neighbouring lane its body reaches into):
SUMO updates a shadow lane only when its own lane changer moves a vehicle sideways, or when
the vehicle moves on to another lane. Without it, traffic on that lane does not see the
body (no leader, no braking, no collision). A sublane request (``changeSublane``) of this
size makes SUMO's lane changer take the vehicle in hand in the same step: it moves it by at
most this much and re-registers its shadow lane at its lateral position, exactly as for its
own vehicles; the pose written by moveToXY then replaces the position (the platoon keeps its
exact pose and SUMO's longitudinal motion). Requests below about 2e-5 m are ignored by SUMO;
the one left behind is SUMO's lateral speed reading of at most 0.01 m/s."""

STEERED_LANE_CHANGE_MODE = 0b11_0000_0000
"""SUMO lane change mode of the vehicles latcosim steers (``setLaneChangeMode``).

Bits 0-7 are 0: SUMO's lane-change model makes no change of its own (strategic,
cooperative, speed gain, keep right). Bits 8-9 are 3 ("change if not blocked"): a TraCI
request, here the footprint registration (:data:`SUBLANE_NUDGE`), is carried out without
adapting the vehicle's speed or its neighbours'. With 0 there (lane change mode 0) SUMO
makes every request urgent (``LCA_URGENT``: "change regardless of blockers, adapt own speed
and speed of blockers"), and its lane changer then brakes a platoon vehicle whose lateral
move it cannot complete before the end of its lane: measured in the adopted test-track
scenario, cav2 slowed to 9.19 m/s at the hairpin's exit instead of 9.64 m/s."""

KEEP_MEMBERS = (("collision.action", "warn"), ("time-to-teleport", "-1"))
"""SUMO options that keep platoon members in the simulation: a collision is reported and
nobody is removed or teleported (FF followers that run off the road touch each other by
design), and no vehicle is teleported out of a jam or away from a lane end (a stall is
diagnosed instead, :mod:`latcosim.cosim.stall`). Junction collisions stay unchecked (SUMO's
default). They apply to the background traffic too, the least that keeps members in: SUMO
has no per-vehicle collision action. ``simulation.sumo_options`` may override them (then
members may be lost: their fate says why)."""

POSITION_EPS = 0.1
"""SUMO's ``POSITION_EPS`` [m]: a body overhanging its lane by more than this on the last
internal lane of a junction is stopped at the exit (see :meth:`Simulation.fit_junction_exits`)."""

EXIT_OVERLAP = 0.05
"""Overhang [m] beyond its lane that SUMO is shown of a platoon vehicle it would stop at a
junction exit (half of :data:`POSITION_EPS`)."""

EXIT_STOP_SPEED = 1.0
"""Below this speed [m/s] a platoon vehicle overhanging a junction exit is taken to be held
there by SUMO, and is shown to SUMO inside its lane (:meth:`Simulation.fit_junction_exits`).
Faster ones are left to SUMO: it brakes them while they overhang (the paper's FF run: v11,
0.105 m over at t = 32.9 s, braked from 9.0 to 5.4 m/s and went on once back within 0.1 m)."""


QUIET = (("no-step-log", "true"), ("duration-log.disable", "true"), ("no-warnings", "true"))
"""SUMO options that keep the console quiet."""


def steps_every(interval: float, step: float) -> int:
    """SUMO steps of ``step`` [s] between two checks meant every ``interval`` [s]: the
    nearest whole number, at least one (every step when the step is longer)."""
    return max(1, round(interval / step))


class VehicleLost(LatcosimError):
    """A platoon vehicle is no longer in the simulation (``vehicle``: its id)."""

    def __init__(self, message: str, vehicle: str):
        super().__init__(message)
        self.vehicle = vehicle


@dataclass(frozen=True)
class RoadPosition:
    """A place on SUMO's road network: ``edge`` id, ``lane`` index, ``pos`` [m] along the lane."""

    edge: str
    lane: int
    pos: float


class Simulation:
    """A running SUMO simulation: libsumo in process, or sumo-gui through TraCI.

    Parameters
    ----------
    net : Path
        SUMO network (ignored when ``sumocfg`` names one).
    step : float
        Step length [s].
    seed : int
        SUMO's random seed.
    lateral_resolution : float
        Sublane width [m] (sublane model: others react to lateral offsets).
    sumocfg : Path or None
        A SUMO configuration whose network, demand and options the run keeps.
    gui : bool
        Run sumo-gui through TraCI (needs a display) instead of libsumo.
    extra : list of str
        Further SUMO options.
    log : Path or None
        A file that receives everything SUMO prints (its ``Error:`` and other lines go to
        the process's standard error otherwise) while the simulation runs; see
        :meth:`log_summary`.
    """

    def __init__(self, net: Path, step: float, seed: int, lateral_resolution: float,
                 sumocfg: Path | None = None, gui: bool = False,
                 extra: list[str] | tuple[str, ...] | None = None, log: Path | None = None):
        self.log = Path(log) if log is not None else None
        self._saved_stderr: tuple[int, object] | None = None
        if gui:
            if sys.platform.startswith("linux") and not (
                    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                raise LatcosimError("--gui (simulation.gui) needs a display, and DISPLAY is not "
                                    "set: run without --gui, or under xvfb-run")
            import sumolib
            import traci

            self._sumo, binary = traci, sumolib.checkBinary("sumo-gui")
        else:
            import libsumo

            self._sumo, binary = libsumo, "sumo"
        scenario = ["-c", str(sumocfg)] if sumocfg else ["--net-file", str(net)]
        extra = list(extra or [])
        self._error_log = None
        if "--error-log" not in extra:
            # SUMO's errors (e.g. why it refuses to insert a vehicle) are read back from here.
            handle, self._error_log = tempfile.mkstemp(prefix="latcosim_sumo_", suffix=".log")
            os.close(handle)
            extra += ["--error-log", self._error_log]
        given = {option.lstrip("-") for option in extra if option.startswith("--")}
        defaults = [(name, value) for name, value in KEEP_MEMBERS + QUIET if name not in given]
        args = [
            binary, *scenario, "--step-length", repr(step), "--seed", str(seed),
            "--lateral-resolution", repr(lateral_resolution),
            *[item for name, value in defaults for item in (f"--{name}", value)],
        ] + (["--start", "true", "--quit-on-end", "true"] if gui else []) + extra
        self._capture()
        try:
            self._sumo.start(args)
        except Exception as exc:  # noqa: BLE001 - libsumo and traci raise their own types
            self._release()
            where = sumocfg or net
            said = self.log_summary()
            raise NetworkError(f"SUMO could not start on {where}: {exc}".splitlines()[0]
                               + (f" ({said})" if said else "")) from None
        self._vehicle = self._sumo.vehicle
        self._simulation = self._sumo.simulation
        self._lane_widths: dict[str, float] = {}
        self._exit_lanes: dict[str, bool] = {}
        self._watched: set[str] = set()
        self._closed = False
        self.errors: list[str] = []
        """SUMO's warnings and errors, read from its error log when it closes."""
        self.requested: dict[str, RoadPosition] = {}
        """Where each vehicle added by :meth:`add_vehicle` was asked to depart."""

    @staticmethod
    def version() -> str:
        """SUMO version number, e.g. ``"1.28.0"``."""
        import libsumo

        return str(libsumo.getVersion()[1]).removeprefix("SUMO ").strip()

    def close(self) -> None:
        """End the simulation (once; a second call does nothing) and keep SUMO's error
        messages (:meth:`errors_about`): SUMO writes its error log out only when it ends."""
        if self._closed:
            return
        self._closed = True
        try:
            self._sumo.close()
        finally:
            self._release()
        if self._error_log and Path(self._error_log).is_file():
            self.errors = Path(self._error_log).read_text(errors="replace").splitlines()
            Path(self._error_log).unlink(missing_ok=True)

    def errors_about(self, ids: list[str]) -> dict[str, str]:
        """After :meth:`close`: SUMO's error messages that name one of ``ids`` (the last
        one for each), without SUMO's ``Error:`` prefix and time stamp."""
        found: dict[str, str] = {}
        wanted = set(ids)
        for line in self.errors:
            if not line.startswith("Error:") or "'" not in line:
                continue
            named = line.split("'")[1]
            if named in wanted:
                text = line.removeprefix("Error:").strip()
                found[named] = text.split(", time=")[0].rstrip(".")
        return found

    def emergency_insertions(self) -> list[str]:
        """After :meth:`close`: vehicles SUMO inserted in an emergency situation."""
        return [line.split("'")[1] for line in self.errors
                if "inserted in an emergency situation" in line and "'" in line]

    def pending(self) -> set[str]:
        """Vehicles SUMO still waits to insert."""
        return set(self._simulation.getPendingVehicles())

    def lane_speed_limit(self, edge: str, lane: int) -> float:
        """Speed limit of a lane [m/s]."""
        return float(self._sumo.lane.getMaxSpeed(f"{edge}_{lane}"))

    def lane_length(self, edge: str, lane: int) -> float:
        """Length of a lane [m] (SUMO's lane length)."""
        return float(self._sumo.lane.getLength(f"{edge}_{lane}"))

    def _capture(self) -> None:
        """Send file descriptor 2 (where SUMO's C++ code prints) to :attr:`log`; Python's
        ``sys.stderr`` keeps writing to the terminal."""
        if self.log is None:
            return
        sys.stderr.flush()
        saved = os.dup(2)
        target = os.open(self.log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(target, 2)
        os.close(target)
        previous = sys.stderr
        sys.stderr = os.fdopen(os.dup(saved), "w", buffering=1, errors="replace")
        self._saved_stderr = (saved, previous)

    def _release(self) -> None:
        if self._saved_stderr is None:
            return
        saved, previous = self._saved_stderr
        self._saved_stderr = None
        mine = sys.stderr
        mine.flush()
        os.dup2(saved, 2)
        os.close(saved)
        sys.stderr = previous
        mine.close()

    def log_summary(self) -> str:
        """One line on what SUMO printed into :attr:`log` ('' if nothing of note): the
        number of error and warning lines, the first error, and the file."""
        if self.log is None or not self.log.is_file():
            return ""
        lines = self.log.read_text(errors="replace").splitlines()
        errors = [line for line in lines if line.startswith("Error:")]
        warnings = [line for line in lines if line.startswith("Warning:")]
        if not errors and not warnings:
            return ""
        first = (errors or warnings)[0][:160]
        return (f"SUMO printed {len(errors)} error(s) and {len(warnings)} warning(s), first: "
                f"'{first}'; all in {self.log}")

    def time(self) -> float:
        """Simulation time [s]."""
        return self._simulation.getTime()

    def add_vehicle_type(self, type_id: str, length: float, width: float, max_speed: float,
                         sigma: float, vehicle_class: str = "passenger") -> None:
        """A car type with the given size [m], speed limit [m/s], Krauss sigma and SUMO
        vehicle class (lanes must allow it)."""
        vtype = self._sumo.vehicletype
        vtype.copy("DEFAULT_VEHTYPE", type_id)
        vtype.setVehicleClass(type_id, vehicle_class)
        vtype.setLength(type_id, length)
        vtype.setWidth(type_id, width)
        vtype.setMaxSpeed(type_id, max_speed)
        vtype.setImperfection(type_id, sigma)

    def road_position(self, x_front: float, y_front: float) -> RoadPosition:
        """The lane position of a front-bumper point [m]."""
        edge, pos, lane = self._simulation.convertRoad(float(x_front), float(y_front))
        return RoadPosition(edge=edge, lane=int(lane), pos=float(pos))

    def crosses_roads(self, edge: str, end: bool = False) -> bool:
        """Whether the junction at an edge's start (``end``: its end; an internal edge's
        own) joins or splits roads (more than one normal edge in or out). Only there does a
        pose on its internal lanes lie on lanes of other connections too; elsewhere (a node
        where one road's geometry changes) the internal lanes are those of the one road,
        side by side."""
        edges = self._sumo.edge
        junction = edges.getToJunction(edge) if end else edges.getFromJunction(edge)
        nodes = self._sumo.junction
        incoming = [e for e in nodes.getIncomingEdges(junction) if not e.startswith(":")]
        outgoing = [e for e in nodes.getOutgoingEdges(junction) if not e.startswith(":")]
        return len(incoming) > 1 or len(outgoing) > 1

    def add_vehicle(self, vehicle_id: str, edges: list[str], type_id: str, lane: int,
                    pos: float, speed: float) -> None:
        """Add a vehicle on its own route, front bumper at ``pos`` [m] of ``lane``, SUMO's
        lane changing off (:data:`STEERED_LANE_CHANGE_MODE`)."""
        route_id = f"{vehicle_id}_route"
        self._sumo.route.add(route_id, edges)
        self._vehicle.add(vehicle_id, route_id, typeID=type_id, departLane=str(lane),
                          departPos=repr(pos), departSpeed=repr(speed))
        self._vehicle.setLaneChangeMode(vehicle_id, STEERED_LANE_CHANGE_MODE)
        self._vehicle.setLateralAlignment(vehicle_id, "arbitrary")
        self.requested[vehicle_id] = RoadPosition(edge=edges[0], lane=lane, pos=pos)

    def present(self) -> set[str]:
        """Ids of the vehicles currently in the simulation."""
        return set(self._vehicle.getIDList())

    def vehicle_types(self) -> set[str]:
        """Ids of the vehicle types known to the simulation."""
        return set(self._sumo.vehicletype.getIDList())

    def type_of(self, vehicle_id: str) -> str:
        """Vehicle type id of a vehicle."""
        return self._vehicle.getTypeID(vehicle_id)

    def route_ahead(self, vehicle_id: str) -> list[str]:
        """The edges of a vehicle's route from its current edge on."""
        route = list(self._vehicle.getRoute(vehicle_id))
        return route[max(self._vehicle.getRouteIndex(vehicle_id), 0):]

    def lane_index(self, vehicle_id: str) -> int:
        """Index of the vehicle's current lane."""
        return int(self._vehicle.getLaneIndex(vehicle_id))

    def take_over(self, ids: list[str]) -> None:
        """Switch SUMO's lane changing off for vehicles latcosim steers
        (:data:`STEERED_LANE_CHANGE_MODE`)."""
        for vid in ids:
            self._vehicle.setLaneChangeMode(vid, STEERED_LANE_CHANGE_MODE)
            self._vehicle.setLateralAlignment(vid, "arbitrary")

    def restore_route(self, vehicle_id: str, edges: list[str]) -> bool:
        """Give a vehicle a route starting at its current edge; false if SUMO refuses."""
        try:
            self._vehicle.setRoute(vehicle_id, edges)
        except Exception:  # noqa: BLE001 - libsumo.TraCIException or traci's
            return False
        return True

    def route_index(self, vehicle_id: str) -> int:
        """Index of the current edge in the vehicle's route (-1 before insertion)."""
        return int(self._vehicle.getRouteIndex(vehicle_id))

    def routes(self, ids: list[str]) -> list[tuple[str, ...]]:
        """The vehicles' current routes."""
        get = self._vehicle.getRoute
        return [tuple(get(i)) for i in ids]

    def leaders(self, ids: list[str], distance: float) -> list[tuple[str, float]]:
        """``(id, gap [m])`` of the vehicle ahead of each on its lanes (within ``distance``);
        ``("", inf)`` if none."""
        out = []
        for vid in ids:
            leader = self._vehicle.getLeader(vid, distance)
            out.append((leader[0], float(leader[1])) if leader else ("", float("inf")))
        return out

    def loss_facts(self) -> tuple[set[str], set[str], set[str]]:
        """What SUMO reported in the current step, to tell why a vehicle left: ids in a
        collision, starting a teleport, and arrived at their route's end."""
        collided = set()
        for c in self._simulation.getCollisions():
            collided.update((c.collider, c.victim))
        return (collided, set(self._simulation.getStartingTeleportIDList()),
                set(self._simulation.getArrivedIDList()))

    def stall_cause(self, vehicle_id: str, members: set[str]) -> tuple[str, str]:
        """Why a standing vehicle does not move, as SUMO sees it: ``(kind, text)`` with kind
        ``traffic_light`` (red ahead: the light, its program, the phase's length and next
        switch), ``vehicle`` (the vehicle ahead, outside ``members``, standing or slow),
        ``lane_end`` (its lane does not continue the route: a lane change is needed) or
        ``unknown``."""
        v = self._vehicle
        for tls, index, distance, state in v.getNextTLS(vehicle_id)[:1]:
            if state in "rRyYu" and distance < 50.0:
                light = self._sumo.trafficlight
                phase, program = light.getPhase(tls), light.getProgram(tls)
                return "traffic_light", (
                    f"red at traffic light '{tls}' (link {index}, {distance:.1f} m ahead): "
                    f"program '{program}' phase {phase} lasts {light.getPhaseDuration(tls):.0f} s, "
                    f"next switch at t = {light.getNextSwitch(tls):.0f} s (switch lights off: "
                    "--no-traffic-lights)")
        leader = v.getLeader(vehicle_id, 50.0)
        if leader and leader[0] and leader[0] not in members:
            other, gap = leader
            return "vehicle", (f"blocked by vehicle '{other}' {gap:.1f} m ahead (speed "
                               f"{v.getSpeed(other):.1f} m/s, on '{v.getLaneID(other)}')")
        lane = v.getLaneID(vehicle_id)
        best = {b[0]: b for b in v.getBestLanes(vehicle_id)}
        if lane in best and not best[lane][4]:
            onward = [name for name, b in best.items() if b[4]]
            left = self._sumo.lane.getLength(lane) - v.getLanePosition(vehicle_id)
            return "lane_end", (
                f"lane end of '{lane}' {left:.1f} m ahead: its lane has no connection onward "
                f"on the route; {', '.join(onward) or 'no lane'} continues it: a lane change "
                "is needed (road.lane, road.lane_changes)")
        return "unknown", (f"no cause SUMO names: on '{lane}' at "
                           f"{v.getLanePosition(vehicle_id):.1f} m, waiting "
                           f"{v.getWaitingTime(vehicle_id):.0f} s")

    def teleports(self) -> tuple[str, ...]:
        """Vehicles that began a teleport in the last step."""
        return self._simulation.getStartingTeleportIDList()

    def collisions(self) -> list[tuple[str, str]]:
        """``(collider, victim)`` of the collisions of the last step."""
        return [(c.collider, c.victim) for c in self._simulation.getCollisions()]

    def lane_position(self, vehicle_id: str) -> tuple[str, int, float]:
        """``(edge, lane index, position [m])`` of a vehicle's front bumper."""
        return (self._vehicle.getRoadID(vehicle_id), int(self._vehicle.getLaneIndex(vehicle_id)),
                float(self._vehicle.getLanePosition(vehicle_id)))

    def lane_count(self, edge: str) -> int:
        """Number of lanes of an edge."""
        return int(self._sumo.edge.getLaneNumber(edge))

    def cut_in(self, vehicle_id: str, edges: list[str] | None, lane: int, pos: float,
               speed: float, target_lane: int, duration: float) -> None:
        """Make ``vehicle_id`` change to ``target_lane``; with ``edges``, first add it there
        (on ``lane`` at ``pos`` [m], driving ``speed`` [m/s])."""
        if edges is not None:
            route_id = f"{vehicle_id}_route"
            self._sumo.route.add(route_id, edges)
            self._vehicle.add(vehicle_id, route_id, departLane=str(lane), departPos=repr(pos),
                              departSpeed=repr(speed))
        self._vehicle.changeLane(vehicle_id, target_lane, duration)

    def neighbours(self, vehicle_id: str) -> set[str]:
        """Vehicles beside ``vehicle_id`` on its left and right lanes (leaders and followers)."""
        found = set()
        for mode in (0, 1, 2, 3):
            found.update(v for v, _ in self._vehicle.getNeighbors(vehicle_id, mode))
        return found

    def footprint(self, vehicle_id: str) -> tuple[float, float, float, float, float]:
        """``(x, y, angle_deg, length, width)``: front-bumper pose and size of a vehicle."""
        v = self._vehicle
        x, y = v.getPosition(vehicle_id)
        return x, y, v.getAngle(vehicle_id), v.getLength(vehicle_id), v.getWidth(vehicle_id)

    def lane_widths(self, lane_ids: list[str]) -> np.ndarray:
        """Widths [m] of lanes (NaN for ``""``, no lane)."""
        known, get = self._lane_widths, self._sumo.lane.getWidth
        out = np.empty(len(lane_ids))
        for k, lane in enumerate(lane_ids):
            if lane not in known:
                known[lane] = float(get(lane)) if lane else float("nan")
            out[k] = known[lane]
        return out

    def shadow_lanes(self, ids: list[str]) -> list[str]:
        """The lane beside its own that each vehicle's body reaches into, as SUMO's sublane
        model has it registered ('' if none)."""
        get = self._vehicle.getShadowLaneID
        return [get(i) for i in ids]

    def register_footprints(self, ids: list[str], directions: list[float]) -> None:
        """Make SUMO re-register the shadow lanes of these vehicles in this step (see
        :data:`SUBLANE_NUDGE`); ``directions`` +1 / -1 (towards each one's lane centre)."""
        change = self._vehicle.changeSublane
        for vid, direction in zip(ids, directions):
            change(vid, direction * SUBLANE_NUDGE)

    def fit_junction_exits(self, ids: list[str], width: float) -> list[str]:
        """Show SUMO the vehicles ``ids`` (body ``width`` [m]) on the last internal lane of a
        junction inside that lane, where their body overhangs it; returns those shifted.

        SUMO stops a vehicle at a junction's exit when its body overhangs the lane by more
        than ``POSITION_EPS`` and the next edge has no lane beside for it
        (``MSVehicle::brakeForOverlap``): a rule for vehicles SUMO steers sideways itself.
        A platoon vehicle's pose is latcosim's (a desired path rounding a tight corner, an FF
        follower off the road), so SUMO would stop it there for good: the leader of a bs3d
        route stood at the exit of ``:34677652_6_0`` 1.4 m right of the lane centre until the
        time limit. Once SUMO has slowed it below :data:`EXIT_STOP_SPEED` there, its pose in
        SUMO is moved sideways (along its normal, towards the lane centre) until it overhangs
        by :data:`EXIT_OVERLAP`, for the steps it is on such a lane overhanging by more than
        :data:`POSITION_EPS`; latcosim's own pose and every error it records stay as they are."""
        v, shifted = self._vehicle, []
        for vid in ids:
            if v.getSpeed(vid) >= EXIT_STOP_SPEED:
                continue
            lane = v.getLaneID(vid)
            if not lane.startswith(":"):
                continue
            exit_lane = self._exit_lanes.get(lane)
            if exit_lane is None:
                links = self._sumo.lane.getLinks(lane)
                exit_lane = self._exit_lanes[lane] = bool(links) and all(
                    not link[4] for link in links)
            if not exit_lane:
                continue
            offset = v.getLateralLanePosition(vid)
            overlap = abs(offset) + 0.5 * width - 0.5 * self.lane_widths([lane])[0]
            if not overlap > POSITION_EPS:
                continue
            excess = overlap - EXIT_OVERLAP
            x, y = v.getPosition(vid)
            angle = v.getAngle(vid)
            # Left normal of the heading (SUMO angle: degrees clockwise from north).
            a = np.radians(angle)
            toward = -np.sign(offset) * excess
            v.moveToXY(vid, "", -1, x - toward * np.cos(a), y + toward * np.sin(a), angle,
                       KEEP_POSE | ON_ROUTE)
            shifted.append(vid)
        return shifted

    def watch_nearby(self, ids: list[str], radius: float) -> None:
        """Ask SUMO for the vehicles within ``radius`` [m] of each of ``ids`` every step
        (a context subscription: position, angle, length, width); see :meth:`nearby`."""
        tc = self._sumo.constants
        for vid in set(ids) - self._watched:
            self._vehicle.subscribeContext(
                vid, tc.CMD_GET_VEHICLE_VARIABLE, radius,
                [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_LENGTH, tc.VAR_WIDTH])
            self._watched.add(vid)

    def nearby(self, vehicle_id: str) -> dict[str, tuple[float, float, float, float, float]]:
        """``{id: (x, y, angle_deg, length, width)}`` (front bumper, SUMO angle) of the vehicles
        near a watched vehicle in the last step, itself included."""
        tc = self._sumo.constants
        found = self._vehicle.getContextSubscriptionResults(vehicle_id)
        return {other: (v[tc.VAR_POSITION][0], v[tc.VAR_POSITION][1], v[tc.VAR_ANGLE],
                        v[tc.VAR_LENGTH], v[tc.VAR_WIDTH]) for other, v in found.items()}

    def add_background(self, vehicle_id: str, edges: list[str], depart: float, lane: str,
                       type_id: str, position: str = "base") -> bool:
        """Schedule a background vehicle; with two edges ``[from, to]`` a route is searched;
        ``position`` is SUMO's departPos (e.g. ``"random_free"``). Returns false if SUMO
        finds no route."""
        if len(edges) == 2 and edges[0] != edges[1]:
            found = self._simulation.findRoute(edges[0], edges[1], vType=type_id)
            edges = list(found.edges)
            if not edges:
                return False
        self._sumo.route.add(f"{vehicle_id}_route", edges)
        self._vehicle.add(vehicle_id, f"{vehicle_id}_route", typeID=type_id, depart=repr(depart),
                          departLane=lane, departSpeed="max", departPos=position)
        return True

    def add_traffic_type(self, type_id: str, speed_factor: float) -> None:
        """A passenger-car type for background traffic with SUMO's default driver model."""
        self._sumo.vehicletype.copy("DEFAULT_VEHTYPE", type_id)
        self._sumo.vehicletype.setSpeedFactor(type_id, speed_factor)

    def remove(self, vehicle_id: str) -> None:
        """Take a vehicle out of the simulation."""
        self._vehicle.remove(vehicle_id)

    def departed(self) -> list[str]:
        """Vehicles that entered the road in the last step."""
        return list(self._simulation.getDepartedIDList())

    @property
    def arrived_so_far(self) -> set[str]:
        """Vehicles that reached the end of their route in the last step."""
        return set(self._simulation.getArrivedIDList())

    def run_until(self, t: float) -> None:
        """Step the scenario until time ``t`` [s]."""
        while self._simulation.getTime() < t - 1e-9:
            self._simulation.step()

    def step(self) -> None:
        """Finish the step (after :meth:`execute_move` and the pose writes) and advance time."""
        self._simulation.step()

    def execute_move(self) -> None:
        """Run SUMO's longitudinal move of this step, before poses are written."""
        self._simulation.executeMove()

    def speeds(self, ids: list[str]) -> np.ndarray:
        """Speeds [m/s]; raises :class:`LatcosimError` naming a vehicle SUMO no longer has."""
        get = self._vehicle.getSpeed
        try:
            return np.fromiter(map(get, ids), dtype=float, count=len(ids))
        except Exception:  # noqa: BLE001 - libsumo.TraCIException or traci's
            lost = [i for i in ids if i not in self.present()] or ["?"]
            raise VehicleLost(
                f"platoon vehicle {', '.join(lost)} left the simulation at t = "
                f"{self.time():.2f} s (it arrived, collided or was removed)", lost[0]) from None

    def accelerations(self, ids: list[str]) -> np.ndarray:
        """Each vehicle's acceleration [m/s^2] in SUMO's last longitudinal move: its speed
        change over the step divided by the step."""
        get = self._vehicle.getAcceleration
        return np.fromiter(map(get, ids), dtype=float, count=len(ids))

    def ballistic(self) -> bool:
        """SUMO moves positions by the ballistic update (``--step-method.ballistic``: the
        mean of the speeds before and after the step, times the step) rather than its
        default semi-implicit Euler update (the speed after the step, times the step)."""
        return str(self._simulation.getOption("step-method.ballistic")).lower() == "true"

    def max_speeds(self, ids: list[str]) -> np.ndarray:
        """Each vehicle's own maximum speed [m/s] (its type's, unless set per vehicle)."""
        get = self._vehicle.getMaxSpeed
        return np.fromiter(map(get, ids), dtype=float, count=len(ids))

    def set_max_speeds(self, ids: list[str], speeds: np.ndarray) -> None:
        """Set each vehicle's maximum speed [m/s] (``setMaxSpeed``, not ``setSpeed``): SUMO's
        car-following model keeps the vehicle below it, braking and accelerating within the
        vehicle's limits."""
        set_max = self._vehicle.setMaxSpeed
        for vid, v in zip(ids, np.asarray(speeds, dtype=float).tolist()):
            set_max(vid, v)

    def odometers(self, ids: list[str]) -> np.ndarray:
        """Distance driven [m]."""
        get = self._vehicle.getDistance
        return np.array([get(i) for i in ids])

    def lanes(self, ids: list[str]) -> list[str]:
        """Lane ids ('' for a vehicle SUMO has lost off its lanes)."""
        get = self._vehicle.getLaneID
        return [get(i) for i in ids]

    def lateral_offsets(self, ids: list[str]) -> np.ndarray:
        """Lateral offsets from the lane centre [m], left positive."""
        get = self._vehicle.getLateralLanePosition
        return np.array([get(i) for i in ids])

    def front_poses(self, ids: list[str]):
        """Front-bumper positions [m] and angles [deg, clockwise from north]: ``(x, y, angle)``."""
        xy = np.array([self._vehicle.getPosition(i) for i in ids])
        angle = np.array([self._vehicle.getAngle(i) for i in ids])
        return xy[:, 0], xy[:, 1], angle

    def move(self, ids: list[str], x_front: np.ndarray, y_front: np.ndarray,
             angle_deg: np.ndarray, on_route: bool | np.ndarray = False) -> None:
        """Place each vehicle's front bumper at ``(x, y)`` with SUMO ``angle`` (exact pose);
        ``on_route`` (for all, or per vehicle) restricts the lane matching to the vehicle's
        route (:data:`ON_ROUTE`)."""
        move = self._vehicle.moveToXY
        if np.ndim(on_route) == 0:
            modes = [KEEP_POSE | (ON_ROUTE if on_route else 0)] * len(ids)
        else:
            modes = np.where(on_route, KEEP_POSE | ON_ROUTE, KEEP_POSE).tolist()
        poses = zip(ids, np.asarray(x_front, dtype=float).tolist(),
                    np.asarray(y_front, dtype=float).tolist(),
                    np.asarray(angle_deg, dtype=float).tolist(), modes)
        for vid, x, y, angle, mode in poses:
            move(vid, "", -1, x, y, angle, mode)
