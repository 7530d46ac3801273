"""``kernels.route_match`` (:meth:`latcosim.cosim.group.Group.on_route`) on hand-made maps and
node exits, against the rule its docstring states (no SUMO, no path):

- the junction map is read at the front bumper, ``floor((l + to_front) / step)``, clipped to
  the map's first and last sample on an open path;
- one vehicle that is wide is matched to its route whatever the map says;
- a front bumper (of the pose being written: ``vx sumo_step`` further on) is matched to its
  route when the next node exit strictly ahead of it (``np.searchsorted(exits, front,
  side="right")``: an exit the front is exactly on is passed) is at most ``approach`` ahead,
  the boundary included; on a circuit the first exit of the next lap follows the last one,
  on an open path nothing follows the last one.

The expected flags are written out by hand from the positions (all values exact in binary).
"""

from __future__ import annotations

import numpy as np

from latcosim import kernels

NO_EXITS = np.zeros(0)
NO_WIDE = np.zeros(0, bool)
NO_SPEED = np.zeros(0)


def _match(l, exits, *, closed=False, length=100.0, approach=6.0, to_front=0.0, step=1.0,
           junctions=None, wide=NO_WIDE, vx=NO_SPEED, sumo_step=0.5):
    """The flags of route_match for the arc lengths ``l`` (a map without junctions unless
    one is given)."""
    l = np.asarray(l, float)
    if junctions is None:
        junctions = np.zeros(int(length), bool)
    out = np.empty(l.size, bool)
    kernels.route_match(l, to_front, step, closed, junctions, wide, np.asarray(exits, float),
                        vx, sumo_step, length, approach, out)
    return out.tolist()


def test_the_map_is_read_at_the_front_bumper_in_samples_of_step_metres():
    # Samples 2 m apart: sample k covers [2k, 2k + 2). Front bumper 1 m ahead of the C.G.
    junctions = np.array([False, False, False, True, False])     # [6, 8) is a junction
    l = [4.5, 5.0, 6.5, 7.0, 8.5]                               # fronts 5.5, 6, 7.5, 8, 9.5
    assert _match(l, NO_EXITS, length=10.0, step=2.0, to_front=1.0,
                  junctions=junctions) == [False, True, True, False, False]


def test_an_open_path_clips_the_front_to_the_first_and_last_sample():
    junctions = np.array([True, False, False, False])           # only the first metre
    # Fronts before the path's start read sample 0, fronts past its end the last sample.
    assert _match([-3.0, -0.5, 0.25, 1.0, 9.0], NO_EXITS, length=4.0,
                  junctions=junctions) == [True, True, True, False, False]
    junctions = np.array([False, False, False, True])           # only the last metre
    assert _match([-3.0, 2.5, 3.0, 9.0], NO_EXITS, length=4.0,
                  junctions=junctions) == [False, False, True, True]


def test_a_circuit_wraps_the_front_into_the_lap():
    junctions = np.array([True, False, False, False])
    assert _match([-3.0, -1.0, 4.5, 8.5, 2.0], NO_EXITS, closed=True, length=4.0,
                  junctions=junctions) == [False, False, True, True, False]


def test_a_single_wide_vehicle_is_matched_to_its_route():
    for closed in (False, True):
        assert _match([50.0], NO_EXITS, closed=closed, wide=np.ones(1, bool)) == [True]
        assert _match([50.0], NO_EXITS, closed=closed, wide=np.zeros(1, bool)) == [False]


def test_a_front_exactly_on_an_exit_has_passed_it():
    # The front on the exit at 10 m: the next exit is at 50 m, far beyond the approach.
    assert _match([10.0], [10.0, 50.0]) == [False]
    assert _match([10.0], [10.0, 50.0], closed=True) == [False]
    # Just before it, it is still approaching it.
    assert _match([9.75], [10.0, 50.0]) == [True]


def test_the_approach_distance_is_included():
    # Exit at 20 m, approach 6 m: fronts from 14 m (exactly 6 m before) up to the exit.
    l = [13.75, 14.0, 17.0, 19.75, 20.0]
    assert _match(l, [20.0]) == [False, True, True, True, False]
    assert _match(l, [20.0], closed=True) == [False, True, True, True, False]


def test_the_next_exit_is_the_first_one_strictly_ahead_among_several():
    exits = [10.0, 20.0, 30.0, 40.0]
    # Fronts between two exits: only the 6 m before the next one count, each exit in turn.
    l = [12.0, 15.0, 25.0, 35.0, 24.0, 34.0, 3.0]
    assert _match(l, exits) == [False, True, True, True, True, True, False]
    # Each exit passed in turn (the scan walks the sorted exits one at a time).
    assert _match([10.0, 20.0, 30.0, 40.0], exits, approach=9.0) == [False] * 4
    assert _match([10.0, 20.0, 30.0], exits, approach=10.0) == [True] * 3


def test_past_the_last_exit_an_open_path_has_none_ahead():
    # Open path of 100 m, exits at 2 and 60 m: past 60 m no exit follows, even where the
    # first exit (2 m) plus a lap (102 m) would be within the approach.
    assert _match([61.0, 97.0, 99.0, 100.0, 130.0], [2.0, 60.0]) == [False] * 5


def test_past_the_last_exit_a_circuit_approaches_the_first_exit_of_the_next_lap():
    # Circuit of 100 m, exits at 2 and 60 m: the first exit of the next lap is at 102 m.
    l = [61.0, 95.0, 96.0, 99.0, 101.0, 199.0, -1.0, 2.0]
    # fronts 61, 95, 96, 99, 1 (wrapped), 99, 99, 2 (on the exit: the next one is 60)
    assert _match(l, [2.0, 60.0], closed=True) == [False, False, True, True, True, True, True,
                                                   False]


def test_the_front_of_the_pose_being_written_is_a_sumo_step_further():
    # C.G. at 10 m, front bumper 1 m ahead, 8 m/s for 0.5 s: the front is written at 15 m.
    vx = np.array([8.0, 0.0])
    assert _match([10.0, 10.0], [21.0], to_front=1.0, vx=vx) == [True, False]
    assert _match([10.0, 10.0], [20.0], to_front=1.0, vx=vx, approach=5.0) == [True, False]
    # Without speeds the front is where the arc length says.
    assert _match([10.0, 10.0], [21.0], to_front=1.0) == [False, False]
    # On a circuit the written front wraps into the lap: 98 + 1 + 4 = 103 -> 3 m, exit at 5 m.
    assert _match([98.0], [5.0], closed=True, to_front=1.0, vx=np.array([8.0])) == [True]


def test_a_junction_or_an_exit_either_matches():
    junctions = np.zeros(100, bool)
    junctions[40:45] = True
    l = [41.0, 55.0, 70.0]                                      # junction, approach, neither
    assert _match(l, [60.0], junctions=junctions) == [True, True, False]
    wide = np.array([False, False, True])
    assert _match(l, [60.0], junctions=junctions, wide=wide) == [True, True, True]
