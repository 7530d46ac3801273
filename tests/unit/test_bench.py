"""The bench suite's multi-rate cases and their comparison with the single-rate twin."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.studies.bench import MULTI_RATE, cases, norm_difference


def test_every_multi_rate_case_has_its_twin_before_it_and_quick_has_one():
    suite = cases()
    names = [c.name for c in suite]
    twinned = [c for c in suite if c.twin]
    assert {c.twin for c in twinned} >= {"paper_12", "paper_ff_12", "highway_12_background"}
    for case in twinned:
        twin = suite[names.index(case.twin)]
        assert names.index(twin.name) < names.index(case.name)
        assert not twin.twin
        # The same simulated time: SUMO steps scale with the SUMO step.
        assert case.steps * MULTI_RATE["step"] == pytest.approx(twin.steps * 0.01)
        assert case.quick_steps * MULTI_RATE["step"] == pytest.approx(twin.quick_steps * 0.01)
    assert any(c.quick_steps for c in twinned)


def _errors(path, shift=0.0, scale=1.0, start=0.0, end=100.0):
    l = np.arange(start, end, 0.01)
    np.savez(path, **{"v1:l": l, "v1:e_lat": scale * np.sin(l / 7.0) + shift,
                      "v1:e_heading": 0.1 * np.cos(l / 5.0),
                      "v2:l": np.append(l - 20.0, np.nan),
                      "v2:e_lat": np.append(np.sin(l / 3.0), np.nan),
                      "v2:e_heading": np.append(np.zeros_like(l), np.nan)})
    return path


def test_norm_difference_compares_over_the_arc_length_both_covered(tmp_path):
    same = norm_difference(_errors(tmp_path / "a.npz"), _errors(tmp_path / "b.npz", end=90.0))
    assert same == pytest.approx(0.0, abs=1e-12)
    # v1's lateral error 1 % larger: its l2_e_lat norm is 1 % larger.
    larger = norm_difference(_errors(tmp_path / "c.npz", scale=1.01), _errors(tmp_path / "d.npz"))
    assert larger == pytest.approx(0.01, rel=1e-3)
