"""The Python API without SUMO: lazy import, analyze, load's errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

import latcosim
from latcosim.controllers.gains import ControllerGains
from latcosim.exceptions import LatcosimError
from latcosim.theory import analysis
from latcosim.vehicle.bicycle import BicycleParameters


def test_import_latcosim_stays_light():
    code = ("import sys, latcosim; heavy = {'pandas', 'numpy', 'matplotlib', 'libsumo'} & "
            "set(sys.modules); assert not heavy, heavy; assert callable(latcosim.run)")
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr


def test_analyze_matches_the_theory_with_overrides():
    result = latcosim.analyze(overrides={"platoon.speed": 30.0})
    expected = analysis.analyze(BicycleParameters(), 30.0, ControllerGains())
    assert result["cases"]["lfp/e_lat"]["hinf"] == pytest.approx(
        expected["cases"]["lfp/e_lat"]["hinf"], rel=1e-12)
    assert result["cases"]["lfp/e_lat"]["string_stable"] is False      # above 1 at 30 m/s
    assert result["vx"] == 30.0


def test_load_needs_a_results_folder(tmp_path):
    with pytest.raises(LatcosimError, match="meta.json"):
        latcosim.load(tmp_path)
    with pytest.raises(AttributeError):
        latcosim.no_such_function  # noqa: B018
