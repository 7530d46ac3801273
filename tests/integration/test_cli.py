"""The command line on real files: runs, plots, bad input (one line, exit 2), Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from latcosim.api import load
from latcosim.config import run_config as configuration
from latcosim.results import contract
from tests.integration.conftest import EXPERIMENTS, TEST_TRACK, assert_roster

NET = TEST_TRACK / "test_track.net.xml"
LAP = ("start_straight turn_1 turn_2 back_straight s_bend hairpin_approach hairpin "
       "main_straight")


def latcosim(*args, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "latcosim.cli", *map(str, args)],
                          check=False, capture_output=True, text=True, timeout=600, **kwargs)


def quick(*extra):
    return ("run", "--net", NET, "--route", LAP, "--strategy", "lfp", "--vehicles", "2",
            "--speed", "10", *extra)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick") / "run"
    result = latcosim(*quick("--gap", "25", "--out", out, "--quiet"))
    return result, out


def test_quick_run_without_a_config(quick_run):
    result, out = quick_run
    assert result.returncode == 0, result.stderr
    assert_roster(load(out), ["v1", "v2"])
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is True
    assert meta["left"] == [] and meta["events"] == {}
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["vehicle"]) == ["v1", "v2"]
    trajectory = pd.read_csv(out / "trajectory.csv")
    assert list(dict.fromkeys(trajectory["vehicle"])) == ["v1", "v2"]
    assert contract.problems(out, contract.conditions({"lfp"}, network_path=True)) == []
    assert meta["config"]["platoon"]["spacing"] == 25.0
    assert meta["window"]["end"] == pytest.approx(meta["path"]["length"])


def test_resolved_config_reruns_the_same_experiment(quick_run, tmp_path):
    """``latcosim run RESULTS/config.toml`` repeats the run: the same config and, the run
    being deterministic, the same tables to the last digit."""
    _, out = quick_run
    again = configuration.load_file(out / "config.toml")
    assert configuration.to_dict(again) == json.loads((out / "meta.json").read_text())["config"]
    rerun = tmp_path / "rerun"
    result = latcosim("run", out / "config.toml", "--out", rerun, "--quiet")
    assert result.returncode == 0, result.stderr
    for name in ("summary.csv", "errors.csv", "trajectory.csv", "events.csv", "path.csv"):
        assert (rerun / name).read_bytes() == (out / name).read_bytes(), name
    config = json.loads((rerun / "meta.json").read_text())["config"]
    assert config["output"].pop("directory") == str(rerun)
    expected = configuration.to_dict(again)
    expected["output"].pop("directory")
    assert config == expected


def test_plot_writes_the_figures(quick_run, tmp_path):
    _, out = quick_run
    result = latcosim("plot", out, "--out", tmp_path)
    assert result.returncode == 0, result.stderr
    # What the figures draw is tested on synthetic tables (tests/unit/test_plots.py); here:
    # the command draws every figure of a real run.
    for name in ("paths.png", "lateral_error.png", "heading_error.png", "l2_norms.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _bad_inputs(tmp):
    garbage = tmp / "garbage.net.xml"
    garbage.write_text("<net><edge id='a'")
    bad_toml = tmp / "bad.toml"
    bad_toml.write_text("[road\nnet = 1")
    short = tmp / "short.csv"
    short.write_text("x,y\n0,0\n4,0\n")
    unknown_key = tmp / "unknown.toml"
    unknown_key.write_text(f'[road]\nnet = "{NET}"\nroute = ["hairpin"]\n[platoon]\nvehicels = 3\n')
    return {
        "missing config": (("run", tmp / "nope.toml"), "not found"),
        "malformed config": (("run", bad_toml), "malformed"),
        "unknown config key": (("run", unknown_key), "platoon.vehicels"),
        "missing network": (("run", "--net", tmp / "none.net.xml", "--route", "a",
                             "--strategy", "lfp", "--vehicles", "2", "--speed", "10"),
                            "not found"),
        "malformed network": (("run", "--net", garbage, "--route", "a", "--strategy", "lfp",
                               "--vehicles", "2", "--speed", "10"), "cannot read"),
        "unknown edge": (quick()[:4] + ("start_straight no_such_edge",) + quick()[5:],
                         "no_such_edge"),
        "disconnected route": (quick()[:4] + ("start_straight turn_2",) + quick()[5:],
                               ("no lane sequence drives the route from 'start_straight' to "
                               "'turn_2'")),
        "zero vehicles": (quick()[:-3] + ("0", "--speed", "10"), "vehicles"),
        "negative speed": (quick()[:-1] + ("-3",), "speed"),
        "unknown strategy": (quick("--set", "controller.strategy=pid"), "pid"),
        "missing options": (("run", "--net", NET), "--route"),
        "plot of a missing folder": (("plot", tmp / "no_results"), "not found"),
        "unknown option": (quick("--vehicle-count", "3"), "--vehicle-count"),
        "lane index": (quick("--lane", "5"), "no lane 5"),
        "short polyline": (quick("--set", f"road.polyline={short}"), "too short"),
    }


@pytest.mark.parametrize("case", [
    "missing config", "malformed config", "unknown config key", "missing network",
    "malformed network", "unknown edge", "disconnected route", "zero vehicles",
    "negative speed", "unknown strategy", "missing options", "plot of a missing folder",
    "unknown option", "lane index", "short polyline"])
def test_bad_input_is_one_line_and_exit_status_2(case, tmp_path):
    args, needle = _bad_inputs(tmp_path)[case]
    result = latcosim(*args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert needle in lines[0]


def test_ctrl_c_keeps_what_was_recorded(tmp_path):
    out = tmp_path / "interrupted"
    process = subprocess.Popen(
        [sys.executable, "-m", "latcosim.cli", "run", str(EXPERIMENTS / "paper_lfp_12.toml"),
         "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120  # SUMO's log appears when SUMO starts (a busy machine
    while not (out / "sumo.log").exists() and time.monotonic() < deadline:  # may take long)
        time.sleep(0.2)
    time.sleep(6.0)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    meta = json.loads((out / "meta.json").read_text())
    assert meta["complete"] is False
    assert meta["message"].startswith("interrupted")
    trajectory = pd.read_csv(out / "trajectory.csv")
    assert trajectory["t"].max() > 0.5
    assert set(trajectory["vehicle"]) == {f"v{i}" for i in range(1, 13)}
