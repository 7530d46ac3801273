"""Tests of latcosim.cosim.routes: the moving route horizon a platoon vehicle carries in SUMO.

No SUMO: a stand-in records what ``keep_routes`` reads and writes and plays SUMO's part the
way libsumo 1.28 does it (seen in ``tests/integration/test_route_horizon.py``): ``setRoute``
must start at the current edge and SUMO keeps the edges already passed in front of it (the
route index stays); a vehicle advances along its SUMO route; a pose matched to the route
finds the *first* pass of its edge in it, so on a circuit the index jumps back a lap once
the route holds an edge twice; a pose matched to the nearest lane off the route makes that
edge the whole route. The expectation is written from the vehicle's true place on its
planned route, kept by the test, not by ``keep_routes``.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.cosim.platoon import Platoon
from latcosim.cosim.routes import ROUTE_HORIZON, keep_routes

LAP = ("a", "b", "c", "d", "e")
LAPS = 4


class Roads:
    """SUMO's routes for some vehicles: ``route[v]`` and ``index[v]`` as libsumo keeps them."""

    def __init__(self, routes: dict[str, list[str]]):
        self.route = {v: list(r) for v, r in routes.items()}
        self.index = dict.fromkeys(routes, 0)
        self.refuse: set[str] = set()
        self.writes: list[tuple[str, list[str]]] = []

    # What keep_routes calls.
    def routes(self, ids):
        return [tuple(self.route[v]) for v in ids]

    def route_index(self, vid):
        return self.index[vid]

    def restore_route(self, vid, edges):
        if vid in self.refuse or edges[0] != self.route[vid][self.index[vid]]:
            return False        # libsumo refuses a route that does not start on the current edge
        self.writes.append((vid, list(edges)))
        self.route[vid] = self.route[vid][:self.index[vid]] + list(edges)
        return True

    # SUMO's own moves.
    def advance(self, vid):
        """The vehicle enters the next edge of its SUMO route (it must have one)."""
        assert self.index[vid] + 1 < len(self.route[vid]), f"{vid} would arrive: route ended"
        self.index[vid] += 1

    def match_on_route(self, vid):
        """A pose matched to the route: SUMO takes the first pass of the current edge."""
        self.index[vid] = self.route[vid].index(self.current(vid))

    def matched_to(self, vid, edge):
        """A pose matched to the nearest lane found it on ``edge``: the first pass of it in
        the route if the route holds it, else SUMO makes that edge the whole route."""
        if edge in self.route[vid]:
            self.index[vid] = self.route[vid].index(edge)
        else:
            self.route[vid], self.index[vid] = [edge], 0

    def ahead(self, vid):
        return self.route[vid][self.index[vid]:]

    def current(self, vid):
        return self.route[vid][self.index[vid]]


def platoon(n: int, start: int = 0) -> tuple[Platoon, Roads]:
    """``n`` vehicles on a circuit of ``LAP`` driven ``LAPS`` times, each starting on edge
    ``start`` of the lap with the horizon SUMO got at insertion."""
    planned = LAP[start:] + LAP * LAPS
    ids = [f"v{i}" for i in range(1, n + 1)]
    p = Platoon(ids=ids, state=np.zeros((n, 5)), l=np.zeros(n), off_road=np.zeros(n, bool),
                routes=[planned] * n)
    return p, Roads({v: list(planned[:ROUTE_HORIZON]) for v in ids})


def test_the_horizon_moves_along_the_planned_route_over_every_lap():
    """Driving four laps edge by edge, each pose matched to the route, with the horizon
    checked twice on every edge: the route ahead in SUMO is always the next
    ``ROUTE_HORIZON`` planned edges from the vehicle's true place (never an edge twice,
    never a lap skipped), the vehicle never runs out of route, and the whole route (passed
    edges included) never holds more than a lap and a horizon: the index jumps back to the
    first pass once a lap, and that one repair a lap is all that is counted."""
    p, roads = platoon(1)
    planned = p.routes[0]
    jumps = 0
    for true in range(len(planned) - 1):
        for _ in range(2):
            keep_routes(roads, p)
            assert roads.current("v1") == planned[true]
            ahead = roads.ahead("v1")
            assert ahead == list(planned[true:true + ROUTE_HORIZON]), (true, ahead)
            assert len(set(ahead)) == len(ahead)
            assert len(roads.route["v1"]) <= len(LAP) + ROUTE_HORIZON - 1
            assert p.indices == [true]
        roads.advance("v1")
        before = roads.index["v1"]
        roads.match_on_route("v1")
        jumps += roads.index["v1"] < before
    assert jumps == LAPS and p.route_repairs == jumps     # one a lap: the planned route drives 4 laps past its start lap
    # One write per edge entered after the first (the horizon moves once per edge): a check
    # on an edge already written for changes nothing.
    assert len(roads.writes) == len(planned) - 2


