"""Named hostile cases that run real SUMO (issue 11): the diverging gains that crashed
libsumo, result folders that are someone else's or in use, Ctrl-C and SIGTERM, SUMO's own
messages, unknown traffic routes and malformed scenarios, and sweeps whose runs must not
outlive them or be disturbed by a resumed sweep."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from tests.integration.conftest import EXPERIMENTS, ROOT

PAPER = EXPERIMENTS / "paper_lfp_12.toml"
SMALL = ("--set", "platoon.vehicles=3", "--set", "output.figures=false")
TABLES = ("path.csv", "trajectory.csv", "errors.csv", "summary.csv", "events.csv")


def latcosim(*args, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "latcosim.cli", *map(str, args)], check=False,
                          capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "latcosim.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


def one_line(stderr: str) -> list[str]:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert "Traceback" not in stderr, stderr
    return lines


def parses(out: Path) -> dict:
    """Every table parses (a header at least) and meta.json is strict JSON."""
    for name in TABLES:
        assert len(pd.read_csv(out / name).columns) >= 5, name
    return json.loads((out / "meta.json").read_text(),
                      parse_constant=lambda c: pytest.fail(f"meta.json holds {c}"))


def test_diverging_gains_end_the_run_before_sumo_gets_the_pose(tmp_path):
    """k_p = [-2, -3] turned the vehicles around and crashed libsumo (exit 139, nothing
    written); now the run stops with the data so far and one line."""
    out = tmp_path / "diverged"
    result = latcosim("run", PAPER, "--out", out, "--quiet", *SMALL,
                      "--set", "controller.k_p=[-2.0, -3.0]")
    assert result.returncode == 2, result.stderr
    lines = one_line(result.stderr)
    assert len(lines) == 1 and "diverged" in lines[0] and "controller gains" in lines[0], lines
    meta = parses(out)
    assert meta["complete"] is False and "turned around" in meta["message"]
    trajectory = pd.read_csv(out / "trajectory.csv")
    assert trajectory["t"].max() > 0.5 and trajectory[["x", "y"]].abs().max().max() < 1e5
    events = pd.read_csv(out / "events.csv")
    assert "diverged" in set(events["kind"])


def test_out_onto_the_users_folder_is_refused_before_sumo_starts(tmp_path):
    mine = tmp_path / "my"
    mine.mkdir()
    text = PAPER.read_text().replace('"../sumo_nets', f'"{EXPERIMENTS.parent}/sumo_nets')
    (mine / "config.toml").write_text(text + "\n# my comments\n")
    (mine / "summary.csv").write_text("mine\n")
    before = {p.name: p.read_bytes() for p in mine.iterdir()}
    started = time.monotonic()
    result = latcosim("run", mine / "config.toml", "--out", mine, "--quiet")
    assert result.returncode == 2 and time.monotonic() - started < 30
    assert len(one_line(result.stderr)) == 1 and "--overwrite" in result.stderr
    assert {p.name: p.read_bytes() for p in mine.iterdir()} == before
    empty = latcosim("run", mine / "config.toml", "--out", "", "--quiet", cwd=mine)
    assert empty.returncode == 2 and "not a latcosim result" in empty.stderr
    assert {p.name: p.read_bytes() for p in mine.iterdir()} == before


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path):
    out = tmp_path / "shared"
    first = start("run", PAPER, "--out", out, "--quiet", *SMALL)
    try:
        deadline = time.monotonic() + 60
        while not (out / ".latcosim.lock").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        second = latcosim("run", PAPER, "--out", out, "--quiet", *SMALL)
        assert second.returncode == 2, second.stderr
        assert "in use by another latcosim process" in second.stderr
        assert len(one_line(second.stderr)) == 1
    finally:
        _, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert parses(out)["complete"] is True


@pytest.mark.parametrize(("signal_number", "word"), [(signal.SIGTERM, "terminated"),
                                                     (signal.SIGINT, "interrupted")])
def test_a_signal_during_the_loop_keeps_what_was_recorded(tmp_path, signal_number, word):
    out = tmp_path / "signalled"
    process = start("run", PAPER, "--out", out, "--quiet", *SMALL)
    deadline = time.monotonic() + 60
    while not (out / "sumo.log").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(3.0)  # into the loop
    process.send_signal(signal_number)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    meta = parses(out)
    assert meta["complete"] is False and meta["message"].startswith(word), meta["message"]


def test_ctrl_c_at_the_start_leaves_nothing_half_written(tmp_path):
    out = tmp_path / "early"
    process = start("run", PAPER, "--out", out, "--quiet", *SMALL)
    time.sleep(1.0)  # imports, config, the path: before the loop
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    one_line(stderr)
    if (out / "meta.json").exists():  # the signal came late: a complete set of files
        parses(out)
    else:
        assert not [p for p in tmp_path.rglob("*.csv")]


def test_unknown_traffic_route_and_malformed_scenario_are_one_line(tmp_path):
    bad_route = latcosim("run", PAPER, "--out", tmp_path / "a", "--quiet", *SMALL,
                         "--set", "traffic=[{route=['nope'], vehicles_per_hour=100.0}]")
    assert bad_route.returncode == 2 and "traffic[0].route edge 'nope'" in bad_route.stderr
    assert len(one_line(bad_route.stderr)) == 1
    scenario = tmp_path / "bad.sumocfg"
    scenario.write_text('<configuration><input><net-file value="x.net.xml"/>')
    bad = latcosim("run", PAPER, "--out", tmp_path / "b", "--quiet", *SMALL,
                   "--set", f"road.sumocfg={str(scenario)!r}")
    assert bad.returncode == 2, bad.stderr
    lines = one_line(bad.stderr)
    assert len(lines) == 1 and "sumo.log" in lines[0]


def test_sumos_own_messages_go_to_a_log_named_in_one_line(tmp_path):
    out = tmp_path / "log"
    result = latcosim("run", PAPER, "--out", out, "--quiet", *SMALL,
                      "--set", "simulation.sumo_options=['--bogus-option', '1']")
    assert result.returncode == 2
    lines = one_line(result.stderr)
    assert len(lines) == 1 and "Error:" in lines[0] and str(out / "sumo.log") in lines[0]
    assert "bogus-option" in (out / "sumo.log").read_text()


def test_a_channel_that_delivers_nothing_is_warned_about(tmp_path):
    out = tmp_path / "silent"
    result = latcosim("run", PAPER, "--out", out, "--quiet", *SMALL,
                      "--set", "v2v.delay=10.0", "--set", "simulation.max_time=6.0")
    assert result.returncode == 2  # the time limit ends it: incomplete
    assert "no V2V message arrives" in result.stderr
    meta = parses(out)
    assert any("no V2V message arrives" in w for w in meta["warnings"])
    trajectory = pd.read_csv(out / "trajectory.csv")
    assert not trajectory.loc[trajectory["index"] > 1, "v2v_valid"].any()


def sweep_file(tmp_path: Path, body: str) -> Path:
    file = tmp_path / "sweep.toml"
    file.write_text(f'base = "{PAPER}"\nout = "out"\n{body}\n[set]\n"platoon.vehicles" = 2\n'
                    '"output.figures" = false\n')
    return file


def _children_running(out: Path) -> list[int]:
    pids = []
    for lock in (out / "runs").glob("*/.latcosim.lock"):
        text = lock.read_text().strip()
        if text.isdigit():
            pids.append(int(text))
    return [p for p in pids if _alive(p)]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    try:  # a zombie is dead
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


def test_a_killed_sweep_takes_its_runs_with_it(tmp_path):
    file = sweep_file(tmp_path, '[grid]\n"platoon.speed" = [10.0]\n')
    sweep = start("sweep", file, "--workers", "1", "--quiet")
    out = tmp_path / "out"
    deadline = time.monotonic() + 60
    while not _children_running(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    children = _children_running(out)
    assert children, "the run never started"
    time.sleep(2.0)
    sweep.kill()  # SIGKILL: no chance to clean up itself
    sweep.communicate(timeout=30)
    deadline = time.monotonic() + 60
    while any(_alive(p) for p in children) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in children), "a run outlived its sweep"


def test_a_resumed_sweep_leaves_a_folder_held_by_a_live_process_alone(tmp_path):
    file = sweep_file(tmp_path, '[grid]\n"platoon.speed" = [10.0]\n')
    dry = latcosim("sweep", file, "--dry-run")
    point = dry.stdout.split()[0]
    held = tmp_path / "out" / "runs" / point
    held.mkdir(parents=True)
    (held / "stderr.txt").write_text("the other run's\n")
    code = ("import sys, time; from latcosim.results import folder\n"
            "c = folder.claim(sys.argv[1]); print('held', flush=True); time.sleep(120)\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(held)], stdout=subprocess.PIPE,
                              text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "held"
        result = latcosim("sweep", file, "--workers", "1", "--quiet")
        assert result.returncode == 1, result.stderr
        assert "left alone" in result.stdout + result.stderr
        assert (held / "stderr.txt").read_text() == "the other run's\n"
        assert not (held / "done.json").exists()
    finally:
        holder.kill()
        holder.wait()


def test_a_sweep_refuses_a_folder_that_is_not_a_sweeps(tmp_path):
    file = sweep_file(tmp_path, '[grid]\n"platoon.speed" = [10.0]\n')
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("x")
    refused = latcosim("sweep", file, "--out", foreign, "--quiet")
    assert refused.returncode == 2 and "not a latcosim sweep" in refused.stderr
    assert sorted(p.name for p in foreign.iterdir()) == ["thesis.tex"]


# -- 7. one line always: the CLI's safety net ------------------------------------------------
run_cli = latcosim


@pytest.mark.parametrize("args", [
    ("analyze", PAPER, "--set", "controller.k_p=[nan, 0.96]"),
    ("analyze", PAPER, "--set", "controller.k_lp=[inf]"),
    ("design", PAPER, "--grid", "KLP=-0.2:0:20000,KLD=-1:0:20000"),
    ("design", PAPER, "--grid", "KLP=-0.2:0:nan,KLD=-1:0:3"),
    ("design", PAPER, "--speeds", "5:nan:3", "--grid", "KLP=-0.2:0:2,KLD=-1:0:2"),
    ("sweep", "missing_sweep.toml", "--scheduler", "bogus://nowhere"),
    ("check", "no_such_folder"),
    ("plot", "no_such_folder"),
    ("run", PAPER, "--set", "road=5"),
    ("run", PAPER, "--set", "simulation.max_time=nan"),
])
def test_hostile_cli_input_is_one_line_with_status_2(tmp_path, args):
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("latcosim: error:"), result.stderr
    assert "Traceback" not in result.stderr + result.stdout


def test_a_bogus_scheduler_is_one_line(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'base = "{PAPER}"\nout = "o"\n[grid]\n"platoon.vehicles" = [2]\n')
    result = run_cli("sweep", sweep, "--scheduler", "bogus://nowhere", cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "bogus://nowhere" in result.stderr


def test_gui_without_a_display_fails_fast(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([sys.executable, "-m", "latcosim.cli", "run", str(PAPER), "--gui",  # noqa: PLW1510
                             "--out", str(tmp_path / "g"), "--quiet"], capture_output=True,
                            text=True, timeout=60, env={**env, "PYTHONPATH": str(ROOT)})
    assert result.returncode == 2 and "needs a display" in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "g").exists()
