"""Junction matching with real SUMO: the junction map of a desired path against the
network's internal lanes, and the per-vehicle choice of route matching in a run.

The expectation is plain geometry from sumolib, not latcosim: the internal lanes of the
connections the route takes between each pair of its edges (the chain of via lanes),
sampled every 0.25 m and projected on the path by a nearest-point search near the junction.
Where they cover the path, widened by the last and first 5 m of the normal lanes beside
them and by the 5 m margin on top (``group.junction_map``), is where the map must hold;
more than a metre beyond that (the map's step), it must not.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from latcosim.cosim import group, sumo
from latcosim.cosim import loop as cosim
from latcosim.cosim.formation import start_simulation
from tests.integration.conftest import assert_roster, ids, paper_config


def internal_lanes(net, a: str, b: str) -> list[np.ndarray]:
    """Shapes (n x 2) of the internal lanes of the connections from edge ``a`` to ``b``,
    each via lane followed to its end (left turns are split at their waiting point)."""
    shapes = []
    for connection in net.getEdge(a).getConnections(net.getEdge(b)):
        via = connection.getViaLaneID()
        while via:
            lane = net.getLane(via)
            shapes.append(np.array(lane.getShape(), float))
            nxt = [c.getViaLaneID() for c in lane.getOutgoing() if c.getViaLaneID()]
            via = nxt[0] if nxt else ""
    return shapes


def densify(shape: np.ndarray, step: float = 0.25) -> np.ndarray:
    points = [shape[:1]]
    for p, q in pairwise(shape):
        n = max(1, int(np.ceil(np.hypot(*(q - p)) / step)))
        points.append(p + (q - p) * np.linspace(0.0, 1.0, n + 1)[1:, None])
    return np.concatenate(points)


def junction_spans(net, path, route: list[str]) -> list[tuple[float, float]]:
    """For each junction the route crosses: the arc lengths [m] of the path covered by the
    route's own internal lanes there (points within 0.5 m of the path)."""
    spans = []
    for a, b in pairwise(route):
        end = np.array(net.getEdge(a).getLanes()[0].getShape()[-1])
        l_end = float(path.locate([end[0]], [end[1]])[0])
        grid = np.arange(max(l_end - 10.0, 0.0), min(l_end + 60.0, path.length), 0.05)
        samples = path.at(grid)
        near = []
        for shape in internal_lanes(net, a, b):
            for x, y in densify(shape):
                d = np.hypot(samples.x - x, samples.y - y)
                if d.min() < 0.5:
                    near.append(grid[np.argmin(d)])
        if near:
            spans.append((min(near), max(near)))
    return spans


@pytest.fixture(scope="module")
def urban():
    """The urban tour's desired path, its junction map and the network (internal lanes)."""
    import sumolib

    config = paper_config("urban_lfp")
    path = cosim.build_path(config)
    sim = start_simulation(config)
    try:
        marked = group.junction_map(sim, path)
    finally:
        sim.close()
    net = sumolib.net.readNet(str(config.road.net), withInternal=True)
    return config, path, marked, net