def test_each_vehicle_keeps_its_own_place():
    """Three vehicles spread over the lap (the leader two edges ahead): each one's horizon
    follows its own place."""
    p, roads = platoon(3)
    roads.advance("v1"), roads.advance("v1"), roads.advance("v2")
    keep_routes(roads, p)
    assert [roads.current(v) for v in p.ids] == ["c", "b", "a"]
    assert p.indices == [2, 1, 0]
    assert roads.ahead("v1") == ["c", "d", "e", "a"]
    assert roads.ahead("v2") == ["b", "c", "d", "e"]
    assert roads.ahead("v3") == ["a", "b", "c", "d"]


def test_a_pose_matched_to_the_edge_behind_costs_no_lap():
    """After the horizon moved onto 'b' of lap 3, a pose written near the start of 'b' is
    matched to the end of 'a' (the edge behind). The planned route goes back from that 'a'
    of the same lap, not from the next lap's 'a' (which would skip a lap of the planned
    route: the vehicle would finish a lap early)."""
    p, roads = platoon(1)
    planned = p.routes[0]
    b_lap3 = [i for i, e in enumerate(planned) if e == "b"][2]
    for _ in range(b_lap3):
        keep_routes(roads, p)
        roads.advance("v1")
    keep_routes(roads, p)
    assert p.indices == [b_lap3]
    roads.matched_to("v1", "a")
    keep_routes(roads, p)
    assert p.indices == [b_lap3 - 1]
    assert roads.ahead("v1") == list(planned[b_lap3 - 1:b_lap3 - 1 + ROUTE_HORIZON])
    # And on again along the same lap.
    roads.advance("v1")
    keep_routes(roads, p)
    assert p.indices == [b_lap3] and roads.current("v1") == "b"
    assert roads.ahead("v1") == list(planned[b_lap3:b_lap3 + ROUTE_HORIZON])


def test_a_route_sumo_changed_is_repaired_and_counted():
    """SUMO rerouted the vehicle on its current edge ('b', then off the plan): the planned
    horizon goes back, and the repair is counted (``meta.route_repairs``)."""
    p, roads = platoon(1)
    roads.advance("v1")
    keep_routes(roads, p)
    assert p.route_repairs == 0
    roads.route["v1"], roads.index["v1"] = ["b", "x", "y"], 0
    keep_routes(roads, p)
    assert p.route_repairs == 1
    assert roads.ahead("v1") == ["b", "c", "d", "e"] and p.indices == [1]


def test_a_route_sumo_replaced_by_a_wrong_edge_is_left_alone_and_a_refusal_keeps_the_place():
    """An edge that is not on the planned route near the vehicle's place gives nothing to
    repair from (the route is left as SUMO has it); a route SUMO refuses leaves the recorded
    place unchanged, so the next check tries again."""
    p, roads = platoon(1)
    keep_routes(roads, p)
    roads.matched_to("v1", "elsewhere")
    keep_routes(roads, p)
    assert roads.route["v1"] == ["elsewhere"] and p.route_repairs == 0 and p.indices == [0]
    p2, roads2 = platoon(1)
    keep_routes(roads2, p2)
    roads2.advance("v1")
    roads2.refuse.add("v1")
    keep_routes(roads2, p2)
    assert p2.indices == [0]
    roads2.refuse.clear()
    keep_routes(roads2, p2)
    assert p2.indices == [1] and roads2.ahead("v1") == ["b", "c", "d", "e"]


@pytest.mark.parametrize("start", [0, 3])
def test_removing_a_member_keeps_the_others_places(start):
    """A member taken out (``Platoon.remove``) takes its place with it: the others' places
    and horizons stay theirs."""
    p, roads = platoon(3, start)
    for _ in range(3):
        roads.advance("v1")
    roads.advance("v2")
    keep_routes(roads, p)
    p.remove(1)
    roads.advance("v1")
    keep_routes(roads, p)
    assert p.indices == [4, 0]
    assert roads.ahead("v1") == list(p.routes[0][4:4 + ROUTE_HORIZON])
    assert roads.ahead("v3") == list(p.routes[1][:ROUTE_HORIZON])
