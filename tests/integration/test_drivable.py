"""A drivable path at a drivable speed on networks latcosim did not build, from the quick form
with defaults only: a Braunschweig (bs3d, OSM) city route with a corner drawn with R 2.8 m,
and a RiLSA traffic-light junction's turn, both from the eclipse-sumo wheel. The routes are
duarouter's (randomTrips.py --seed 7 on bs3d) and RiLSA's own."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from latcosim.config.run_config import sumo_home

BS3D = sumo_home() / "tools" / "game" / "bs3d" / "bs.net.xml"
BS3D_ROUTE = ("7782975#0 7782975#1 7782975#2 7782975#3 7782975#4 108892340#0 108892340#1 "
              "4314834#0 4304448#1 206498911#0 206498911#1 206498911#2 206498911#3")
"""1.1 km without a traffic light; at 0.62 km a right turn drawn with R 2.8 m."""
RILSA = sumo_home() / "tools" / "sumolib" / "scenario" / "scenarios" / "RiLSA1" / "rilsa1.net.xml"
RILSA_ROUTE = "wmp wm ms"
"""West approach, right turn south (from the approach's lane 1, the one with that turn)."""


def quick(out, net, route, speed, *extra):
    """``latcosim run --net NET --route ROUTE --strategy lfp --vehicles 6 --speed V``."""
    result = subprocess.run(
        [sys.executable, "-m", "latcosim.cli", "run", "--net", str(net), "--route", route,
         "--strategy", "lfp", "--vehicles", "6", "--speed", str(speed), "--out", str(out),
         *extra], capture_output=True, text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    meta = json.loads((out / "meta.json").read_text())
    trajectory = pd.read_csv(out / "trajectory.csv")
    path = pd.read_csv(out / "path.csv")
    return result.stdout, meta, trajectory, path


def check_drivable(stdout, meta, trajectory, path, a_lat=2.5):
    assert meta["complete"], meta["message"]
    assert meta["left"] == []
    info = meta["path"]
    # The path is never tighter than the vehicle steers, though the lanes are drawn tighter.
    assert info["curvature_bound_met"] is True
    assert info["min_radius_bound"] > info["min_radius_vehicle"] > info["min_radius_drawn"]
    assert info["min_radius"] >= 0.99 * info["min_radius_bound"]
    assert np.abs(path["curvature"]).max() <= 1.0 / (0.99 * info["min_radius_bound"])
    assert "min radius drawn" in stdout
    # path.csv's lane_offset is what meta.json reports.
    assert np.abs(path["lane_offset"]).max() == pytest.approx(info["max_lane_offset"], abs=1e-3)
    leader = trajectory[trajectory["vehicle"] == "v1"]
    assert leader["e_lat"].abs().max() < 0.3
    # The cap is the lateral-acceleration bound at the path's curvature (to the 1 % of
    # interpolating both between the path's samples), and SUMO kept every vehicle under it
    # (to the 0.05 m/s below which a change is not sent).
    for _, rows in trajectory.groupby("vehicle"):
        kappa = np.interp(rows["l"], path["l"], np.abs(path["curvature"]))
        assert np.all(rows["speed_cap"] ** 2 * kappa <= a_lat * 1.01)
        assert np.all(rows["speed"].to_numpy()[1:] <= rows["speed_cap"].to_numpy()[:-1] + 0.06)
    return leader


def test_bs3d_city_corner_is_rounded_and_taken_slowly(tmp_path):
    stdout, meta, trajectory, path = quick(tmp_path / "bs3d", BS3D, BS3D_ROUTE, 12)
    info = meta["path"]
    assert info["min_radius_drawn"] < 3.0
    leader = check_drivable(stdout, meta, trajectory, path)
    # Through the tight corner the leader keeps to 2.5 m/s^2 of lateral acceleration
    # (sqrt(2.5 * 5.95) = 3.9 m/s at its tightest), not the street's 12 m/s, which it
    # drives elsewhere.
    corner = (np.abs(leader["l"] - info["min_radius_at"]) < 5.0).to_numpy()
    kappa = np.interp(leader["l"], path["l"], np.abs(path["curvature"]))[corner]
    speed = leader["speed"].to_numpy()[corner]
    assert np.max(speed**2 * kappa) < 2.5 * 1.05
    assert speed.min() < np.sqrt(2.5 * info["min_radius"]) + 0.1
    assert leader["speed"].max() > 11.0


def test_rilsa_turn_on_the_turning_lane(tmp_path):
    stdout, meta, trajectory, path = quick(tmp_path / "rilsa", RILSA, RILSA_ROUTE, 10)
    check_drivable(stdout, meta, trajectory, path)
