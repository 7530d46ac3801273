"""The Python API (latcosim.run / load / analyze) on real libsumo runs, and the runnable
example experiments/api/notebook_example.py."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

import latcosim
import latcosim.api  # a submodule: imported here, not left to another test
from latcosim.exceptions import LatcosimError
from tests.integration.conftest import EXPERIMENTS, ROOT, assert_roster, ids

EXAMPLE = EXPERIMENTS / "api" / "notebook_example.py"


@pytest.fixture(scope="module")
def example_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("api_example") / "run"
    result = subprocess.run([sys.executable, str(EXAMPLE), str(out)], check=False, capture_output=True,
                            text=True, timeout=600, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert "string stable: {'e_lat': True, 'e': True}" in result.stdout
    return out


def test_example_writes_a_results_folder_the_cli_would(example_out):
    for name in ("errors.csv", "trajectory.csv", "path.csv", "summary.csv", "events.csv",
                 "meta.json", "config.toml", "figures/paths.png"):
        assert (example_out / name).is_file(), name


def test_load_gives_the_same_object_back(example_out, tmp_path):
    run = latcosim.load(example_out)
    assert isinstance(run, latcosim.Run)
    summary = pd.read_csv(example_out / "summary.csv")
    pd.testing.assert_frame_equal(run.summary, summary)
    assert run.string_stable == {"e_lat": True, "e": True} == run.meta["string_stable"]
    assert list(run.summary["vehicle"]) == ["v1", "v2", "v3", "v4"]
    # LFP on the test track: every follower's L2 ratio below one (the paper's Fig. 9)
    assert (run.summary["ratio_e_lat"].iloc[1:] < 1.0).all()
    assert set(run.errors["vehicle"]) == set(run.trajectory["vehicle"]) == set(summary["vehicle"])
    # saved again elsewhere, it reads back identical
    copy = latcosim.load(run.save(tmp_path / "copy"))
    for name in ("summary", "errors", "trajectory", "path", "events"):
        pd.testing.assert_frame_equal(getattr(copy, name), getattr(run, name),
                                      check_dtype=False)


def test_run_in_process_from_a_dict_with_overrides(tmp_path):
    data = latcosim.api.resolve_config(EXPERIMENTS / "paper_ff.toml")
    quiet = tmp_path / "untouched"
    run = latcosim.run(data, overrides={"platoon.vehicles": 2, "output.directory": str(quiet),
                                        "output.figures": False})
    assert not quiet.exists()                         # no out: nothing written
    assert_roster(run, ids(2))
    assert run.directory is None and run.complete
    assert list(run.summary["index"]) == [1, 2]
    # FF: the follower inherits the leader's offsets (ratio above one), not string stable
    assert run.summary["ratio_e_lat"].iloc[1] > 1.0
    assert run.string_stable == {"e_lat": False, "e": False}
    assert {"t", "vehicle", "x", "y", "e_lat", "e_lat_ref"} <= set(run.trajectory)
    with pytest.raises(LatcosimError, match="save the run first"):
        run.plot()
    figures = latcosim.load(run.save(tmp_path / "saved")).plot(file_format="svg")
    assert [p.suffix for p in figures] == [".svg"] * 4


def test_bad_overrides_raise_one_line_errors():
    with pytest.raises(LatcosimError, match="platoon.vehicels"):
        latcosim.run(EXPERIMENTS / "paper_lfp.toml", overrides={"platoon.vehicels": 3})
    with pytest.raises(LatcosimError, match="platoon.speed"):
        latcosim.run(EXPERIMENTS / "paper_lfp.toml", overrides={"platoon.speed": -1.0})


def test_sweep_from_python(tmp_path):
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(f'base = "{(EXPERIMENTS / "paper_lfp.toml").as_posix()}"\n'
                          f'out = "{(tmp_path / "out").as_posix()}"\n'
                          '[grid]\n"platoon.vehicles" = [2]\n')
    outcome = latcosim.sweep(sweep_file, workers=1)
    assert outcome.exit_status == 0 and len(outcome.points) == 1
    table = outcome.summary
    assert list(table["vehicle"]) == ["v1", "v2"] and set(table["status"]) == {"ok"}
    point = outcome.run(outcome.points[0].hash)
    assert point.string_stable["e_lat"] == bool(table["string_stable_e_lat"].iloc[0])
    pd.testing.assert_series_equal(point.summary["l2_e_lat"], table["l2_e_lat"],
                                   check_names=False)
