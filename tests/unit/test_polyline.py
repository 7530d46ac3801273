"""Explicit desired-path polylines: reading, closure, self-crossing, bad input."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim.exceptions import LatcosimError
from latcosim.geometry import crosses_itself
from latcosim.path import DesiredPath, read_polyline

T = np.linspace(0.0, 2.0 * np.pi, 240, endpoint=False) + 0.013


@pytest.mark.parametrize(("x", "y", "closed", "expected"), [
    (50.0 * np.cos(T), 50.0 * np.sin(T), True, False),          # circle
    (80.0 * np.sin(T), 40.0 * np.sin(2.0 * T), True, True),     # figure eight
    (np.arange(20.0), np.zeros(20), False, False),              # straight
    (np.array([0.0, 10, 10, 5, 5]), np.array([0.0, 0, 5, 5, -5]), False, True),  # doubles back
])
def test_crosses_itself(x, y, closed, expected):
    assert crosses_itself(x, y, closed) is expected


def _write(tmp_path, x, y, name="path.csv"):
    file = tmp_path / name
    pd.DataFrame({"x": x, "y": y}).to_csv(file, index=False)
    return file


def test_closed_polyline_becomes_a_circuit_with_the_right_curvature(tmp_path):
    radius = 60.0
    t = np.linspace(0.0, 2.0 * np.pi, 600, endpoint=False)
    x, y = radius * np.cos(t), radius * np.sin(t)
    file = _write(tmp_path, np.append(x, x[0]), np.append(y, y[0]))
    px, py, closed = read_polyline(file)
    assert closed and len(px) == len(t)
    path = DesiredPath.from_polyline(px, py, closed)
    assert path.length == pytest.approx(2.0 * np.pi * radius, rel=2e-3)
    np.testing.assert_allclose(path.curve.curvature, 1.0 / radius, rtol=0.01)


def test_open_polyline_stays_open(tmp_path):
    file = _write(tmp_path, np.linspace(0.0, 100.0, 51), np.zeros(51))
    _, _, closed = read_polyline(file)
    assert closed is False


@pytest.mark.parametrize(("content", "needle"), [
    ("x,y\n0,0\n3,0\n", "too short"),
    ("x,y\n0,0\n", "too short"),
    ("a,b\n0,0\n30,0\n", "columns x, y"),
    ("x,y\n0,zero\n30,0\n", "columns x, y"),
])
def test_bad_polylines_are_rejected_with_a_message(tmp_path, content, needle):
    file = tmp_path / "bad.csv"
    file.write_text(content)
    with pytest.raises(LatcosimError, match=needle):
        read_polyline(file)


def test_self_crossing_polyline_needs_permission(tmp_path):
    x, y = 80.0 * np.sin(T), 40.0 * np.sin(2.0 * T)
    file = _write(tmp_path, np.append(x, x[0]), np.append(y, y[0]))  # a closed figure eight
    with pytest.raises(LatcosimError, match="crosses itself"):
        read_polyline(file)
    x, _, _ = read_polyline(file, allow_crossing=True)
    assert len(x) >= len(T) - 1
