"""Tests of the events table (latcosim.results.events) on hand-made masks and synthetic
trajectories.

References: runs of True found by a plain loop; lane departures where
|e_lat| > lane_width / 2 - vehicle_width / 2 (strictly); fallbacks only after a follower's
first valid step, never for the leader (index 1).
"""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pandas as pd
import pytest

from latcosim.results.events import (
    COLUMNS,
    VehicleEvents,
    counts,
    derived_events,
    events_table,
    intervals,
)

LANE, WIDTH = 3.5, 1.5  # limit 1.75 - 0.75 = 1.0 m, exact in binary
LIMIT = 1.0


def runs_by_loop(mask) -> list[tuple[int, int]]:
    """(start, end) of the runs of True, end inclusive, by a plain loop."""
    out, start = [], None
    for i, value in enumerate(list(mask) + [False]):
        if value and start is None:
            start = i
        elif not value and start is not None:
            out.append((start, i - 1))
            start = None
    return out


# -- intervals -------------------------------------------------------------------------------
@pytest.mark.parametrize(("mask", "expected"), [
    ([], []),
    ([False], []),
    ([True], [(0, 0)]),
    ([False, False, False], []),
    ([True, True, True], [(0, 2)]),
    ([True, False, False], [(0, 0)]),
    ([False, False, True], [(2, 2)]),
    ([True, True, False, True, False, False, True, True], [(0, 1), (3, 3), (6, 7)]),
    ([False, True, False, True, False], [(1, 1), (3, 3)]),
])
def test_intervals_of_hand_made_masks(mask, expected):
    got = intervals(np.array(mask, dtype=bool))
    assert [(int(a), int(b)) for a, b in got] == expected


def test_intervals_of_random_masks_match_a_loop():
    rng = np.random.default_rng(0)
    for n in (1, 2, 5, 50, 500):
        for p in (0.1, 0.5, 0.9):
            mask = rng.random(n) < p
            assert [(int(a), int(b)) for a, b in intervals(mask)] == runs_by_loop(mask)


# -- derived events --------------------------------------------------------------------------
T = np.round(0.1 * np.arange(12), 10)
E_LAT = {
    "p0": [0.0, 1.2, 1.3, 1.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, -0.5, -1.01],
    "p1": [0.0] * 12,
    "p2": [-1.1, -1.1, 0.0, 0.0, 0.9, 1.0, 1.0000001, 0.0, 0.0, 0.0, 0.0, 0.0],
}
VALID = {
    "p0": [False] * 12,  # the leader: never a fallback, whatever is logged
    "p1": [False, False, False, True, True, False, False, True, True, True, False, False],
    "p2": [False] * 12,  # never heard its predecessor: in fallback throughout
}
INDEX = {"p0": 1, "p1": 2, "p2": 3}


def trajectory(column: str = "v2v_valid") -> pd.DataFrame:
    """Per-step log, all vehicles at each step (as the recorder writes it)."""
    rows = []
    for k, t in enumerate(T):
        for vid, index in INDEX.items():
            rows.append({"t": t, "l": 10.0 * t + 20.0 * (3 - index), "vehicle": vid,
                         "index": index, "e_lat": E_LAT[vid][k], column: VALID[vid][k]})
    return pd.DataFrame(rows)


def expected_events(fallback_kind: str) -> set[tuple]:
    """(vehicle, kind, start step, end step), found independently."""
    out = set()
    for vid, index in INDEX.items():
        departures = [abs(e) > LIMIT for e in E_LAT[vid]]
        out |= {(vid, "lane_departure", a, b) for a, b in runs_by_loop(departures)}
        if index > 1:
            # After the first valid datum; a follower that never gets one is in fallback
            # throughout.
            first = VALID[vid].index(True) if any(VALID[vid]) else -1
            fallback = [not v and k > first for k, v in enumerate(VALID[vid])]
            out |= {(vid, fallback_kind, a, b) for a, b in runs_by_loop(fallback)}
    return out


