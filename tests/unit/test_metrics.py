"""Tests of latcosim.results.metrics: L2 norms over arc length, the arc-length grid, the verdict.

Closed forms: integral of sin^2 over a period 2 pi is pi, of sin^2(k l) over 0..2 pi also pi;
of a constant c over a length L is c^2 L; of (a l) over 0..L is a^2 L^3 / 3.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from latcosim.results.metrics import (
    GRID_COLUMNS,
    Norms,
    l2_norm,
    monotone_rows,
    on_arc_length_grid,
    string_stable,
    summarise,
)


@pytest.mark.parametrize(("values", "l", "expected"), [
    (np.sin(np.linspace(0, 2 * np.pi, 2001)), np.linspace(0, 2 * np.pi, 2001), np.sqrt(np.pi)),
    (np.sin(3 * np.linspace(0, 2 * np.pi, 2001)), np.linspace(0, 2 * np.pi, 2001),
     np.sqrt(np.pi)),
    (np.full(11, 0.5), np.linspace(0, 40.0, 11), 0.5 * np.sqrt(40.0)),
])
def test_l2_norm_closed_forms(values, l, expected):
    assert l2_norm(values, l) == pytest.approx(expected, rel=1e-9)


def test_l2_norm_of_a_ramp_converges_at_second_order():
    # Trapezoidal rule on l^2: error (b - a) h^2 / 6 * max f'' / 2 ~ L h^2 / 6.
    length = 3.0
    exact = np.sqrt(length**3 / 3.0)
    errors = []
    for n in (31, 61):
        l = np.linspace(0.0, length, n)
        errors.append(abs(l2_norm(l, l) ** 2 - exact**2))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.01)
    assert l2_norm(np.linspace(0, 3, 3001), np.linspace(0, 3, 3001)) == pytest.approx(
        exact, rel=1e-6)


def test_l2_norm_on_a_non_uniform_grid():
    l = np.sort(np.concatenate(([0.0, 2 * np.pi], np.random.default_rng(3).uniform(
        0, 2 * np.pi, 20000))))
    assert l2_norm(np.sin(l), l) == pytest.approx(np.sqrt(np.pi), rel=1e-6)


def errors_table(amplitudes_lat, amplitudes_heading, order=None):
    """A grid table: vehicle i has e_lat = A_i sin l and e_heading = B_i cos l on 0..2 pi."""
    l = np.linspace(0.0, 2.0 * np.pi, 4001)
    frames = []
    for i, (a, b) in enumerate(zip(amplitudes_lat, amplitudes_heading)):
        frames.append(pd.DataFrame({"vehicle": f"v{i + 1}", "index": i + 1, "l": l,
                                    "e_lat": a * np.sin(l), "e_heading": b * np.cos(l),
                                    "steer": 0.0, "speed": 10.0, "t": l / 10.0}))
    if order is not None:
        frames = [frames[k] for k in order]
    return pd.concat(frames, ignore_index=True)


def test_summarise_norms_and_ratios():
    lat = [0.4, 0.3, 0.2, 0.25]
    head = [0.01, 0.02, 0.03, 0.01]
    summary = summarise(errors_table(lat, head))
    assert list(summary.columns) == ["vehicle", "index", "l2_e_lat", "l2_e", "max_abs_e_lat",
                                     "ratio_e_lat", "ratio_e"]
    lat, head = np.array(lat), np.array(head)
    np.testing.assert_allclose(summary["l2_e_lat"], lat * np.sqrt(np.pi), rtol=1e-9)
    np.testing.assert_allclose(summary["l2_e"], np.sqrt(np.pi * (lat**2 + head**2)), rtol=1e-9)
    np.testing.assert_allclose(summary["max_abs_e_lat"], lat, rtol=1e-6)
    assert np.isnan(summary["ratio_e_lat"].iloc[0]) and np.isnan(summary["ratio_e"].iloc[0])
    np.testing.assert_allclose(summary["ratio_e_lat"].iloc[1:], lat[1:] / lat[:-1], rtol=1e-9)
    np.testing.assert_allclose(summary["ratio_e"].iloc[1:], np.sqrt(
        (lat[1:] ** 2 + head[1:] ** 2) / (lat[:-1] ** 2 + head[:-1] ** 2)), rtol=1e-9)


def test_summarise_orders_by_platoon_index_not_by_name():
    """12 vehicles (v10 sorts before v2 as a string), rows given shuffled."""
    lat = 0.5 * 0.9 ** np.arange(12)
    order = np.random.default_rng(0).permutation(12)
    summary = summarise(errors_table(lat, 0.0 * lat, order))
    np.testing.assert_array_equal(summary["index"], np.arange(1, 13))
    np.testing.assert_allclose(summary["ratio_e_lat"].iloc[1:], 0.9, rtol=1e-9)
    assert string_stable(summary) == {"e_lat": True, "e": True}


@pytest.mark.parametrize(("lat", "head", "verdict"), [
    ([0.4, 0.3, 0.2], [0.0, 0.0, 0.0], {"e_lat": True, "e": True}),
    ([0.4, 0.3, 0.3], [0.0, 0.0, 0.0], {"e_lat": False, "e": False}),  # ratio exactly 1
    ([0.4, 0.45, 0.2], [0.0, 0.0, 0.0], {"e_lat": False, "e": False}),
    ([0.4, 0.3, 0.2], [0.1, 0.3, 0.4], {"e_lat": True, "e": False}),
    ([0.2, 0.3, 0.4], [0.0, 0.0, 0.0], {"e_lat": False, "e": False}),
    ([0.4], [0.1], {"e_lat": True, "e": True}),  # a single vehicle: nothing to violate
])
def test_string_stable(lat, head, verdict):
    assert string_stable(summarise(errors_table(lat, head))) == verdict


def test_monotone_rows_drops_standstills_and_backward_steps():
    l = np.array([0.0, 1.0, 1.0, 2.0, 1.5, 1.8, 3.0, 2.9, 4.0])
    np.testing.assert_array_equal(monotone_rows(l), [True, True, False, True, False, False,
                                                     True, False, True])
    assert monotone_rows(np.array([5.0]))[0]


def trajectory_log(vehicle, index, l, seed):
    rng = np.random.default_rng(seed)
    n = len(l)
    return pd.DataFrame({"vehicle": vehicle, "index": index, "l": l,
                         **{name: rng.normal(size=n) for name in GRID_COLUMNS}})


def test_on_arc_length_grid_interpolates_each_vehicle_and_is_nan_outside():
    lead = trajectory_log("v1", 1, np.linspace(-10.0, 120.0, 400), 1)
    # The follower stands still a moment and steps back once (projection jitter).
    l2 = np.concatenate((np.linspace(-40.0, 30.0, 200), [30.0, 29.9], np.linspace(30.5, 90, 150)))
    follow = trajectory_log("v2", 2, l2, 2)
    grid = np.arange(0.0, 100.0 + 1e-9, 0.5)
    out = on_arc_length_grid(pd.concat([follow, lead], ignore_index=True), grid)
    assert list(out.columns) == ["vehicle", "index", "l", *GRID_COLUMNS]
    assert len(out) == 2 * len(grid)
    for log in (lead, follow):
        rows = out[out["vehicle"] == log["vehicle"].iloc[0]]
        np.testing.assert_array_equal(rows["l"], grid)
        l = log["l"].to_numpy()
        keep = np.concatenate(([True], l[1:] > np.maximum.accumulate(l)[:-1]))
        inside = (grid >= l[keep][0]) & (grid <= l[keep][-1])
        for name in GRID_COLUMNS:
            expected = np.interp(grid, l[keep], log[name].to_numpy()[keep])
            np.testing.assert_allclose(rows[name].to_numpy()[inside], expected[inside],
                                       rtol=1e-12)
            assert rows[name].to_numpy()[~inside].size == 0 or np.all(
                np.isnan(rows[name].to_numpy()[~inside]))
    follower = out[out["vehicle"] == "v2"]
    assert np.isnan(follower["e_lat"].to_numpy()[grid > 90.0]).all()
    assert np.isfinite(follower["e_lat"].to_numpy()[grid <= 90.0]).all()
    assert out["index"].tolist()[: len(grid)] == [1] * len(grid)  # ordered by index


def test_grid_sampler_in_pieces_equals_the_whole_log_interpolation():
    """A log with stand-stills, a backward step and NaN after the vehicle left, fed in
    pieces of 1, 7 and 64 samples: the same grid values as the whole-log interpolation, and
    the streamed norms equal the whole-grid norms."""
    from latcosim.results.metrics import GridSampler, Norms

    rng = np.random.default_rng(5)
    l = np.cumsum(np.abs(rng.normal(0.08, 0.05, 900))) - 5.0
    l[100:110] = l[99]          # standing
    l[300] = l[299] - 0.3       # a step back
    l[850:] = np.nan            # left the platoon
    log = pd.DataFrame({"vehicle": "v2", "index": 2, "l": l, "t": 0.01 * np.arange(900),
                        **{c: rng.standard_normal(900) for c in ("e_lat", "e_heading",
                                                                 "steer", "speed")}})
    grid = np.arange(0.0, 80.0, 0.1)
    whole = on_arc_length_grid(log, grid)
    for size in (1, 7, 64):
        sampler, pieces, norms = GridSampler(grid), [], Norms()
        for start in range(0, 900, size):
            part = log.iloc[start:start + size]
            pieces.append(sampler.feed(part["l"].to_numpy(), {c: part[c].to_numpy() for c in
                                                              ("e_lat", "e_heading", "steer",
                                                               "speed", "t")}))
        pieces.append(sampler.finish())
        got = {c: np.concatenate([p[c] for p in pieces]) for c in ("l", "e_lat", "t")}
        np.testing.assert_array_equal(got["l"], grid)
        np.testing.assert_array_equal(got["e_lat"], whole["e_lat"].to_numpy())
        np.testing.assert_array_equal(got["t"], whole["t"].to_numpy())
        finite = np.isfinite(got["e_lat"])
        for p in pieces:
            ok = np.isfinite(p["e_lat"])
            norms.feed(p["l"][ok], p["e_lat"][ok], p["e_heading"][ok])
        expected = summarise(whole[finite.tolist()])
        assert norms.row()["l2_e_lat"] == pytest.approx(expected["l2_e_lat"].iloc[0], rel=1e-12)


# -- Norms: the streamed norms of results.py ------------------------------------------------
def test_norms_fed_in_pieces_equal_closed_forms():
    """e_lat = a sin(2 pi l / L), e_heading = c cos(2 pi l / L) over one period L on a uniform
    grid: the trapezoidal rule is exact for these squares, so ||e_lat||^2 = a^2 L / 2 and
    ||e||^2 = (a^2 + c^2) L / 2; fed in three unequal pieces, the joins' trapezoids count."""
    a, c, length = 0.3, 0.05, 40.0
    l = np.linspace(0.0, length, 401)
    e_lat, e_heading = a * np.sin(2 * np.pi * l / length), c * np.cos(2 * np.pi * l / length)
    norms = Norms()
    for piece in (slice(0, 37), slice(37, 38), slice(38, 250), slice(250, 250),
                  slice(250, None)):
        norms.feed(l[piece], e_lat[piece], e_heading[piece])
    row = norms.row()
    assert row["l2_e_lat"] == pytest.approx(a * np.sqrt(length / 2), rel=1e-12)
    assert row["l2_e"] == pytest.approx(np.sqrt((a**2 + c**2) * length / 2), rel=1e-12)
    assert row["max_abs_e_lat"] == pytest.approx(a, rel=1e-12)  # l = 10 m is a grid point


