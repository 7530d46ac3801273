"""The route horizon with real libsumo: on a small circuit driven for three laps, the route
ahead of each platoon vehicle in SUMO stays a short moving window of its planned route
(``latcosim.cosim.routes.keep_routes``), the whole SUMO route stays bounded (it does not grow with
the laps), no lap is restarted or skipped, and the vehicle drives the planned edges in order,
as many as its distance driven says.

The circuit is a circle of R = 40 m drawn as five edges (``ring`` fixture). What SUMO holds
is read straight from libsumo after every route check of the run.

What SUMO 1.28 does with the horizon (found here): ``setRoute`` keeps the edges already
passed in front of the new ones, so the whole route grows by an edge per edge driven until
it holds the current edge twice; a pose matched to the route then takes the first pass and
the route index jumps back a lap. ``keep_routes`` puts the horizon back at the next check
(one ``route_repairs`` per vehicle and lap), so the whole route never exceeds a lap plus the
horizon.
"""

from __future__ import annotations

import subprocess
from itertools import pairwise

import numpy as np
import pytest

from latcosim.config import run_config as configuration
from latcosim.cosim import group as group_module
from latcosim.cosim import loop as cosim
from latcosim.cosim.routes import ROUTE_CHECK_INTERVAL, ROUTE_HORIZON, keep_routes
from latcosim.cosim.sumo import steps_every
from tests.integration.conftest import assert_roster, ids

RADIUS = 40.0
EDGES = [f"r{i}" for i in range(5)]
LAPS = 3


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    """A counter-clockwise circle of radius 40 m, one lane, five edges of 72 degrees each
    (r0 starts at (40, 0)); lane shapes sampled every 2 degrees."""
    import sumolib

    folder = tmp_path_factory.mktemp("ring")
    nodes, edges = [], []
    for i in range(5):
        a = np.radians(72.0 * i)
        nodes.append(f'<node id="n{i}" x="{RADIUS * np.cos(a):.4f}" '
                     f'y="{RADIUS * np.sin(a):.4f}"/>')
        arc = np.radians(np.arange(72.0 * i, 72.0 * (i + 1) + 1e-9, 2.0))
        shape = " ".join(f"{RADIUS * np.cos(t):.4f},{RADIUS * np.sin(t):.4f}" for t in arc)
        edges.append(f'<edge id="r{i}" from="n{i}" to="n{(i + 1) % 5}" numLanes="1" '
                     f'speed="13.89" shape="{shape}" spreadType="center"/>')
    (folder / "r.nod.xml").write_text("<nodes>" + "".join(nodes) + "</nodes>")
    (folder / "r.edg.xml").write_text("<edges>" + "".join(edges) + "</edges>")
    net = folder / "r.net.xml"
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", str(folder / "r.nod.xml"),
         "-e", str(folder / "r.edg.xml"), "-o", str(net), "--no-turnarounds", "true",
         "--geometry.remove", "false", "--offset.disable-normalization", "true",
         "--lefthand", "false"], check=True, capture_output=True)
    return net


def test_three_laps_keep_a_short_moving_route_and_drive_the_planned_edges(ring, monkeypatch):
    import libsumo

    seen: dict[str, list[tuple[str, tuple[str, ...], int]]] = {}

    def watched(sim, platoon):
        keep_routes(sim, platoon)
        for vid, route in zip(platoon.ids, sim.routes(platoon.ids)):
            seen.setdefault(vid, []).append(
                (libsumo.vehicle.getRoadID(vid), route, sim.route_index(vid)))

    monkeypatch.setattr(group_module, "keep_routes", watched)
    config = configuration.load(
        {"road": {"net": str(ring), "route": EDGES},
         "platoon": {"vehicles": 3, "speed": 10.0, "spacing": 15.0, "start": 5.0,
                     "max_lateral_acceleration": False},
         "controller": {"strategy": "lfp"},
         "simulation": {"laps": LAPS, "step": 0.02}}, ring.parent)
    result = cosim.run(config, progress=False)
    assert_roster(result, ids(3))
    # One jump back of SUMO's route index per vehicle and lap, each repaired.
    assert 0 < result.meta["route_repairs"] <= 3 * (LAPS + 1)
    lap = result.meta["path"]["length"]
    assert lap == pytest.approx(2.0 * np.pi * RADIUS, rel=1e-3)
    following = {e: EDGES[(k + 1) % 5] for k, e in enumerate(EDGES)}
    trajectory = result.trajectory
    for vid in ids(3):
        checks = seen[vid]
        # A check every ROUTE_CHECK_INTERVAL (0.1 s: 5 steps of 0.02 s) over the whole run.
        rows = trajectory[trajectory["vehicle"] == vid]
        every = steps_every(ROUTE_CHECK_INTERVAL, 0.02)
        assert every == 5
        assert len(checks) == pytest.approx(len(rows) / every, abs=2)
        visited = []
        for road, route, index in checks:
            ahead = route[index:]
            # A short window of the lap order ahead, each edge once; the whole route at
            # most a lap and the horizon, whatever the lap.
            assert 2 <= len(ahead) <= ROUTE_HORIZON, (vid, route, index)
            assert len(set(ahead)) == len(ahead), (vid, route, index)
            assert all(following[a] == b for a, b in pairwise(route)), (vid, route)
            assert len(route) <= len(EDGES) + ROUTE_HORIZON - 1, (vid, route)
            if not road.startswith(":"):
                assert road == ahead[0], (vid, road, route, index)
                if not visited or visited[-1] != road:
                    visited.append(road)
        # The edges in driving order: each the one after the last, none skipped or driven
        # again out of turn.
        assert all(following[a] == b for a, b in pairwise(visited)), (vid, visited)
        # As many edge changes as the distance driven crosses edge boundaries (every 72
        # degrees from (R, 0)): the vehicle drove its three laps and no lap twice.
        l = rows["l"].to_numpy()
        assert l[-1] - l[0] > LAPS * lap - 50.0
        start = np.arctan2(rows["y"].iloc[0], rows["x"].iloc[0]) % (2.0 * np.pi)
        end = start + (l[-1] - l[0]) / RADIUS
        boundaries = int(np.floor(end / np.radians(72.0)) - np.floor(start / np.radians(72.0)))
        assert abs((len(visited) - 1) - boundaries) <= 1, (vid, len(visited), boundaries)
