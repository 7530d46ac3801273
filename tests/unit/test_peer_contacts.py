"""Contacts between groups from latcosim's own poses (no SUMO call) give what SUMO's
context subscription gave: the same contacts, the same depths."""

from __future__ import annotations

import numpy as np

from latcosim.config.run_config import Config
from latcosim.cosim.surroundings import NEARBY_RADIUS, Surroundings
from latcosim.vehicle.bicycle import sumo_angle


class NearbySim:
    """What :meth:`latcosim.cosim.sumo.Simulation.nearby` reports for given bodies."""

    def __init__(self, ids, bodies):
        self.ids, self.bodies = ids, bodies

    def nearby(self, vid):
        k = self.ids.index(vid)
        x, y = self.bodies[0][k], self.bodies[1][k]
        return {other: body for other, *body in zip(*self.others)
                if np.hypot(body[0] - x, body[1] - y) < NEARBY_RADIUS}


def test_peer_contacts_match_the_sumo_reports():
    rng = np.random.default_rng(4)
    config = Config()
    ids = [f"a{k}" for k in range(8)]
    x_front = np.arange(8) * 7.0
    y_front = rng.normal(0.0, 0.3, 8)
    psi = rng.normal(0.0, 0.05, 8)
    others = [f"b{k}" for k in range(10)]
    ox, oy = rng.uniform(-5.0, 60.0, 10), rng.normal(0.0, 1.5, 10)
    opsi = rng.normal(0.0, 0.3, 10)
    olength, owidth = np.full(10, 4.9), np.full(10, 1.9)
    sim = NearbySim(ids, (x_front, y_front))
    sim.others = (others, ox, oy, sumo_angle(opsi), olength, owidth)
    l = np.arange(8.0)
    found = []
    for peers in (None, (others, ox, oy, opsi, olength, owidth)):
        surroundings = Surroundings(config, ids)
        surroundings.check_contacts(sim, 1.0, l, x_front, y_front, psi, peers is None, peers)
        rows = surroundings.contacts.finish()
        found.append(sorted((r["vehicle"], r["detail"]) for r in rows))
    assert found[0], "the case has contacts"
    assert found[0] == found[1]
