"""How a platoon gets onto the road: SUMO started for the scenario, the platoon inserted at
its planned places, or adopted from the scenario's own demand."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from latcosim.config.run_config import TYPE_ID, Config, type_id
from latcosim.cosim.platoon import Plan, Platoon, laps_needed, plan_from, vehicle_route
from latcosim.cosim.routes import ROUTE_HORIZON
from latcosim.cosim.speed_cap import SpeedCap
from latcosim.cosim.sumo import Simulation
from latcosim.exceptions import LatcosimError
from latcosim.road.path import DesiredPath
from latcosim.vehicle import bicycle as vehicle

KRAUSS_DECEL = 4.5
"""Deceleration of SUMO's default car type [m/s^2] (the platoon's type copies it)."""


def insert_platoon(sim: Simulation, config: Config, path: DesiredPath, plan_: Plan,
                   ids: list[str] | None = None, type_id: str = TYPE_ID) -> Platoon:
    """Add the platoon to SUMO at its planned places, step once and check that SUMO
    inserted every vehicle; returns its model state."""
    platoon = add_platoon(sim, config, path, plan_, ids, type_id)
    sim.step()
    check_inserted(sim, platoon.ids, config)
    return platoon


def _shown(ids: list[str]) -> str:
    return ", ".join(ids[:5]) + (f" and {len(ids) - 5} more" if len(ids) > 5 else "")


def stop_speed(distance: float, time_gap: float, decel: float = KRAUSS_DECEL) -> float:
    """Highest speed [m/s] from which Krauss stops within ``distance`` [m] (its safe speed
    ``-b tau + sqrt((b tau)^2 + 2 b d)``)."""
    bt = decel * time_gap
    return max(-bt + float(np.sqrt(bt * bt + 2.0 * decel * max(distance, 0.0))), 0.0)


class InsertionRefused(LatcosimError):
    """SUMO did not insert some platoon vehicles. Its own reasons are in its error log,
    which it writes out when it ends: :meth:`explained` completes the message with them
    after :meth:`Simulation.close`."""

    def __init__(self, missing: list[str], refused: list[str], junction_speed: float,
                 config: Config):
        self.missing, self.refused, self.junction_speed = missing, refused, junction_speed
        self.config = config
        super().__init__(self.explained({}))

    def explained(self, reasons: dict[str, str]) -> str:
        """The one-line message with SUMO's reasons (vehicle id -> SUMO's message)."""
        first = next((v for v in self.refused if v in reasons), None)
        said = f"SUMO: {reasons[first]}" if first else "SUMO refused them, see its log"
        insist = ("let SUMO insert them anyway with platoon.emergency_insert = true (--set "
                  "platoon.emergency_insert=true; with road.sumocfg: --set "
                  "'simulation.sumo_options=[\"--emergency-insert\",\"true\"]')")
        if (first is None or "junction too close" in reasons[first]) \
                and self.junction_speed >= 3.0:
            fix = (f"{insist}, or lower the speed to {np.floor(self.junction_speed):g} m/s "
                   "(--speed, platoon.speed), at which they can stop before the junction "
                   "ahead, or start the platoon elsewhere (platoon.start, or another first "
                   "edge)")
        else:
            fix = (f"{insist}, or start the platoon elsewhere (platoon.start, or another "
                   "first edge), or lower the speed (--speed, platoon.speed)")
        return f"SUMO could not insert {_shown(self.missing)} ({said}): {fix}"


def check_inserted(sim: Simulation, ids: list[str], config: Config) -> None:
    """Raise if SUMO did not insert all of ``ids`` in the last step, with a fix: a spacing
    above SUMO's secure gap for vehicles it keeps waiting; for vehicles it refused
    (:class:`InsertionRefused`, completed with SUMO's reason after it closes), a speed at
    which they can stop before the end of their lane, or another start."""
    present = sim.present()
    missing = [v for v in ids if v not in present]
    if not missing:
        return
    pc, length = config.platoon, config.vehicle.length
    waiting = sim.pending()
    refused = [v for v in missing if v not in waiting]
    if refused:
        speed = min(_junction_speed(sim, v, pc.time_gap) for v in refused)
        raise InsertionRefused(missing, refused, speed, config)
    spacing = pc.initial_spacing(length)
    secure = length + 2.5 + pc.time_gap * pc.speed
    if spacing < secure:
        fix = (f"the spacing {spacing:g} m is below SUMO's secure gap at {pc.speed:g} m/s "
               f"({secure:.1f} m, C.G. to C.G.): give --gap {np.ceil(1.25 * secure):g} "
               "(platoon.spacing), or leave it out for the default, which follows the speed")
    else:
        fix = ("another vehicle is in the way: move the platoon (platoon.start, "
               "platoon.depart) or give more room (--gap / platoon.spacing, platoon.headway)")
    raise LatcosimError(f"SUMO could not insert {_shown(missing)} (SUMO keeps them waiting: "
                        f"no room at their speed behind the vehicle ahead): {fix}")


def _junction_speed(sim: Simulation, vehicle_id: str, time_gap: float) -> float:
    """Speed at which a vehicle asked to depart where :attr:`Simulation.requested` says can
    stop before the end of its lane (where SUMO's unprioritised junction is)."""
    place = sim.requested.get(vehicle_id)
    if place is None:
        return 1.0
    distance = sim.lane_length(place.edge, place.lane) - place.pos
    return stop_speed(distance, time_gap)


def add_platoon(sim: Simulation, config: Config, path: DesiredPath, plan_: Plan,
                ids: list[str] | None = None, type_id: str = TYPE_ID) -> Platoon:
    """Add the vehicles of a plan to SUMO (ids ``v1 .. vn`` unless given) of vehicle type
    ``type_id`` (made with the platoon's size, speed and class unless it exists) and
    initialise their model state; SUMO inserts them in its next step."""
    p, n = config.vehicle, len(plan_.l0)
    if type_id not in sim.vehicle_types():
        sim.add_vehicle_type(type_id, p.length, p.width, config.platoon.speed,
                             config.simulation.sigma,
                             config.simulation.vehicle_class or "passenger")
    start = path.at(plan_.l0)
    state = np.zeros((n, 5))
    state[:, vehicle.X], state[:, vehicle.Y], state[:, vehicle.PSI] = start.x, start.y, start.heading
    xf, yf = vehicle.front_bumper(state, p)
    laps = laps_needed(plan_, path.length) if plan_.closed else 0
    cleared = clear_insertion_area(sim, xf, yf, config.platoon.initial_spacing(p.length))
    ids = list(ids) if ids is not None else [f"v{i + 1}" for i in range(n)]
    routes = []
    depart = departure_speeds(config, path, plan_.l0)
    for i, vid in enumerate(ids):
        place = sim.road_position(xf[i], yf[i])
        ahead = 0.0
        while place.edge.startswith(":") and ahead < 50.0:
            # In a junction: SUMO inserts a vehicle whole on a normal edge, so it enters
            # a little farther on and its first pose write moves it back.
            ahead += 0.25
            point = path.at(plan_.l0[i] + p.cg_to_front_bumper + ahead)
            place = sim.road_position(float(point.x), float(point.y))
        edges = vehicle_route(config.road.route, place.edge, plan_.closed, laps)
        routes.append(tuple(edges))
        # At most the lane's speed limit: SUMO would otherwise raise the vehicle's speed
        # factor to match a faster departure and let it drive above the limits all along.
        speed = min(float(depart[i]), sim.lane_speed_limit(place.edge, place.lane))
        sim.add_vehicle(vid, edges[:ROUTE_HORIZON], type_id, place.lane, place.pos, speed)
    platoon = Platoon(ids=ids, state=state, l=plan_.l0.astype(float), off_road=np.zeros(n, bool),
                      routes=routes)
    for vid in cleared:
        platoon.events.append({"t": sim.time(), "l": float("nan"), "vehicle": vid,
                               "kind": "cleared", "detail": "removed to make room for the platoon"})
    return platoon


def departure_speeds(config: Config, path: DesiredPath, l0: np.ndarray) -> np.ndarray:
    """Each vehicle's departure speed [m/s]: ``platoon.speed``, but at most the curvature
    speed cap at its start ``l0`` [m] (:mod:`latcosim.cosim.speed_cap`, with its preview), so that
    a platoon inserted just before a tight corner (a route that starts with a turnaround)
    can take it; ``platoon.speed`` everywhere when the cap is off."""
    speed = np.full(len(l0), float(config.platoon.speed))
    cap = config.platoon.max_lateral_acceleration
    if cap is False:
        return speed
    limit = SpeedCap.of_path(path, float(cap), config.platoon.curve_deceleration)
    return np.minimum(speed, limit.at(np.asarray(l0, dtype=float)))


def clear_insertion_area(sim: Simulation, x: np.ndarray, y: np.ndarray, spacing: float):
    """Remove background vehicles standing where the platoon is about to be inserted (within
    half a spacing, and at least 10 m, of a planned front bumper); returns their ids."""
    present = sorted(sim.present())
    if not present:
        return []
    fx, fy, _ = sim.front_poses(present)
    near = np.min(np.hypot(fx[:, None] - x[None, :], fy[:, None] - y[None, :]), axis=1)
    gone = [v for v, d in zip(present, near) if d < max(0.5 * spacing, 10.0)]
    for vid in gone:
        sim.remove(vid)
    return gone


def start_simulation(config: Config, groups: list[Config] | None = None,
                     log: Path | None = None) -> Simulation:
    """Start SUMO for ``config`` (its .sumocfg if any); inserted platoons with a car-following
    model other than Krauss get their vehicle types (one per group) from an additional
    file."""
    s, road = config.simulation, config.road
    extra = list(s.sumo_options)
    if s.traffic_lights == "off" and "--tls.all-off" not in extra:
        extra += ["--tls.all-off", "true"]
    if (config.platoon.source == "insert" and config.platoon.emergency_insert
            and not road.sumocfg and "--emergency-insert" not in extra):
        extra += ["--emergency-insert", "true"]
    if config.platoon.source == "insert" and config.platoon.car_following != "Krauss":
        files = additional_files(road.sumocfg) + [platoon_type_file(groups or [config])]
        extra += ["--additional-files", ",".join(files)]
    return Simulation(road.net, s.step, s.seed, s.lateral_resolution,
                      sumocfg=road.sumocfg or None, gui=s.gui, extra=extra, log=log)


def platoon_type_file(groups: list[Config]) -> str:
    """A SUMO additional file defining the platoons' vehicle types, one per group (its
    car-following model, time gap, size, speed and class); returns its path (in a temporary
    folder)."""
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="latcosim_"))
    file = folder / "platoon_type.add.xml"
    types = []
    for k, config in enumerate(groups):
        p, pc = config.vehicle, config.platoon
        vehicle_class = config.simulation.vehicle_class or "passenger"
        types.append(
            f'    <vType id="{type_id(k)}" carFollowModel="{pc.car_following}" '
            f'tau="{pc.time_gap}" length="{p.length}" width="{p.width}" maxSpeed="{pc.speed}" '
            f'sigma="{config.simulation.sigma}" vClass="{vehicle_class}"/>')
    file.write_text("<additional>\n" + "\n".join(types) + "\n</additional>\n")
    return str(file)


