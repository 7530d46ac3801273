"""Fixtures of the integration tests: real networks built by netconvert, real libsumo runs."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from latcosim.config import run_config as configuration
from latcosim.cosim import loop as cosim

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"
TEST_TRACK = ROOT / "sumo_nets" / "test_track"


def pytest_collection_modifyitems(items):
    for item in items:
        if "integration" in str(item.fspath):
            item.add_marker(pytest.mark.integration)


@pytest.fixture(scope="session")
def straight_net(tmp_path_factory) -> Path:
    """A straight two-lane road of three edges; the middle one has a 6 m/s speed limit, so
    SUMO's car following brakes and accelerates the platoon. Built without internal lanes:
    a zero-size junction's internal lane is 0.1 m long with no drawn extent, a mismatch
    between SUMO's lane lengths and the drawing that would blur the comparison."""
    import sumolib

    folder = tmp_path_factory.mktemp("straight")
    (folder / "s.nod.xml").write_text(
        '<nodes><node id="n0" x="0" y="0"/><node id="n1" x="400" y="0"/>'
        '<node id="n2" x="600" y="0"/><node id="n3" x="1500" y="0"/></nodes>')
    (folder / "s.edg.xml").write_text(
        '<edges>'
        '<edge id="a" from="n0" to="n1" numLanes="2" speed="13.89"/>'
        '<edge id="b" from="n1" to="n2" numLanes="2" speed="6.0"/>'
        '<edge id="c" from="n2" to="n3" numLanes="2" speed="13.89"/>'
        '</edges>')
    net = folder / "s.net.xml"
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", str(folder / "s.nod.xml"),
         "-e", str(folder / "s.edg.xml"), "-o", str(net), "--no-turnarounds", "true",
         "--no-internal-links", "true"],
        check=True, capture_output=True)
    return net


def paper_config(name: str, *overrides: str):
    """An experiment config with overrides."""
    return configuration.load_file(EXPERIMENTS / f"{name}.toml", list(overrides))


@pytest.fixture(scope="session")
def paper_runs():
    """The 12-vehicle LFP and FF experiments, run once per session."""
    return {name: cosim.run(paper_config(name), progress=False)
            for name in ("paper_lfp_12", "paper_ff_12")}


def assert_roster(result, vehicles: list[str], left: tuple[str, ...] = (),
                  complete: bool = True) -> None:
    """The complete vehicle list and ``meta`` of a run, checked before any norm: every
    platoon vehicle ``vehicles`` (in platoon order) is in the trajectory; the summary and the
    errors hold exactly those that did not leave, in that order; ``meta`` names the ones that
    left, each with one ``member_left`` event and none else; the run completed (or not)."""
    assert result.complete is complete, result.meta.get("message")
    trajectory = list(dict.fromkeys(result.trajectory["vehicle"]))
    assert trajectory == vehicles, ("trajectory", trajectory)
    stayed = [v for v in vehicles if v not in left]
    assert list(result.summary["vehicle"]) == stayed, ("summary", list(result.summary["vehicle"]))
    assert list(dict.fromkeys(result.errors["vehicle"])) == stayed
    assert result.meta["left"] == list(left), result.meta["left"]
    members = result.meta["members"]
    assert list(members) == vehicles, list(members)
    assert all(members[v]["fate"] != "finished" for v in left), members
    if complete:
        assert all(members[v]["fate"] == "finished" for v in stayed), members
    gone = result.events[result.events["kind"] == "member_left"]
    assert sorted(gone["vehicle"]) == sorted(left), gone
    assert result.meta["events"].get("member_left", 0) == len(left)
    assert result.meta["events"] == {
        str(k): int(v) for k, v in result.events["kind"].value_counts().sort_index().items()}
    assert not result.errors["e_lat"].isna().any(), "a member's errors end before the window"


def ids(n: int, platoons: int = 1) -> list[str]:
    """Vehicle ids of ``platoons`` platoons of ``n``: ``v1..vn`` or ``p1.v1..pK.vn``."""
    if platoons == 1:
        return [f"v{i}" for i in range(1, n + 1)]
    return [f"p{k}.v{i}" for k in range(1, platoons + 1) for i in range(1, n + 1)]
