"""``kernels.speed_cap`` (:meth:`latcosim.cosim.speed_cap.SpeedCap.apply` without SUMO) at the
edges of what it promises, on hand-made profiles (no SUMO):

- SUMO is told a new cap only when it moved *more* than ``change`` from what it was last
  told (a change of exactly ``change`` is not sent), or when it is back at the vehicle's own
  maximum;
- a vehicle whose arc length is not a number (it diverged) gets a NaN cap, as
  ``np.minimum`` gives, and SUMO is not told anything for it (its last cap stands); the
  other vehicles of the call are handled as usual.

Every value is exact in binary, so the boundaries are hit exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels

PROFILE_L = np.array([0.0, 50.0, 100.0])


def _apply(l, profile_cap, base, sent, change=0.5, length=0.0):
    """``(cap, changed, sent after, count)`` of one kernel call."""
    l, base, told = np.asarray(l, float), np.asarray(base, float), np.asarray(sent, float).copy()
    cap, changed = np.empty(l.size), np.empty(l.size, bool)
    count = kernels.speed_cap(l, length, PROFILE_L, np.asarray(profile_cap, float), base, told,
                              change, cap, changed)
    return cap.tolist(), changed.tolist(), told.tolist(), count


@pytest.mark.parametrize("length", [0.0, 100.0])
def test_a_change_of_exactly_the_threshold_is_not_sent(length):
    # Profile 10.5 m/s everywhere, own maximum 20 m/s. Last told: 10, 10.25 and 9.75 m/s.
    cap, changed, told, count = _apply([10.0, 20.0, 30.0], [10.5, 10.5, 10.5], [20.0] * 3,
                                       [10.0, 10.25, 11.0], length=length)
    assert cap == [10.5, 10.5, 10.5]
    assert changed == [False, False, False]     # |10.5 - 10| = 0.5 is not more than 0.5
    assert told == [10.0, 10.25, 11.0]
    assert count == 0
    # Just over the threshold it is sent.
    cap, changed, told, count = _apply([10.0, 20.0], [10.5, 10.5, 10.5], [20.0, 20.0],
                                       [9.75, 11.25], length=length)
    assert changed == [True, True] and told == [10.5, 10.5] and count == 2


def test_back_at_the_own_maximum_is_sent_however_small_the_change():
    # Profile 30 m/s, above the own maxima: the cap is the own maximum, told 0.25 m/s below.
    cap, changed, told, count = _apply([10.0, 10.0], [30.0, 30.0, 30.0], [12.0, 12.0],
                                       [11.75, 12.0])
    assert cap == [12.0, 12.0]
    assert changed == [True, False] and told == [12.0, 12.0] and count == 1


@pytest.mark.parametrize("length", [0.0, 100.0])
def test_a_vehicle_without_an_arc_length_gets_no_cap_and_sumo_is_not_told(length):
    # Vehicle 1 diverged (arc length NaN); its neighbours are capped as usual (25 m: 15 m/s
    # halfway between 10 and 20 m/s; 75 m: 15 m/s), each told 20 m/s before.
    cap, changed, told, count = _apply([25.0, math.nan, 75.0], [10.0, 20.0, 10.0],
                                       [30.0, 30.0, 30.0], [20.0, 20.0, 20.0], length=length)
    assert cap[0] == 15.0 and math.isnan(cap[1]) and cap[2] == 15.0
    assert changed == [True, False, True]
    assert told == [15.0, 20.0, 15.0]
    assert count == 2
    # Alone in the call: nothing is sent (not even its own maximum).
    cap, changed, told, count = _apply([math.nan], [10.0, 20.0, 10.0], [12.0], [8.0],
                                       length=length)
    assert math.isnan(cap[0]) and changed == [False] and told == [8.0] and count == 0


def test_a_vehicle_without_a_maximum_speed_gets_no_cap():
    cap, changed, told, count = _apply([25.0], [10.0, 20.0, 10.0], [math.nan], [20.0])
    assert math.isnan(cap[0]) and changed == [False] and told == [20.0] and count == 0
