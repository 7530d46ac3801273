"""The paper's findings (Section IV), reproduced in SUMO on the test track with 12 vehicles."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from latcosim.cosim import loop as cosim
from latcosim.results import contract
from tests.integration.conftest import assert_roster, ids, paper_config


def test_lfp_lateral_error_norm_strictly_decreases(paper_runs):
    result = paper_runs["paper_lfp_12"]
    assert_roster(result, ids(12))
    assert result.meta["off_road"] == [] and result.meta["events"] == {}
    norms = result.summary.sort_values("index")["l2_e_lat"].to_numpy()
    assert len(norms) == 12
    assert np.all(np.diff(norms) < 0.0), norms
    assert result.meta["string_stable"]["e_lat"] is True
    # The decrease is substantial, not marginal: the last vehicle's norm is a fraction of the
    # leader's, and every ratio is clearly below one.
    assert norms[-1] < 0.1 * norms[0]
    assert result.summary["ratio_e_lat"].iloc[1:].max() < 0.9


def test_ff_norms_strictly_increase(paper_runs):
    result = paper_runs["paper_ff_12"]
    assert_roster(result, ids(12))
    summary = result.summary
    for column in ("l2_e_lat", "l2_e"):
        assert np.all(np.diff(summary[column].to_numpy()) > 0.0), summary[column].to_numpy()
    assert result.meta["string_stable"] == {"e_lat": False, "e": False}


@pytest.mark.parametrize("name", ["paper_lfp_12", "paper_ff_12"])
def test_every_member_finishes(paper_runs, name):
    """All 12 members stay in SUMO to the end, FF's off-road followers too (they cut the
    hairpin metres inside, where SUMO would cut a pose matched to the nearest lane down to
    one edge's route), and each has its norms over the whole window."""
    result = paper_runs[name]
    expected = [f"v{i}" for i in range(1, 13)]
    assert result.complete
    assert result.meta["left"] == []
    members = result.meta["members"]
    assert list(members) == expected
    assert {f["fate"] for f in members.values()} == {"finished"}
    lap = result.meta["path"]["length"]
    assert all(f["l"] >= lap for f in members.values())
    assert "member_left" not in result.meta["events"]
    assert sorted(result.summary["vehicle"], key=lambda v: int(v[1:])) == expected
    counts = result.errors.groupby("vehicle")["l"].count()
    assert sorted(counts.index, key=lambda v: int(v[1:])) == expected
    assert counts.nunique() == 1


def test_leaders_identical_across_strategies(paper_runs):
    """The leader's law is the same in FF and LFP: its errors must agree (an independent check
    that the strategies differ only in the followers)."""
    for run in paper_runs.values():
        assert run.summary["vehicle"].iloc[0] == "v1" and "v1" not in run.meta["left"]
    lfp = paper_runs["paper_lfp_12"].summary.set_index("index")
    ff = paper_runs["paper_ff_12"].summary.set_index("index")
    assert lfp.loc[1, "l2_e_lat"] == pytest.approx(ff.loc[1, "l2_e_lat"], rel=1e-5)


@pytest.mark.parametrize("name", ["paper_lfp_12", "paper_ff_12"])
def test_window_is_one_full_lap_for_everyone(paper_runs, name):
    result = paper_runs[name]
    path = result.path
    lap = result.meta["path"]["length"]
    assert result.meta["window"]["start"] == 0.0
    assert result.meta["window"]["end"] == pytest.approx(lap)
    assert result.complete
    assert result.errors.groupby("index")["e_lat"].count().min() == len(
        result.errors[result.errors["index"] == 1])
    assert not result.errors["e_lat"].isna().any()
    # The test track's desired path: ~1295 m, tightest radius ~7.4 m (the hairpin, lane 1).
    assert lap == pytest.approx(1295.1, abs=1.0)
    hairpin = 1.0 / np.abs(path["curvature"]).max()
    assert 7.0 < hairpin < 7.6


def test_ff_followers_run_off_the_road_and_are_flagged(paper_runs):
    result = paper_runs["paper_ff_12"]
    assert result.complete
    assert "v12" in result.meta["off_road"]
    last = result.trajectory[result.trajectory["vehicle"] == "v12"]
    assert last["off_road"].any()
    assert result.summary.set_index("index").loc[12, "max_abs_e_lat"] > 4.0


@pytest.mark.parametrize(("name", "strategy"), [("paper_lfp_12", "lfp"),
                                              ("paper_ff_12", "ff")])
def test_exports_follow_the_contract(paper_runs, tmp_path, name, strategy):
    """The exported folder holds exactly the columns, types, booleans and row order of
    latcosim/results/contract.py (the README's table is generated from it)."""
    result = paper_runs[name]
    out = result.export(tmp_path / "run")
    present = contract.conditions({strategy}, ff_followers=strategy == "ff", network_path=True,
                                  speed_cap=False)  # the paper configs keep their speed
    assert contract.problems(out, present) == []
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is True
    assert meta["versions"]["sumo"].startswith("1.")
    assert meta["config"]["platoon"]["vehicles"] == 12
    assert meta["string_stable"] == ({"e_lat": True, "e": True} if strategy == "lfp" else
                                     {"e_lat": False, "e": False})
    # The errors on the grid are the trajectory's errors at the same arc length.
    errors = pd.read_csv(out / "errors.csv")
    v3 = errors[errors["vehicle"] == "v3"]
    log = result.trajectory[result.trajectory["vehicle"] == "v3"]
    assert np.interp(500.0, log["l"], log["e_lat"]) == pytest.approx(
        np.interp(500.0, v3["l"], v3["e_lat"]), abs=1e-4)


def test_halving_the_step_changes_the_norms_by_less_than_one_percent():
    coarse = cosim.run(paper_config("paper_lfp", "platoon.vehicles=4"), progress=False)
    fine = cosim.run(paper_config("paper_lfp", "platoon.vehicles=4", "simulation.step=0.005"),
                     progress=False)
    for run in (coarse, fine):
        assert_roster(run, ids(4))
    for column in ("l2_e_lat", "l2_e"):
        a, b = coarse.summary[column].to_numpy(), fine.summary[column].to_numpy()
        assert np.max(np.abs(a / b - 1.0)) < 0.01, (column, a, b)
