"""The theory commands on real files: ``analyze``, ``design`` and ``check`` (after a real
libsumo run), through ``python -m latcosim.cli``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from latcosim.api import load
from tests.integration.conftest import EXPERIMENTS, assert_roster, ids

PAPER_LFP = EXPERIMENTS / "paper_lfp.toml"
CASES = {"lfp/e_lat", "lfp/e", "ff/e_lat", "ff/e"}
PNG = b"\x89PNG\r\n\x1a\n"


def latcosim(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "latcosim.cli", *map(str, args)],
                          check=False, capture_output=True, text=True, timeout=600)


def assert_one_line_error(result: subprocess.CompletedProcess):
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("latcosim: error:"), result.stderr
    assert "Traceback" not in result.stderr


def test_analyze_json():
    result = latcosim("analyze", PAPER_LFP, "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["vx"] == 10.0
    assert data["kff"] == pytest.approx(1.586, abs=5e-4)
    assert data["closed_loop"]["stable"] is True
    assert len(data["closed_loop"]["poles"]) == 4
    assert all(re < 0 for re, _ in data["closed_loop"]["poles"])
    assert set(data["cases"]) == CASES
    for name, case in data["cases"].items():
        for key in ("hinf", "omega_peak", "string_stable", "relation"):
            assert key in case, (name, key)
    verdicts = {name: case["string_stable"] for name, case in data["cases"].items()}
    assert verdicts == {"lfp/e_lat": True, "lfp/e": False, "ff/e_lat": False, "ff/e": False}
    assert data["cases"]["lfp/e_lat"]["hinf"] == pytest.approx(1.0, abs=1e-9)
    assert data["cases"]["lfp/e"]["hinf"] > 1.0


def test_analyze_json_at_35_m_s_loses_string_stability():
    result = latcosim("analyze", PAPER_LFP, "--set", "platoon.speed=35", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["vx"] == 35.0
    assert not any(case["string_stable"] for case in data["cases"].values())
    assert data["cases"]["lfp/e_lat"]["hinf"] > 1.0


def test_analyze_text_and_bode(tmp_path):
    out = tmp_path / "bode.png"
    result = latcosim("analyze", "--bode", out)
    assert result.returncode == 0, result.stderr
    for name in CASES:
        assert name in result.stdout
    assert f"bode: {out}" in result.stdout
    assert out.read_bytes()[:8] == PNG
    assert out.stat().st_size > 10_000


def test_analyze_bad_override_is_one_line():
    assert_one_line_error(latcosim("analyze", PAPER_LFP, "--set", "platoon.speed=0"))


def test_design_writes_the_gain_map_and_the_speed_sweep(tmp_path):
    out = tmp_path / "design"
    result = latcosim("design", "--grid", "KLP=-0.1:0:11,KLD=-0.5:0:11", "--speeds", "5:35:7",
                      "--out", out)
    assert result.returncode == 0, result.stderr
    for name in ("gain_map.png", "speed_sweep.png"):
        assert (out / name).read_bytes()[:8] == PNG
        assert (out / name).stat().st_size > 10_000
    table = pd.read_csv(out / "gain_map.csv")
    assert len(table) == 121
    np.testing.assert_allclose(np.sort(table["k_lp"].unique()), np.linspace(-0.1, 0.0, 11))
    np.testing.assert_allclose(np.sort(table["k_ld"].unique()), np.linspace(-0.5, 0.0, 11))
    assert not table[np.isclose(table["k_lp"], 0.0)]["string_stable"].any()
    chosen = table[np.isclose(table["k_lp"], -0.04) & np.isclose(table["k_ld"], -0.3)]
    assert chosen["string_stable"].item()
    sweep = pd.read_csv(out / "speed_sweep.csv").set_index("speed")
    np.testing.assert_allclose(sweep.index, [5, 10, 15, 20, 25, 30, 35])
    assert sweep.loc[10.0, "string_stable"] and not sweep.loc[35.0, "string_stable"]
    assert "best gains" in result.stdout


@pytest.mark.parametrize("grid", ["KLP=-0.1:0:11", "KLP=-0.1:0,KLD=-0.5:0:11",
                                  "KLP=-0.1:0:11,KXX=0:1:3", "KLP=a:0:3,KLD=-0.5:0:3"])
def test_design_bad_grid_is_one_line(tmp_path, grid):
    result = latcosim("design", "--grid", grid, "--out", tmp_path / "design")
    assert_one_line_error(result)
    assert not (tmp_path / "design" / "gain_map.csv").exists()


def test_design_bad_speeds_is_one_line(tmp_path):
    result = latcosim("design", "--grid", "KLP=-0.1:0:3,KLD=-0.5:0:3", "--speeds", "5:35",
                      "--out", tmp_path)
    assert_one_line_error(result)


def test_design_zero_speed_is_one_line(tmp_path):
    result = latcosim("design", "--grid", "KLP=-0.1:0:3,KLD=-0.5:0:3", "--speeds", "0:30:4",
                      "--out", tmp_path)
    assert_one_line_error(result)


def test_check_needs_a_results_folder(tmp_path):
    assert_one_line_error(latcosim("check", tmp_path))


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("theory_check") / "run"
    result = latcosim("run", PAPER_LFP, "--set", "platoon.vehicles=3", "--out", out, "--quiet")
    assert result.returncode == 0, result.stderr
    assert_roster(load(out), ids(3))
    return out


def test_check_small_real_run(small_run):
    result = latcosim("check", small_run)
    assert result.returncode == 0, result.stderr
    assert "lfp/e_lat" in result.stdout
    report = json.loads((small_run / "theory_check.json").read_text())
    assert report["case"] == "lfp/e_lat"
    assert report["bound"] == pytest.approx(1.0, abs=1e-9)
    assert report["ratios_within_bound"] is True
    # co-simulation and linear model agree within 2 % before the hairpin
    assert report["max_abs_relative_difference_mild_curves"] < 0.02
    assert 0.0 < report["mild_until_l"] < np.inf
    assert [v["index"] for v in report["vehicles"]] == [1, 2, 3]
    table = pd.read_csv(small_run / "theory_check.csv")
    assert len(table) == 3
    # the linear model's own ratios are those of a string-stable map as well
    assert (table["ratio_e_lat_linear"].iloc[1:] < 1.0).all()


def test_check_ff_run_where_a_member_left(tmp_path):
    # FF, 3 vehicles, member 2 removed at 40 s: v3 then follows v1, in SUMO and in the linear
    # model; had the model kept a linear v2, its v3 would be 50 % off (24.6 vs 15.8)
    out = tmp_path / "run"
    result = latcosim("run", EXPERIMENTS / "paper_ff.toml", "--set", "platoon.vehicles=3",
                      "--set", "removals=[{time = 40.0, member = 2}]", "--out", out, "--quiet")
    assert result.returncode == 0, result.stderr
    assert_roster(load(out), ids(3), left=("v2",))   # removed by the config: complete
    result = latcosim("check", out)
    assert result.returncode == 0, result.stderr
    assert "None" not in result.stdout and "bound" not in result.stdout.splitlines()[0]
    assert "no finite bound" in result.stdout
    assert "v3 follows v1 from l = " in result.stdout
    report = json.loads((out / "theory_check.json").read_text())
    assert report["bound"] is None and report["ratios_within_bound"] is None
    assert [v["vehicle"] for v in report["vehicles"]] == ["v1", "v3"]
    (step,) = report["relinked"]["v3"]
    assert step["predecessor"] == "v1" and 300.0 < step["from_l"] < 400.0   # ~10 m/s x 40 s
    v3 = report["vehicles"][1]
    assert abs(v3["relative_difference"]) < 0.05
