"""The platoon's footprint in SUMO: every lane a platoon vehicle's body covers knows it.

SUMO's sublane model (``--lateral-resolution``) keeps, for a vehicle whose body reaches
into the lane beside its own, a *shadow lane* on which it counts as a (partial) vehicle:
traffic there takes it as leader or follower, keeps its lateral gaps to it, decides lane
changes around it and collides with it. moveToXY places a platoon vehicle exactly but does
not update the shadow lane while the vehicle stays on its lane (see
:data:`latcosim.cosim.sumo.SUBLANE_NUDGE`), so traffic on the neighbouring lane would drive
through a platoon vehicle that reaches into it.

:class:`Footprints` finds, every :data:`CHECK_INTERVAL`, the vehicles whose body is
within :data:`NEAR_MARGIN` of a lane border (from SUMO's lateral offset and lane width) and
has SUMO re-register their shadow lanes in every step until the next check. Vehicles well
inside their lane cost nothing but the check. The paper's platoon changes lanes: in
``paper_lfp_12`` 16 % of the checks find a vehicle near a border. Measured under load in
``latcosim bench --case paper_12`` (6000 steps, 12 vehicles): the check 163 us per call
(16 us per step), the requests 17 us per step (1.9 per step), together 1.4 % of latcosim's
step; in the floor, on and off in alternating 100-step blocks of one run, 44-49 us per step,
3-5 % of the floor's step, SUMO's own step unchanged within the noise.
"""

from __future__ import annotations

import numpy as np

from latcosim.cosim.sumo import Simulation

CHECK_INTERVAL = 0.1
"""Time [s] between two searches for the vehicles near a lane border (every SUMO step if
the step is longer; :func:`latcosim.cosim.sumo.steps_every`)."""

NEAR_MARGIN = 0.5
"""Body side to lane border [m] below which a vehicle's shadow lane is kept up to date:
covers a lateral speed of 5 m/s between two checks (:data:`CHECK_INTERVAL`)."""


def near_border(offset: np.ndarray, lane_width: np.ndarray, vehicle_width: float,
                margin: float = NEAR_MARGIN) -> np.ndarray:
    """Whether a body of ``vehicle_width`` [m] at lateral ``offset`` [m] from its lane's
    centre (left positive) comes within ``margin`` [m] of the border of a lane of
    ``lane_width`` [m], or crosses it; false without a lane (NaN width)."""
    with np.errstate(invalid="ignore"):
        return np.abs(offset) + 0.5 * vehicle_width > 0.5 * lane_width - margin


class Footprints:
    """Which platoon vehicles get their shadow lanes re-registered, and the calls that do it.

    Parameters
    ----------
    vehicle_width : float
        Body width [m] of the platoon vehicles.
    """

    def __init__(self, vehicle_width: float):
        self.vehicle_width = vehicle_width
        self.ids: list[str] = []
        self.directions: list[float] = []
        self.exit_fits: dict[str, int] = {}
        """Steps each vehicle was shown to SUMO inside its lane at a junction exit."""

    def check(self, sim: Simulation, ids: list[str], lanes: list[str]) -> None:
        """Find the vehicles near a lane border (``lanes``: their SUMO lanes, '' off the
        network)."""
        offset = sim.lateral_offsets(ids)
        near = near_border(offset, sim.lane_widths(lanes), self.vehicle_width)
        self.ids = [v for v, n in zip(ids, near) if n]
        self.directions = [-1.0 if o > 0.0 else 1.0 for o, n in zip(offset, near) if n]

    def drop(self, vehicle_id: str) -> None:
        """Forget a vehicle that left the simulation."""
        keep = [k for k, v in enumerate(self.ids) if v != vehicle_id]
        self.ids = [self.ids[k] for k in keep]
        self.directions = [self.directions[k] for k in keep]

    def register(self, sim: Simulation) -> None:
        """This step's shadow-lane registration (after the poses were written), and the
        junction exits SUMO would stop an overhanging vehicle at
        (:meth:`latcosim.cosim.sumo.Simulation.fit_junction_exits`, counted in ``exit_fits``)."""
        if self.ids:
            sim.register_footprints(self.ids, self.directions)
            for vid in sim.fit_junction_exits(self.ids, self.vehicle_width):
                self.exit_fits[vid] = self.exit_fits.get(vid, 0) + 1
