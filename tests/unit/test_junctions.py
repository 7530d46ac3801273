"""Tests of the junction map of a desired path and of the per-vehicle route matching
(``latcosim.cosim.group.junction_map``, ``Group.on_route``), without SUMO.

A stand-in answers ``road_position`` with an internal lane (``:j``) inside given boxes of the
plane and a normal edge elsewhere. The expectation is written from the path's geometry: the
arc lengths whose point is inside a box, widened by the 5 m margin along the path (cyclic
on a circuit, cut at the ends of an open path), by a plain loop over the samples.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from latcosim.cosim.group import JUNCTION_MARGIN, WIDE_FRACTION, Group, junction_map, node_exits
from latcosim.cosim.sumo import RoadPosition
from latcosim.road.path import DesiredPath


class Junctions:
    """``road_position`` of a network whose internal lanes fill the boxes
    ``(x0, x1, y0, y1)``."""

    def __init__(self, *boxes, edge_length: float | None = None):
        self.boxes = boxes
        self.edge_length = edge_length

    crossing = True
    """Whether the junction joins or splits roads (:meth:`Simulation.crosses_roads`)."""

    def road_position(self, x, y):
        inside = any(x0 <= x <= x1 and y0 <= y <= y1 for x0, x1, y0, y1 in self.boxes)
        if inside:
            return RoadPosition(edge=":j_0", lane=0, pos=0.0)
        if self.edge_length is None:   # one long edge: no lane ends nearby
            return RoadPosition(edge="e", lane=0, pos=1e3)
        k = int(x // self.edge_length)
        return RoadPosition(edge=f"e{k}", lane=0, pos=float(x - k * self.edge_length))

    def lane_length(self, edge, lane):
        return 1e4 if self.edge_length is None else self.edge_length

    def crosses_roads(self, edge, end=False):
        return self.crossing


def straight(length: float) -> DesiredPath:
    x = np.linspace(0.0, length, int(length) + 1)
    return DesiredPath.from_polyline(x, np.zeros_like(x), closed=False)


def circle(radius: float) -> DesiredPath:
    angle = np.linspace(0.0, 2.0 * np.pi, 2000, endpoint=False)
    return DesiredPath.from_polyline(radius * np.cos(angle), radius * np.sin(angle), closed=True)


def expected(path: DesiredPath, sim: Junctions) -> np.ndarray:
    """For l = 0, 1, 2, ... m: some point within ``JUNCTION_MARGIN`` along the path lies in
    a junction (a plain loop; along a circuit the distance is the shorter way round)."""
    l = np.arange(0.0, path.length, 1.0)
    point = path.at(l)
    inside = [sim.road_position(x, y).edge.startswith(":") for x, y in zip(point.x, point.y)]
    core = l[np.array(inside)]
    marked = []
    for s in l:
        gap = np.abs(core - s)
        if path.closed:
            gap = np.minimum(gap, np.floor(path.length) + 1.0 - gap)   # samples 1 m apart
        marked.append(bool(len(core)) and gap.min() <= JUNCTION_MARGIN + 1e-9)
    return np.array(marked)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` sample of each run of true values."""
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def test_the_margin_is_five_metres():
    assert JUNCTION_MARGIN == 5.0 and WIDE_FRACTION == 0.5


def test_an_open_path_marks_each_junction_and_five_metres_either_side():
    """A 200 m straight through junctions at x = 60.5-63.5 m and 120.5-121.5 m: exactly the
    samples 56..68 and 116..126 are marked."""
    path = straight(200.0)
    sim = Junctions((60.5, 63.5, -5.0, 5.0), (120.5, 121.5, -5.0, 5.0))
    marked = junction_map(sim, path)
    assert len(marked) == 200          # l = 0, 1, ..., 199 m
    assert runs(marked) == [(56, 68), (116, 126)]
    np.testing.assert_array_equal(marked, expected(path, sim))


def test_lane_ends_count_as_the_junction():
    """Edges 50 m long joined without internal lanes inside the boxes (wide lanes, where the
    nearest lane of a point in the junction is still the normal one): the last and first 5 m
    of each edge are marked, widened by the margin, so 45..55, 95..105 and 145..155 m are
    marked and the rest is not."""
    path = straight(200.0)
    marked = junction_map(Junctions(edge_length=50.0), path)
    runs_ = runs(marked)
    assert runs_[0][0] == 0 and runs_[-1][1] == 199      # the path's own ends are lane ends
    for end in (50, 100, 150):
        assert marked[end - 5: end + 5].all(), end
    assert not marked[15:35].any() and not marked[65:85].any()


def test_an_open_path_is_not_padded_round_its_ends():
    """A junction at the start of an open path widens only forwards, one at its end only
    backwards: an open path does not continue into its start."""
    path = straight(100.0)
    start, end = Junctions((-1.0, 1.5, -5.0, 5.0)), Junctions((98.5, 101.0, -5.0, 5.0))
    assert runs(junction_map(start, path)) == [(0, 6)]
    assert runs(junction_map(end, path)) == [(94, 99)]
    for sim in (start, end):
        np.testing.assert_array_equal(junction_map(sim, path), expected(path, sim))