def test_norms_heading_part_is_its_own_integral():
    """Constant errors: ||e||^2 - ||e_lat||^2 = c^2 L exactly, whatever e_lat is."""
    norms = Norms()
    l = np.linspace(0.0, 10.0, 11)
    norms.feed(l[:4], np.full(4, 0.2), np.full(4, 0.01))
    norms.feed(l[4:], np.full(7, 0.2), np.full(7, 0.01))
    row = norms.row()
    assert row["l2_e_lat"] ** 2 == pytest.approx(0.04 * 10.0, rel=1e-12)
    assert row["l2_e"] ** 2 - row["l2_e_lat"] ** 2 == pytest.approx(1e-4 * 10.0, rel=1e-9)
    assert row["max_abs_e_lat"] == 0.2


def test_norms_of_nothing():
    row = Norms().row()
    assert row["l2_e_lat"] == 0.0 and row["l2_e"] == 0.0 and row["max_abs_e_lat"] == -np.inf


def test_grid_of_several_platoons_with_a_late_starter():
    """With a platoon column: one block per (platoon, index, vehicle) in that order, the
    labels carried, a fresh 0..n-1 index, and NaN on the grid points before a vehicle's
    first sample (left) and after its last (right)."""
    a = trajectory_log("p2.v1", 1, np.linspace(20.0, 60.0, 81), 3).assign(platoon=2)
    b = trajectory_log("p1.v2", 2, np.linspace(-5.0, 100.0, 211), 4).assign(platoon=1)
    grid = np.arange(0.0, 80.0 + 1e-9, 1.0)
    out = on_arc_length_grid(pd.concat([a, b], ignore_index=True), grid)
    assert list(out.columns) == ["vehicle", "index", "l", *GRID_COLUMNS, "platoon"]
    assert list(out.index) == list(range(2 * len(grid)))
    assert list(out.drop_duplicates("vehicle")[["vehicle", "index", "platoon"]].itertuples(
        index=False, name=None)) == [("p1.v2", 2, 1), ("p2.v1", 1, 2)]
    late = out[out["vehicle"] == "p2.v1"]
    inside = (grid >= 20.0) & (grid <= 60.0)
    assert np.isnan(late["e_lat"].to_numpy()[~inside]).all()
    np.testing.assert_allclose(late["e_lat"].to_numpy()[inside],
                               np.interp(grid[inside], a["l"], a["e_lat"]), rtol=1e-12)


