"""The platoon's SUMO routes: a short moving horizon of each vehicle's planned route."""

from __future__ import annotations

from latcosim.cosim.platoon import Platoon
from latcosim.cosim.sumo import Simulation

ROUTE_CHECK_INTERVAL = 0.1
"""Time [s] between two checks of the SUMO routes (every SUMO step if the step is longer;
:func:`latcosim.cosim.sumo.steps_every`)."""


ROUTE_HORIZON = 4
"""Edges of its planned route a platoon vehicle carries in SUMO at a time. moveToXY matches
poses to the vehicle's route (keepRoute bit 0), and its cost grows with the route's length:
a short moving horizon keeps the cost flat. SUMO keeps the edges already driven in front of
a new route, so the route it holds can still come to hold an edge twice and the vehicle's
place in it jump back a lap; :func:`keep_routes` finds that at its next check (every
``ROUTE_CHECK_STEPS`` steps) and gives the planned horizon back, counted in
``route_repairs`` (9 for 3 vehicles over 3 laps of a 5-edge ring,
``tests/integration/test_route_horizon.py``)."""


def keep_routes(sim: Simulation, platoon: Platoon) -> None:
    """Move each vehicle's SUMO route along its planned route (``ROUTE_HORIZON`` edges from
    the current one), and give the planned route back where SUMO replaced it."""
    if not platoon.indices:
        platoon.indices = [0] * len(platoon.ids)
    for k, (vid, now) in enumerate(zip(platoon.ids, sim.routes(platoon.ids))):
        own, base = platoon.routes[k], platoon.indices[k]
        ahead = now[max(sim.route_index(vid), 0):]
        if not ahead:
            continue
        # Search from a little before the last place: a pose written near an edge's end
        # can be matched to the edge before, and a search from ``base`` alone would then
        # find the same edge a lap later and skip a lap of the planned route.
        later = [i for i in range(max(base - 2, 0), len(own)) if own[i] == ahead[0]]
        if not later:
            continue
        position = later[0]
        planned = own[position:position + ROUTE_HORIZON]
        prefix = ahead == planned[:len(ahead)]
        # On the edge the horizon was written for, SUMO's route must still hold all of it:
        # one cut short (moveToXY matched an off-road pose to another edge and back, leaving
        # a one-edge route) would end the trip at that edge's end ("route end"), as it did
        # an FF follower on a bs3d route.
        cut = prefix and position == base and len(ahead) < len(planned)
        if prefix and position == base and not cut:
            continue
        if not prefix or cut:
            platoon.route_repairs += 1
        if sim.restore_route(vid, list(planned)):
            platoon.indices[k] = position
