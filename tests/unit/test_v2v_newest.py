"""A V2V query exactly at a stored message's arc length is valid (the documented interval
``l0 <= l <= l1`` is closed), the newest message included: latcosim.information.v2v (the kernel
``receive_messages``) and the numpy reference it replaced.

Expected values: the message sent at that arc length (``u = 10 l``, exact in binary for the
arc lengths used), np.interp between messages; invalid before the oldest and past the newest.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.information.v2v import MessageBuffers
from tests.unit.reference.v2v import MessageBuffers as ReferenceBuffers

IMPLEMENTATIONS = [MessageBuffers, ReferenceBuffers]


def sent(cls, arcs):
    """One row that received ``u = 10 l`` at each arc length of ``arcs`` [m]."""
    buffers = cls(1, ("u",), min_spacing=0.25, history_length=50.0)
    for l in arcs:
        buffers.send(np.array([l]), {"u": np.array([10.0 * l])})
    return buffers


@pytest.mark.parametrize("cls", IMPLEMENTATIONS)
@pytest.mark.parametrize("count", [2, 3, 5, 40, 60])
def test_a_query_at_the_newest_message_is_valid_and_gives_it(cls, count):
    arcs = 0.5 * np.arange(count)
    buffers = sent(cls, arcs)
    values, valid = buffers.receive(np.array([arcs[-1]]))
    assert valid.tolist() == [True]
    assert values["u"][0] == 10.0 * arcs[-1]


@pytest.mark.parametrize("cls", IMPLEMENTATIONS)
def test_a_follower_reaching_the_newest_message_step_by_step(cls):
    """Queries walking up to the newest message (the pointer following), then past it."""
    arcs = 0.5 * np.arange(30)
    buffers = sent(cls, arcs)
    for q in np.arange(0.0, arcs[-1] + 1e-9, 0.125):
        values, valid = buffers.receive(np.array([q]))
        assert valid.tolist() == [True], q
        assert values["u"][0] == pytest.approx(np.interp(q, arcs, 10.0 * arcs), abs=1e-12)
    _, valid = buffers.receive(np.array([arcs[-1] + 0.125]))
    assert valid.tolist() == [False]


@pytest.mark.parametrize("cls", IMPLEMENTATIONS)
def test_the_oldest_message_is_valid_and_outside_is_not(cls):
    arcs = 0.5 * np.arange(6)
    values, valid = sent(cls, arcs).receive(np.array([0.0]))
    assert valid.tolist() == [True] and values["u"][0] == 0.0
    _, valid = sent(cls, arcs).receive(np.array([-0.125]))
    assert valid.tolist() == [False]
    _, valid = sent(cls, arcs).receive(np.array([2.625]))
    assert valid.tolist() == [False]