@pytest.mark.parametrize(("column", "kind"), [("v2v_valid", "v2v_fallback"),
                                              ("sensing_valid", "sensing_fallback")])
def test_derived_events_on_a_synthetic_trajectory(column, kind):
    frame = trajectory(column)
    rows = derived_events(frame, LANE, WIDTH)
    found = set()
    for row in rows:
        assert set(row) == set(COLUMNS)
        log = frame[frame["vehicle"] == row["vehicle"]].reset_index(drop=True)
        a = int(np.flatnonzero(np.isclose(log["t"], row["t"]))[0])
        assert row["l"] == log["l"][a]
        end = float(row["detail"].split("until t = ")[1].split(" s")[0])
        b = int(np.flatnonzero(np.isclose(log["t"], end))[0])
        found.add((row["vehicle"], row["kind"], a, b))
    assert found == expected_events(kind)
    assert len(rows) == len(found)
    # The hand-made expectation, spelled out.
    assert found == {("p0", "lane_departure", 1, 2), ("p0", "lane_departure", 11, 11),
                     ("p2", "lane_departure", 0, 1), ("p2", "lane_departure", 6, 6),
                     ("p1", kind, 5, 6), ("p1", kind, 10, 11), ("p2", kind, 0, 11)}
    assert not any(r["vehicle"] == "p0" and r["kind"] == kind for r in rows)


def test_derived_event_details():
    rows = derived_events(trajectory(), LANE, WIDTH)
    by = {(r["vehicle"], r["kind"], round(r["t"], 6)): r for r in rows}
    departure = by[("p0", "lane_departure", 0.1)]
    assert departure["l"] == pytest.approx(41.0)
    assert departure["detail"] == "until t = 0.20 s, l = 42.0 m (0.10 s), max |e_lat| 1.30 m"
    assert by[("p0", "lane_departure", 1.1)]["detail"].endswith("(0.00 s), max |e_lat| 1.01 m")
    fallback = by[("p1", "v2v_fallback", 0.5)]
    assert fallback["l"] == pytest.approx(25.0)
    assert fallback["detail"] == "until t = 0.60 s, l = 26.0 m (0.10 s)"


def test_no_events_on_a_clean_trajectory():
    frame = trajectory()
    frame["e_lat"] = 0.99
    frame["v2v_valid"] = True
    assert derived_events(frame, LANE, WIDTH) == []


def test_fallback_from_the_first_step_after_a_valid_start():
    frame = trajectory()
    p1 = frame["vehicle"] == "p1"
    frame.loc[p1, "v2v_valid"] = [True] + [False] * 11
    rows = [r for r in derived_events(frame, LANE, WIDTH)
            if r["kind"] == "v2v_fallback" and r["vehicle"] == "p1"]
    assert len(rows) == 1
    assert rows[0]["t"] == pytest.approx(0.1)
    assert rows[0]["detail"].startswith("until t = 1.10 s")


def test_without_the_valid_columns_only_lane_departures():
    frame = trajectory().drop(columns="v2v_valid")
    kinds = {r["kind"] for r in derived_events(frame, LANE, WIDTH)}
    assert kinds == {"lane_departure"}


# -- the table and its counts ----------------------------------------------------------------
LOGGED = [
    {"t": 0.5, "l": 12.0, "vehicle": "p2", "kind": "cut_in", "detail": "car1 ahead of p2"},
    {"t": 0.0, "l": 40.0, "vehicle": "p0", "kind": "collision", "detail": "with car7"},
    {"t": 0.5, "l": float("nan"), "vehicle": "p0", "kind": "member_left", "detail": "gone"},
]


