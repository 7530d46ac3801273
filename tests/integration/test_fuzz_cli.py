"""Property-based fuzz of ``latcosim run`` (issue 11.8): hostile ``--set`` overrides on a
short paper run, each in its own process. Every input must end with exit 0 and finite
results, or exit 2 and one line (warnings aside); never a traceback, a signal, a hang, or a
changed file outside the results folder. Budget: about a minute (LATCOSIM_FUZZ_EXAMPLES
scales it, tests/README.md)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzzing import budget, override
from tests.integration.conftest import EXPERIMENTS, ROOT

SHORT = ["--set", "platoon.vehicles=2", "--set", "simulation.step=0.05",
         "--set", "output.figures=false"]
TALLY = {"tried": 0, "exit 0": 0, "exit 2": 0}


def snapshot(folder: Path) -> dict[str, int]:
    return {str(p): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


@budget(10)
@given(st.lists(override(), min_size=1, max_size=2))
def test_hostile_runs_exit_0_finite_or_2_with_one_line(tmp_path_factory, overrides):
    TALLY["tried"] += 1
    sandbox = tmp_path_factory.mktemp("fuzz")
    config = sandbox / "config.toml"
    config.write_text((EXPERIMENTS / "paper_lfp_12.toml").read_text().replace(
        '"../', f'"{EXPERIMENTS.parent}/'))
    out = sandbox / "out"
    before = snapshot(sandbox), snapshot(EXPERIMENTS.parent / "sumo_nets")
    argv = ["run", str(config), "--out", str(out), "--quiet", *SHORT]
    argv += [a for o in overrides for a in ("--set", o)]
    result = subprocess.run([sys.executable, "-m", "latcosim.cli", *argv], check=False,
                            capture_output=True, text=True, timeout=180, cwd=sandbox,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    text = result.stdout + result.stderr
    assert result.returncode in (0, 2), (overrides, result.returncode, text[-2000:])
    assert "Traceback" not in text, (overrides, text[-2000:])
    after = snapshot(sandbox), snapshot(EXPERIMENTS.parent / "sumo_nets")
    outside = {k: v for k, v in after[0].items() if not k.startswith(str(out))}
    assert outside == before[0] and after[1] == before[1], overrides
    lines = [line for line in result.stderr.splitlines()
             if line.strip() and not line.startswith("latcosim: warning:")]
    if result.returncode == 0:
        TALLY["exit 0"] += 1
        meta = json.loads((out / "meta.json").read_text(),
                          parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
        assert meta["complete"] is True
        summary = pd.read_csv(out / "summary.csv")
        assert all(math.isfinite(v) for v in summary[["l2_e_lat", "l2_e"]].to_numpy().ravel())
    else:
        TALLY["exit 2"] += 1
        assert len(lines) == 1 and lines[0].startswith("latcosim: "), (overrides, lines)


def test_zz_fuzz_figures(capsys):
    with capsys.disabled():
        print(f"\ncli fuzz figures: {json.dumps(TALLY)}")
