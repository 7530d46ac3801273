"""Lanes of a route: the lane sequence a vehicle class can drive along a list of edges.

SUMO knows which lanes continue a route: its connections (lane to lane, through the
junction-internal lanes) and the vehicle classes each lane and connection allows. The plan
here uses only that knowledge (sumolib's reading of the network), no notion of its own:

* a lane may be used if it allows the vehicle class; a junction may be crossed on a
  connection that the class may use (its lanes and its internal lanes allow it);
* within an edge the path may change lanes, across lanes that all allow the class, at most
  once per edge (crossing one or more lanes), and never inside a junction;
* among the lane sequences that drive the route, the plan takes the one of least cost:
  every lane change costs as much as :data:`CHANGE_COST` metres driven one lane away from
  the preferred lane (``road.lane``: an index, or ``"right"`` / ``"left"``, the outermost
  lane allowing the class), and every metre driven ``k`` lanes away from it costs ``k``;
  a change compressed below its full length costs :data:`COMPRESSED_COST` more.

Placement rule of a change (documented in the README): it crosses ``n`` lanes over
``n * max(LANE_CHANGE_TIME * v, LANE_CHANGE_MINIMUM)`` metres, ``v`` the platoon's speed
capped by the edge's speed limit, starting :data:`EDGE_MARGIN` after the start of its edge
(as early as the lane allows: right after the junction). Where the edge is shorter (OSM
networks have lanes that appear on edges a few metres long), the change is compressed to the
edge (less a margin of 10 % of its length at each end) and marked ``compressed``: such a
change is a lateral step that the desired path's smoothing rounds, leaving the lane centres
there; the plan avoids it wherever another sequence drives the route.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from latcosim.exceptions import NetworkError
from latcosim.road.network import LaneChange

LANE_CHANGE_TIME = 4.0
"""Duration of a lane change per lane crossed at the planned speed [s]: the quintic blend's
peak lateral acceleration is then 5.77 * 3.2 m / (4 s)^2 = 1.15 m/s^2 at any speed."""

LANE_CHANGE_MINIMUM = 20.0
"""Shortest full-length lane change per lane crossed [m] (slow speeds)."""

EDGE_MARGIN = 1.0
"""Distance of a lane change from the ends of its edge [m]."""

CHANGE_COST = 200.0
"""Cost of one lane change, in metres driven one lane away from the preferred lane."""

COMPRESSED_COST = 10000.0
"""Extra cost of a lane change shorter than its full length [m-equivalents]."""


@dataclass(frozen=True)
class LanePlan:
    """A lane sequence along a route.

    Attributes
    ----------
    edges : tuple of str
        The route's edges.
    lanes : tuple of (int, int)
        ``(entry lane, exit lane)`` index on every edge.
    changes : tuple of LaneChange
        The lane changes, in driving order (``edge``, ``pos``, ``length``, ``to_lane``).
    closed : bool
        The last edge's exit lane connects to the first edge's entry lane (a circuit).
    compressed : tuple of str
        Edges whose change is shorter than its full length (short edges).
    """

    edges: tuple[str, ...]
    lanes: tuple[tuple[int, int], ...]
    changes: tuple[LaneChange, ...]
    closed: bool
    compressed: tuple[str, ...] = ()

    @property
    def start_lane(self) -> int:
        """Lane index at the start of the route."""
        return self.lanes[0][0]

    @property
    def entries(self) -> tuple[int, ...]:
        """Entry lane on every edge."""
        return tuple(entry for entry, _ in self.lanes)


def parse_lane(value) -> int | str:
    """``road.lane`` checked: a non-negative index, or ``"right"`` / ``"left"``."""
    if isinstance(value, str):
        if value not in ("right", "left"):
            raise ValueError(f"road.lane must be a lane index, 'right' or 'left', got '{value}'")
        return value
    if value < 0:
        raise ValueError(f"road.lane must not be negative, got {value}")
    return value


def _allowed(lane, vehicle_class: str | None) -> bool:
    return vehicle_class is None or lane.allows(vehicle_class)


def _connection_usable(net, connection, vehicle_class: str | None) -> bool:
    """The class may drive this connection: its lanes and its internal lanes allow it."""
    if vehicle_class is None:
        return True
    if not (connection.allows(vehicle_class) and connection.getFromLane().allows(vehicle_class)
            and connection.getToLane().allows(vehicle_class)):
        return False
    via = connection.getViaLaneID()
    seen = 0
    while via and seen < 8:
        lane = net.getLane(via)
        if not lane.allows(vehicle_class):
            return False
        nxt = [c for c in lane.getOutgoing() if c.getViaLaneID()]
        via = nxt[0].getViaLaneID() if nxt else ""
        seen += 1
    return True


def connections(net, edge, next_edge, vehicle_class: str | None) -> dict[int, list[int]]:
    """Lanes of ``next_edge`` each lane of ``edge`` connects to, for the vehicle class."""
    out: dict[int, list[int]] = {}
    for c in edge.getOutgoing().get(next_edge, []):
        if _connection_usable(net, c, vehicle_class):
            out.setdefault(c.getFromLane().getIndex(), []).append(c.getToLane().getIndex())
    return out


def change_length(lanes_crossed: int, speed: float) -> float:
    """Full length [m] of a lane change crossing ``lanes_crossed`` lanes at ``speed`` [m/s]."""
    return lanes_crossed * max(LANE_CHANGE_TIME * speed, LANE_CHANGE_MINIMUM)


def _preferred(preference: int | str, allowed: list[int], count: int) -> int:
    if preference == "right":
        return min(allowed)
    if preference == "left":
        return max(allowed)
    return min(int(preference), count - 1)


class _Edge:
    """What the plan needs of one route edge."""

    def __init__(self, edge, vehicle_class: str | None, preference, speed: float):
        lanes = edge.getLanes()
        self.id = edge.getID()
        self.count = len(lanes)
        self.allowed = [i for i, ln in enumerate(lanes) if _allowed(ln, vehicle_class)]
        self.length = lanes[0].getLength()
        self.speed = min(speed, edge.getSpeed()) if edge.getSpeed() > 0 else speed
        self.preferred = (_preferred(preference, self.allowed, self.count)
                          if self.allowed else 0)

    def change(self, entry: int, exit_: int):
        """``(LaneChange, compressed)`` from ``entry`` to ``exit_`` on this edge, or None if
        the lanes between are not all allowed."""
        if entry == exit_:
            return None
        low, high = sorted((entry, exit_))
        if any(i not in self.allowed for i in range(low, high + 1)):
            return None
        n = high - low
        full = change_length(n, self.speed)
        if full <= self.length - 2.0 * EDGE_MARGIN:
            return LaneChange(edge=self.id, pos=EDGE_MARGIN, length=full, to_lane=exit_), False
        margin = min(EDGE_MARGIN, 0.1 * self.length)
        return (LaneChange(edge=self.id, pos=margin, length=self.length - 2.0 * margin,
                           to_lane=exit_), True)

    def cost(self, entry: int, exit_: int, compressed: bool | None) -> float:
        """Cost of driving the edge from ``entry`` to ``exit_`` (``compressed`` None: no
        change)."""
        if compressed is None:
            return abs(entry - self.preferred) * self.length
        return (CHANGE_COST + (COMPRESSED_COST if compressed else 0.0)
                + abs(exit_ - self.preferred) * self.length)


def plan_lanes(net, edges: list[str], preference: int | str = 0,
               vehicle_class: str | None = "passenger", speed: float = 10.0,
               closed: bool | None = None) -> LanePlan:
    """The least-cost lane sequence along ``edges`` (see the module docstring).

    ``closed`` None: a circuit if the last edge connects back to the first one on the start
    lane, else open; True demands the circuit.

    Raises
    ------
    NetworkError
        For an unknown edge, a route edge with no lane for the class, or a route that no
        lane sequence drives (naming the edge pair and the lanes tried).
    """
    known = {e.getID() for e in net.getEdges()}
    for e in edges:
        if e not in known:
            raise NetworkError(f"route edge '{e}' is not in the network (check the edge ids)")
    if not edges:
        raise NetworkError("the route has no edges")
    first = net.getEdge(edges[0])
    if isinstance(preference, int) and preference >= first.getLaneNumber():
        raise NetworkError(
            f"edge '{edges[0]}' has no lane {preference} (it has {first.getLaneNumber()} lanes):"
            f" give road.lane (--lane) 0..{first.getLaneNumber() - 1}, right or left")
    info = [_Edge(net.getEdge(e), vehicle_class, preference, speed) for e in edges]
    for edge in info:
        if not edge.allowed:
            raise NetworkError(
                f"no lane of edge '{edge.id}' allows {vehicle_class} vehicles: choose another "
                "route or set simulation.vehicle_class")
    links = [connections(net, net.getEdge(a), net.getEdge(b), vehicle_class)
             for a, b in itertools.pairwise(edges)]
    _check_reachable(info, links, vehicle_class)
    closing = (connections(net, net.getEdge(edges[-1]), net.getEdge(edges[0]), vehicle_class)
               if len(edges) > 1 and closed is not False else {})
    best = None
    if closing:
        for start in info[0].allowed:
            found = _solve(info, links, lambda lane, s=start: s in closing.get(lane, []),
                           start)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
    if best is None:
        if closed:
            raise NetworkError(f"route is not a circuit for {vehicle_class}: no lane of "
                               f"'{edges[-1]}' connects back to '{edges[0]}'")
        best = _solve(info, links, lambda lane: True, None)
        is_closed = False
    else:
        is_closed = True
    _, lanes, changes, compressed = best
    return LanePlan(edges=tuple(edges), lanes=tuple(lanes), changes=tuple(changes),
                    closed=is_closed, compressed=tuple(compressed))


def _options(edge: _Edge, entry: int):
    """``(exit lane, change or None, compressed or None)`` for every exit from ``entry``."""
    yield entry, None, None
    for exit_ in edge.allowed:
        found = edge.change(entry, exit_)
        if found is not None:
            yield exit_, found[0], found[1]


def _solve(info: list[_Edge], links, final, start: int | None):
    """Least-cost plan by dynamic programming backwards over the edges: ``(cost, lanes,
    changes, compressed edges)`` or None. ``final(exit lane)`` says whether an exit lane of
    the last edge may end the route; ``start`` fixes the entry lane of the first edge."""
    k_last = len(info) - 1
    # best[k][entry] = (cost to the end, exit lane, change, compressed, next entry)
    best: list[dict] = [{} for _ in info]
    for k in range(k_last, -1, -1):
        edge = info[k]
        for entry in edge.allowed:
            choice = None
            for exit_, change, compressed in _options(edge, entry):
                cost = edge.cost(entry, exit_, compressed)
                if k == k_last:
                    if not final(exit_):
                        continue
                    candidates = [(cost, None)]
                else:
                    candidates = [(cost + best[k + 1][to][0], to)
                                  for to in links[k].get(exit_, []) if to in best[k + 1]]
                for total, to in candidates:
                    if choice is None or total < choice[0]:
                        choice = (total, exit_, change, compressed, to)
            if choice is not None:
                best[k][entry] = choice
    entries = [start] if start is not None else info[0].allowed
    entries = [e for e in entries if e in best[0]]
    if not entries:
        return None
    entry = min(entries, key=lambda e: best[0][e][0])
    total = best[0][entry][0]
    lanes, changes, compressed = [], [], []
    for k in range(len(info)):
        _, exit_, change, squeezed, to = best[k][entry]
        lanes.append((entry, exit_))
        if change is not None:
            changes.append(change)
            if squeezed:
                compressed.append(info[k].id)
        entry = to
    return total, lanes, changes, compressed


def _check_reachable(info: list[_Edge], links, vehicle_class: str | None) -> None:
    """Raise naming the first edge pair that no lane sequence crosses."""
    entries = set(info[0].allowed)
    for k in range(len(info) - 1):
        edge = info[k]
        tried = sorted({exit_ for e in entries for exit_, _, _ in _options(edge, e)})
        entries = {to for lane in tried for to in links[k].get(lane, [])
                   if to in info[k + 1].allowed}
        if not entries:
            linked = sorted(links[k])
            shown = ", ".join(map(str, tried))
            if linked:
                why = (f"only lane{'s' if len(linked) > 1 else ''} "
                       f"{', '.join(map(str, linked))} of '{edge.id}' connect"
                       f"{'' if len(linked) > 1 else 's'} to it, and the lanes between do not "
                       f"allow {vehicle_class}")
            else:
                why = f"'{edge.id}' has no connection to it usable by {vehicle_class}"
            raise NetworkError(
                f"no lane sequence drives the route from '{edge.id}' to '{info[k + 1].id}' "
                f"for {vehicle_class} (lanes tried on '{edge.id}': {shown}; {why}): fix the "
                "route or give road.lane_changes")
