"""Lane sequences of routes from SUMO's connections (sumolib reading of the networks the
eclipse-sumo wheel ships; no simulation), route sources, and the default spacing."""

from __future__ import annotations

import argparse
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from latcosim.cli import _quick_config
from latcosim.config import run_config as configuration
from latcosim.config.run_config import PlatoonConfig, sumo_home
from latcosim.exceptions import ConfigError, LatcosimError, NetworkError
from latcosim.road.lanes import (
    EDGE_MARGIN,
    LANE_CHANGE_MINIMUM,
    LANE_CHANGE_TIME,
    change_length,
    plan_lanes,
)
from latcosim.road.network import read_network, route_polyline
from latcosim.road.route_sources import route_between, route_from_file

GAME = sumo_home() / "tools" / "game"
RACE = ["172927073#0", "172927073#1", "172927073#2", "172927073#3", "172927073#4",
        "172927073#5", "172927499#0", "172927499#1"]


@pytest.fixture(scope="module")
def a10kw():
    return read_network(GAME / "A10KW" / "osm.net.xml")


def _a10kw_routes(count: int) -> list[list[str]]:
    root = ElementTree.parse(GAME / "A10KW" / "osm.passenger.rou.xml").getroot()
    return [v.find("route").get("edges").split() for v in root.iter("vehicle")][:count]


def _check_drivable(net, plan, vehicle_class):
    """Independently of the planner: every lane used allows the class, every junction is
    crossed on a connection of SUMO's from the exit lane to the next entry lane, and every
    change crosses allowed lanes inside one edge."""
    for k, (edge_id, (entry, exit_)) in enumerate(zip(plan.edges, plan.lanes)):
        lanes = net.getEdge(edge_id).getLanes()
        for i in range(min(entry, exit_), max(entry, exit_) + 1):
            assert lanes[i].allows(vehicle_class), (edge_id, i)
        if k + 1 < len(plan.edges):
            to = net.getEdge(plan.edges[k + 1])
            pairs = {(c.getFromLane().getIndex(), c.getToLane().getIndex())
                     for c in net.getEdge(edge_id).getOutgoing().get(to, [])
                     if c.allows(vehicle_class)}
            assert (exit_, plan.lanes[k + 1][0]) in pairs, (edge_id, exit_, plan.lanes[k + 1])
    changed = [edge for edge, (a, b) in zip(plan.edges, plan.lanes) if a != b]
    assert [c.edge for c in plan.changes] == changed
    for c in plan.changes:
        length = net.getEdge(c.edge).getLanes()[0].getLength()
        assert 0.0 < c.pos and c.pos + c.length < length


def test_the_issue_route_gets_the_connected_lanes_and_a_change(a10kw):
    """The issue's refusal: '24498410#0' lane 0 has no connection to '256366925'; only
    lane 1 has. The plan starts on lane 1 and changes back to lane 0 (preferred) at the
    start of '256366925', over 4 s at the speed (capped by the edge's limit)."""
    plan = plan_lanes(a10kw, ["24498410#0", "256366925"], 0, "passenger", 25.0)
    assert plan.lanes == ((1, 1), (1, 0))
    (change,) = plan.changes
    limit = a10kw.getEdge("256366925").getSpeed()
    assert change.edge == "256366925" and change.to_lane == 0
    assert change.pos == EDGE_MARGIN
    assert change.length == pytest.approx(max(LANE_CHANGE_TIME * min(25.0, limit),
                                              LANE_CHANGE_MINIMUM))
    _check_drivable(a10kw, plan, "passenger")
    polyline = route_polyline(a10kw, list(plan.edges), plan.start_lane, list(plan.changes),
                              vehicle_class="passenger", entries=plan.entries)
    assert polyline.changes[0]["from_lane"] == 1 and polyline.changes[0]["to_lane"] == 0


def test_duarouter_routes_of_a10kw_all_get_a_lane_sequence(a10kw):
    """SUMO's own router's routes (the wheel's osm.passenger.rou.xml): the issue found 7
    of 48 connected on one lane; every one has a lane sequence."""
    routes = _a10kw_routes(150)
    single_lane = 0
    for edges in routes:
        plan = plan_lanes(a10kw, edges, 0, "passenger", 25.0)
        _check_drivable(a10kw, plan, "passenger")
        single_lane += not plan.changes
    assert single_lane < len(routes)