def test_urban_map_is_the_internal_lanes_widened_by_ten_metres(urban):
    config, path, marked, net = urban
    spans = junction_spans(net, path, list(config.road.route))
    assert len(spans) == len(config.road.route) - 1 == 10       # every junction of the tour
    l = np.arange(0.0, path.length, group.JUNCTION_STEP)
    assert len(marked) == len(l)
    margin = 2 * group.JUNCTION_MARGIN     # the lane ends beside, then the margin
    surely = np.zeros(len(l), bool)
    maybe = np.zeros(len(l), bool)
    for lo, hi in spans:
        assert 5.0 < hi - lo < 40.0                  # a turn or a crossing, 9-14 m setbacks
        surely |= (l >= lo - margin + 1.0) & (l <= hi + margin - 1.0)
        maybe |= (l >= lo - margin - 1.0) & (l <= hi + margin + 1.0)
    assert marked[surely].all(), l[surely & ~marked]
    assert not marked[~maybe].any(), l[marked & ~maybe]
    # Each junction is one marked run, 20 m longer than its internal lanes.
    edges = np.diff(np.concatenate(([0], marked.astype(int), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    assert len(starts) == len(spans)
    for (lo, hi), a, b in zip(spans, starts, stops):
        assert (b - a) * group.JUNCTION_STEP == pytest.approx(hi - lo + 2 * margin, abs=2.0)


def test_a_circuit_of_one_road_has_no_junction_to_mark():
    """Every node of the test track carries the one road on (one normal edge in, one out):
    nowhere on the lap is a pose matched to the route, so SUMO's route matching cannot
    misplace a vehicle past a node (the hairpin's exit, tests/integration/test_scenarios.py);
    the urban tour's junctions are all marked (above)."""
    config = paper_config("paper_lfp_12")
    path = cosim.build_path(config)
    sim = start_simulation(config)
    try:
        marked = group.junction_map(sim, path)
        internal = [e for e in sim._sumo.edge.getIDList() if e.startswith(":")]
        crossing = [sim.crosses_roads(e) for e in internal]
    finally:
        sim.close()
    assert path.closed and len(internal) >= 8            # a node per bend or straight
    assert not any(crossing)
    assert not marked.any()


def test_route_matching_near_the_junction_in_a_run(monkeypatch):
    """Two vehicles through the right turn at c2 (b2_c2 -> c2_c1): every pose written within
    3 m of an internal lane of the network is matched to the vehicle's route, every pose
    farther than 11.5 m from all of them (the lane ends beside, the margin, the map's step
    and the front bumper's step ahead) to the nearest lane (nobody is half a lane off the
    path); SUMO keeps each vehicle on the route's edges and the turn's internal lane."""
    import sumolib

    written, roads = [], set()
    move, step = sumo.Simulation.move, sumo.Simulation.step

    def spy_move(self, vehicles, x, y, angle, on_route=False):
        written.append((np.array(x), np.array(y),
                        np.broadcast_to(on_route, (len(vehicles),)).copy()))
        move(self, vehicles, x, y, angle, on_route=on_route)

    def spy_step(self):
        step(self)
        roads.update(self._vehicle.getRoadID(v) for v in self._vehicle.getIDList())

    monkeypatch.setattr(sumo.Simulation, "move", spy_move)
    monkeypatch.setattr(sumo.Simulation, "step", spy_step)
    route = ["b2_c2", "c2_c1"]
    config = paper_config("urban_lfp", "platoon.vehicles=2", f"road.route={route}",
                          "road.path_file=''", "road.lane_changes=[]", "road.lane=0",
                          "platoon.start=5.0", "platoon.speed=12.0",
                          "platoon.max_lateral_acceleration=2.5", "simulation.step=0.02",
                          "output.figures=false")
    result = cosim.run(config, progress=False)
    assert_roster(result, ids(2))
    assert result.meta["route_repairs"] == 0
    assert result.trajectory["e_lat"].abs().max() < 0.5 * 3.2
    net = sumolib.net.readNet(str(config.road.net), withInternal=True)
    turn = {lane.getEdge().getID() for lane in
            [net.getLane(c.getViaLaneID()) for c in
             net.getEdge(route[0]).getConnections(net.getEdge(route[1]))]}
    assert roads <= set(route) | turn, roads
    inner = np.concatenate([densify(np.array(lane.getShape(), float))
                            for e in net.getEdges(withInternal=True) if e.getID().startswith(":")
                            for lane in e.getLanes()])
    x, y, flag = (np.concatenate([w[k] for w in written]) for k in range(3))
    distance = np.min(np.hypot(x[:, None] - inner[None, :, 0], y[:, None] - inner[None, :, 1]),
                      axis=1)
    assert (distance < 3.0).sum() > 200 and (distance > 11.5).sum() > 500
    assert flag[distance < 3.0].all()
    assert not flag[distance > 11.5].any()
