"""``[[traffic]] initial = N`` with real SUMO: N background vehicles are on the road, spread
along the flow's route, when the platoon starts; they are not platoon members, and the run
around them keeps its whole roster.

The highway's main line: the platoon (3 LFP vehicles at 25 m/s) on main_1 .. main_8, the
initial vehicles on main_2 .. main_7 ahead of it (six edges of 91-92 m, three lanes).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from latcosim.cosim import loop as cosim
from latcosim.cosim.fleet import group_configs
from latcosim.cosim.formation import start_simulation
from latcosim.cosim.surroundings import add_traffic
from tests.integration.conftest import assert_roster, ids, paper_config

PLATOON_ROUTE = [f"main_{i}" for i in range(1, 9)]
FLOW_ROUTE = [f"main_{i}" for i in range(2, 8)]
N = 24


def config(flow_route=FLOW_ROUTE, *extra):
    flow = f"traffic=[{{route={flow_route}, initial={N}, vehicles_per_hour=1.0}}]"
    return paper_config(
        "highway_lfp", "platoon.vehicles=3", f"road.route={PLATOON_ROUTE}",
        "road.path_file=''", "road.lane=1", "road.lane_changes=[]", flow.replace("'", '"'),
        "simulation.step=0.02", "output.figures=false", *extra)


def test_the_initial_vehicles_are_on_the_road_along_the_route_at_the_start():
    """After SUMO's first step (t = 0.02 s), with the platoon inserted, most of the N
    initial vehicles are on the road, and all of them 0.1 s later (none waiting), each on
    an edge of the flow's route, spread
    over most of its edges (SUMO's departPos alone would queue them on the first), no two
    overlapping on a lane, none of them a platoon member or on the platoon's edge."""
    c = config()
    configs = group_configs(c)
    paths = [cosim.build_path(g) for g in configs]
    plans = [cosim.plan(p, g.platoon, g.vehicle.length, g.simulation.laps)
             for g, p in zip(configs, paths)]
    sim = start_simulation(c, configs)
    try:
        add_traffic(sim, c, [], 3600.0)
        sim.run_until(c.platoon.depart)
        groups = cosim.insert_groups(sim, configs, paths, plans)
        assert sim.time() == pytest.approx(c.simulation.step)
        initial = [f"traffic_0_{n}" for n in range(N)]
        # SUMO tries a few random free places a step: most find one in the first step,
        # the rest within a few steps (they wait, not on another edge).
        assert len(set(initial) & sim.present()) >= 0.8 * N
        for _ in range(5):
            sim.step()
        present = sim.present()
        assert set(initial) <= present, sorted(set(initial) - present)
        assert not set(initial) & sim.pending()
        platoon = groups[0].ids
        assert platoon == ids(3) and not set(initial) & set(platoon)
        places = {v: sim.lane_position(v) for v in initial}
        edges = Counter(edge for edge, _, _ in places.values())
        assert set(edges) <= set(FLOW_ROUTE), edges
        assert len(edges) >= 4, edges
        assert {sim.lane_position(v)[0] for v in platoon} == {"main_1"}
        # No two bodies on one lane closer than a car's length (5 m, front to front).
        for (edge, lane), group in _by_lane(places).items():
            assert np.all(np.diff(sorted(group)) >= 5.0), (edge, lane, sorted(group))
    finally:
        sim.close()


def _by_lane(places):
    lanes: dict[tuple[str, int], list[float]] = {}
    for edge, lane, pos in places.values():
        lanes.setdefault((edge, lane), []).append(pos)
    return lanes


def test_a_run_among_initial_traffic_keeps_its_roster():
    """The whole run: every platoon member finishes; the background vehicles never enter
    the results (trajectory, summary, errors and members hold the platoon only); no
    collision, nothing cleared (the traffic started ahead of the platoon)."""
    result = cosim.run(config(), progress=False)
    assert_roster(result, ids(3))
    assert result.meta["events"] == {}
    assert float(result.trajectory["t"].min()) == pytest.approx(0.0, abs=0.05)
    assert np.isfinite(result.summary["l2_e_lat"]).all()


def test_initial_traffic_where_the_platoon_starts_is_cleared_at_t0():
    result = cosim.run(config(PLATOON_ROUTE[:3]), progress=False)
    assert_roster(result, ids(3))
    cleared = result.events[result.events["kind"] == "cleared"]
    assert len(cleared) >= 1 and not cleared["vehicle"].isin(ids(3)).any()
