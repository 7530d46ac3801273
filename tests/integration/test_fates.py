"""Every platoon member accounted for: fates in meta.json, the verdict over a broken chain
(real libsumo runs)."""

from __future__ import annotations

import pytest

from latcosim import cosim
from latcosim.cli import main
from tests.integration.conftest import paper_config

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
    assert result.complete, result.meta["message"]
    assert [f["fate"] for f in result.meta["members"].values()] == ["finished"] * 3
    assert result.meta["string_stable"] is not None
    assert list(result.summary["vehicle"]) == ["v1", "v2", "v3"]