def test_string_stable_per_platoon_with_its_own_first_vehicle():
    """Several platoons: each platoon's first vehicle (lowest index, e.g. 2 after its leader
    left) has no predecessor and is not judged; every other vehicle's ratio must be < 1."""
    summary = pd.DataFrame({
        "vehicle": ["p1.v1", "p1.v2", "p2.v2", "p2.v3"], "index": [1, 2, 2, 3],
        "l2_e_lat": [1.0, 0.5, 3.0, 2.0], "l2_e": [1.0, 0.6, 3.0, 2.5], "platoon": [1, 1, 2, 2]})
    from latcosim.results.metrics import with_ratios

    summary = with_ratios(summary)
    assert np.isnan(summary["ratio_e_lat"].iloc[2])  # p2.v2 opens its platoon
    assert string_stable(summary) == {"e_lat": True, "e": True}
    growing = summary.copy()
    growing.loc[3, ["ratio_e_lat"]] = 1.0  # not strictly below one
    assert string_stable(growing) == {"e_lat": False, "e": True}


def test_grid_sampler_piece_without_new_samples_emits_nothing_and_goes_on():
    """A piece whose samples are all behind (a step back) or NaN (left) reaches no new grid
    point: it returns none, and the next pieces continue the interpolation; grid points
    before the first sample are NaN."""
    from latcosim.results.metrics import GridSampler

    grid = np.arange(0.0, 10.0 + 1e-9, 1.0)
    sampler = GridSampler(grid, names=("e_lat",))
    first = sampler.feed(np.array([2.5, 4.2]), {"e_lat": np.array([25.0, 42.0])})
    np.testing.assert_array_equal(first["l"], [0.0, 1.0, 2.0, 3.0, 4.0])
    assert np.isnan(first["e_lat"][:3]).all()
    np.testing.assert_allclose(first["e_lat"][3:], [30.0, 40.0])
    for l in (np.array([3.0, 4.0]), np.array([np.nan]), np.array([])):
        nothing = sampler.feed(l, {"e_lat": 7.0 * np.ones(len(l))})
        assert len(nothing["l"]) == 0 and len(nothing["e_lat"]) == 0
    rest = sampler.feed(np.array([6.2, 9.0]), {"e_lat": np.array([62.0, 90.0])})
    np.testing.assert_allclose(rest["l"], [5.0, 6.0, 7.0, 8.0, 9.0])
    np.testing.assert_allclose(rest["e_lat"], [50.0, 60.0, 70.0, 80.0, 90.0])
    end = sampler.finish()
    np.testing.assert_array_equal(end["l"], [10.0])
    assert np.isnan(end["e_lat"]).all()
