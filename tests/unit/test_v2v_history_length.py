"""latcosim.information.v2v keeps the messages of the last ``history_length`` metres.

Reference: messages 0.25 m apart (exact in binary); a follower history_length - 0.1 m behind
its sender needs the message history_length behind the newest: np.interp of what was sent.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.information.v2v import MessageBuffers


@pytest.mark.parametrize("history_length", [16.0, 15.75, 8.0])
def test_messages_within_history_length_of_the_newest_are_kept(history_length):
    spacing = 0.25
    buffers = MessageBuffers(1, ("u",), min_spacing=spacing, history_length=history_length)
    lag = history_length - 0.1
    sent = []
    for k in range(400):
        l = spacing * k
        sent.append(l)
        buffers.send(np.array([l]), {"u": np.array([np.sin(l)])})
        if l > lag:
            values, valid = buffers.receive(np.array([l - lag]))
            assert valid[0]
            assert values["u"][0] == pytest.approx(np.interp(l - lag, sent, np.sin(sent)),
                                                   rel=1e-12)
