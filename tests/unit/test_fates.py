"""Member fates and the verdict over a chain (pure logic, no SUMO)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from latcosim.cosim import fates
from latcosim.results.tables import Results


@pytest.mark.parametrize(("facts", "reason"), [
    (({"v5"}, set(), {"v5"}), "collision"),
    ((set(), {"v5"}, {"v5"}), "teleport"),
    ((set(), set(), {"v5"}), "route end"),
    (({"v4", "x"}, {"v6"}, {"v7"}), "unknown"),
])
def test_loss_reason_names_what_sumo_reported(facts, reason):
    assert fates.loss_reason("v5", *facts) == reason


def test_a_planned_removal_is_removed_not_lost():
    planned = fates.departure("v2", 30.0, 280.0, {"v2"}, set(), set(), {"v2"})
    assert planned["fate"] == "removed"
    unplanned = fates.departure("v3", 31.0, 270.0, {"v2"}, set(), set(), {"v3"})
    assert unplanned == {"fate": "lost", "reason": "route end", "t": 31.0, "l": 270.0,
                         "detail": fates.LOSS_EXPLANATIONS["route end"]}


def test_roster_keeps_order_and_every_member():
    departed = {"v2": {"fate": "lost", "reason": "route end", "t": 5.0, "l": 40.0}}
    present = {"v1": (9.0, 100.0), "v3": (9.0, 60.0)}
    done = fates.roster(["v1", "v2", "v3"], departed, present, finished=True)
    assert list(done) == ["v1", "v2", "v3"]
    assert [f["fate"] for f in done.values()] == ["finished", "lost", "finished"]
    assert done["v3"]["l"] == 60.0
    early = fates.roster(["v1", "v2", "v3"], departed, present, finished=False)
    assert [f["fate"] for f in early.values()] == ["running", "lost", "running"]


def test_a_broken_chain_has_no_verdict_a_planned_removal_keeps_it():
    verdict = {"e_lat": True, "e": True}
    members = ["v1", "v2", "v3"]
    removed = {"v1": {"fate": "finished"}, "v2": {"fate": "removed", "t": 3.0, "l": 30.0},
               "v3": {"fate": "finished"}}
    assert fates.chain_verdict(verdict, members, removed) == (verdict, "")
    broken = dict(removed, v2={"fate": "lost", "reason": "teleport", "t": 3.0, "l": 30.0})
    value, reason = fates.chain_verdict(verdict, members, broken)
    assert value is None
    assert reason == "chain broken: v2 lost (teleport) at t = 3.00 s, l = 30.0 m"
    # Another platoon's loss does not touch this one's verdict.
    assert fates.chain_verdict(verdict, ["v1", "v3"], broken) == (verdict, "")


def test_overall_verdict_is_null_if_any_platoon_has_none():
    yes, no = {"e_lat": True, "e": True}, {"e_lat": False, "e": True}
    assert fates.overall_verdict([yes, no]) == {"e_lat": False, "e": True}
    assert fates.overall_verdict([yes, None]) is None
    assert fates.overall_verdict([]) is None


def test_console_table_shows_lost_members_in_platoon_order():
    summary = pd.DataFrame({"vehicle": ["v1", "v3"], "index": [1, 3], "l2_e_lat": [1.0, 0.5],
                            "platoon": [1, 1]})
    members = {"v1": {"fate": "finished", "t": 9.0, "l": 100.0},
               "v2": {"fate": "lost", "reason": "route end", "t": 5.0, "l": 40.0},
               "v3": {"fate": "finished", "t": 9.0, "l": 60.0}}
    meta = {"members": members, "string_stable": None, "complete": False,
            "verdict_reason": "chain broken: v2 lost (route end) at t = 5.00 s, l = 40.0 m",
            "message": "chain broken"}
    text = Results(pd.DataFrame(), pd.DataFrame(), pd.DataFrame(), summary, meta).report()
    rows = text.splitlines()
    assert [r.split()[0] for r in rows[1:4]] == ["v1", "v2", "v3"]
    assert "lost (route end) at t = 5.00 s, l = 40.0 m" in rows[2]
    assert "members: 3: 2 finished, 1 lost" in text
    assert "string stable: null (chain broken: v2 lost" in text
    assert math.isnan(fates.roster(["v9"], {}, {}, True)["v9"]["t"])
