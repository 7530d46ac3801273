"""Tests of latcosim.results.contract, the written results schema: it catches what it promises to
catch (wrong columns, order, types, booleans, row order), and the README's table is the one
generated from it."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from latcosim.results import contract

ROOT = Path(__file__).resolve().parents[2]
LFP = contract.conditions({"lfp"}, speed_cap=False)


def good_folder(folder: Path) -> Path:
    """A two-vehicle LFP results folder written by hand to the contract."""
    rows = {
        "errors.csv": "vehicle,index,l,e_lat,e_heading,steer,speed,t,platoon\n"
                      "v1,1,0,0.1,0.01,0.002,10,1.0,1\nv1,1,0.1,0.1,0.01,0.002,10,1.01,1\n"
                      "v2,2,0,0.05,0.0,0.001,10,3.0,1\nv2,2,0.1,,,,,,1\n",
        "trajectory.csv": "t,vehicle,index,x,y,heading,speed,steer,l,e_lat,e_heading,vy,r,"
                          "off_road,u_l,v2v_valid,platoon\n"
                          "0.01,v1,1,0,0,0,10,0,0,0,0,0,0,false,0,true,1\n"
                          "0.02,v1,1,0.1,0,0,10,0,0.1,0,0,0,0,false,0,true,1\n"
                          "0.01,v2,2,-20,0,0,10,0,-20,0,0,0,0,true,1e-05,false,1\n",
        "path.csv": "l,x,y,heading,curvature\n0.0,0,0,0,0\n0.1,0.1,0,0,-0.001\n",
        "summary.csv": "vehicle,index,l2_e_lat,l2_e,max_abs_e_lat,ratio_e_lat,ratio_e,"
                       "min_lateral_clearance,platoon\nv1,1,1.0,1.1,0.1,,,,1\n"
                       "v2,2,0.5,0.6,0.05,0.5,0.545,2.3,1\n",
        "events.csv": "t,l,vehicle,kind,detail,platoon\n0.5,,car3,cleared,removed,\n"
                      "2.0,20.0,v2,v2v_fallback,\"until t = 2.10 s, l = 21.0 m (0.10 s)\",1\n",
    }
    for name, text in rows.items():
        (folder / name).write_text(text)
    meta = {k: None for k in contract.META_KEYS}
    meta["events"] = {"cleared": 1, "v2v_fallback": 1}
    (folder / "meta.json").write_text(json.dumps(meta))
    return folder


def test_a_folder_written_to_the_contract_holds(tmp_path):
    assert contract.problems(good_folder(tmp_path), LFP) == []


def edit(folder: Path, file: str, old: str, new: str) -> Path:
    path = folder / file
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return folder


@pytest.mark.parametrize(("file", "old", "new", "message"), [
    ("summary.csv", "min_lateral_clearance,platoon", "platoon,min_lateral_clearance",
     "summary.csv: columns"),
    ("trajectory.csv", "v2v_valid,platoon", "v2v_valid,lateral_jerk,platoon",
     "add ['lateral_jerk'] to latcosim/results/contract.py FILES['trajectory.csv']"),
    ("events.csv", ",platoon\n", "\n", "events.csv: columns"),
    ("trajectory.csv", "false,0,true,1\n0.02", "False,0,true,1\n0.02",
     "off_road should be bool, got 'False'"),
    ("trajectory.csv", "0,true,1\n0.01,v2", "0,1,1\n0.01,v2", "v2v_valid should be bool"),
    ("errors.csv", "v1,1,0.1", "v1,1.0,0.1", "index should be int"),
    ("summary.csv", "v2,2,0.5", "v2,2,abc", "l2_e_lat should be float"),
    ("errors.csv", "v1,1,0.1,0.1,0.01,0.002,10,1.01", "v1,1,-0.1,0.1,0.01,0.002,10,1.01",
     "errors.csv: rows not"),
    ("trajectory.csv", "0.02,v1", "0.005,v1", "trajectory.csv: rows not"),
    ("summary.csv", "v1,1,1.0,1.1,0.1,,,,1\nv2,2,0.5,0.6,0.05,0.5,0.545,2.3,1",
     "v2,2,0.5,0.6,0.05,0.5,0.545,2.3,1\nv1,1,1.0,1.1,0.1,,,,1", "summary.csv: rows not"),
    ("events.csv", "0.5,,car3", "2.5,,car3", "events.csv: rows not"),
    ("events.csv", "v2v_fallback,", "contact,", "kinds ['contact'] not in"),
    ("path.csv", "0.1,0.1,0", "0.0,0.1,0", "path.csv: rows not"),
    ("meta.json", '"v2v_fallback": 1', '"v2v_fallback": 2', "do not count"),
])
def test_each_breach_is_named(tmp_path, file, old, new, message):
    found = contract.problems(edit(good_folder(tmp_path), file, old, new), LFP)
    assert any(message in p for p in found), found


def test_conditional_columns():
    assert contract.columns("trajectory.csv", LFP)[-3:] == ["u_l", "v2v_valid", "platoon"]
    ff = contract.columns("trajectory.csv", contract.conditions({"ff"}, ff_followers=True,
                                                                speed_cap=False))
    assert contract.columns("trajectory.csv", contract.conditions({"ff"}))[-2:] == [
        "speed_cap", "platoon"]
    assert ff[-6:] == ["off_road", "e_lat_ref", "e_heading_ref", "curvature_ref",
                       "sensing_valid", "platoon"]
    assert contract.columns("trajectory.csv", {"ff"})[-5:] == [
        "off_road", "e_lat_ref", "e_heading_ref", "curvature_ref", "platoon"]
    assert contract.columns("path.csv", set()) == ["l", "x", "y", "heading", "curvature"]
    assert contract.columns("path.csv", {"several groups"})[-1] == "group"
    assert contract.order("trajectory.csv", ["u_l", "speed_cap", "x", "e_lat_ref"]) == [
        "x", "e_lat_ref", "u_l", "speed_cap"]
    for spec in contract.FILES.values():
        assert all(c.type in contract.TYPES and set(c.when.split("|")) <= set(contract.WHEN)
                   for c in spec)
        names = [c.name for c in spec]
        assert len(names) == len(set(names))


def test_every_per_vehicle_table_ends_with_platoon():
    for file in ("errors.csv", "trajectory.csv", "summary.csv", "events.csv"):
        assert contract.FILES[file][-1].name == "platoon", file
    assert "platoon" not in contract.columns("path.csv", {"several groups"})


def test_the_readme_table_is_generated_from_the_contract(tmp_path):
    text = (ROOT / "README.md").read_text()
    start, end = text.index(contract.START), text.index(contract.END) + len(contract.END)
    assert text[start:end] == contract.markdown(), (
        "README.md's results table is out of date: run "
        "python -m latcosim.results.contract README.md")
    copy = tmp_path / "README.md"
    copy.write_text(text.replace("`summary.csv`", "`summaries.csv`", 1))
    assert contract.update_readme(copy) is True
    assert copy.read_text() == text
    assert contract.update_readme(copy) is False


def test_the_results_module_writes_what_the_contract_lists():
    """events.COLUMNS are the events table's columns before ``platoon``; the trajectory's
    fixed columns (group.TRAJECTORY_COLUMNS) come in the contract's order."""
    from latcosim.cosim.group import TRAJECTORY_COLUMNS
    from latcosim.results.events import COLUMNS

    assert contract.columns("events.csv") == [*COLUMNS, "platoon"]
    assert contract.order("trajectory.csv", TRAJECTORY_COLUMNS) == TRAJECTORY_COLUMNS
    assert pd.Index(contract.columns("trajectory.csv")).is_unique
