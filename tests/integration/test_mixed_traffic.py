"""Mixed traffic and imperfect information with real SUMO: background traffic, cut-ins,
members that leave, V2V delay and loss, bad input."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from latcosim.cosim import loop as cosim
from tests.integration.conftest import EXPERIMENTS, assert_roster, ids, paper_config

CUT_IN = "cut_ins=[{time=75.0, behind=2}]"


@pytest.fixture(scope="module")
def cut_in_runs():
    """4 vehicles inserted into the highway's own traffic at 60 s; a car cuts in behind
    vehicle 2 at 75 s."""
    return {s: cosim.run(paper_config("highway_traffic", "platoon.vehicles=4", CUT_IN,
                                      f"controller.strategy={s}"), progress=False)
            for s in ("lfp", "ff")}


def test_background_traffic_runs_alongside_the_platoon(cut_in_runs):
    result = cut_in_runs["lfp"]
    assert_roster(result, ids(4))
    assert result.meta["config"]["simulation"]["lateral_resolution"] > 0.0  # sublane model on
    clearance = result.summary["min_lateral_clearance"].dropna()
    # Vehicles of the scenario's demand passed beside the platoon: a lane width minus half
    # widths (3.5 - 0.95 - 0.9 = 1.65 m) when centred, less when they or we are off-centre.
    assert len(clearance) >= 1
    assert 0.0 < clearance.min() < 2.0


def test_cut_in_is_recorded_and_the_run_goes_on(cut_in_runs):
    result = cut_in_runs["lfp"]
    assert_roster(result, ids(4))
    events = result.events
    cut = events[(events["kind"] == "cut_in") & events["detail"].str.contains("into the gap")]
    assert len(cut) == 1 and cut["vehicle"].iloc[0] == "v3"
    assert cut["t"].iloc[0] == pytest.approx(75.0, abs=0.02)
    # V2V still hears the platoon predecessor: no fallback for v3 after the cut-in.
    assert not ((events["kind"] == "v2v_fallback") & (events["vehicle"] == "v3")).any()
    assert np.isfinite(result.summary["l2_e_lat"]).all()


def test_ff_follower_hidden_by_the_cut_in_drives_off_and_diverges_when_it_sees_again(
        cut_in_runs):
    """FF has no path but the one it saw its predecessor drive. The intruder hides v2 from
    v3 for 8.6 s (200 m at 21-24 m/s); past the last pose it recorded v3 drives on straight
    along that pose's yaw while the highway curves away, until it is 1.7 m off the lane's
    centre (a lane departure). Then it sees v2 again, 1.7 m aside of its straight: the step
    in its reference makes it steer 0.39 rad, a yaw rate of 1.35 rad/s at 24.4 m/s (33 m/s^2,
    beyond tyres; the linear tyre model gives it) and the divergence check ends the run.
    Measured: the same run with the footprint registration off, and on the tree before the
    footprint and contact checks existed, is identical to the last digit up to that point;
    without the divergence check (older trees) v3 went on to 36 m/s^2 and 2.75 m off."""
    result = cut_in_runs["ff"]
    assert_roster(result, ids(4), complete=False)
    events = result.events
    cut = events[(events["kind"] == "cut_in") & events["detail"].str.contains("into the gap")]
    assert len(cut) == 1 and cut["vehicle"].iloc[0] == "v3"
    assert cut["t"].iloc[0] == pytest.approx(75.0, abs=0.02)
    v3 = events[events["vehicle"] == "v3"]
    # The intruder hides v2's pose from v3's sensor for long: v3 falls back to its recorded
    # path and drives past its end ...
    hidden = v3[v3["kind"] == "sensing_fallback"]
    assert len(hidden) >= 1 and hidden["t"].min() >= 75.0
    first = hidden.iloc[0]["detail"]
    assert float(first.split("(")[1].split(" s)")[0]) > 5.0, first
    # ... leaves its lane ...
    departed = v3[v3["kind"] == "lane_departure"]
    assert len(departed) == 1 and departed["t"].iloc[0] > hidden["t"].min()
    # ... and ends the run diverging just after it sees v2 again (the only divergence).
    diverged = events[events["kind"] == "diverged"]
    assert list(diverged["vehicle"]) == ["v3"]
    t_end = diverged["t"].iloc[0]
    assert t_end > departed["t"].iloc[0] and t_end == pytest.approx(result.trajectory["t"].max())
    assert "yaw rate" in diverged["detail"].iloc[0]
    log = result.trajectory[result.trajectory["vehicle"] == "v3"]
    assert log["e_lat"].abs().max() > 1.5
    # Until it lost sight of v2 it tracked closely.
    before = log[log["t"] < hidden["t"].min()]
    assert before["e_lat"].abs().max() < 0.05


def test_cut_in_at_an_arc_length():
    result = cosim.run(paper_config("highway_lfp", "platoon.vehicles=3",
                                    "cut_ins=[{at=1000.0, behind=1}]"), progress=False)
    assert_roster(result, ids(3))
    cut = result.events[result.events["kind"] == "cut_in"]
    assert len(cut) == 1 and cut["l"].iloc[0] == pytest.approx(1000.0, abs=1.0)
    assert cut["vehicle"].iloc[0] == "v2"


@pytest.mark.parametrize("member", [1, 4])
def test_removing_the_leader_or_the_last_member(member):
    """The leader leaves: v2 leads the rest (its index stays 2, it follows no one and is
    judged as the chain's first); the last leaves: the others are untouched."""
    result = cosim.run(paper_config("paper_lfp", "platoon.vehicles=4", "simulation.max_time=40",
                                    f"removals=[{{time=20.0, member={member}}}]"),
                       progress=False)
    gone = f"v{member}"
    assert_roster(result, ids(4), left=(gone,), complete=False)     # stopped at 40 s
    assert "time limit" in result.meta["message"]
    assert list(dict.fromkeys(result.trajectory["vehicle"])) == ids(4)
    left = result.events[result.events["kind"] == "member_left"]
    assert list(left["vehicle"]) == [gone] and left["t"].iloc[0] == pytest.approx(20.0, abs=0.02)
    log = result.trajectory
    after = log[(log["vehicle"] == gone) & (log["t"] > 20.05)]
    assert after["l"].isna().all()  # no rows of it once it left
    stayed = log[(log["vehicle"] != gone) & (log["t"] > 20.05)]
    assert stayed["l"].notna().all() and set(stayed["vehicle"]) == set(ids(4)) - {gone}
    if member == 1:
        # v2 now leads: no predecessor's messages, so it steers like a leader (no u_l).
        v2 = log[(log["vehicle"] == "v2") & (log["t"] > 20.5)]
        assert v2["v2v_valid"].all()
        assert not ((result.events["kind"] == "v2v_fallback")
                    & (result.events["vehicle"] == "v2")).any()


def test_a_removed_member_is_recorded_and_the_chain_closes():
    result = cosim.run(paper_config("paper_lfp", "platoon.vehicles=4",
                                    "removals=[{time=30.0, member=2}]"), progress=False)
    assert_roster(result, ids(4), left=("v2",))
    events = result.events
    left = events[events["kind"] == "member_left"]
    assert list(left["vehicle"]) == ["v2"] and left["t"].iloc[0] == pytest.approx(30.0, abs=0.02)
    assert list(result.summary["vehicle"]) == ["v1", "v3", "v4"]
    members = result.meta["members"]
    assert list(members) == ["v1", "v2", "v3", "v4"]
    assert [members[v]["fate"] for v in members] == ["finished", "removed", "finished",
                                                     "finished"]
    assert members["v2"]["t"] == pytest.approx(30.0, abs=0.02)
    # v3 now learns from v1, and the chain stays string stable in e_lat.
    assert result.meta["string_stable"]["e_lat"] is True
    assert not ((events["kind"] == "v2v_fallback") & (events["vehicle"] == "v3")).any()


def test_lfp_stays_string_stable_with_100_ms_delay_and_20_percent_loss():
    """Messages are indexed by arc length and the follower is 20 m (2 s) behind: a 0.1 s
    delay and 20 % loss leave it plenty of data for its own arc length. The channel is
    honoured: the learned inputs differ from the ideal run's (lost and late messages), by
    little."""
    ideal = cosim.run(paper_config("paper_lfp"), progress=False)
    lossy = cosim.run(paper_config("paper_lfp", "v2v.delay=0.1", "v2v.loss=0.2"),
                      progress=False)
    for run in (ideal, lossy):
        assert_roster(run, ids(run.meta["config"]["platoon"]["vehicles"]))
    assert lossy.meta["string_stable"]["e_lat"] is True
    assert np.all(np.diff(lossy.summary["l2_e_lat"].to_numpy()) < 0.0)
    np.testing.assert_allclose(lossy.summary["l2_e_lat"], ideal.summary["l2_e_lat"], rtol=0.01)
    a, b = (run.trajectory for run in (ideal, lossy))
    followers = a["index"] > 1
    assert np.max(np.abs(a["u_l"][followers].to_numpy() - b["u_l"][followers].to_numpy())) > 1e-6


def test_v2v_delay_beyond_the_time_gap_falls_back_to_feedforward():
    """A 3 s delay against a 2 s gap: no follower ever has a message for its own arc length,
    so every follower logs v2v_valid = false throughout, one v2v_fallback interval over its
    whole run, and steers with u_l = k_ff kappa (the leader is untouched)."""
    result = cosim.run(paper_config("paper_lfp", "platoon.vehicles=3", "v2v.delay=3.0"),
                       progress=False)
    assert_roster(result, ids(3))
    log = result.trajectory
    followers = log[log["index"] > 1]
    assert not followers["v2v_valid"].any()
    assert log[log["index"] == 1]["v2v_valid"].all()
    fallback = result.events[result.events["kind"] == "v2v_fallback"]
    assert sorted(fallback["vehicle"]) == ["v2", "v3"]
    steps = followers.groupby("vehicle")["t"].count()
    step = result.meta["config"]["simulation"]["step"]
    assert result.meta["fallback_time_s"]["v2v_fallback"] == pytest.approx(
        {v: n * step for v, n in steps.items()}, abs=1e-6)


def test_sensing_range_shorter_than_the_spacing_hides_every_predecessor():
    """FF with sensing.range = 5 m and followers 20 m apart: no follower ever sees its
    predecessor, so each tracks the straight it was seeded with and logs sensing_valid =
    false throughout, with one sensing_fallback interval; the leader is unaffected."""
    result = cosim.run(paper_config("paper_ff", "platoon.vehicles=3", "sensing.range=5.0",
                                    "simulation.max_time=20"), progress=False)
    assert_roster(result, ids(3), complete=False)                   # stopped at 20 s
    assert "time limit" in result.meta["message"]
    log = result.trajectory
    assert list(dict.fromkeys(log["vehicle"])) == ids(3)
    assert not log[log["index"] > 1]["sensing_valid"].any()
    assert log[log["index"] == 1]["sensing_valid"].all()
    fallback = result.events[result.events["kind"] == "sensing_fallback"]
    assert sorted(fallback["vehicle"]) == ["v2", "v3"]
    assert result.meta["events"]["sensing_fallback"] == 2
    assert set(result.meta["events"]) <= {"sensing_fallback", "lane_departure"}


@pytest.mark.parametrize(("override", "needle"), [
    ("v2v.loss=1.5", "v2v.loss"),
    ("v2v.delay=-0.1", "v2v.delay"),
    ("platoon.car_following=Wiedemann", "car_following"),
    ("cut_ins=[{time=1.0, behind=1, vehicle='ghost'}]", "ghost"),
])
def test_bad_mixed_traffic_input_is_one_line_exit_2(override, needle, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "latcosim.cli", "run", str(EXPERIMENTS / "paper_lfp.toml"),
         "--set", "platoon.vehicles=2", "--set", override, "--quiet", "--out", str(tmp_path / "run")],
        capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert needle in lines[0]


def test_background_flows_and_random_trips_added_by_latcosim():
    """[[traffic]] on a plain network: a Poisson flow on the main line and random trips;
    the platoon is inserted among them (vehicles in its way are cleared and logged)."""
    main = [f"main_{i}" for i in range(1, 29)]
    config = paper_config(
        "highway_lfp", "platoon.vehicles=3", "platoon.depart=40.0",
        f"traffic=[{{route={main!r}, vehicles_per_hour=1500.0, lane='random'}}, "
        "{vehicles_per_hour=300.0}]".replace("'", '"'))
    result = cosim.run(config, progress=False)
    assert_roster(result, ids(3))
    # Vehicles of the flows stood where the platoon was inserted: cleared and logged, each
    # a background vehicle (no platoon number).
    cleared = result.events[result.events["kind"] == "cleared"]
    assert len(cleared) >= 1 and result.meta["events"]["cleared"] == len(cleared)
    assert not cleared["vehicle"].isin(ids(3)).any()
    assert result.meta["string_stable"]["e_lat"] is True
    assert result.summary["min_lateral_clearance"].notna().any()
