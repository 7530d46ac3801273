"""The real-network catalogue: routes that SUMO's router (duarouter from the eclipse-sumo
wheel, fixed seed) finds on five networks of different kinds, each run with latcosim's
quick form only (with ``--no-traffic-lights`` on the game networks, whose lights are red
for 1000 s and more by design).

Used by ``tests/integration/test_router_routes.py`` (assertions) and by
``experiments/real_networks/run_catalogue.py`` (the table in the README). No per-network
tuning: each network has a speed for its kind of road and nothing else.

Routes: ``TRIPS`` random trips between edges the vehicle class may use (Python's
``random.Random(seed)``), routed by duarouter (``--seed``); each route found is cut to its
first edges covering ``ROUTE_LENGTH`` (a part of a fastest route is a fastest route), and the
first ones of each network (in trip order) are the catalogue. They go into a route file, and
each run names its route by ``--route-file FILE --route-id ID``.
"""

from __future__ import annotations

import random
import subprocess
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

SEED = 42
"""Seed of the trips and of duarouter."""

TRIPS = 60
"""Random trips routed per network."""

ROUTE_LENGTH = (300.0, 1000.0)
"""A catalogue route covers at least the first and at most the second length [m] (SUMO lane
lengths) and at least :data:`ROUTE_EDGES` edges, cut from the start of a routed trip."""

ROUTE_EDGES = 3
"""Fewest edges of a catalogue route (so that it crosses junctions)."""


@dataclass(frozen=True)
class Network:
    """A network of the catalogue and how it is driven.

    Attributes
    ----------
    name, kind : str
        Short name and kind of road.
    net : str
        ``sumo:`` path of the ``.net.xml``.
    speed : float
        Platoon speed [m/s] (``--speed``), one per kind of road.
    vehicle_class : str
        SUMO class the trips are routed for (what latcosim picks itself for the route).
    routes : int
        Routes taken (LFP); the first ``ff_routes`` of them also run with FF.
    traffic_lights : bool
        Whether the network's lights run (``False``: ``--no-traffic-lights``). The networks
        of SUMO's game (``tools/game``) hold lights red for 1000-10000 s by design (a bs3d
        light red for 1000 s stalls two routes, and the run says so; see
        ``tests/integration/test_router_routes.py``), so they run with lights off; the
        traffic-light scenario (RiLSA) keeps them.
    """

    name: str
    kind: str
    net: str
    speed: float
    vehicle_class: str = "passenger"
    routes: int = 5
    ff_routes: int = 1
    traffic_lights: bool = False


NETWORKS = (
    Network("A10KW", "motorway with links", "sumo:tools/game/A10KW/osm.net.xml", 25.0,
            routes=6),
    Network("bremen_highway", "highway with ramps", "sumo:tools/game/highway/highway.net.xml",
            25.0),
    Network("spreewaldring", "race track", "sumo:tools/game/racing/spreewaldring.net.xml",
            15.0, vehicle_class="vip"),
    Network("bs3d", "city (Braunschweig)", "sumo:tools/game/bs3d/bs.net.xml", 10.0, routes=6),
    Network("rilsa1", "traffic lights (RiLSA)",
            "sumo:tools/sumolib/scenario/scenarios/RiLSA1/rilsa1.net.xml", 12.0, routes=4,
            traffic_lights=True),
)

VEHICLES = 3
"""Platoon size of every run (``--vehicles``)."""


@dataclass(frozen=True)
class Route:
    """One catalogue route: its network, id in the route file, edges and SUMO length [m]."""

    network: Network
    id: str
    edges: tuple[str, ...]
    length: float


def sumo_path(path: str) -> Path:
    """A ``sumo:`` path resolved in the installed SUMO."""
    from latcosim.config.run_config import resolve_path

    return Path(resolve_path(path, Path.cwd()))


def _trips(net, network: Network, rng: random.Random) -> list[tuple[str, str]]:
    edges = sorted(e.getID() for e in net.getEdges()
                   if e.getFunction() != "internal" and e.allows(network.vehicle_class))
    pairs = []
    while len(pairs) < TRIPS:
        a, b = rng.sample(edges, 2)
        pairs.append((a, b))
    return pairs


def routes(network: Network, folder: Path) -> tuple[Path, list[Route]]:
    """The network's catalogue routes and the route file holding them (written into
    ``folder``): duarouter's routes of seeded random trips, cut to ``ROUTE_LENGTH``."""
    import sumolib

    net_file = sumo_path(network.net)
    net = sumolib.net.readNet(str(net_file))
    rng = random.Random(f"{SEED}-{network.name}")
    trips = folder / f"{network.name}.trips.xml"
    rows = [f'<vType id="car" vClass="{network.vehicle_class}"/>']
    rows += [f'<trip id="{network.name}_{k}" type="car" depart="{k}" from="{a}" to="{b}"/>'
             for k, (a, b) in enumerate(_trips(net, network, rng))]
    trips.write_text("<routes>\n" + "\n".join(rows) + "\n</routes>\n")
    routed = folder / f"{network.name}.routed.rou.xml"
    subprocess.run(
        [sumolib.checkBinary("duarouter"), "-n", str(net_file), "--route-files", str(trips),
         "-o", str(routed), "--seed", str(SEED), "--ignore-errors", "true",
         "--no-warnings", "true", "--no-step-log", "true", "--write-trips.geo", "false"],
        check=True, capture_output=True)
    found: list[Route] = []
    for vehicle in ElementTree.parse(routed).getroot().iter("vehicle"):
        route = vehicle.find("route")
        if route is None:
            continue
        edges, length = [], 0.0
        for e in route.get("edges").split():
            if length >= ROUTE_LENGTH[0] and len(edges) >= ROUTE_EDGES:
                break
            edges.append(e)
            length += net.getEdge(e).getLength()
        fits = (ROUTE_LENGTH[0] <= length <= ROUTE_LENGTH[1] and len(edges) >= ROUTE_EDGES
                and all(tuple(edges) != r.edges for r in found))
        if fits:
            found.append(Route(network, vehicle.get("id"), tuple(edges), length))
        if len(found) == network.routes:
            break
    file = folder / f"{network.name}.rou.xml"
    file.write_text("<routes>\n" + "\n".join(
        f'    <route id="{r.id}" edges="{" ".join(r.edges)}"/>' for r in found) + "\n</routes>\n")
    return file, found


def command(route: Route, route_file: Path, strategy: str, out: Path,
            traffic_lights: bool | None = None) -> list[str]:
    """The quick-form arguments of a run (after ``latcosim``); ``traffic_lights`` overrides
    the network's :attr:`Network.traffic_lights`."""
    lights = route.network.traffic_lights if traffic_lights is None else traffic_lights
    return ["run", "--net", route.network.net, "--route-file", str(route_file),
            "--route-id", route.id, "--strategy", strategy, "--vehicles", str(VEHICLES),
            "--speed", f"{route.network.speed:g}", "--out", str(out), "--quiet"] \
        + ([] if lights else ["--no-traffic-lights"])