def additional_files(sumocfg: str) -> list[str]:
    """The additional files a .sumocfg names (absolute), so that ours can be added to them."""
    if not sumocfg:
        return []
    from xml.etree import ElementTree

    node = ElementTree.parse(sumocfg).getroot().find(".//additional-files")
    if node is None or not node.get("value"):
        return []
    base = Path(sumocfg).parent
    return [str((base / f.strip()).resolve()) for f in node.get("value").split(",") if f.strip()]


def wait_for_platoon(sim: Simulation, config: Config) -> list[str]:
    """Run the scenario until the platoon's vehicles are all on the road; their ids in
    departure order (leader first)."""
    pc, limit = config.platoon, config.simulation.max_time or 3600.0
    if pc.source == "type" and pc.vehicle_type not in sim.vehicle_types():
        known = ", ".join(sorted(t for t in sim.vehicle_types() if not t.startswith("DEFAULT")))
        raise LatcosimError(f"vehicle type '{pc.vehicle_type}' is not in the scenario "
                            f"(types: {known or 'none'}): fix platoon.vehicle_type")
    chosen: list[str] = list(pc.ids)
    while True:
        present = sim.present()
        if pc.source == "type":
            for vid in sim.departed():
                if len(chosen) < pc.vehicles and sim.type_of(vid) == pc.vehicle_type:
                    chosen.append(vid)
        if len(chosen) == pc.vehicles and all(v in present for v in chosen):
            return chosen
        gone = [v for v in chosen if v not in present and v in sim.arrived_so_far]
        if gone:
            raise LatcosimError(f"platoon vehicle {gone[0]} left the scenario before the "
                                "whole platoon was on the road")
        if sim.time() > limit:
            raise LatcosimError(
                f"only {len([v for v in chosen if v in present])} of {pc.vehicles} platoon "
                f"vehicles were on the road by t = {limit:.0f} s: check platoon.vehicle_type "
                "/ platoon.ids and the demand, or raise simulation.max_time")
        sim.step()