def test_an_undrivable_route_names_the_edge_pair_and_the_lanes_tried(a10kw):
    with pytest.raises(NetworkError, match=r"from '24498410#0' to '-164719879'.*lanes tried "
                                           r"on '24498410#0': 0, 1"):
        plan_lanes(a10kw, ["24498410#0", "-164719879"], 0, "passenger", 25.0)


def test_preferred_lane_index_right_and_left(a10kw):
    wide = next(e for e in a10kw.getEdges() if e.getFunction() != "internal"
                and e.getLaneNumber() == 3 and all(ln.allows("passenger") for ln in e.getLanes())
                and e.getLength() > 100.0)
    for preference, lane in ((0, 0), (1, 1), (2, 2), ("right", 0), ("left", 2)):
        plan = plan_lanes(a10kw, [wide.getID()], preference, "passenger", 20.0)
        assert plan.lanes == ((lane, lane),), preference
    with pytest.raises(NetworkError, match=f"'{wide.getID()}' has no lane 3 .*0..2, right or"):
        plan_lanes(a10kw, [wide.getID()], 3, "passenger", 20.0)


def test_race_track_lanes_need_the_vip_class_and_close_the_circuit():
    net = read_network(GAME / "racing" / "spreewaldring.net.xml")
    with pytest.raises(NetworkError, match="allows passenger"):
        plan_lanes(net, RACE, 0, "passenger", 10.0)
    plan = plan_lanes(net, RACE, 0, "vip", 10.0)
    assert plan.closed and not plan.changes


def test_change_length_scales_with_speed_and_lanes_crossed():
    assert change_length(1, 2.0) == LANE_CHANGE_MINIMUM
    assert change_length(1, 25.0) == pytest.approx(100.0)
    assert change_length(2, 25.0) == pytest.approx(200.0)


def test_route_file_ids_and_trips(tmp_path, a10kw):
    edges = _a10kw_routes(1)[0]
    file = tmp_path / "demand.rou.xml"
    file.write_text(
        "<routes>\n"
        f'  <route id="r1" edges="{" ".join(edges)}"/>\n'
        '  <vehicle id="car" depart="0" route="r1"/>\n'
        f'  <vehicle id="own" depart="0"><route edges="{" ".join(edges[:3])}"/></vehicle>\n'
        f'  <trip id="t" depart="0" from="{edges[0]}" to="{edges[-1]}"/>\n'
        '  <flow id="f" begin="0" end="9" number="2" route="r1"/>\n'
        "</routes>\n")
    assert route_from_file(file, "r1") == tuple(edges)
    assert route_from_file(file, "car") == tuple(edges)
    assert route_from_file(file, "own") == tuple(edges[:3])
    assert route_from_file(file, "f") == tuple(edges)
    routed = route_from_file(file, "t", a10kw, "passenger")
    assert routed == route_between(a10kw, edges[0], edges[-1], "passenger")
    with pytest.raises(NetworkError, match=r"no route or vehicle 'nope'.*ids: r1, car"):
        route_from_file(file, "nope")


def test_router_gives_sumolibs_fastest_route(a10kw):
    edges = _a10kw_routes(1)[0]
    found, _ = a10kw.getOptimalPath(a10kw.getEdge(edges[0]), a10kw.getEdge(edges[-1]),
                                    fastest=True, vClass="passenger")
    assert route_between(a10kw, edges[0], edges[-1], "passenger") == tuple(
        e.getID() for e in found)
    with pytest.raises(NetworkError, match="'nowhere' is not in the network"):
        route_between(a10kw, edges[0], "nowhere", "passenger")


def _quick(**given):
    values = {"net": Path("n.net.xml"), "route": None, "route_file": None, "route_id": None,
              "from_edge": None, "to_edge": None, "lane": 0, "strategy": "lfp",
              "vehicles": 3, "speed": 10.0, "gap": None, "sumocfg": None}
    values.update(given)
    return argparse.Namespace(**values)


