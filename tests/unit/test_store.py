"""The run log's store: blocks spilled to disk give back exactly what was recorded."""

from __future__ import annotations

import numpy as np
import pandas as pd

from latcosim.results.recorder import Recorder, block_steps
from latcosim.results.store import VehicleStore
from latcosim.results.tables import LazyTable, write_csv


def record(recorder: Recorder, steps: int, seed: int = 3):
    """Random steps, one vehicle leaving half-way; returns what was recorded."""
    rng = np.random.default_rng(seed)
    n = len(recorder.ids)
    truth = {"x": np.full((steps, n), np.nan), "ok": np.zeros((steps, n), bool)}
    for k in range(steps):
        rows = list(range(n)) if k < steps // 2 else list(range(n - 1))
        x, ok = rng.standard_normal(len(rows)), rng.random(len(rows)) > 0.5
        values = {"x": x, "ok": ok}
        if k >= steps // 3:  # a column that first comes later
            values["late"] = np.full(len(rows), float(k))
        recorder.record(0.01 * (k + 1), values, rows)
        truth["x"][k, rows], truth["ok"][k, rows] = x, ok
    return truth


def test_spilled_blocks_read_back_exactly():
    recorder = Recorder(["a", "b", "c"], chunk=64)
    truth = record(recorder, 1000)
    assert recorder.store.spilled
    np.testing.assert_array_equal(recorder.column("x"), truth["x"])
    np.testing.assert_array_equal(recorder.column("ok"), truth["ok"])
    late = recorder.column("late")
    assert np.isnan(late[: 1000 // 3]).all()
    assert late[500, 0] == 500.0
    np.testing.assert_allclose(recorder.times, 0.01 * np.arange(1, 1001))


def test_one_block_stays_in_memory_and_matches_a_spilled_store():
    small, large = Recorder(["a", "b"], chunk=4096), Recorder(["a", "b"], chunk=50)
    record(small, 300)
    record(large, 300)
    assert not small.store.spilled and large.store.spilled
    pd.testing.assert_frame_equal(small.to_frame(["x"]), large.to_frame(["x"]))


def test_vehicle_frames_are_labelled_and_in_time_order():
    recorder = Recorder(["v1", "v2"], labels={"index": np.array([1, 2]),
                                              "platoon": np.array([1, 1])}, chunk=16)
    record(recorder, 100)
    frame = recorder.vehicle_frame(1, ["x"])
    assert list(frame.columns) == ["t", "vehicle", "index", "x", "ok", "late", "platoon"]
    assert (frame["vehicle"] == "v2").all() and (np.diff(frame["t"]) > 0).all()


def test_block_size_bounds_the_memory_per_column():
    assert block_steps(12) == 8192
    assert block_steps(200) * 200 <= 2**17
    assert block_steps(10**6) == 256


def test_spilled_files_go_with_the_store(tmp_path):
    store = VehicleStore(2)
    for _ in range(3):
        store.append({"x": np.ones((10, 2))})
    folder = store._directory
    assert folder.is_dir()
    store.close()
    assert not folder.exists()


def test_csv_export_in_parts_equals_pandas(tmp_path):
    recorder = Recorder(["a", "b"], chunk=32)
    record(recorder, 200)
    table = LazyTable(lambda: recorder.frames(["x"]))
    rows = write_csv(table.parts(), tmp_path / "t.csv")
    back = pd.read_csv(tmp_path / "t.csv")
    expected = recorder.to_frame(["x"])
    assert rows == len(expected) == 400
    pd.testing.assert_frame_equal(back, expected, check_dtype=False)


def test_packed_columns_record_what_the_same_columns_recorded_one_by_one():
    """``Recorder.record(..., packed=(names, rows))`` (the lateral step records the
    observation's first rows so) gives the tables of the same columns passed one by one:
    values, column order, blocks handed to the store and a vehicle leaving half-way."""
    rng = np.random.default_rng(5)
    ids, steps, names = ["a", "b", "c"], 700, ("x", "y", "heading")
    plain, packed = (Recorder(ids, chunk=256) for _ in range(2))
    for k in range(steps):
        rows = [0, 1, 2] if k < steps // 2 else [0, 2]
        obs = rng.standard_normal((4, len(rows)))
        extra = {"steer": obs[3], "off_road": obs[3] > 0.0}
        plain.record(0.01 * k, {**dict(zip(names, obs)), **extra}, rows)
        packed.record(0.01 * k, extra, rows, (names, obs[:3]))
    assert packed.names == [*names, "steer", "off_road"]
    order = ["x", "y", "heading", "steer"]
    pd.testing.assert_frame_equal(packed.to_frame(order), plain.to_frame(order))
    assert packed.column("off_road").dtype == bool


def test_the_recorded_rows_are_the_observations_first_rows_in_order():
    """``group.RECORDED_ROWS`` names rows 0-8 of the packed observation (``heading`` is
    ``OBS_PSI``, ``speed`` is ``OBS_VX``): the lateral step records ``rows[:9]`` so."""
    from latcosim import kernels
    from latcosim.cosim import group

    named = {"heading": "PSI", "speed": "VX"}
    assert [getattr(kernels, f"OBS_{named.get(n, n.upper())}")
            for n in group.RECORDED_ROWS] == list(range(len(group.RECORDED_ROWS)))