def test_events_table_is_sorted_and_holds_everything():
    frame = trajectory()
    table = events_table(LOGGED, frame, LANE, WIDTH)
    derived = derived_events(frame, LANE, WIDTH)
    assert list(table.columns) == COLUMNS
    assert len(table) == len(LOGGED) + len(derived)
    assert np.all(np.diff(table["t"].to_numpy()) >= 0)
    # Ties in t are ordered by vehicle.
    for _t, group in table.groupby("t"):
        assert list(group["vehicle"]) == sorted(group["vehicle"])
    at_half = table[np.isclose(table["t"], 0.5)]
    assert list(zip(at_half["vehicle"], at_half["kind"])) == [
        ("p0", "member_left"), ("p1", "v2v_fallback"), ("p2", "cut_in")]
    assert list(zip(table["vehicle"][:2], table["kind"][:2])) == [
        ("p0", "collision"), ("p2", "lane_departure")]
    assert list(table.index) == list(range(len(table)))
    assert Counter(table["kind"]) == Counter([r["kind"] for r in LOGGED + derived])


def test_events_table_without_trajectory_or_events():
    empty = pd.DataFrame(columns=["t", "l", "vehicle", "index", "e_lat", "v2v_valid"])
    table = events_table(LOGGED, empty, LANE, WIDTH)
    assert list(table.columns) == COLUMNS
    assert list(table["kind"]) == ["collision", "member_left", "cut_in"]
    nothing = events_table([], empty, LANE, WIDTH)
    assert list(nothing.columns) == COLUMNS and len(nothing) == 0
    assert counts(nothing) == {}


def test_counts_per_kind():
    table = events_table(LOGGED, trajectory(), LANE, WIDTH)
    got = counts(table)
    assert got == {"collision": 1, "cut_in": 1, "lane_departure": 4, "member_left": 1,
                   "v2v_fallback": 3}
    assert list(got) == sorted(got)
    assert all(type(k) is str and type(v) is int for k, v in got.items())


# -- the log fed in pieces (as results.py streams a real run, 16384 steps a piece) ----------
def expected_details(fallback_kind: str) -> dict[tuple, str]:
    """(vehicle, kind, start step) -> detail, written out from the hand-made data."""
    out = {}
    for vid, kind, a, b in expected_events(fallback_kind):
        t0, t1 = T[a], T[b]
        l1 = 10.0 * t1 + 20.0 * (3 - INDEX[vid])
        detail = f"until t = {t1:.2f} s, l = {l1:.1f} m ({t1 - t0:.2f} s)"
        if kind == "lane_departure":
            detail += f", max |e_lat| {max(abs(e) for e in E_LAT[vid][a:b + 1]):.2f} m"
        out[(vid, kind, a)] = detail
    return out


def fed_in_pieces(frame: pd.DataFrame, cuts: list[int], step: float = 0.1):
    rows, seconds = [], {}
    for vid, log in frame.groupby("vehicle", sort=True):
        stream = VehicleEvents(vid, LANE, WIDTH, step)
        bounds = [0, *cuts, len(log)]
        for a, b in itertools.pairwise(bounds):
            stream.feed(log.iloc[a:b])
        found, per_kind = stream.finish()
        rows += found
        seconds[vid] = per_kind
    return rows, seconds


@pytest.mark.parametrize("cuts", [[], [2], [1, 2], [5], [6], [10, 11], [11],
                                  list(range(1, 12))])
def test_intervals_across_pieces_are_joined(cuts):
    """Runs that cross a join (p0's departure over steps 1-2, p1's fallback over 5-6 and
    10-11, p2's over everything) are one row each, with their true end and peak, whatever
    the cuts; the fallback seconds count the invalid steps after the first valid one."""
    rows, seconds = fed_in_pieces(trajectory(), cuts)
    got = {}
    for row in rows:
        a = int(np.flatnonzero(np.isclose(T, row["t"]))[0])
        assert row["l"] == pytest.approx(10.0 * T[a] + 20.0 * (3 - INDEX[row["vehicle"]]))
        got[(row["vehicle"], row["kind"], a)] = row["detail"]
    assert len(rows) == len(got)
    assert got == expected_details("v2v_fallback")
    assert seconds == {"p0": {}, "p1": {"v2v_fallback": 0.4}, "p2": {"v2v_fallback": 1.2}}
    for vid in INDEX:
        times = [r["t"] for r in rows if r["vehicle"] == vid]
        assert times == sorted(times)