def test_a_circuit_is_padded_across_its_start():
    """On a circle (R = 40 m, 252 samples), a junction on sample 1 (just after the start
    line) is marked 5 m back into the end of the lap, and one on sample 250 (just before
    it) 5 m forward into the lap's start."""
    radius = 40.0
    path = circle(radius)
    after = Junctions((radius - 2.0, radius + 2.0, 0.4, 1.2))
    marked = junction_map(after, path)
    assert len(marked) == 252
    np.testing.assert_array_equal(marked, expected(path, after))
    assert runs(marked) == [(0, 6), (248, 251)]
    before = Junctions((radius - 2.0, radius + 2.0, -1.8, -1.0))
    marked = junction_map(before, path)
    np.testing.assert_array_equal(marked, expected(path, before))
    assert runs(marked) == [(0, 3), (245, 251)]


def test_no_junction_no_mark():
    assert not junction_map(Junctions(), straight(50.0)).any()
    assert not junction_map(Junctions(), circle(20.0)).any()


def test_a_node_of_one_road_is_not_marked():
    """The internal lanes of a node where no road joins or splits (a change of one road's
    geometry) are not marked: the pose lies on that road's lanes only, and SUMO's nearest-lane
    matching places it right where its route matching does not."""
    sim = Junctions((60.5, 63.5, -5.0, 5.0))
    sim.crossing = False
    assert not junction_map(sim, straight(200.0)).any()


def group(junctions, l, closed: bool, wide=False, front: float = 2.2, exits=(), vx=None,
          length: float = 1000.0):
    """What ``Group.on_route`` reads of a group."""
    return SimpleNamespace(
        junctions=None if junctions is None else np.asarray(junctions, bool),
        node_exits=np.asarray(exits, float), vx=None if vx is None else np.asarray(vx, float),
        platoon=SimpleNamespace(l=np.asarray(l, float)),
        config=SimpleNamespace(vehicle=SimpleNamespace(cg_to_front_bumper=front),
                               simulation=SimpleNamespace(step=0.01)),
        path=SimpleNamespace(closed=closed, length=length), wide=wide)


class Node(Junctions):
    """A node of one road (no road joins or splits) whose internal lane ``:n_0`` fills
    ``x0 <= x <= x1``, between edge ``a`` and edge ``b``."""

    crossing = False

    def __init__(self, x0, x1):
        super().__init__()
        self.x0, self.x1 = x0, x1

    def road_position(self, x, y):
        edge = "a" if x < self.x0 else ":n_0" if x <= self.x1 else "b"
        return RoadPosition(edge=edge, lane=0, pos=0.0)


@pytest.mark.parametrize("x0, x1", [(60.2, 60.5), (60.5, 63.5), (59.9, 61.2)])
def test_a_node_exit_is_the_end_of_its_internal_lane_to_a_millimetre(x0, x1):
    """Internal lanes shorter than the 1 m samples too (0.3 m between two samples)."""
    exits = node_exits(Node(x0, x1), straight(200.0))
    assert exits == pytest.approx([x1], abs=1e-3)


def test_a_junction_of_roads_has_no_node_exit():
    sim = Node(60.2, 60.5)
    sim.crossing = True
    assert len(node_exits(sim, straight(200.0))) == 0


def test_poses_are_matched_to_the_route_up_to_a_node_exit_and_not_past_it():
    """The window is the 6 m before the exit, read at the front bumper of the pose being
    written (a step, vx dt = 0.1 m, ahead of the arc length read)."""
    exit_ = 100.0
    front = np.array([93.0, 94.5, 99.85, 99.95, 100.5])     # front bumper + 0.1 m: written
    g = group(np.zeros(1000, bool), front - 2.2, closed=False, exits=[exit_],
              vx=np.full(5, 10.0))
    np.testing.assert_array_equal(Group.on_route(g), [False, True, True, False, False])
    # On a circuit the window wraps round the start line.
    g = group(np.zeros(1000, bool), np.array([996.0, 999.0, 1.5]) - 2.2, closed=True,
              exits=[1.0], vx=np.full(3, 10.0))
    np.testing.assert_array_equal(Group.on_route(g), [True, True, False])


def test_on_route_reads_the_map_at_each_front_bumper():
    """The map is read at the front bumper's arc length (C.G. + 2.2 m), per vehicle."""
    marked = np.zeros(100, bool)
    marked[40:51] = True
    l = np.array([36.0, 37.9, 38.0, 48.7, 48.9, 10.0])
    np.testing.assert_array_equal(Group.on_route(group(marked, l, closed=False)),
                                  [False, True, True, True, False, False])


def test_on_route_on_a_circuit_wraps_every_lap_and_an_open_path_clips():
    """On a circuit the front's arc length is read lap after lap (l = 2 laps + 42 m is
    junction sample 42); on an open path beyond either end it is the end sample."""
    marked = np.zeros(100, bool)
    marked[40:51] = True
    marked[99] = True
    l = np.array([200.0 + 40.0, 100.0 + 97.0, 300.0 + 60.0])
    np.testing.assert_array_equal(Group.on_route(group(marked, l, closed=True, front=2.0)),
                                  [True, True, False])
    l = np.array([250.0, -30.0, 45.0])
    np.testing.assert_array_equal(Group.on_route(group(marked, l, closed=False, front=2.0)),
                                  [True, False, True])


@pytest.mark.parametrize("closed", [True, False])
def test_a_wide_vehicle_is_matched_to_its_route_anywhere(closed):
    """A vehicle more than half a lane off the path is matched to its own route even far
    from any junction; the others are not."""
    marked = np.zeros(100, bool)
    wide = np.array([True, False, False])
    out = Group.on_route(group(marked, [10.0, 20.0, 30.0], closed, wide=wide))
    np.testing.assert_array_equal(out, [True, False, False])


def test_before_the_map_is_made_every_pose_is_matched_to_the_route():
    assert Group.on_route(group(None, [1.0], closed=True)) is True
