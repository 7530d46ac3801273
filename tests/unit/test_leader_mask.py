"""latcosim.controllers.base.leader_mask and Chain for masks given as 0/1 numbers, and the error for
a chain whose first vehicle leads nothing.

Reference: the followers and predecessors read off the mask by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.controllers.base import Chain, leader_mask


def test_a_mask_of_zeros_and_ones_is_a_bool_mask():
    """Two platoons, vehicles 0-2 and 3-4, given as the integers 1 0 0 1 0: followers 1, 2
    and 4 follow 0, 1 and 3 (an integer mask negated bitwise would make every vehicle a
    follower)."""
    mask = leader_mask(np.array([1, 0, 0, 1, 0]))
    assert mask.dtype == bool
    assert mask.tolist() == [True, False, False, True, False]
    chain = Chain([1, 0, 0, 1, 0])
    assert chain.followers.tolist() == [1, 2, 4]
    assert chain.predecessors.tolist() == [0, 1, 3]
    assert chain.rows == 3


def test_a_chain_must_start_with_a_leader():
    with pytest.raises(ValueError, match="^the first vehicle of a chain must lead a platoon$"):
        leader_mask(np.array([False, True, False]))
