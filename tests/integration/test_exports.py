"""Parquet tables and SUMO fcd.xml of a real run, read back by pandas, sumolib and SUMO's
traceExporter."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import latcosim
from latcosim.results.tables import Results
from tests.integration.conftest import EXPERIMENTS, assert_roster, ids

FCD_ATTRIBUTES = ["id", "x", "y", "angle", "type", "speed", "pos", "lane", "slope"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("exports")
    run = latcosim.run(EXPERIMENTS / "paper_ff.toml", out=root / "parquet", overrides={
        "platoon.vehicles": 2, "output.format": "parquet", "output.fcd": True,
        "output.figures": False})
    assert_roster(run, ids(2))
    meta = dict(run.meta, config={**run.meta["config"], "output": {
        **run.meta["config"]["output"], "format": "csv", "fcd": False}})
    Results(run.path, run.trajectory, run.errors, run.summary, meta, run.events).export(
        root / "csv")
    return run, root


@pytest.mark.parametrize("name", ["errors", "trajectory", "path", "summary", "events"])
def test_parquet_tables_are_the_csv_contract(exported, name):
    _, root = exported
    assert not (root / "parquet" / f"{name}.csv").exists()
    parquet = pd.read_parquet(root / "parquet" / f"{name}.parquet")
    csv = pd.read_csv(root / "csv" / f"{name}.csv")
    assert list(parquet.columns) == list(csv.columns)
    assert len(parquet) == len(csv)
    if len(csv):
        pd.testing.assert_frame_equal(parquet, csv, check_dtype=False, rtol=1e-12)


def test_a_parquet_folder_loads_plots_and_checks(exported):
    run, root = exported
    again = latcosim.load(root / "parquet")
    pd.testing.assert_frame_equal(again.summary, run.summary, check_dtype=False)
    assert next(p.name for p in again.plot()) == "paths.png"
    result = subprocess.run([sys.executable, "-m", "latcosim.cli", "check", root / "parquet"],
                            check=False, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr


def test_fcd_is_read_by_sumolib_with_sumo_conventions(exported):
    import sumolib

    run, root = exported
    file = root / "parquet" / "fcd.xml"
    rows = list(sumolib.xml.parse_fast(str(file), "vehicle", FCD_ATTRIBUTES))
    trajectory = run.trajectory
    assert len(rows) == len(trajectory)
    steps = [float(s.time) for s in sumolib.xml.parse_fast(str(file), "timestep", ["time"])]
    assert steps == sorted(steps) and len(steps) == trajectory["t"].nunique()
    fcd = pd.DataFrame([r._asdict() for r in rows])
    for column in ("x", "y", "angle", "speed", "pos", "slope"):
        fcd[column] = fcd[column].astype(float)
    v2 = fcd[fcd["id"] == "v2"].reset_index(drop=True)
    log = trajectory[trajectory["vehicle"] == "v2"].reset_index(drop=True)
    # the front bumper, as SUMO places a vehicle: C.G. + (a + front overhang) along the yaw
    vehicle = run.meta["config"]["vehicle"]
    front = vehicle["cg_to_front_axle"] + vehicle["front_overhang"]
    np.testing.assert_allclose(v2["x"], log["x"] + front * np.cos(log["heading"]), atol=1e-4)
    np.testing.assert_allclose(v2["y"], log["y"] + front * np.sin(log["heading"]), atol=1e-4)
    # angle in degrees clockwise from north: heading 0 (east) is 90, heading pi/2 (north) 0
    east = np.cos(np.radians(90.0 - v2["angle"]))
    np.testing.assert_allclose(east, np.cos(log["heading"]), atol=1e-6)
    np.testing.assert_allclose(v2["speed"], log["speed"], atol=1e-4)
    # lanes of the network, positions as sumolib computes them for the same point
    net = sumolib.net.readNet(run.meta["config"]["road"]["net"], withInternal=True)
    route = set(run.meta["config"]["road"]["route"])
    edges = {lane.rsplit("_", 1)[0] for lane in fcd["lane"]}
    assert {e for e in edges if not e.startswith(":")} <= route
    for row in fcd.sample(200, random_state=1).itertuples():
        lane = net.getLane(row.lane)
        # sumolib's lane position: in units of the lane's length, not of its drawn shape
        pos, distance = lane.getClosestLanePosAndDist((row.x, row.y), perpendicular=False)
        assert distance < 3.0
        assert row.pos == pytest.approx(pos, abs=0.02)
        assert 0.0 <= row.pos <= lane.getLength() + 1e-6
    assert set(fcd["type"]) == {"latcosim_platoon"}


def test_fcd_is_read_by_sumo_trace_exporter(exported, tmp_path):
    import sumo

    _, root = exported
    tool = Path(sumo.__file__).parent / "tools" / "traceExporter.py"
    out = tmp_path / "gps.dat"
    result = subprocess.run([sys.executable, str(tool), "--fcd-input",
                             str(root / "parquet" / "fcd.xml"), "--gpsdat-output", str(out)],
                            check=False, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = out.read_text().splitlines()
    assert len(lines) == len(latcosim.load(root / "parquet").trajectory)
    assert {line.split("\t")[0] for line in lines} == {"v1", "v2"}
