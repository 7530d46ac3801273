"""Fixtures of the integration tests: real networks built by netconvert, real libsumo runs."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from latcosim import config as configuration
from latcosim import cosim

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
