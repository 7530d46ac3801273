"""Users' own scenarios: a .sumocfg whose demand contains the platoon, bad scenario input."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from latcosim.cosim import loop as cosim
from tests.integration.conftest import EXPERIMENTS, assert_roster, paper_config


@pytest.fixture(scope="module")
def adopted():
    """The test-track scenario's first three "cav" vehicles, adopted from its own demand."""
    config = paper_config("test_track_scenario", "platoon.vehicles=3")
    return cosim.run(config, progress=False)


def test_platoon_is_picked_by_type_from_the_scenario_demand(adopted):
    assert_roster(adopted, ["cav0", "cav1", "cav2"])
    # The route of the scenario repeats a lap: the desired path is the circuit, and the window
    # one lap of it from where the leader was taken over.
    window = adopted.meta["window"]
    assert window["end"] - window["start"] == pytest.approx(adopted.meta["path"]["length"])
    assert adopted.meta["path"]["closed"] is True


def test_adopted_platoon_is_string_stable_and_tracks_closely(adopted):
    assert_roster(adopted, ["cav0", "cav1", "cav2"])
    norms = adopted.summary["l2_e_lat"].to_numpy()
    assert np.all(np.diff(norms) < 0.0)
    assert adopted.meta["string_stable"]["e_lat"] is True
    assert adopted.summary["max_abs_e_lat"].max() < 0.3


def test_adopted_platoon_keeps_the_scenario_speed(adopted):
    assert_roster(adopted, ["cav0", "cav1", "cav2"])
    speeds = adopted.trajectory["speed"]
    assert speeds.min() > 9.5 and speeds.max() <= 10.0 + 1e-9


def test_adopted_platoon_holds_its_speed_through_the_hairpin_exit(adopted):
    """The cav vehicles have maxSpeed 10 m/s and depart at it, and nothing slows them: SUMO
    keeps each where latcosim writes it. (SUMO 1.28's route matching, keepRoute 3, held
    them at the hairpin's end for 13 steps past the 0.3 m internal lane to the main
    straight, up to 1.56 m to the side of the pose, and braked them to 9.64 m/s; the test
    track's nodes join no roads, so latcosim matches there to the nearest lane,
    :func:`latcosim.cosim.group.junction_map`.)"""
    speeds = adopted.trajectory["speed"]
    assert speeds.min() == pytest.approx(10.0, abs=1e-9)


def test_platoon_adopted_by_ids_in_the_given_order():
    """platoon.source = "ids": exactly the named vehicles of the demand, in the given order
    (leader first), whatever their order in the demand."""
    config = paper_config("test_track_scenario", "platoon.vehicles=2", "platoon.source=ids",
                          "platoon.ids=['cav1', 'cav3']", "simulation.max_time=120")
    result = cosim.run(config, progress=False)
    assert_roster(result, ["cav1", "cav3"], complete=False)        # stopped at 120 s
    assert "time limit" in result.meta["message"]
    assert list(dict.fromkeys(result.trajectory["vehicle"])) == ["cav1", "cav3"]
    assert list(result.trajectory.drop_duplicates("vehicle")["index"]) == [1, 2]
    assert result.meta["config"]["platoon"]["ids"] == ["cav1", "cav3"]


def test_unknown_vehicle_type_is_one_line_exit_2():
    result = subprocess.run(
        [sys.executable, "-m", "latcosim.cli", "run", str(EXPERIMENTS / "test_track_scenario.toml"),
         "--set", "platoon.vehicle_type=truck", "--quiet"],
        capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "truck" in lines[0] and "cav" in lines[0]
