"""Tests of the predecessor-history buffers: latcosim.information.history, latcosim.information.v2v,
latcosim.information.sensing.

References: the ring buffer keeps the last ``capacity`` samples; V2V values are linear
interpolations in l of what was sent (checked against np.interp); a recorded circular path
of radius R has curvature 1/R and a point at radius R - d is d to its left (CCW).
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.information.history import History
from latcosim.information.sensing import RecordedPaths
from latcosim.information.v2v import MessageBuffers


# -- History ---------------------------------------------------------------------------------
def test_history_ring_wraps_around_and_keeps_the_newest_samples():
    h = History(2, ("a", "b"), capacity=4)
    for k in range(7):
        # Row 0 gets every sample, row 1 only the even ones.
        h.append(np.array([True, k % 2 == 0]), {"a": np.array([k, 10 + k]) * 1.0,
                                                "b": np.array([-k, -10 - k]) * 1.0})
    np.testing.assert_array_equal(h.count, [7, 4])
    np.testing.assert_array_equal(h.last("a"), [6.0, 16.0])
    np.testing.assert_array_equal(h.last("b"), [-6.0, -16.0])
    # Sample k of row 0 has value k; the oldest kept is 7 - 4 = 3.
    samples = np.array([[3, 4, 5, 6], [0, 1, 2, 3]])
    np.testing.assert_array_equal(h.take("a", samples), [[3, 4, 5, 6], [10, 12, 14, 16]])
    # Window clipping to the stored samples: oldest..newest = 3..6 and 0..3.
    window = h.window(np.array([1, -2]), 7)
    np.testing.assert_array_equal(window, [[3, 3, 3, 4, 5, 6, 6], [0, 0, 0, 1, 2, 3, 3]])
    np.testing.assert_array_equal(h.take("a", window)[0], [3, 3, 3, 4, 5, 6, 6])


def test_history_masked_append_of_no_rows_is_a_no_op_and_empty_window_is_zero():
    h = History(3, ("a",), capacity=8)
    h.append(np.zeros(3, bool), {"a": np.ones(3)})
    np.testing.assert_array_equal(h.count, 0)
    np.testing.assert_array_equal(h.window(np.array([5, 0, -3]), 2), np.zeros((3, 2)))


# -- MessageBuffers --------------------------------------------------------------------------
def test_messages_are_interpolated_in_l_and_invalid_outside_the_received_range():
    buffers = MessageBuffers(2, ("u", "v"), min_spacing=0.05)
    sent = []
    for k in range(40):
        l = np.array([0.3 * k + 0.01 * k**1.5, 5.0 + 0.2 * k])
        values = {"u": np.sin(l), "v": l**2}
        buffers.send(l, values)
        sent.append((l, values["u"], values["v"]))
    l_sent = np.array([s[0] for s in sent])
    u_sent = np.array([s[1] for s in sent])
    v_sent = np.array([s[2] for s in sent])
    # Row 0 ends at l = 11.7 + 2.4, row 1 covers 5.0 .. 12.8; query upwards in small steps.
    for q0 in np.linspace(0.0, 14.0, 57):
        query = np.array([q0, q0])
        values, valid = buffers.receive(query)
        for row in range(2):
            inside = l_sent[0, row] <= q0 <= l_sent[-1, row]
            assert valid[row] == inside
            if inside:
                assert values["u"][row] == pytest.approx(
                    np.interp(q0, l_sent[:, row], u_sent[:, row]), rel=1e-12, abs=1e-15)
                assert values["v"][row] == pytest.approx(
                    np.interp(q0, l_sent[:, row], v_sent[:, row]), rel=1e-12)
            else:
                assert values["u"][row] == 0.0 and values["v"][row] == 0.0


def test_messages_closer_than_min_spacing_are_not_kept():
    buffers = MessageBuffers(1, ("u",), min_spacing=0.5)
    for l, u in [(0.0, 0.0), (0.2, 100.0), (0.6, 6.0), (0.9, 100.0), (1.2, 12.0)]:
        buffers.send(np.array([l]), {"u": np.array([u])})
    assert buffers.history.count[0] == 3
    values, valid = buffers.receive(np.array([0.3]))
    assert valid[0]
    assert values["u"][0] == pytest.approx(3.0)  # between (0, 0) and (0.6, 6)
    values, _ = buffers.receive(np.array([0.9]))
    assert values["u"][0] == pytest.approx(9.0)  # between (0.6, 6) and (1.2, 12)


def test_message_window_slides_forward_over_a_long_history():
    """More messages than the 64-sample search window: a follower driving behind keeps
    finding the bracketing pair, including across buffer wrap-around."""
    buffers = MessageBuffers(1, ("u",), min_spacing=0.05, history_length=20.0)
    capacity = buffers.history.capacity
    steps = 3 * capacity
    for k in range(steps):
        l_lead = 0.1 * k
        buffers.send(np.array([l_lead]), {"u": np.array([np.cos(l_lead)])})
        l_follow = l_lead - 10.0 + 0.013
        if l_follow > 0.0:
            values, valid = buffers.receive(np.array([l_follow]))
            assert valid[0]
            # Linear interpolation of cos between samples 0.1 m apart: error <= 0.1^2 / 8.
            assert values["u"][0] == pytest.approx(np.cos(l_follow), abs=0.1**2 / 8 + 1e-12)


# -- RecordedPaths ---------------------------------------------------------------------------
@pytest.mark.parametrize("d", [0.0, 0.4, -0.4])
def test_recorded_circle_projection_errors_and_curvature(d):
    # 0.12 m per step: every pose is recorded (chords above min_spacing = 0.1 m).
    radius, speed, dt = 30.0, 12.0, 0.01
    paths = RecordedPaths(1, min_spacing=0.1, history_length=50.0)
    gap = 15.0  # the follower is 15 m of arc behind
    step = speed * dt / radius
    checked = 0
    for k in range(1000):
        phi = k * step  # predecessor's polar angle; it heads phi + pi/2
        paths.record(np.array([radius * np.cos(phi)]), np.array([radius * np.sin(phi)]),
                     np.array([phi + np.pi / 2]))
        phi_f = phi - gap / radius
        if phi_f < 0.05:
            continue
        rf = radius - d
        eps = 0.01 * np.sin(phi_f)  # heading error of the follower
        ref = paths.project(np.array([rf * np.cos(phi_f)]), np.array([rf * np.sin(phi_f)]),
                            np.array([phi_f + np.pi / 2 + eps]))
        sag = (speed * dt) ** 2 / (8 * radius)
        assert ref.e_lat[0] == pytest.approx(d, abs=1.5 * sag)
        assert ref.curvature[0] * radius == pytest.approx(1.0, rel=1e-3)
        # Recorded arc length (chords of 0.12 m) advances as R phi_f (see the test
        # below for its origin).
        if checked == 0:
            s0, phi0 = ref.s[0], phi_f
        assert ref.s[0] - s0 == pytest.approx(radius * (phi_f - phi0),
                                              abs=abs(d) * 0.24 / radius + 1e-3)
        assert ref.e_heading[0] == pytest.approx(eps, abs=0.1 / radius)
        checked += 1
    assert checked > 800
    assert paths.history.count[0] > paths.history.capacity  # the ring wrapped around


def test_recorded_arc_length_counts_from_the_first_sample():
    paths = RecordedPaths(1, min_spacing=0.1)
    for x in np.arange(0.0, 2.0, 0.5):
        paths.record(np.array([100.0 + x]), np.array([50.0]), np.zeros(1))
    s = paths.history.take("s", np.arange(paths.history.count[0])[None, :])[0]
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0, 1.5], atol=1e-12)


def test_recorded_path_keeps_poses_only_every_min_spacing():
    paths = RecordedPaths(1, min_spacing=0.1)
    for x in np.arange(0.0, 1.0, 0.03):
        paths.record(np.array([x]), np.zeros(1), np.zeros(1))
    xs = paths.history.take("x", np.arange(paths.history.count[0])[None, :])[0]
    np.testing.assert_allclose(xs, [0.0, 0.12, 0.24, 0.36, 0.48, 0.6, 0.72, 0.84, 0.96],
                               atol=1e-12)  # the first pose at least 0.1 m after the last
    s = paths.history.take("s", np.arange(paths.history.count[0])[None, :])[0]
    np.testing.assert_allclose(np.diff(s), np.diff(xs), atol=1e-12)


def test_seed_straight_places_the_follower_on_the_straight_behind_its_predecessor():
    paths = RecordedPaths(2, min_spacing=0.1)
    psi = np.array([0.0, 0.5])
    x, y = np.array([100.0, 10.0]), np.array([0.0, -5.0])
    gap = np.array([20.0, 12.0])
    paths.seed_straight(x, y, psi, 40.0, gap)
    # Followers `gap` behind on the straight, one 0.3 m to the left, one 0.2 m to the right.
    side = np.array([0.3, -0.2])
    fx = x - gap * np.cos(psi) - side * np.sin(psi)
    fy = y - gap * np.sin(psi) + side * np.cos(psi)
    ref = paths.project(fx, fy, psi)
    np.testing.assert_allclose(ref.e_lat, side, atol=1e-9)
    np.testing.assert_allclose(ref.s, 40.0 - gap, atol=1e-9)
    np.testing.assert_allclose(ref.e_heading, 0.0, atol=1e-12)
    np.testing.assert_allclose(ref.curvature, 0.0, atol=1e-12)


def test_relink_drops_a_row_and_finds_the_relocated_row_again():
    """Three receivers; receiver 2 (row 1) leaves. Row 1 is dropped (old row 2 becomes row 1,
    its messages and pointer intact) and row 0 now serves a follower farther back, at an arc
    length its pointer had long passed: the values there are found again from all its stored
    messages (np.interp of what was sent)."""
    buffers = MessageBuffers(3, ("u",), min_spacing=0.05)
    sent_l, sent_u = [], []
    for k in range(600):
        l = np.array([0.5 * k, 0.5 * k - 20.0, 0.5 * k - 40.0])
        u = np.array([np.sin(0.01 * l[0]), 100.0 + l[1], -l[2]])
        buffers.send(l, {"u": u})
        sent_l.append(l)
        sent_u.append(u)
        if k > 2:
            buffers.receive(l - 20.0)  # each follower 20 m behind: the pointers advance
    sent_l, sent_u = np.array(sent_l), np.array(sent_u)
    buffers.relink(1, 0)
    assert len(buffers.pointer) == 2
    query = np.array([35.0, 240.0])  # row 0 far back (its pointer is near l = 279)
    values, valid = buffers.receive(query)
    assert valid.all()
    np.testing.assert_allclose(values["u"][0], np.interp(35.0, sent_l[:, 0], sent_u[:, 0]),
                               rtol=1e-12)
    np.testing.assert_allclose(values["u"][1], np.interp(240.0, sent_l[:, 2], sent_u[:, 2]),
                               rtol=1e-12)
    # And later queries follow on from there.
    values, valid = buffers.receive(np.array([36.0, 241.0]))
    assert valid.all()
    np.testing.assert_allclose(values["u"], [np.interp(36.0, sent_l[:, 0], sent_u[:, 0]),
                                             np.interp(241.0, sent_l[:, 2], sent_u[:, 2])],
                               rtol=1e-12)


def test_relink_of_the_last_row_keeps_the_others_searching_where_they_were():
    buffers = MessageBuffers(2, ("u",), min_spacing=0.05)
    for k in range(200):
        l = np.array([0.5 * k, 0.5 * k - 20.0])
        buffers.send(l, {"u": 2.0 * l})
        buffers.receive(l - 20.0)
    pointer = buffers.pointer[0]
    buffers.relink(1, None)
    assert list(buffers.pointer) == [pointer]
    values, valid = buffers.receive(np.array([80.0]))
    assert valid.all() and values["u"][0] == pytest.approx(160.0)


# -- History against a plain-list model ------------------------------------------------------
class ListHistory:
    """Every sample ever appended, per row, in Python lists; the ring keeps the last
    ``capacity`` of them."""

    def __init__(self, rows, channels, capacity):
        self.channels, self.capacity = channels, capacity
        self.rows = [[] for _ in range(rows)]

    def append(self, mask, values):
        for j, on in enumerate(mask):
            if on:
                self.rows[j].append([float(values[c][j]) for c in self.channels])

    def remove_row(self, row):
        del self.rows[row]

    def bounds(self, j):
        n = len(self.rows[j])
        return max(n - self.capacity, 0), max(n - 1, 0)


def check_against_model(h: History, model: ListHistory, rng) -> None:
    rows = len(model.rows)
    assert h.rows == rows
    np.testing.assert_array_equal(h.row_numbers, np.arange(rows))
    np.testing.assert_array_equal(h.count, [len(r) for r in model.rows])
    if rows:  # (with no rows left, nothing reads it)
        assert h.filled == all(len(r) > 0 for r in model.rows)
    for j, samples in enumerate(model.rows):
        if samples:
            for k, name in enumerate(model.channels):
                assert h.last(name)[j] == samples[-1][k]
        numbers, values = h.stored(j)
        oldest = max(len(samples) - model.capacity, 0)
        np.testing.assert_array_equal(numbers, np.arange(oldest, len(samples)))
        np.testing.assert_array_equal(values.reshape(-1, len(model.channels)),
                                      np.array(samples[oldest:]).reshape(-1, len(model.channels)))
    if rows == 0:
        return
    # Clipping and windows: plain min/max against each row's stored range.
    queries = rng.integers(-5, max(len(r) for r in model.rows) + 5, size=(rows, 6))
    expected = np.array([[min(max(q, model.bounds(j)[0]), model.bounds(j)[1]) for q in row]
                         for j, row in enumerate(queries)])
    before = queries.copy()
    np.testing.assert_array_equal(h.clip(queries), expected)
    np.testing.assert_array_equal(queries, before)  # not in place unless asked
    for width in (1, 3, 5, 3):
        start = rng.integers(-4, max(len(r) for r in model.rows) + 2, size=rows)
        window = h.window(start, width)
        assert window.shape == (rows, width)
        for j in range(rows):
            lo, hi = model.bounds(j)
            assert list(window[j]) == [min(max(s, lo), hi) for s in range(start[j], start[j] + width)]
    # Values at stored sample numbers, one channel and all channels.
    stored = [j for j in range(rows) if model.rows[j]]
    if len(stored) < rows:
        return
    picks = h.clip(rng.integers(0, max(len(r) for r in model.rows), size=(rows, 4)))
    every = h.take_all(picks)
    assert every.shape == (rows, 4, len(model.channels))
    for k, name in enumerate(model.channels):
        got = h.take(name, picks)
        for j in range(rows):
            want = [model.rows[j][s][k] for s in picks[j]]
            assert list(got[j]) == want
            assert list(every[j, :, k]) == want


@pytest.mark.parametrize(("rows", "capacity", "p_all", "removals"), [
    (3, 4, 0.5, (1,)), (4, 8, 0.8, (3, 0)), (1, 2, 0.3, ()), (1, 3, 0.5, (0,)), (5, 16, 0.9, (2, 2, 0)),
    (2, 1, 0.5, (0,)),
])
def test_history_matches_a_plain_list_model(rows, capacity, p_all, removals):
    """Random appends (all rows, or a random subset; at first never the last row), ring
    wrap-around, rows of different lengths (some empty, some wrapped) and row removals: counts, last values, stored samples,
    clipping, windows and lookups agree with lists of every sample ever appended."""
    rng = np.random.default_rng(rows * 100 + capacity)
    channels = ("a", "b", "c")
    h, model = History(rows, channels, capacity), ListHistory(rows, channels, capacity)
    check_against_model(h, model, rng)
    steps = 6 * capacity + 10
    remove_at = {steps * (i + 1) // (len(removals) + 1): r for i, r in enumerate(removals)}
    for step in range(steps):
        n = len(model.rows)
        if step < capacity + 3 and n > 1:  # row 0 wraps around while the last row is empty
            mask = np.zeros(n, bool)
            mask[:-1] = rng.random(n - 1) < 0.5
            mask[0] = True
        else:
            mask = np.ones(n, bool) if rng.random() < p_all else rng.random(n) < 0.5
        values = {c: rng.normal(size=n) + 10.0 * step for c in channels}
        h.append(mask, values)
        model.append(mask, values)
        check_against_model(h, model, rng)
        if step in remove_at:
            h.remove_row(remove_at[step])
            model.remove_row(remove_at[step])
            check_against_model(h, model, rng)


# -- MessageBuffers against a plain-list model -----------------------------------------------
@pytest.mark.parametrize(("seed", "spacing", "lead_step", "lags"), [
    (1, 0.05, (0.0, 0.12), (0.5, 1.5)),   # about one message per step, jumps of ~12
    (2, 0.05, (0.0, 0.3), (-0.5, 4.0)),   # jumps of up to ~30 messages: the full window
    (3, 0.2, (-0.1, 0.6), (-1.0, 6.0)),   # senders that stand still or step back
])
def test_message_buffers_match_a_plain_list_model(seed, spacing, lead_step, lags):
    """Senders starting at negative l, moving by random steps (some below the spacing, some
    backwards), messages delivered to random rows; followers querying at non-decreasing l
    behind, level with or ahead of their sender (a lag drawn anew every 40 steps; a shorter
    lag makes the query jump forward by many messages). Kept messages: the first one delivered,
    then each delivered one at least ``spacing`` beyond the last kept; values are np.interp
    over the kept ones, valid only inside their range."""
    rng = np.random.default_rng(seed)
    rows = 3
    buffers = MessageBuffers(rows, ("u", "w"), min_spacing=spacing, history_length=60.0)
    kept = [[] for _ in range(rows)]  # (l, u, w)
    l_send = -5.0 - 3.0 * np.arange(rows)
    query = np.full(rows, -np.inf)
    checked = invalid = 0
    for step in range(800):
        l_send = l_send + rng.uniform(*lead_step, rows)
        values = {"u": np.sin(l_send) + step, "w": np.cos(3.0 * l_send) - step}
        delivered = rng.random(rows) < 0.8
        buffers.send(l_send.copy(), values, delivered if step % 3 else None)
        for j in range(rows):
            if (step % 3 == 0 or delivered[j]) and (not kept[j]
                                                     or l_send[j] >= kept[j][-1][0] + spacing):
                kept[j].append((l_send[j], values["u"][j], values["w"][j]))
        if step % 40 == 0:
            lag = rng.uniform(*lags, rows)
        query = np.maximum(query, l_send - lag)
        got, valid = buffers.receive(query.copy())
        for j in range(rows):
            ls = [m[0] for m in kept[j]]
            inside = len(ls) >= 2 and ls[0] <= query[j] <= ls[-1]
            assert bool(valid[j]) == inside, (step, j)
            for k, name in ((1, "u"), (2, "w")):
                want = np.interp(query[j], ls, [m[k] for m in kept[j]]) if inside else 0.0
                assert got[name][j] == pytest.approx(want, rel=1e-12, abs=1e-9)
            checked += inside
            invalid += not inside
    assert checked > 1000 and invalid > 20
    np.testing.assert_array_equal(buffers.history.count, [len(k) for k in kept])


def test_a_message_exactly_min_spacing_beyond_the_last_kept_is_kept():
    """Spacings and positions exact in binary: l = 0, 0.25, 0.5 with min_spacing 0.25 are all
    kept, 0.625 is not (0.125 beyond 0.5), 0.75 is."""
    buffers = MessageBuffers(1, ("u",), min_spacing=0.25)
    for l in (0.0, 0.25, 0.5, 0.625, 0.75):
        buffers.send(np.array([l]), {"u": np.array([4.0 * l])})
    assert buffers.history.count[0] == 4
    np.testing.assert_array_equal(buffers.history.stored(0)[1][:, 0], [0.0, 0.25, 0.5, 0.75])


def test_two_relinks_renumber_the_rows_still_to_be_searched_again():
    """Five receivers; row 3 is relocated (its follower now farther back), then row 1 is
    dropped before any query: old row 3 is now row 2 and is still searched again from all its
    messages; the others continue where they were."""
    buffers = MessageBuffers(5, ("u",), min_spacing=0.05)
    sent_l, sent_u = [], []
    for k in range(500):
        l = 0.4 * k - 10.0 * np.arange(5)
        u = np.cos(0.05 * l) + np.arange(5)
        buffers.send(l, {"u": u})
        sent_l.append(l)
        sent_u.append(u)
        if k > 2:
            buffers.receive(l - 15.0)
    sent_l, sent_u = np.array(sent_l), np.array(sent_u)
    buffers.relink(4, 3)   # receiver 5 leaves; row 3 now serves a follower far back
    buffers.relink(1, None)
    assert len(buffers.pointer) == 3
    query = np.array([184.0, 170.0, 20.0])  # rows: old 0, old 2, old 3 (far back)
    values, valid = buffers.receive(query)
    assert valid.all()
    for row, old in enumerate((0, 2, 3)):
        assert values["u"][row] == pytest.approx(
            np.interp(query[row], sent_l[:, old], sent_u[:, old]), rel=1e-12)


def test_seed_between_places_followers_on_the_arc_they_stand_on():
    """A platoon inserted on a circle (R 60 m and 20 m, followers 38.65 m behind): the
    seeded recorded path runs along the arc, so each follower starts on it and stays within
    2 cm of it as it drives the arc up to its predecessor's start (the straight seed puts
    the R 20 m follower metres off)."""
    for radius, tolerance in ((60.0, 1e-3), (20.0, 0.02)):
        def pose(a, radius=radius):
            return radius * np.sin(a), radius - radius * np.cos(a), a
        a0 = np.array([0.3, 1.5])
        a1 = a0 + 38.65 / radius
        paths = RecordedPaths(2, min_spacing=0.05, history_length=400.0)
        paths.seed_between(*pose(a1), *pose(a0))
        worst = 0.0
        for f in np.linspace(0.0, 0.98, 200):
            ref = paths.project(*pose(a0 + f * (a1 - a0)))
            worst = max(worst, float(np.max(np.abs(ref.e_lat))))
            np.testing.assert_allclose(ref.e_heading, 0.0, atol=5e-3)
        assert worst < tolerance, (radius, worst)