def test_quick_form_route_options():
    assert _quick_config(_quick(route="a b"))["road"]["route"] == ["a", "b"]
    road = _quick_config(_quick(from_edge="a", to_edge="b", lane="left"))["road"]
    assert (road["from_edge"], road["to_edge"], road["lane"]) == ("a", "b", "left")
    with pytest.raises(LatcosimError, match="--route-file and --route-id go together"):
        _quick_config(_quick(route_file=Path("x.rou.xml")))
    with pytest.raises(LatcosimError, match="give one of --route, --from/--to"):
        _quick_config(_quick(route="a", from_edge="a", to_edge="b"))
    assert "spacing" not in _quick_config(_quick(route="a"))["platoon"]
    assert _quick_config(_quick(route="a", gap=30.0))["platoon"]["spacing"] == 30.0


def test_route_sources_in_the_config(tmp_path):
    net = str(GAME / "A10KW" / "osm.net.xml")
    edges = _a10kw_routes(1)[0]
    base = {"road": {"net": net}, "controller": {"strategy": "lfp"}}
    config = configuration.load({**base, "road": {"net": net, "from_edge": edges[0],
                                                  "to_edge": edges[-1], "lane": "right"}},
                                tmp_path)
    assert config.road.route == route_between(read_network(net), edges[0], edges[-1],
                                              "passenger")
    assert config.road.lane == "right"
    with pytest.raises(ConfigError, match="road.lane must be a lane index, 'right' or 'left'"):
        configuration.load({**base, "road": {"net": net, "route": edges, "lane": "middle"}},
                           tmp_path)
    with pytest.raises(ConfigError, match="road.route_file and road.route_id go together"):
        configuration.load({**base, "road": {"net": net, "route_file": "x.rou.xml"}}, tmp_path)
    with pytest.raises(ConfigError, match="road.route differs"):
        configuration.load({**base, "road": {"net": net, "route": edges[:2],
                                             "from_edge": edges[0], "to_edge": edges[-1]}},
                           tmp_path)


def test_vehicle_class_follows_the_route_when_not_given(tmp_path):
    net = str(GAME / "racing" / "spreewaldring.net.xml")
    data = {"road": {"net": net, "route": RACE}, "controller": {"strategy": "lfp"}}
    assert configuration.load(data, tmp_path).simulation.vehicle_class == "vip"
    data["simulation"] = {"vehicle_class": "passenger"}
    assert configuration.load(data, tmp_path).simulation.vehicle_class == "passenger"


@pytest.mark.parametrize("speed", [5.0, 10.0, 12.5, 25.0, 36.0])
def test_default_spacing_keeps_more_than_sumos_secure_gap(speed):
    """SUMO inserts a follower at the leader's speed only with a gap of its minGap (2.5 m)
    plus tau * v (Krauss, tau = 1 s): the default spacing (C.G. to C.G.) keeps 25 % more of
    tau * v, and is the paper's 20 m up to 10 m/s."""
    platoon = PlatoonConfig(speed=speed)
    spacing = platoon.initial_spacing(4.9)
    assert spacing >= 4.9 + 2.5 + 1.0 * speed
    assert spacing == pytest.approx(max(20.0, 4.9 + 2.5 + 1.25 * speed))
    assert (spacing == 20.0) == (speed <= 10.0)
    assert PlatoonConfig(speed=speed, spacing=20.0).initial_spacing(4.9) == 20.0
    assert np.isfinite(spacing)


def test_path_figure_marks_the_lane_changes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from latcosim.results.plots import _draw_lane_changes

    change = {"x_start": 1.0, "y_start": 2.0, "x_end": 80.0, "y_end": 5.2, "from_lane": 1,
              "to_lane": 0, "compressed": True}
    fig, ax = plt.subplots()
    _draw_lane_changes(ax, {"lane_changes": [change]})
    starts = [line for line in ax.lines if line.get_label() == "lane change (start, end)"]
    assert len(starts) == 1 and list(starts[0].get_xdata()) == [1.0]
    assert [t.get_text() for t in ax.texts] == ["1\u21920 (compressed)"]
    plt.close(fig)
