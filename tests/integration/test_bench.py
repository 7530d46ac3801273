"""``latcosim bench`` end to end on one small case: the paper's 12 vehicles for 300 steps,
latcosim and its floor each in a fresh process, as the command runs them, with its
multi-rate twin over the same 3 s (30 SUMO steps of 0.1 s). The JSON holds every field the
README documents, finite and positive, and its ratio is the two timings' quotient. No
timing is asserted: the machine may be busy.

The kernels' own timing (``kernel_compile_s``, ``kernel_load_s``: two more processes, one
compiling every kernel from an empty cache) is replaced by a stand-in here to keep the test
short; the cases' processes are real.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import pytest

from latcosim import cli
from latcosim.studies import bench
from tests.integration.conftest import ROOT

STEPS = 300


def documented() -> tuple[set[str], set[str], set[str], set[str]]:
    """The JSON's fields as the README's Benchmark section lists them: top level, machine,
    per case, and those of multi-rate cases only."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("The JSON (`tests/integration/test_bench.py`"):]
    section = section[:section.index("\n\n", section.index("| field | meaning |"))]
    intro, table = section.split("| field | meaning |")
    machine = set(re.findall(r"`(\w+)`", intro[intro.index("`machine`"):intro.index("`quick`")]))
    machine.discard("machine")
    top = {"machine", "quick", "cases"} | set(re.findall(r"`(kernel_\w+)`", intro))
    case = {name for row in table.splitlines()[2:]
            for name in re.findall(r"`(\w+)`", row.split("|")[1])}
    multi = {name for row in table.splitlines()[2:] if "(multi-rate cases only)" in row
             for name in re.findall(r"`(\w+)`", row.split("|")[1])}
    return top, machine, case - multi, multi


def test_bench_one_case_writes_every_documented_field(tmp_path, monkeypatch, capsys):
    small = [dataclasses.replace(c, quick_steps=STEPS if c.name == "paper_12" else STEPS // 10)
             for c in bench.cases() if c.name in ("paper_12", "paper_12_multirate")]
    monkeypatch.setattr(bench, "cases", lambda: small)
    monkeypatch.setattr(bench, "kernel_seconds",
                        lambda: {"kernel_compile_s": 1.0, "kernel_load_s": 0.5})
    monkeypatch.setenv("TMPDIR", str(tmp_path))          # the cases' results and poses
    out = tmp_path / "bench.json"
    assert cli.main(["bench", "--quick", "--case", "paper_12_multirate", "--json",
                     str(out)]) == 0
    printed = capsys.readouterr().out
    assert "paper_12" in printed and f"written: {out}" in printed
    figures = json.loads(out.read_text())
    top, machine, case, multi = documented()
    assert len(case) == 17 and {"ratio", "floor_us_per_step", "control_step"} <= case
    assert multi == {"single_rate_case", "cost_vs_single_rate", "norm_max_rel_diff"}
    assert set(figures) == top
    assert set(figures["machine"]) == machine
    assert figures["machine"]["sumo"].startswith("1.") and figures["machine"]["cpus"] >= 1
    assert figures["quick"] is True
    row, twin = figures["cases"]
    assert set(row) == case, set(row) ^ case
    assert set(twin) == case | multi, set(twin) ^ (case | multi)
    assert twin["name"] == "paper_12_multirate" and twin["single_rate_case"] == "paper_12"
    assert twin["sumo_step"] == 0.1 and twin["control_step"] == 0.01
    assert twin["steps"] == STEPS // 10
    assert twin["cost_vs_single_rate"] == pytest.approx(
        twin["wall_s_per_simulated_s"] / row["wall_s_per_simulated_s"], rel=1e-2, abs=1e-3)
    # The paper's constant speed: the lateral loop sees the same speeds at both rates.
    assert twin["norm_max_rel_diff"] == pytest.approx(0.0, abs=1e-9)
    assert row["name"] == "paper_12" and row["description"]
    assert row["vehicles"] == 12 and row["present_at_start"] == 12 and row["background"] == 0
    assert row["steps"] == STEPS
    numbers = {k: v for k, v in row.items() if k not in ("name", "description", "background")}
    numbers.update({f"twin {k}": v for k, v in twin.items()
                    if k in ("floor_us_per_step", "ratio", "cost_vs_single_rate")})
    for key, value in numbers.items():
        assert isinstance(value, (int, float)) and not isinstance(value, bool), key
        assert math.isfinite(value) and value > 0, (key, value)
    assert row["ratio"] == pytest.approx(
        row["latcosim_us_per_step"] / row["floor_us_per_step"], abs=1e-3)
    assert row["realtime_factor"] == pytest.approx(
        row["sumo_step"] / (row["latcosim_us_per_step"] * 1e-6), rel=1e-2)
    assert row["sumo_step"] == row["control_step"] == 0.01
    assert row["export_rows"] >= 12 * STEPS
    assert row["peak_rss_mb"] >= row["peak_rss_loop_mb"]
    # The case's results went to the temporary folder given, and its poses were removed.
    results = tmp_path / "latcosim_bench"
    assert (results / "paper_12" / "meta.json").is_file()
    assert not list(results.glob("*_poses.npz")) and not list(results.glob("*_errors.npz"))


def test_bench_unknown_case_is_one_line(capsys):
    assert cli.main(["bench", "--case", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope" in err
