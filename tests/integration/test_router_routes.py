"""Routes from SUMO's router on five networks of the eclipse-sumo wheel, each run with the
quick form only (``latcosim run --net NET --route-file FILE --route-id ID --strategy lfp
--vehicles 3 --speed V``, with ``--no-traffic-lights`` on SUMO's game networks, whose lights
are red for 1000 s and more by design; see experiments/real_networks/catalogue.py): a
motorway with links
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

KNOWN: dict[tuple[str, str, int], str] = {}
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
    window = meta["window"]
    assert window["end"] > window["start"], window  # the verdict is over some road


def _assert_window_told(folder: Path, meta):
    """A window shorter than planned is said, naming the member that fell behind: from
    the trajectory, the least far any member got is the window's end."""
    import pandas as pd

    reach = pd.read_csv(folder / "trajectory.csv").groupby("vehicle")["l"].max()
    window = meta["window"]
    if "planned_end" in window:
        assert window["end"] < window["planned_end"], window
        assert window["cut_by"] == reach.idxmin(), (window, reach)
        assert window["end"] == pytest.approx(reach.min(), abs=1e-6), (window, reach)
    else:
        assert reach.min() >= window["end"] - 1e-6, (window, reach)


@pytest.mark.parametrize(("name", "k"), list(_cases(ff=False)))
def test_lfp_drives_the_router_routes(catalogue_routes, name, k, tmp_path):
    row, meta = _run(catalogue_routes, name, k, "lfp", tmp_path)
    _assert_accounted_for(row, meta)
    _assert_window_told(tmp_path / "out", meta)
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + catalogue.VEHICLES, summary
    assert row["leader_max_abs_e_lat"] < 0.3, row


@pytest.mark.parametrize(("name", "k"), list(_cases(ff=True)))
def test_ff_keeps_every_member_on_the_router_routes(catalogue_routes, name, k, tmp_path):
    """FF followers may run off the road (by design), but none may be lost."""
    row, meta = _run(catalogue_routes, name, k, "ff", tmp_path)
    _assert_accounted_for(row, meta)
    _assert_window_told(tmp_path / "out", meta)
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + catalogue.VEHICLES, summary


def test_a_light_held_red_by_design_stalls_the_run_and_says_why(catalogue_routes, tmp_path):
    """With the game network's lights on, bs3d_6 meets a light whose program holds red for
    1000 s: the run reports the stall with SUMO's cause (the light, its phase's length and
    the flag that switches lights off) and ends early, incomplete, nobody lost. Stall
    times shortened (stall_time 5 s, stall_limit 10 s) to keep the test short."""
    file, routes = catalogue_routes["bs3d"]
    route = next(r for r in routes if r.id == "bs3d_6")
    out = tmp_path / "out"
    row = run_one(route, file, "lfp", out, traffic_lights=True,
                  extra=("--set", "simulation.stall_time=5", "--set",
                         "simulation.stall_limit=10"))
    meta = json.loads((out / "meta.json").read_text())
    assert row["exit"] == 2, row
    assert meta["complete"] is False
    for text in ("stalled", "red at traffic light", "lasts 1000 s", "--no-traffic-lights"):
        assert text in meta["message"], meta["message"]
    assert lost_members(meta) == [], meta["members"]
    events = (out / "events.csv").read_text()
    assert "stalled" in events and "lasts 1000 s" in events, events
