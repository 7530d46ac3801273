"""latcosim.results.events.ContactIntervals: a contact SUMO reports more than once keeps its first
report, and a contact seen once is an interval of zero length at that time.

Reference: the detail text written out for the times and places fed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from latcosim.results.events import ContactIntervals


def test_a_contact_keeps_sumos_first_report():
    log = ContactIntervals(gap=0.1)
    log.seen(2.0, 30.0, "v2", "car_7", sumo="car_7 hit v2")
    log.seen(2.05, 30.5, "v2", "car_7", overlap=0.12)
    log.seen(2.1, 31.0, "v2", "car_7", sumo="v2 hit car_7")  # a later report of the same
    (row,) = log.finish()
    assert row["detail"] == ("until t = 2.10 s, l = 31.0 m (0.10 s), with car_7, "
                             "peak overlap 0.12 m, SUMO: car_7 hit v2")


def test_a_contact_seen_once_ends_where_it_began():
    log = ContactIntervals(gap=0.1)
    log.seen(4.0, 12.5, "v1", "bus_2", overlap=0.3)
    log.close_stale(4.5)
    (row,) = log.finish()
    assert (row["t"], row["l"], row["vehicle"]) == (4.0, 12.5, "v1")
    assert row["detail"] == ("until t = 4.00 s, l = 12.5 m (0.00 s), with bus_2, "
                             "peak overlap 0.30 m, not reported by SUMO")


def test_a_contact_whose_overlap_was_never_measured_says_so():
    log = ContactIntervals(gap=0.1)
    log.seen(1.0, 5.0, "v4", "car_1", sumo="car_1 hit v4")
    (row,) = log.finish()
    assert row["detail"] == ("until t = 1.00 s, l = 5.0 m (0.00 s), with car_1, "
                             "overlap not measured, SUMO: car_1 hit v4")


def test_saturated_samples_are_counted_over_the_pieces_at_or_above_one():
    """Tyre usage 0.5, 1.0 (exactly at the limit: saturated), 1.5 in a first piece and 1.9,
    0.99 in a second: 3 saturated samples in all."""
    from latcosim.results.events import VehicleEvents

    events = VehicleEvents("v1", 3.5, 1.5, 0.1)
    assert events.saturated == 0
    for t, used in (([0.0, 0.1, 0.2], [0.5, 1.0, 1.5]), ([0.3, 0.4], [1.9, 0.99])):
        events.feed(pd.DataFrame({"t": t, "index": 1, "l": 10.0 * np.array(t),
                                  "e_lat": 0.0, "tyre_usage": used}))
    assert events.saturated == 3
