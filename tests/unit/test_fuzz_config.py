"""Property-based fuzz of the config schema and the theory commands (issue 11.8): any
``--set`` overrides on the paper's config either load into a config whose every number is
finite, or fail with one line (a :class:`LatcosimError`); ``latcosim analyze`` on what loads
exits 0 with strict JSON or 2 with one line. Budget: a few hundred examples, derandomised
(LATCOSIM_FUZZ_EXAMPLES scales it, tests/README.md)."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from latcosim import cli
from latcosim.config import run_config as configuration
from latcosim.exceptions import LatcosimError
from tests.fuzzing import budget, override

PAPER = Path(__file__).resolve().parents[2] / "experiments" / "paper_lfp_12.toml"
TALLY = {"config": {"tried": 0, "loaded": 0, "refused": 0},
         "analyze": {"tried": 0, "exit 0": 0, "exit 2": 0}}


def numbers(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from numbers(v)
    elif isinstance(value, list | tuple):
        for v in value:
            yield from numbers(v)
    elif isinstance(value, float):
        yield value


@pytest.mark.slow
@budget(300)
@given(st.lists(override(), min_size=1, max_size=4))
def test_any_overrides_load_finite_or_fail_in_one_line(overrides):
    TALLY["config"]["tried"] += 1
    try:
        config = configuration.load_file(PAPER, overrides)
    except LatcosimError as exc:
        TALLY["config"]["refused"] += 1
        assert "\n" not in str(exc) and str(exc).strip()
        return
    TALLY["config"]["loaded"] += 1
    assert all(math.isfinite(v) for v in numbers(configuration.to_dict(config)))


def run_main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as exc:  # argparse
            status = exc.code
    return status, out.getvalue(), err.getvalue()


@pytest.mark.slow
@budget(40)
@given(st.lists(override(), min_size=1, max_size=3), st.booleans())
def test_analyze_exits_0_with_strict_json_or_2_with_one_line(overrides, as_json):
    TALLY["analyze"]["tried"] += 1
    argv = ["analyze", str(PAPER)] + [a for o in overrides for a in ("--set", o)]
    status, out, err = run_main(argv + (["--json"] if as_json else []))
    assert status in (0, 2), err
    assert "Traceback" not in out + err
    if status == 0:
        TALLY["analyze"]["exit 0"] += 1
        if as_json:
            json.loads(out, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    else:
        TALLY["analyze"]["exit 2"] += 1
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("latcosim: error:"), err


def test_zz_fuzz_figures(capsys):
    """Prints how many inputs were tried and how they were handled (none is left: a
    failure above fails its test)."""
    with capsys.disabled():
        print(f"\nfuzz figures: {json.dumps(TALLY)}")
