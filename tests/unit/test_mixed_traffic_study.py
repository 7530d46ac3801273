"""The run loop shared by the mixed-traffic grid studies (experiments/mixed_traffic/study.py),
without SUMO: runs that fail at the config, the table of a grid, the exit status, options."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "mixed_traffic"))

import study


def test_event_seconds_sums_the_durations_of_one_kind():
    events = pd.DataFrame({"kind": ["v2v_fallback", "other", "v2v_fallback", "v2v_fallback"],
                           "detail": ["v2 (1.20 s)", "(9 s)", "v3 (0.30 s)", "no duration"]})
    seconds, rows = study.event_seconds(events, "v2v_fallback")
    assert seconds == pytest.approx(1.5)
    assert rows == 3


def test_a_run_that_fails_is_a_row_not_an_error():
    case = {"delay": -1.0}
    row, per_vehicle = study.run_case(case, ROOT / "experiments" / "paper_lfp.toml",
                                      ["v2v.delay=-1.0"], measure=None)
    assert row["delay"] == -1.0
    assert row["complete"] is False
    assert row["message"].startswith("ConfigError")
    assert per_vehicle.empty


def test_grid_table_keeps_the_columns_in_order_and_prints_progress(capsys):
    def run(case):
        row = dict(case, complete=case["x"] > 0, wall_s=1.0, message="")
        return row, pd.DataFrame({"index": [1, 2], "x": [case["x"]] * 2})

    table, per_vehicle = study.run_grid([{"x": 1.0}, {"x": -1.0}], run,
                                        lambda case, row: f"x {case['x']:g}",
                                        ["x", "complete", "missing", "wall_s"])
    assert list(table.columns) == ["x", "complete", "missing", "wall_s"]
    assert table["missing"].isna().all()
    assert len(per_vehicle) == 4
    assert capsys.readouterr().out.splitlines() == ["[1/2] x 1 (1 s)", "[2/2] x -1 (1 s)"]
    assert study.report_incomplete(table.assign(message="boom"), lambda r: f"x {r['x']:g}") == 1
    assert capsys.readouterr().err == "incomplete: x -1: boom\n"
    assert study.report_incomplete(table.iloc[:1], str) == 0


def test_options_take_the_grid_axes_and_the_switch(tmp_path):
    axes = [("--delays", (0.0, 0.1), "delays [s]"), ("--losses", (0.0,), "losses")]
    args = study.parse_args([], "d", tmp_path, "label", axes, ("--no-bursty", "no bursts"))
    assert (args.out, args.vehicles, args.delays, args.losses) == (tmp_path, 6, [0.0, 0.1],
                                                                   [0.0])
    assert not (args.no_bursty or args.keep_runs or args.quiet)
    args = study.parse_args(["--delays", "0.3", "--no-bursty", "--vehicles", "3"], "d",
                            tmp_path, "label", axes, ("--no-bursty", "no bursts"))
    assert (args.delays, args.no_bursty, args.vehicles) == ([0.3], True, 3)