def test_rows_after_leaving_are_skipped_in_pieces():
    """Rows with l NaN (after the vehicle left) in a later piece neither close nor extend
    an interval."""
    frame = trajectory()
    p0 = frame[frame["vehicle"] == "p0"].reset_index(drop=True)
    gone = p0.iloc[[2]].assign(l=np.nan, e_lat=5.0, t=T[2] + 0.05)
    stream = VehicleEvents("p0", LANE, WIDTH, 0.1)
    stream.feed(p0.iloc[:2])
    stream.feed(gone)
    stream.feed(p0.iloc[2:])
    rows, _ = stream.finish()
    assert [(r["t"], r["detail"]) for r in rows] == [
        (T[1], "until t = 0.20 s, l = 42.0 m (0.10 s), max |e_lat| 1.30 m"),
        (T[11], "until t = 1.10 s, l = 51.0 m (0.00 s), max |e_lat| 1.01 m")]


def test_contacts_are_intervals_with_their_peak_and_sumos_word():
    from latcosim.results.events import ContactIntervals

    log = ContactIntervals(gap=0.075)
    for k in range(10):                      # 0.00 .. 0.45 s, every 0.05 s
        t = 0.05 * k
        log.seen(t, 10.0 + t, "v3", "truck_1", overlap=0.1 + 0.02 * k)
        if k == 4:
            log.seen(t, 10.0 + t, "v3", "truck_1", sumo="truck_1 hit v3")
        log.close_stale(t)
    log.close_stale(0.6)                     # 0.15 s later: over
    log.seen(1.0, 11.0, "v3", "truck_1", overlap=0.05)   # a second contact, never SUMO's
    rows = log.finish()
    assert [r["t"] for r in rows] == [0.0, 1.0]
    assert rows[0]["detail"] == ("until t = 0.45 s, l = 10.4 m (0.45 s), with truck_1, "
                                 "peak overlap 0.28 m, SUMO: truck_1 hit v3")
    assert rows[1]["detail"].endswith("peak overlap 0.05 m, not reported by SUMO")
    assert {r["kind"] for r in rows} == {"collision"}
    assert log.peak == {"v3": pytest.approx(0.28)}
def test_never_valid_follower_counts_its_whole_wait_from_a_late_start():
    """A follower that starts at t = 5 s, l = 100 m and never hears its predecessor: one
    fallback from its first sample to its last, and (t_end - t_start) / step + 1 samples of
    fallback time (not counted from t = 0 or from l)."""
    t = 5.0 + 0.1 * np.arange(8)
    log = pd.DataFrame({"t": t, "l": 100.0 + 2.0 * np.arange(8), "index": 2, "e_lat": 0.0,
                        "v2v_valid": False})
    stream = VehicleEvents("v2", LANE, WIDTH, 0.1)
    stream.feed(log.iloc[:3])
    stream.feed(log.iloc[3:])
    rows, seconds = stream.finish()
    assert [(r["t"], r["l"], r["detail"]) for r in rows] == [
        (5.0, 100.0, "until t = 5.70 s, l = 114.0 m (0.70 s)")]
    assert seconds == {"v2v_fallback": 0.8}


def test_valid_flags_read_back_as_objects_are_booleans():
    """A valid column of Python objects (as a table with missing values holds it) is read as
    booleans: the fallback is where it is False."""
    frame = trajectory()
    frame["v2v_valid"] = frame["v2v_valid"].astype(object)
    rows = derived_events(frame, LANE, WIDTH)
    fallbacks = {(r["vehicle"], round(r["t"], 6)) for r in rows if r["kind"] == "v2v_fallback"}
    assert fallbacks == {("p1", 0.5), ("p1", 1.0), ("p2", 0.0)}
