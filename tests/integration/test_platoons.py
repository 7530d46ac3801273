"""Several platoons in one run, with real libsumo on the test track."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim.cosim import loop as cosim
from latcosim.results import contract
from tests.integration.conftest import assert_roster, ids, paper_config

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def single():
    return cosim.run(paper_config("paper_lfp", "platoon.vehicles=3"), progress=False)


def test_k_platoons_on_a_route_each_match_the_single_platoon(single):
    """Three platoons of three, 100 m apart, at the paper's constant speed: each one drives
    the lap like the single platoon does, so its norms are the single platoon's."""
    many = cosim.run(paper_config("paper_lfp", "platoon.vehicles=3", "platoon.count=3"),
                     progress=False)
    assert_roster(single, ids(3))
    assert_roster(many, ids(3, platoons=3))
    summary = many.summary
    assert list(summary["platoon"]) == [1, 1, 1, 2, 2, 2, 3, 3, 3]
    assert [p["vehicles"] for p in many.meta["platoons"]] == [
        [f"p{k}.v{i}" for i in (1, 2, 3)] for k in (1, 2, 3)]
    for k in (1, 2, 3):
        part = summary[summary["platoon"] == k]
        np.testing.assert_allclose(part["l2_e_lat"], single.summary["l2_e_lat"], rtol=1e-5)
        assert np.isnan(part["ratio_e_lat"].iloc[0])  # a leader has no predecessor
    assert [p["platoon"] for p in many.meta["platoons"]] == [1, 2, 3]
    assert all(p["string_stable"] == {"e_lat": True, "e": True} for p in many.meta["platoons"])
    # The second platoon's leader starts 2 spacings + headway behind the first's.
    l0 = many.meta["initial_conditions"]["l0"]
    assert l0[0] - l0[3] == pytest.approx(2 * 20.0 + 60.0)


def test_platoons_with_their_own_strategies(tmp_path):
    """An LFP platoon and an FF platoon behind it: each keeps its own finding (LFP norms
    decrease, FF norms grow), judged per platoon; the run's verdict is false."""
    config = paper_config("paper_lfp", "platoon.vehicles=3",
                          "platoons=[{strategy='lfp'}, {strategy='ff', start=120.0}]")
    results = cosim.run(config, progress=False)
    assert_roster(results, ids(3, platoons=2))
    verdicts = {p["strategy"]: p["string_stable"]["e_lat"] for p in results.meta["platoons"]}
    assert verdicts == {"lfp": True, "ff": False}
    assert results.meta["string_stable"]["e_lat"] is False
    s = results.summary
    lfp, ff = s[s["platoon"] == 1]["l2_e_lat"], s[s["platoon"] == 2]["l2_e_lat"]
    assert (np.diff(lfp) < 0).all() and (np.diff(ff) > 0).all()
    # Exports: one table over both platoons with both laws' columns, exactly the contract's
    # (each law's columns empty for the other platoon's vehicles).
    out = results.export(tmp_path / "run")
    present = contract.conditions({"lfp", "ff"}, ff_followers=True, network_path=True,
                                  several_groups=True, speed_cap=False)
    assert contract.problems(out, present) == []
    trajectory = pd.read_csv(out / "trajectory.csv", low_memory=False)
    assert list(dict.fromkeys(trajectory["vehicle"])) == ids(3, platoons=2)
    lfp_rows = trajectory["platoon"] == 1
    assert trajectory.loc[lfp_rows, "u_l"].notna().all()
    assert trajectory.loc[lfp_rows, "e_lat_ref"].isna().all()
    assert trajectory.loc[~lfp_rows, "u_l"].isna().all()
    errors = pd.read_csv(out / "errors.csv")
    assert errors.groupby("vehicle")["l"].count().nunique() == 1


def test_a_long_run_streams_to_disk_and_gives_the_same_norms(single):
    """Two laps: the log outgrows one block and spills to disk; the first lap's errors are
    the one-lap run's."""
    two = cosim.run(paper_config("paper_lfp", "platoon.vehicles=3", "simulation.laps=2"),
                    progress=False)
    assert_roster(two, ids(3))
    assert two.meta["window"]["end"] == pytest.approx(
        2 * single.meta["window"]["end"], rel=1e-9)
    errors = two.errors
    first = errors[errors["l"] <= single.meta["window"]["end"]]
    one = single.errors
    np.testing.assert_allclose(first["e_lat"].to_numpy(), one["e_lat"].to_numpy(),
                               atol=1e-9)
