"""latcosim.information.v2v: the size of the message ring and where a relocated row's search
restarts.

References: the number of messages ``history_length`` metres hold at ``min_spacing`` (plain
arithmetic), and the arc lengths of the messages sent (a plain loop over them).
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.information.v2v import MessageBuffers


@pytest.mark.parametrize("history_length, min_spacing", [
    (400.0, 0.05),    # LFP's default: 8001 messages
    (15.75, 0.25),    # 63 spacings + 1 = 64 messages, a power of two
    (16.0, 0.25),     # 65 messages
    (1.0, 0.5),       # 3 messages
])
def test_the_ring_holds_history_length_and_less_than_twice_that(history_length, min_spacing):
    """Memory: the ring keeps every message of ``history_length`` (``L / s + 1`` of them)
    and fewer than twice as many (a ring of any larger size only costs memory)."""
    needed = history_length / min_spacing + 1
    buffers = MessageBuffers(2, ("u",), min_spacing=min_spacing, history_length=history_length)
    assert needed <= buffers.history.capacity < 2 * needed


def sent(rows: int, count: int, step: float = 0.3):
    """Buffers whose row j received messages at l = step k - 7 j, u = l (k < count)."""
    buffers = MessageBuffers(rows, ("u",), min_spacing=0.05, history_length=60.0)
    l = step * np.arange(count)[:, None] - 7.0 * np.arange(rows)[None, :]
    for k in range(count):
        buffers.send(l[k], {"u": l[k]})
    return buffers, l


def last_below(l_sent: np.ndarray, l: float) -> int:
    """Number (since the first) of the last message sent below ``l``; 0 if none is."""
    below = [k for k, lk in enumerate(l_sent) if lk < l]
    return below[-1] if below else 0


@pytest.mark.parametrize("query", [0.1, 0.4, 5.05, 20.0])
def test_a_relocated_row_searches_again_from_the_message_just_below_its_arc_length(query):
    """After a relink, the relocated row's pointer (the message its bounded search starts
    from, two before it) is the last message below the follower's arc length, found among all
    its messages: on the first pair (0.1: message 0), the second (0.4: message 1) and beyond
    the 64 messages of the bounded search from where the row searched before (20.0)."""
    buffers, l = sent(3, 150)
    values, valid = buffers.receive(np.array([1.0, -6.0, -13.0]))  # pointers at message 3
    assert valid.all()
    buffers.relink(2, 1)  # the last receiver leaves; row 1 now serves a follower far back
    offset = 7.0  # row 1's messages start at -7 m
    l_now = np.array([1.3, query - offset])
    buffers.locate(l_now)  # what receive does first
    assert buffers.pointer[1] == last_below(l[:, 1], query - offset)
    values, valid = buffers.receive(l_now)
    assert valid.all()
    assert values["u"][1] == pytest.approx(query - offset, abs=1e-12)


def test_sending_after_a_relink_reaches_every_remaining_row():
    """Messages sent without a delivery mask after rows left reach each remaining row (the
    rows kept are read back exactly at the sent arc lengths)."""
    buffers, l = sent(4, 40)
    buffers.relink(1, 0)
    buffers.relink(2, None)
    new = np.array([20.0, 10.0])
    buffers.send(new, {"u": new + 1.0})
    values, valid = buffers.receive(new - 0.15)
    assert valid.all()
    # between the last message before (l = 11.7 - 7 j) and the new one
    for j, (l_old, l_new) in enumerate(zip(l[-1, [0, 2]], new)):
        w = (new[j] - 0.15 - l_old) / (l_new - l_old)
        assert values["u"][j] == pytest.approx(l_old + w * (l_new + 1.0 - l_old), rel=1e-12)
