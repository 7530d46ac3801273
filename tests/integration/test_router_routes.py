"""Routes from SUMO's router on five networks of the eclipse-sumo wheel, each run with the
quick form only (``latcosim run --net NET --route-file FILE --route-id ID --strategy lfp
--vehicles 3 --speed V``; see experiments/real_networks/catalogue.py): a motorway with links
(A10KW), a highway with ramps (Bremen), a race track (Spreewaldring), a city (bs3d
Braunschweig) and a traffic-light junction (RiLSA). 26 routes with LFP, 5 with FF.

Every run must complete with every member accounted for and a computed verdict; the LFP
leader (tracking the desired path) stays within 0.3 m of it. Routes are 300-1000 m and the
platoon has 3 vehicles, so that each run costs seconds.

Cases marked xfail(strict=True) fail today, for the reason the marker names (measured on
the catalogue, see experiments/real_networks/README.md); whoever's change makes one pass
removes its marker.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "real_networks"))

import catalogue
from run_catalogue import lost_members, run_one

UTURN = ("the route turns around on the spot (SUMO's turnaround connection, R < 1 m drawn): "
         "no curvature-bounded path fits in the lane, the leader is 0.31 m off")
RED_BY_DESIGN = ("the game network holds a light red for 1000 s by design: the run stalls "
                 "and says so (the fix it names, --no-traffic-lights, is beyond the quick form)")
JUNCTION_STALL = ("the leader stands still inside junction :34677652 from t = 4.7 s, no cause "
                  "SUMO names (issue 10.6's diagnosis), until the time limit")
FF_NO_WINDOW = ("FF: the last follower leaves the path at t = 0.2 s (100 m off), its arc length "
                "stays 0, so the L2 window is empty and no verdict is computed")
FF_LOST = "FF: follower v2 off the road on the U-turn route is lost (route end) at l = 278 m"

KNOWN = {
    ("lfp", "bs3d", 0): UTURN,
    ("lfp", "bs3d", 3): JUNCTION_STALL,
    ("lfp", "bs3d", 4): RED_BY_DESIGN,
    ("lfp", "bs3d", 5): RED_BY_DESIGN,
    ("ff", "A10KW", 0): FF_NO_WINDOW,
    ("ff", "bs3d", 0): FF_LOST,
}
"""Cases that fail today, and why (see the module docstring)."""


def _cases(ff: bool):
    for network in catalogue.NETWORKS:
        for k in range(network.ff_routes if ff else network.routes):
            reason = KNOWN.get(("ff" if ff else "lfp", network.name, k))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            yield pytest.param(network.name, k, id=f"{network.name}-{k}", marks=marks)


@pytest.fixture(scope="module")
def catalogue_routes(tmp_path_factory):
    """Every network's routes from duarouter (fixed seed), with their route files."""
    folder = tmp_path_factory.mktemp("catalogue")
    return {n.name: catalogue.routes(n, folder) for n in catalogue.NETWORKS}


def _run(catalogue_routes, name, k, strategy, tmp_path):
    file, routes = catalogue_routes[name]
    assert len(routes) > k, f"duarouter gave {len(routes)} routes for {name}"
    row = run_one(routes[k], file, strategy, tmp_path / "out")
    meta = json.loads((tmp_path / "out" / "meta.json").read_text())
    return row, meta


def _assert_accounted_for(row, meta):
    assert row["exit"] == 0, row["message"]
    assert meta["complete"] is True, meta["message"]
    assert lost_members(meta) == [], meta
    fates = {v: fate["fate"] for v, fate in meta["members"].items()}
    assert len(fates) == catalogue.VEHICLES and set(fates.values()) == {"finished"}, fates
    verdict = meta["string_stable"]
    assert verdict is not None and isinstance(verdict["e_lat"], bool), verdict


@pytest.mark.parametrize(("name", "k"), list(_cases(ff=False)))
def test_lfp_drives_the_router_routes(catalogue_routes, name, k, tmp_path):
    row, meta = _run(catalogue_routes, name, k, "lfp", tmp_path)
    _assert_accounted_for(row, meta)
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + catalogue.VEHICLES, summary
    assert row["leader_max_abs_e_lat"] < 0.3, row


@pytest.mark.parametrize(("name", "k"), list(_cases(ff=True)))
def test_ff_keeps_every_member_on_the_router_routes(catalogue_routes, name, k, tmp_path):
    """FF followers may run off the road (by design), but none may be lost."""
    row, meta = _run(catalogue_routes, name, k, "ff", tmp_path)
    _assert_accounted_for(row, meta)
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + catalogue.VEHICLES, summary
