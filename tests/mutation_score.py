"""Mutation score per module from mutmut's results (``mutants/**/*.meta``).

Run after ``mutmut run`` (see tests/README.md): ``python tests/mutation_score.py``.
Exit codes in the meta files: 1 = killed (a test failed), 0 = survived, 33 = no test
covers it, 36/24/-24/152/255... = timeout or crash (counted as killed by mutmut: the mutant
broke the run), None = not run yet.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

SURVIVED = {0, 5}
NO_TESTS = {33}


def _codes(meta: Path) -> dict:
    """The exit codes of one module's mutants (empty while mutmut is writing the file)."""
    try:
        return json.loads(meta.read_text())["exit_code_by_key"]
    except (json.JSONDecodeError, KeyError):
        return {}


def scores(root: Path = Path("mutants")) -> dict[str, tuple[int, int, int, int]]:
    """Module -> (mutants run, killed, survived, not covered)."""
    out = {}
    for meta in sorted(root.rglob("*.py.meta")):
        codes = _codes(meta)
        done = [c for c in codes.values() if c is not None]
        if not codes:
            continue
        module = str(meta.relative_to(root)).removesuffix(".py.meta").replace("/", ".")
        survived = sum(c in SURVIVED for c in done)
        uncovered = sum(c in NO_TESTS for c in done)
        out[module] = (len(done), len(done) - survived - uncovered, survived, uncovered)
    return out


def survivors(root: Path = Path("mutants")) -> list[str]:
    """Names of the mutants that survived or that no test covers."""
    names = []
    for meta in sorted(root.rglob("*.py.meta")):
        codes = _codes(meta)
        names += [k for k, c in codes.items() if c in SURVIVED | NO_TESTS]
    return names


if __name__ == "__main__":
    if sys.argv[1:] == ["--survivors"]:
        print("\n".join(survivors()))
        raise SystemExit(0)
    total = [0, 0, 0, 0]
    print(f"{'module':40s} {'run':>6s} {'killed':>7s} {'survived':>9s} {'no test':>8s} {'score':>7s}")
    for module, row in scores().items():
        total = [a + b for a, b in zip(total, row)]
        score = 100.0 * row[1] / row[0] if row[0] else float("nan")
        print(f"{module:40s} {row[0]:6d} {row[1]:7d} {row[2]:9d} {row[3]:8d} {score:6.1f}%")
    score = 100.0 * total[1] / total[0] if total[0] else float("nan")
    print(f"{'total':40s} {total[0]:6d} {total[1]:7d} {total[2]:9d} {total[3]:8d} {score:6.1f}%")
