"""Named hostile inputs that need no SUMO (issue 11): every config number validated at load,
result folders claimed safely, atomic writes, strict JSON, damaged results read back as one
line. The ones that run SUMO are in tests/integration/test_hostile_runs.py."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from latcosim.config import run_config as configuration
from latcosim.exceptions import ConfigError, LatcosimError
from latcosim.results import folder as folders
from latcosim.results.readback import ResultsError, read_meta, read_table
from latcosim.results.tables import Results, strict_json

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "experiments" / "paper_lfp_12.toml"


def load(*overrides: str):
    return configuration.load_file(PAPER, list(overrides))


# -- 3. every number validated at load, with its range in the message ------------------------
@pytest.mark.parametrize(("override", "needle"), [
    ("platoon.depart=inf", "platoon.depart must be a finite number"),
    ("platoon.depart=1e9", "platoon.depart must be in [0, 86400] s"),
    ("simulation.max_time=nan", "simulation.max_time must be a finite number"),
    ("simulation.max_time=1e9", "simulation.max_time must be in [0, 1e+06]"),
    ("simulation.laps=10000000", "simulation.laps must be in [1, 10000]"),
    ("simulation.step=1.0", "simulation.step must be in [0.001, 0.1] s"),
    ("simulation.step=1e-9", "simulation.step must be in [0.001, 0.1] s"),
    ("simulation.seed=-1", "simulation.seed must be in [0, 2147483647]"),
    ("output.grid_spacing=1e-9", "output.grid_spacing must be in [0.001, 100] m"),
    ("output.grid_spacing=inf", "output.grid_spacing must be a finite number"),
    ("v2v.jitter=nan", "v2v.jitter must be a finite number"),
    ("v2v.delay=inf", "v2v.delay must be a finite number"),
    ("v2v.delay=100.0", "v2v.delay must be in [0, 10] s"),
    ("sensing.position_noise=nan", "sensing.position_noise must be a finite number"),
    ("sensing.heading_noise=7.0", "sensing.heading_noise must be in [0, 3.1416] rad"),
    ("controller.k_p=[nan, 0.96]", "controller.k_p[0] must be a finite number"),
    ("controller.k_d=[0.0, inf]", "controller.k_d[1] must be a finite number"),
    ("controller.k_lp=[1e6]", "controller.k_lp[0] must be in [-1000, 1000]"),
    ("controller.k_lp=[-0.1, -0.2]", "controller.k_lp needs 1 value"),
    ("controller.k_ff=nan", "controller.k_ff must be a finite number"),
    ("vehicle.mass=nan", "vehicle.mass must be a finite number"),
    ("vehicle.mass=1e9", "vehicle.mass must be in [1, 100000]"),
    ("platoon.speed=inf", "platoon.speed must be a finite number"),
    ("platoon.speed=1000.0", "platoon.speed must be in (0, 100] m/s"),
    ("platoon.vehicles=100000", "platoon.vehicles must be in [1, 1000]"),
    ("road.smoothing_length=nan", "road.smoothing_length must be a finite number"),
    ("road.smoothing_length=1e-300", "road.smoothing_length must be in [0.01, 200] m"),
    ("road.lane_changes=[{edge='e', pos=1.0, length=nan, to_lane=1}]",
     "road.lane_changes[0].length must be a finite number"),
    ("road=5", "road must be a table"),
    ("platoon=[1, 2]", "platoon must be a table"),
    ("traffic=5", "traffic must be an array of tables"),
    ("traffic=[{vehicles_per_hour=1e9}]", "traffic.vehicles_per_hour must be in (0, 36000]"),
    ("cut_ins=[{time=nan}]", "cut_ins[0].time must be a finite number"),
    ("removals=[{time=inf, member=2}]", "removals[0].time must be a finite number"),
    ("simulation.max_time=10.0", "platoon.depart"),  # with depart below
])
def test_bad_numbers_are_one_line_errors_at_load(override, needle):
    overrides = [override]
    if override == "simulation.max_time=10.0":
        overrides.append("platoon.depart=20.0")
    if override.startswith("road.lane_changes"):
        # The paper's path file replaces road.lane_changes: test on a config without it.
        data = {"road": {"net": str(PAPER), "route": ["e"]}}
        with pytest.raises(ConfigError) as info:
            configuration.load(data, ROOT, overrides)
    else:
        with pytest.raises(ConfigError) as info:
            configuration.load_file(PAPER, overrides)
    message = str(info.value)
    assert needle in message and "\n" not in message


def test_laps_times_route_edges_is_bounded():
    with pytest.raises(ConfigError, match="drive fewer laps"):
        configuration.load({"road": {"net": "x.net.xml", "route": [f"e{k}" for k in range(200)]},
                            "simulation": {"laps": 10000}}, ROOT)


def test_the_paper_config_still_loads():
    config = load()
    assert config.simulation.step == 0.01 and config.output.grid_spacing == 0.1


def test_every_number_of_the_default_config_is_range_checked():
    """A config dataclass built directly (not from TOML) rejects nan as well."""
    from latcosim.config.run_config import OutputConfig, PlatoonConfig, SimulationConfig
    from latcosim.information.channel import ChannelConfig
    from latcosim.vehicle.bicycle import BicycleParameters

    for cls, name in [(PlatoonConfig, "depart"), (SimulationConfig, "max_time"),
                      (OutputConfig, "grid_spacing"), (ChannelConfig, "jitter"),
                      (BicycleParameters, "yaw_inertia")]:
        with pytest.raises(ValueError, match=name):
            cls(**{name: math.nan})


# -- 1. result folders -----------------------------------------------------------------------
def test_a_folder_with_the_users_config_is_refused(tmp_path):
    mine = tmp_path / "my"
    mine.mkdir()
    (mine / "config.toml").write_text("# my own config, with comments\n")
    with pytest.raises(folders.FolderError, match="not a latcosim result .config.toml.*"
                                                  "--overwrite"):
        folders.claim(mine)
    assert (mine / "config.toml").read_text() == "# my own config, with comments\n"
    assert sorted(p.name for p in mine.iterdir()) == ["config.toml"]  # no lock left either


def test_overwrite_keeps_the_users_config_and_replaces_only_latcosims_files(tmp_path):
    mine = tmp_path / "my"
    mine.mkdir()
    (mine / "config.toml").write_text("# mine\n")
    (mine / "notes.txt").write_text("keep\n")
    with folders.claim(mine, overwrite=True) as held:
        assert held.config_name == folders.RESOLVED_CONFIG
        tiny_results().export(mine, held)
    assert (mine / "config.toml").read_text() == "# mine\n"
    assert (mine / "notes.txt").read_text() == "keep\n"
    meta = read_meta(mine)
    assert meta[folders.MARKER]["config_file"] == folders.RESOLVED_CONFIG
    # A later run into the same folder (now latcosim's) still keeps the user's config.toml.
    with folders.claim(mine) as held:
        assert held.config_name == folders.RESOLVED_CONFIG
        tiny_results().export(mine, held)
    assert (mine / "config.toml").read_text() == "# mine\n"


@pytest.mark.parametrize("make", ["file", "parent_file", "read_only", "empty"])
def test_bad_output_paths_are_refused_before_the_run(tmp_path, make):
    if make == "file":
        target = tmp_path / "out"
        target.write_text("x")
        needle = "is a file"
    elif make == "parent_file":
        (tmp_path / "parent").write_text("x")
        target, needle = tmp_path / "parent" / "out", "is a file"
    elif make == "read_only":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only folders")
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        target, needle = locked / "out", "cannot create"
    else:
        target, needle = Path(""), "holds files that are not a latcosim result"
        os.chdir(tmp_path)
        (tmp_path / "something.txt").write_text("x")
    with pytest.raises(folders.FolderError, match=needle):
        folders.claim(target)


def test_a_second_claim_on_a_folder_is_refused_while_the_first_holds_it(tmp_path):
    out = tmp_path / "run"
    with folders.claim(out):
        code = ("import sys; from latcosim.results import folder\n"
                "try:\n    folder.claim(sys.argv[1])\nexcept folder.FolderError as e:\n"
                "    print(e); sys.exit(2)\n")
        other = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True,  # noqa: PLW1510
                               text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert other.returncode == 2 and "in use by another latcosim process" in other.stdout
        assert str(os.getpid()) in other.stdout
    assert not out.exists()  # created by the claim, never written: removed


def test_a_lock_held_by_another_process_is_seen(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    code = ("import sys, time; from latcosim.results import folder\n"
            "c = folder.claim(sys.argv[1]); print('held', flush=True); time.sleep(30)\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE,
                              text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "held"
        assert folders.locked_by_other(out)
        (out / "stderr.txt").write_text("x")
        assert folders.clear_for_rerun(out) is False and (out / "stderr.txt").exists()
    finally:
        holder.kill()
        holder.wait()
    assert not folders.locked_by_other(out)
    assert folders.clear_for_rerun(out) and not (out / "stderr.txt").exists()


# -- 2. atomic writes, headers, strict JSON --------------------------------------------------
def tiny_results(complete: bool = True, rows: bool = True) -> Results:
    path = pd.DataFrame({"l": [0.0, 1.0], "x": [0.0, 1.0], "y": [0.0, 0.0],
                         "heading": [0.0, 0.0], "curvature": [0.0, 0.0]})
    if rows:
        errors = pd.DataFrame({"vehicle": ["v1"], "index": [1], "l": [0.0], "e_lat": [0.0],
                               "e_heading": [0.0], "steer": [0.0], "speed": [1.0], "t": [0.0],
                               "platoon": [1]})
        summary = pd.DataFrame({"vehicle": ["v1"], "index": [1], "l2_e_lat": [0.0],
                                "l2_e": [0.0], "max_abs_e_lat": [0.0],
                                "ratio_e_lat": [np.nan], "ratio_e": [np.inf], "platoon": [1],
                                "min_lateral_clearance": [np.nan]})
    else:
        errors, summary = pd.DataFrame(), pd.DataFrame()
    meta = {"config": configuration.to_dict(load()), "versions": {"latcosim": "0"},
            "complete": complete, "message": "", "window": {"start": 0.0, "end": math.nan},
            "ratio": np.float64("nan")}
    return Results(path, pd.DataFrame(), errors, summary, meta, pd.DataFrame())


def test_meta_json_is_strict_json_without_nan(tmp_path):
    out = tiny_results().export(tmp_path / "run")
    text = (out / "meta.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    meta = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict {c}"))
    assert meta["window"]["end"] is None and meta["ratio"] is None
    assert strict_json({"a": [math.inf, 1.0]}) == {"a": [None, 1.0]}


def test_an_incomplete_run_writes_tables_that_parse(tmp_path):
    out = tiny_results(complete=False, rows=False).export(tmp_path / "run")
    for name in ("errors.csv", "summary.csv", "trajectory.csv", "events.csv", "path.csv"):
        table = pd.read_csv(out / name)
        assert len(table.columns) >= 5, name
    assert list(pd.read_csv(out / "summary.csv").columns[:3]) == ["vehicle", "index", "l2_e_lat"]


def test_an_export_over_an_earlier_result_never_mixes_them(tmp_path):
    """The new files are written beside the folder and moved in, meta.json last: a failure
    while writing leaves the old result whole; stale latcosim files go."""
    out = tmp_path / "run"
    tiny_results().export(out)
    (out / "theory_check.json").write_text("{}")
    before = (out / "meta.json").read_text()

    broken = tiny_results()
    broken.summary = None  # to_csv fails half way through the writing
    with pytest.raises(Exception):  # noqa: B017
        broken.export(out)
    assert (out / "meta.json").read_text() == before  # the old result, untouched
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]
    tiny_results().export(out)
    assert not (out / "theory_check.json").exists()  # stale: it belonged to the old result


def test_an_interrupt_during_the_export_marks_the_result_incomplete(tmp_path):
    results = tiny_results()
    out = results.export(tmp_path / "run", interrupted=lambda: True)
    meta = read_meta(out)
    assert meta["complete"] is False and "interrupted during the export" in meta["message"]


# -- 6. reading damaged results back: one line naming the file -------------------------------
@pytest.mark.parametrize(("damage", "needle"), [
    ("meta_not_json", "meta.json is not valid JSON"),
    ("meta_list", "meta.json holds a JSON list"),
    ("meta_missing", "meta.json is missing"),
    ("summary_empty", "summary.csv is empty"),
    ("summary_header_only", "summary.csv has no rows"),
    ("errors_renamed", "errors.csv lacks the column(s) e_lat"),
    ("path_text", "path.csv: column x holds values that are not numbers"),
    ("summary_binary", "summary.csv"),
])
def test_damaged_results_are_one_line_for_plot_and_check(tmp_path, damage, needle):
    from latcosim.results.plots import plot_results
    from latcosim.theory.check import check

    out = tiny_results().export(tmp_path / "run")
    if damage == "meta_not_json":
        (out / "meta.json").write_text("{not json")
    elif damage == "meta_list":
        (out / "meta.json").write_text("[1, 2]")
    elif damage == "meta_missing":
        (out / "meta.json").unlink()
    elif damage == "summary_empty":
        (out / "summary.csv").write_text("")
    elif damage == "summary_header_only":
        (out / "summary.csv").write_text("vehicle,index,l2_e_lat,l2_e,ratio_e_lat,ratio_e\n")
    elif damage == "errors_renamed":
        (out / "errors.csv").write_text("vehicle,index,l,elat,e_heading\nv1,1,0,0,0\n")
    elif damage == "path_text":
        (out / "path.csv").write_text("l,x,y,heading,curvature\n0,a,0,0,0\n")
    else:
        (out / "summary.csv").write_bytes(b"\x00\xff\xfe\x00" * 64)
    # plot draws a folder without meta.json (no verdict in the titles); check needs it.
    for reader in (check,) if damage == "meta_missing" else (check, plot_results):
        with pytest.raises(LatcosimError) as info:
            reader(out)
        assert needle in str(info.value) and "\n" not in str(info.value), reader


def test_read_table_names_the_file(tmp_path):
    (tmp_path / "summary.csv").write_text("\n")
    with pytest.raises(ResultsError, match=str(tmp_path / "summary.csv")):
        read_table(tmp_path, "summary.csv")


def test_sigterm_handler_turns_into_an_interrupt():
    from latcosim.cosim import interrupts

    interrupts.install()
    try:
        with pytest.raises(interrupts.Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):
                pass
        interrupts.defer()
        os.kill(os.getpid(), signal.SIGTERM)  # noted, not raised
        assert interrupts.received() == "SIGTERM"
    finally:
        interrupts.restore()


def test_a_sweep_keeps_another_sweeps_definition(tmp_path):
    from latcosim.studies.sweep_plan import expand, load_sweep
    from latcosim.studies.sweep_run import write_definition

    file = tmp_path / "s.toml"
    file.write_text(f'base = "{PAPER}"\nout = "out"\n[grid]\n"platoon.vehicles" = [2, 3]\n')
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text('{"sweep": {"file": "another"}}\n')
    sweep = load_sweep(file)
    write_definition(sweep, expand(sweep))
    kept = list(out.glob("sweep.previous-*.json"))
    assert len(kept) == 1 and json.loads(kept[0].read_text()) == {"sweep": {"file": "another"}}
    write_definition(sweep, expand(sweep))  # the same sweep again: resumed, nothing kept
    assert len(list(out.glob("sweep.previous-*.json"))) == 1
