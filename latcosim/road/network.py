"""Reading SUMO networks (sumolib) and turning a route into the polyline of a desired path.

Only file reading lives here; the running simulation is reached through :mod:`latcosim.cosim.sumo`.
Positions are in SUMO's network frame [m]. SUMO lane positions are in units of the lane's
``length``, which may differ from the length of its drawn shape; they are rescaled here.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latcosim.exceptions import NetworkError
from latcosim.road.geometry import polyline_length


@dataclass(frozen=True)
class LaneChange:
    """A lane change of the desired path, placed by ``edge`` and ``pos`` or by ``at``.

    Attributes
    ----------
    edge : str
        Edge on which the change happens.
    pos : float
        Lane position where the change starts [m, SUMO lane-length units].
    length : float
        Length of the change along the edge [m], (0, 10000].
    to_lane : int
        Lane index after the change.
    at : float or None
        Alternatively, where the change starts as a distance along the route [m] (SUMO
        lengths of the lanes driven, internal lanes included); ``edge`` and ``pos`` are then
        derived from it.
    """

    edge: str = ""
    pos: float = 0.0
    length: float = 0.0
    to_lane: int = -1
    at: float | None = None


@dataclass(frozen=True)
class RoutePolyline:
    """Raw polyline of the desired path along a route, before smoothing.

    Attributes
    ----------
    x, y : ndarray
        Vertices [m].
    closed : bool
        The route's last edge leads back to its first edge on the same lane (a circuit).
    """

    x: np.ndarray
    y: np.ndarray
    closed: bool
    changes: tuple[dict, ...] = ()
    """Every lane change: ``edge``, ``pos``, ``length``, ``from_lane``, ``to_lane`` and the
    network points of its start and end (``x_start, y_start, x_end, y_end``) [m]."""


def read_network(path: Path):
    """Read a ``.net.xml`` with junction-internal lanes; raise :class:`NetworkError` if unusable.

    The last networks read are kept (by path and modification time): a run reads its network
    for the route, the vehicle class and the desired path. Callers must not modify it."""
    path = Path(path)
    if not path.is_file():
        raise NetworkError(f"network file not found: {path} (give the path to a SUMO .net.xml)")
    return _read_network(str(path.resolve()), path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=2)
def _read_network(path: str, modified: int):
    import sumolib

    try:
        return sumolib.net.readNet(path, withInternal=True)
    except Exception as exc:  # noqa: BLE001 - sumolib raises xml.sax and attribute errors of many kinds
        raise NetworkError(f"cannot read SUMO network {path}: {exc}".splitlines()[0]) from None


def net_of_sumocfg(path: Path) -> Path:
    """The network file named by a ``.sumocfg`` (``<net-file value=...>``), resolved against it."""
    from xml.etree import ElementTree

    path = Path(path)
    if not path.is_file():
        raise NetworkError(f"SUMO configuration not found: {path}")
    try:
        node = ElementTree.parse(path).getroot().find(".//net-file")
    except ElementTree.ParseError as exc:
        raise NetworkError(f"malformed SUMO configuration {path}: {exc}") from None
    if node is None or not node.get("value"):
        raise NetworkError(f"{path} names no net-file: add one or give road.net")
    return (path.parent / node.get("value").split(",")[0]).resolve()


def _point_at(shape: np.ndarray, fraction: float) -> np.ndarray:
    """Point at ``fraction`` (0..1) of the drawn length of a polyline ``shape`` (k x 2)."""
    s = polyline_length(shape[:, 0], shape[:, 1])
    target = np.clip(fraction, 0.0, 1.0) * s[-1]
    return np.array([np.interp(target, s, shape[:, 0]), np.interp(target, s, shape[:, 1])])


def _smoothstep(sigma: np.ndarray) -> np.ndarray:
    """Quintic blend 0 -> 1 with zero slope and curvature at both ends."""
    sigma = np.clip(sigma, 0.0, 1.0)
    return sigma**3 * (10.0 - 15.0 * sigma + 6.0 * sigma**2)


def _edge_points(edge, lane: int, changes: list[LaneChange], spacing: float):
    """Vertices along one edge on ``lane``, blending lanes inside lane changes.

    Returns ``(points, lane_at_end)``.
    """
    lanes = edge.getLanes()
    shapes = [np.asarray(ln.getShape(), float) for ln in lanes]
    length = lanes[lane].getLength()
    changes = sorted(changes, key=lambda c: c.pos)
    n = max(int(np.ceil(length / spacing)), 1)
    pos = np.linspace(0.0, length, n + 1)
    points = []
    current = lane
    for p in pos:
        active = current
        blend = None
        for change in changes:
            if change.pos <= p <= change.pos + change.length:
                blend = (change, float(_smoothstep((p - change.pos) / change.length)))
            elif p > change.pos + change.length:
                active = change.to_lane
        frac = p / length
        if blend is None:
            points.append(_point_at(shapes[active], frac))
        else:
            change, w = blend
            start_lane = active
            a = _point_at(shapes[start_lane], frac)
            b = _point_at(shapes[change.to_lane], frac)
            points.append((1.0 - w) * a + w * b)
    for change in changes:
        current = change.to_lane
    return np.array(points), current


def _change_points(edge, lane: int, changes: list[LaneChange]) -> list[dict]:
    """Start and end points of the lane changes on one edge entered on ``lane``."""
    lanes = edge.getLanes()
    length = lanes[lane].getLength()
    out = []
    for change in sorted(changes, key=lambda c: c.pos):
        start = _point_at(np.asarray(lanes[lane].getShape(), float), change.pos / length)
        end = _point_at(np.asarray(lanes[change.to_lane].getShape(), float),
                        (change.pos + change.length) / length)
        out.append({"edge": edge.getID(), "pos": change.pos, "length": change.length,
                    "from_lane": lane, "to_lane": change.to_lane,
                    "x_start": float(start[0]), "y_start": float(start[1]),
                    "x_end": float(end[0]), "y_end": float(end[1])})
        lane = change.to_lane
    return out


def _place(net, edges: list[str], change: LaneChange) -> LaneChange:
    """Turn a lane change given by distance ``at`` along the route into ``edge`` and ``pos``
    (distances from the lengths of lane 0 and of the internal lanes between edges)."""
    from dataclasses import replace

    start = 0.0
    for k, edge_id in enumerate(edges):
        edge = net.getEdge(edge_id)
        length = edge.getLanes()[0].getLength()
        if change.at < start + length:
            return replace(change, edge=edge_id, pos=max(change.at - start, 0.0), at=None)
        start += length
        if k + 1 < len(edges):
            conn = _connection(edge, net.getEdge(edges[k + 1]), 0)
            via = conn.getViaLaneID() if conn is not None else ""
            start += net.getLane(via).getLength() if via else 0.0
    raise NetworkError(f"lane change at {change.at} m lies beyond the route ({start:.0f} m)")


def _connection(edge, next_edge, lane: int, to_lane: int | None = None):
    """The connection from ``lane`` of ``edge`` to ``next_edge``: to lane ``to_lane`` if
    given, else keeping the lane index if possible."""
    options = [c for c in edge.getOutgoing().get(next_edge, []) if c.getFromLane().getIndex() == lane]
    if to_lane is not None:
        options = [c for c in options if c.getToLane().getIndex() == to_lane]
    if not options:
        return None
    same = [c for c in options if c.getToLane().getIndex() == lane]
    return (same or options)[0]


def _via_points(net, connection) -> list[np.ndarray]:
    """Shapes of the junction-internal lanes of a connection (following split internal lanes)."""
    shapes = []
    via = connection.getViaLaneID()
    seen = 0
    while via and seen < 8:
        lane = net.getLane(via)
        shapes.append(np.asarray(lane.getShape(), float))
        nxt = [c for c in lane.getOutgoing() if c.getViaLaneID()]
        via = nxt[0].getViaLaneID() if nxt else ""
        seen += 1
    return shapes


def route_polyline(
    net,
    edges: list[str],
    lane: int,
    lane_changes: list[LaneChange],
    spacing: float = 1.0,
    vehicle_class: str | None = None,
    entries: tuple[int, ...] | None = None,
) -> RoutePolyline:
    """Polyline of the desired path along ``edges``, starting on ``lane``.

    The path follows lane centres, through junction-internal lanes, and blends between lane
    centres inside the given lane changes (quintic lateral profile). ``entries`` (a
    :class:`latcosim.road.lanes.LanePlan`'s) gives the lane each edge is entered on, so each
    junction is crossed on the planned connection; otherwise the lane index is kept where
    a connection allows it.

    Raises
    ------
    NetworkError
        For an unknown edge, a lane index the edge lacks, or consecutive edges that are not
        connected from the current lane.
    """
    known = {e.getID() for e in net.getEdges()}
    for e in edges:
        if e not in known:
            raise NetworkError(f"route edge '{e}' is not in the network (check the edge ids)")
    lane_changes = [_place(net, edges, c) if c.at is not None else c for c in lane_changes]
    for change in lane_changes:
        if change.edge not in edges:
            raise NetworkError(f"lane change on edge '{change.edge}' which is not on the route")
        if not 0.0 < change.length <= 10000.0:
            raise NetworkError(f"lane change on '{change.edge}' needs a length in (0, 10000] m, "
                               f"got {change.length!r}")
    parts: list[np.ndarray] = []
    described: list[dict] = []
    current = lane
    for k, edge_id in enumerate(edges):
        edge = net.getEdge(edge_id)
        if not 0 <= current < edge.getLaneNumber():
            raise NetworkError(
                f"edge '{edge_id}' has no lane {current} (it has {edge.getLaneNumber()} lanes)"
            )
        if vehicle_class and not edge.getLanes()[current].allows(vehicle_class):
            raise NetworkError(
                f"lane {current} of edge '{edge_id}' does not allow {vehicle_class} vehicles: "
                "choose another road.lane or set simulation.vehicle_class")
        changes = [c for c in lane_changes if c.edge == edge_id]
        for c in changes:
            if not 0 <= c.to_lane < edge.getLaneNumber():
                raise NetworkError(f"lane change to lane {c.to_lane} on '{edge_id}': no such lane")
        described += _change_points(edge, current, changes)
        points, current = _edge_points(edge, current, changes, spacing)
        parts.append(points)
        if k + 1 < len(edges):
            nxt = net.getEdge(edges[k + 1])
            conn = _connection(edge, nxt, current, entries[k + 1] if entries else None)
            if conn is None:
                raise NetworkError(
                    f"route is disconnected: no connection from '{edge_id}' lane {current} "
                    f"to '{edges[k + 1]}' (fix the edge order or add a lane change)"
                )
            parts.extend(_via_points(net, conn))
            current = conn.getToLane().getIndex()
    last, first = net.getEdge(edges[-1]), net.getEdge(edges[0])
    closing = _connection(last, first, current, lane if entries else None)
    closed = closing is not None and closing.getToLane().getIndex() == lane and len(edges) > 1
    if closed:
        parts.extend(_via_points(net, closing))
    xy = np.vstack(parts)
    return RoutePolyline(x=xy[:, 0], y=xy[:, 1], closed=closed, changes=tuple(described))
