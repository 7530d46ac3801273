"""Every platoon member accounted for: fates in meta.json, the verdict over a broken chain
(real libsumo runs)."""

from __future__ import annotations

import pytest

from latcosim.cli import main
from latcosim.cosim import loop as cosim
from tests.integration.conftest import assert_roster, ids, paper_config

TELEPORT_REMOVES = ('simulation.sumo_options=["--time-to-teleport", "5", '
                    '"--time-to-teleport.remove", "true"]')


def test_an_unplanned_loss_breaks_the_chain_no_verdict_and_incomplete(tmp_path, capsys):
    """With SUMO's teleporting turned back on (5 s, removing), the urban platoon's leader
    waits at the red light and SUMO removes it: it is lost, with the reason, the chain
    is broken, the verdict is null and the run incomplete (exit status 2)."""
    out = tmp_path / "lost"
    status = main(["run", "experiments/urban_lfp.toml", "--quiet", "--out", str(out),
                   "--set", "platoon.vehicles=3", "--set", "output.figures=false",
                   "--set", TELEPORT_REMOVES])
    assert status == 2
    import json
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is False
    assert meta["string_stable"] is None
    assert meta["verdict_reason"].startswith("chain broken: v1 lost (teleport)")
    members = meta["members"]
    assert list(members) == ["v1", "v2", "v3"]
    assert all(f["fate"] == "lost" and f["reason"] == "teleport" for f in members.values())
    # Removed where it stood: at the stop line of the light, before its first turn.
    assert members["v1"]["t"] < 30.0 and 250.0 < members["v1"]["l"] < 300.0
    assert "chain broken" in capsys.readouterr().err


def test_without_teleporting_the_same_run_keeps_every_member():
    result = cosim.run(paper_config("urban_lfp", "platoon.vehicles=3"), progress=False)
    assert_roster(result, ids(3))
    assert [f["fate"] for f in result.meta["members"].values()] == ["finished"] * 3
    assert result.meta["string_stable"] is not None
    assert list(result.summary["vehicle"]) == ["v1", "v2", "v3"]


HELD_RED = """<additional>
    <tlLogic id="b1" type="static" programID="held_red" offset="0">
        <phase duration="10000" state="rrrrrrrrrrrrrrrr"/>
        <phase duration="42" state="GGGGGGGGGGGGGGGG"/>
    </tlLogic>
</additional>
"""


@pytest.fixture()
def held_red(tmp_path):
    """A program for the urban network's light that holds red for 10000 s (as the game
    networks' lights do), loaded after the network's own so SUMO runs it."""
    file = tmp_path / "held_red.add.xml"
    file.write_text(HELD_RED)
    return f'simulation.sumo_options=["--additional-files", "{file}"]'


def test_a_light_held_red_gives_a_stall_naming_it_and_ends_the_run_early(held_red, tmp_path,
                                                                          capsys):
    out = tmp_path / "red"
    status = main(["run", "experiments/urban_lfp.toml", "--quiet", "--out", str(out),
                   "--set", "platoon.vehicles=3", "--set", "output.figures=false",
                   "--set", held_red, "--set", "simulation.stall_time=20",
                   "--set", "simulation.stall_limit=60"])
    assert status == 2
    import json

    import pandas as pd
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is False
    assert meta["message"].startswith("stalled: v1 stands still since t = ")
    assert "red at traffic light 'b1'" in meta["message"]
    assert "phase 0 lasts 10000 s" in meta["message"]
    events = pd.read_csv(out / "events.csv")
    stalled = events[events["kind"] == "stalled"]
    assert list(stalled["vehicle"]) == ["v1"]
    assert stalled["detail"].iloc[0].startswith("traffic_light: red at traffic light 'b1'")
    # Reported after 20 s of standing, ended after 60 s: long before the 10000 s red ends
    # and before the time limit.
    standing_since = float(meta["message"].split("since t = ")[1].split(" s")[0])
    assert stalled["t"].iloc[0] == pytest.approx(standing_since + 20.0, abs=0.2)
    assert meta["members"]["v1"]["t"] == pytest.approx(standing_since + 60.0, abs=0.2)
    assert {f["fate"] for f in meta["members"].values()} == {"running"}
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "red at traffic light 'b1'" in err[0]


def test_with_traffic_lights_off_the_platoon_drives_through(held_red, tmp_path):
    out = tmp_path / "off"
    status = main(["run", "experiments/urban_lfp.toml", "--quiet", "--out", str(out),
                   "--set", "platoon.vehicles=3", "--set", "output.figures=false",
                   "--set", held_red, "--set", "simulation.stall_time=20",
                   "--no-traffic-lights"])
    assert status == 0
    import json
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is True
    assert meta["config"]["simulation"]["traffic_lights"] == "off"
    assert "stalled" not in meta["events"]
    assert [f["fate"] for f in meta["members"].values()] == ["finished"] * 3


def _game(name: str) -> str:
    import os

    import sumo
    return os.path.join(os.path.dirname(sumo.__file__), "tools", "game", name)


A10KW = ["--net", _game("A10KW/osm.net.xml"), "--route-file",
         _game("A10KW/osm.passenger.rou.xml"), "--route-id", "veh51", "--strategy", "lfp",
         "--vehicles", "3", "--speed", "10", "--quiet", "--set", "simulation.stall_time=20",
         "--set", "simulation.stall_limit=60"]


def test_a10kw_light_held_red_for_10000_s_stalls_and_ends_early(tmp_path, capsys):
    """The shipped A10KW motorway junction holds each approach red for 10000 s: the quick
    form of a duarouter route through it stops there, and the run says so and ends 60 s
    later instead of running silently to the time limit."""
    import json
    out = tmp_path / "a10"
    assert main(["run", *A10KW, "--out", str(out)]) == 2
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is False
    light = "GS_cluster_1643085231_21432440_32500280_32500282"
    assert f"red at traffic light '{light}'" in meta["message"]
    assert "lasts 10000 s" in meta["message"]
    assert meta["events"]["stalled"] == 1
    assert {f["fate"] for f in meta["members"].values()} == {"running"}
    assert meta["members"]["v1"]["t"] < 200.0      # not the time limit
    assert light in capsys.readouterr().err


def test_a10kw_with_traffic_lights_off_drives_the_route(tmp_path):
    import json
    out = tmp_path / "a10_off"
    assert main(["run", *A10KW, "--out", str(out), "--no-traffic-lights"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is True
    assert [f["fate"] for f in meta["members"].values()] == ["finished"] * 3
    assert meta["string_stable"] is not None
    assert "stalled" not in meta["events"]


def test_bs3d_city_light_held_red_for_1000_s_stalls_naming_it(tmp_path):
    """Braunschweig (bs3d, shipped with SUMO): the route SUMO's router finds from
    206498903 to -159243113 meets a light whose program holds red for 1000 s."""
    import json
    out = tmp_path / "bs3d"
    status = main(["run", "--net", _game("bs3d/bs.net.xml"), "--from", "206498903",
                   "--to=-159243113", "--strategy", "lfp", "--vehicles", "3", "--speed", "10",
                   "--quiet", "--out", str(out), "--set", "simulation.stall_time=20",
                   "--set", "simulation.stall_limit=60"])
    assert status == 2
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is False
    assert ("red at traffic light 'cluster_104171179_28142770_28298581_28298587'"
            in meta["message"])
    assert "lasts 1000 s" in meta["message"]
    assert meta["events"]["stalled"] == 1
