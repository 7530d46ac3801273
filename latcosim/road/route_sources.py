"""Where a route's edges come from: a SUMO route file, or SUMO's router between two edges.

A route is given as its edges (``road.route``), as a route or vehicle id in a SUMO route file
(``road.route_file`` + ``road.route_id``: a ``<route>``, a ``<vehicle>`` or ``<flow>`` with its
own route or a route reference, a ``<trip>`` routed from its ``from``/``to``/``via``), or as
``road.from_edge`` + ``road.to_edge``, routed by sumolib's router (the fastest route for the
vehicle class, through connections the class may use, as duarouter's default does).
"""

from __future__ import annotations

import itertools
from pathlib import Path

from latcosim.exceptions import NetworkError


def route_between(net, from_edge: str, to_edge: str, vehicle_class: str | None,
                  via: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The fastest route ``from_edge`` -> ``via`` ... -> ``to_edge`` for the vehicle class
    (sumolib's Dijkstra on travel time at the speed limits)."""
    stops = [from_edge, *via, to_edge]
    for e in stops:
        if not net.hasEdge(e):
            raise NetworkError(f"edge '{e}' is not in the network (check the edge ids)")
    edges: list[str] = []
    for a, b in itertools.pairwise(stops):
        found, _ = net.getOptimalPath(net.getEdge(a), net.getEdge(b), fastest=True,
                                      vClass=vehicle_class)
        if not found:
            raise NetworkError(f"SUMO's router finds no route from '{a}' to '{b}' for "
                               f"{vehicle_class} vehicles: choose other edges or set "
                               "simulation.vehicle_class")
        ids = [e.getID() for e in found]
        edges += ids[1:] if edges else ids
    return tuple(edges)


def route_from_file(path: Path, route_id: str, net=None,
                    vehicle_class: str | None = None) -> tuple[str, ...]:
    """The edges of route or vehicle ``route_id`` in a SUMO route file (``net`` is needed
    only for a trip, which is routed)."""
    from xml.etree import ElementTree

    path = Path(path)
    if not path.is_file():
        raise NetworkError(f"route file not found: {path}")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise NetworkError(f"malformed route file {path}: {exc}") from None
    routes = {r.get("id"): r.get("edges", "").split() for r in root.iter("route") if r.get("id")}
    for node in root:
        if node.get("id") != route_id:
            continue
        if node.tag == "route":
            return tuple(routes[route_id])
        if node.tag in ("vehicle", "flow", "trip"):
            edges = _own_route(node, routes)
            if edges:
                return tuple(edges)
            if node.get("from") and node.get("to"):
                if net is None:
                    raise NetworkError(f"trip '{route_id}' needs the network to be routed")
                via = tuple(node.get("via", "").split())
                return route_between(net, node.get("from"), node.get("to"), vehicle_class, via)
            raise NetworkError(f"{node.tag} '{route_id}' in {path} has no route and no "
                               "from/to edges")
        if node.tag == "routeDistribution":
            members = list(node.iter("route"))
            if members:
                return tuple(_edges_of(members[0], routes))
    if route_id in routes:
        return tuple(routes[route_id])
    ids = [n.get("id") for n in root if n.tag in ("route", "vehicle", "flow", "trip")
           and n.get("id")]
    shown = ", ".join(ids[:5]) + (f" ... ({len(ids)} in all)" if len(ids) > 5 else "")
    raise NetworkError(f"no route or vehicle '{route_id}' in {path} (ids: {shown or 'none'}): "
                       "fix road.route_id / --route-id")


def _edges_of(route, routes: dict) -> list[str]:
    if route.get("edges"):
        return route.get("edges").split()
    return routes.get(route.get("refId", ""), [])


def _own_route(node, routes: dict) -> list[str]:
    """A vehicle's or flow's route: a child ``<route>``, the chosen route of a child
    ``<routeDistribution>`` (its ``last`` attribute), or a ``route`` reference."""
    child = node.find("route")
    if child is not None:
        return _edges_of(child, routes)
    distribution = node.find("routeDistribution")
    if distribution is not None:
        members = distribution.findall("route")
        if members:
            chosen = int(distribution.get("last", "0"))
            return _edges_of(members[min(chosen, len(members) - 1)], routes)
    if node.get("route"):
        if node.get("route") not in routes:
            raise NetworkError(f"{node.tag} '{node.get('id')}' refers to route "
                               f"'{node.get('route')}', which the file does not define")
        return routes[node.get("route")]
    return []
