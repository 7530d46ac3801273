"""Several platoons in one run, with real libsumo on the test track."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim import cosim
from tests.integration.conftest import paper_config

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def single():
    return cosim.run(paper_config("paper_lfp", "platoon.vehicles=3"), progress=False)


def test_k_platoons_on_a_route_each_match_the_single_platoon(single):
    """Three platoons of three, 100 m apart, at the paper's constant speed: each one drives
    the lap like the single platoon does, so its norms are the single platoon's."""
    many = cosim.run(paper_config("paper_lfp", "platoon.vehicles=3", "platoon.count=3"),
                     progress=False)
    assert many.complete
    summary = many.summary
    assert list(summary["vehicle"]) == [f"p{k}.v{i}" for k in (1, 2, 3) for i in (1, 2, 3)]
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
    verdicts = {p["strategy"]: p["string_stable"]["e_lat"] for p in results.meta["platoons"]}
    assert verdicts == {"lfp": True, "ff": False}
    assert results.meta["string_stable"]["e_lat"] is False
    s = results.summary
    lfp, ff = s[s["platoon"] == 1]["l2_e_lat"], s[s["platoon"] == 2]["l2_e_lat"]
    assert (np.diff(lfp) < 0).all() and (np.diff(ff) > 0).all()
    # Exports: one table over both platoons, platoon column last, both groups' columns.
    out = results.export(tmp_path / "run")
    trajectory = pd.read_csv(out / "trajectory.csv", low_memory=False)
    assert trajectory.columns[-1] == "platoon"
    assert {"u_l", "e_lat_ref"} <= set(trajectory.columns)
    assert set(trajectory["vehicle"]) == {f"p{k}.v{i}" for k in (1, 2) for i in (1, 2, 3)}
    errors = pd.read_csv(out / "errors.csv")
    assert errors.groupby("vehicle")["l"].count().nunique() == 1


def test_a_long_run_streams_to_disk_and_gives_the_same_norms(single):
    """Two laps: the log outgrows one block and spills to disk; the first lap's errors are
    the one-lap run's."""
    two = cosim.run(paper_config("paper_lfp", "platoon.vehicles=3", "simulation.laps=2"),
                    progress=False)
    assert two.complete and two.meta["window"]["end"] == pytest.approx(
        2 * single.meta["window"]["end"], rel=1e-9)
    errors = two.errors
    first = errors[errors["l"] <= single.meta["window"]["end"]]
    one = single.errors
    np.testing.assert_allclose(first["e_lat"].to_numpy(), one["e_lat"].to_numpy(),
                               atol=1e-9)