def one_lap(route: list[str]) -> list[str]:
    """A route that repeats a lap (``A B C A B C A``) reduced to the lap (``A B C``), so the
    desired path is the circuit; other routes unchanged."""
    for period in range(1, len(route) // 2 + 1):
        if all(route[i] == route[i + period] for i in range(len(route) - period)):
            return route[:period]
    return route


def adopt_platoon(sim: Simulation, config: Config) -> tuple[Config, list[str]]:
    """The desired path of adopted vehicles: the leader's route from the last vehicle's
    edge, on the last vehicle's lane. Returns the config with that route and the ids."""
    ids = wait_for_platoon(sim, config)
    leader_route = list(sim.routes([ids[0]])[0])
    last_edge = sim.route_ahead(ids[-1])[0]
    if last_edge not in leader_route:
        raise LatcosimError(f"platoon vehicle {ids[-1]} is on '{last_edge}', not on the "
                            f"leader's route: the platoon must share one route")
    route = one_lap(leader_route[leader_route.index(last_edge):])
    for vid in ids:
        if sim.route_ahead(vid)[0] not in route:
            raise LatcosimError(f"platoon vehicle {vid} is off the leader's route")
    road = replace(config.road, route=tuple(route), lane=sim.lane_index(ids[-1]))
    return replace(config, road=road), ids


def adopted_state(sim: Simulation, config: Config, path: DesiredPath,
                  ids: list[str]) -> tuple[Platoon, Plan]:
    """Model state of adopted vehicles (leader first: departure or ``platoon.ids`` order)
    from their SUMO poses; on a circuit the arc lengths are unwrapped to decrease."""
    p = config.vehicle
    xf, yf, angle = sim.front_poses(ids)
    psi = np.unwrap(vehicle.yaw_from_sumo(angle))
    x, y = vehicle.centre_of_gravity(xf, yf, psi, p)
    l0 = path.locate(x, y)
    for i in range(1, len(l0)):
        if path.closed:
            while l0[i] >= l0[i - 1]:
                l0[i] -= path.length
        elif l0[i] >= l0[i - 1]:
            raise LatcosimError(f"platoon vehicle {ids[i]} is not behind {ids[i - 1]} on the "
                                "route: list platoon.ids leader first")
    state = np.zeros((len(ids), 5))
    state[:, vehicle.X], state[:, vehicle.Y], state[:, vehicle.PSI] = x, y, psi
    sim.take_over(ids)
    routes = [tuple(sim.route_ahead(v)) for v in ids]
    for vid, own in zip(ids, routes):
        sim.restore_route(vid, list(own[:ROUTE_HORIZON]))
    return (Platoon(ids=list(ids), state=state, l=l0, off_road=np.zeros(len(ids), bool),
                    routes=routes), plan_from(path, l0, p.length))
