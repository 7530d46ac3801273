"""Tests of latcosim.information.v2v beyond tests/unit/test_buffers.py: the edges of the message
search window and repeated re-linking.

Reference: np.interp over the messages sent (every one kept: they are farther apart than
``min_spacing``), valid only between the first and the last.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.information.v2v import MessageBuffers


def sent_on_a_grid(rows: int, count: int, step: float = 0.1):
    """Buffers that received messages at l = step k - 5 j on row j, u = sin(l) + j."""
    buffers = MessageBuffers(rows, ("u",), min_spacing=0.05)
    l = step * np.arange(count)[:, None] - 5.0 * np.arange(rows)[None, :]
    for k in range(count):
        buffers.send(l[k], {"u": np.sin(l[k]) + np.arange(rows)})
    return buffers, l, np.sin(l) + np.arange(rows)


def check(buffers, query, l, u):
    values, valid = buffers.receive(np.array(query, float))
    assert valid.dtype == bool and values["u"].dtype == float
    for j, q in enumerate(query):
        assert bool(valid[j]) == (l[0, j] <= q <= l[-1, j])
        if valid[j]:
            assert values["u"][j] == pytest.approx(np.interp(q, l[:, j], u[:, j]), rel=1e-12)
    return valid


def test_valid_is_a_bool_array_on_the_narrow_and_the_full_search():
    buffers, l, u = sent_on_a_grid(2, 200)
    assert check(buffers, [0.05, -4.95], l, u).all()   # the narrow search decides
    assert check(buffers, [3.05, -1.95], l, u).all()   # 30 messages on: the full window
    assert not check(buffers, [30.0, 16.0], l, u).any()  # past the last message


def test_a_jump_onto_the_last_pair_of_the_full_window_is_found():
    """The full window holds 64 messages from two before the pointer: after a query at the
    first message, one between messages 60 and 61 is in its last pair."""
    buffers, l, u = sent_on_a_grid(1, 200)
    check(buffers, [0.05], l, u)
    assert check(buffers, [6.05], l, u).all()
    assert check(buffers, [6.07], l, u).all()  # and the search goes on from there


def test_a_step_back_on_one_row_while_another_jumps_ahead():
    """Row 0 steps back by 1.5 messages (projection jitter) while row 1 jumps 20 messages
    ahead, so the full window decides for both: both are still interpolated."""
    buffers, l, u = sent_on_a_grid(2, 300)
    for q in np.arange(5.0, 10.0, 0.1):
        check(buffers, [q + 0.03, q - 5.0 + 0.03], l, u)
    assert check(buffers, [9.93 - 0.15, 9.93 - 5.0 + 2.0], l, u).all()
    assert check(buffers, [9.83, 7.0], l, u).all()


def test_relink_after_a_search_again_and_relink_again():
    """Receivers leave one after another with queries between: each relocated row is found
    again from all its messages, and the other rows go on."""
    buffers, l, u = sent_on_a_grid(4, 600)
    for q in np.arange(0.03, 40.0, 0.1):
        check(buffers, q - 5.0 * np.arange(4), l, u)
    buffers.relink(3, 2)  # the last receiver leaves; row 2 now far back
    query = np.array([40.0, 35.0, 5.0])
    assert check(buffers, query, l[:, :3], u[:, :3]).all()
    buffers.relink(0, 0)  # the first leaves; old row 1 is row 0, far back too
    kept = [1, 2]
    valid = check(buffers, [12.0, 5.1], l[:, kept], u[:, kept])
    assert valid.all()
    valid = check(buffers, [12.1, 5.2], l[:, kept], u[:, kept])
    assert valid.all()
