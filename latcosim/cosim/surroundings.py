"""What happens around the platoon during a run: who sees whom, cut-ins, collisions.

Discrete events are collected as rows ``(t, l, vehicle, kind, detail)`` for ``events.csv``
(see :mod:`latcosim.results.events`). What each strategy does on a cut-in: FF's onboard sensor sees
the vehicle physically ahead, so its predecessor is hidden (with ``sensing.occlusion``) and
it keeps tracking the path recorded so far; LFP still hears its platoon predecessor over V2V
and keeps its learned input; SUMO's car following of the follower reacts to the intruder.
"""

from __future__ import annotations

import numpy as np

from latcosim import kernels
from latcosim.config.run_config import Config
from latcosim.cosim.sumo import Simulation, steps_every
from latcosim.exceptions import LatcosimError
from latcosim.results.events import ContactIntervals
from latcosim.vehicle.rectangles import body_centre, overlap_depth, reach

SENSING_LOOKAHEAD = 250.0
"""How far ahead [m] SUMO is asked for a follower's leader when checking occlusion."""

CONTACT_INTERVAL = 0.05
"""Time [s] between two contact checks of the platoon's bodies (every step if the step is
longer)."""

NEARBY_RADIUS = 30.0
"""Distance [m] around a platoon vehicle's front bumper within which SUMO reports other
vehicles for the contact check: a body longer than a 25 m road train that overlaps it has
its front bumper nearer."""


def add_traffic(sim: Simulation, config: Config, net_edges: list[str], horizon: float) -> int:
    """Schedule the background flows of ``config.traffic`` (Poisson departures, seeded,
    after the ``initial`` vehicles placed along the route at its begin); returns the number
    of vehicles. Random trips pick origin and destination edges among
    ``net_edges`` and let SUMO find the route."""
    rng = np.random.default_rng(config.simulation.seed + 104729)
    places = np.random.default_rng(config.simulation.seed + 7919)
    count = 0
    for k, flow in enumerate(config.traffic):
        type_id = f"latcosim_traffic_{k}"
        sim.add_traffic_type(type_id, flow.speed_factor)
        end = flow.end or horizon
        if flow.initial:
            # SUMO's departPos is on the first edge of a vehicle's route: each initial
            # vehicle starts on an edge of the route drawn by its lane length (lanes times
            # length), so they are spread along the whole route, not queued on its first.
            room = np.array([sim.lane_count(e) * sim.lane_length(e, 0) for e in flow.route])
            starts = places.choice(len(flow.route), size=flow.initial, p=room / room.sum())
        for n in range(flow.initial):
            if sim.add_background(f"traffic_{k}_{count}", list(flow.route[starts[n]:]),
                                  flow.begin, "random", type_id, position="random_free"):
                count += 1
        t = flow.begin + rng.exponential(3600.0 / flow.vehicles_per_hour)
        while t < end:
            if flow.route:
                edges = list(flow.route)
            else:
                edges = list(rng.choice(net_edges, size=2, replace=False))
            if sim.add_background(f"traffic_{k}_{count}", edges, t, flow.lane, type_id):
                count += 1
            t += rng.exponential(3600.0 / flow.vehicles_per_hour)
    return count


class Surroundings:
    """Per-step checks of the platoon's surroundings, with an event log."""

    def __init__(self, config: Config, ids: list[str], path=None):
        self.config = config
        self.path = path
        self.ids = ids
        self.events: list[dict] = []
        self.pending = list(config.cut_ins)
        self.ahead_of: dict[str, str] = {}
        self.removals = sorted(config.removals, key=lambda r: r.time)
        self.min_clearance: dict[str, float] = {}
        self.original = list(ids)
        self.removed: set[str] = set()
        self.collided: set[str] = set()
        self.teleported: set[str] = set()
        self.sensing = config.controller.strategy == "ff" and (
            config.sensing.occlusion or config.sensing.range > 0.0)
        self.outsiders = bool(config.traffic or config.cut_ins or config.road.sumocfg)
        """Vehicles outside the platoon may be on the road (traffic, cut-ins, a scenario's
        demand, other groups: set by :class:`latcosim.cosim.group.Group`); without them no vehicle
        can hide a predecessor and :meth:`visible` asks SUMO nothing."""
        self.contact_steps = steps_every(CONTACT_INTERVAL, config.simulation.step)
        self.contacts = ContactIntervals(gap=1.5 * self.contact_steps * config.simulation.step)
        self._pairs: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._leaders: tuple[float, list[tuple[str, float]]] | None = None

    def check_contacts(self, sim: Simulation, t: float, l: np.ndarray, x_front: np.ndarray,
                       y_front: np.ndarray, psi: np.ndarray, others: bool,
                       peers: tuple | None = None) -> None:
        """Contacts of the platoon's bodies (front bumpers ``x_front, y_front`` [m], headings
        ``psi`` [rad]) with each other and, with ``others``, with every vehicle SUMO has
        within :data:`NEARBY_RADIUS` (see :meth:`Simulation.watch_nearby`), or with the
        ``peers`` given (``(ids, x_front, y_front, psi, length, width)`` of other groups'
        vehicles, from latcosim's own poses) within that radius: oriented rectangles,
        separating-axis test; each overlap feeds :attr:`contacts`."""
        ids, p = self.ids, self.config.vehicle
        length, width = p.length, p.width
        cx, cy = body_centre(x_front, y_front, psi, length)
        n = len(ids)
        if n > 1:
            if n not in self._pairs:
                a, b = np.triu_indices(n, 1)
                self._pairs[n] = a, b, np.empty(len(a))
            a, b, depth = self._pairs[n]
            # The pairs' overlaps in one kernel call (rectangles.overlap_depth's arithmetic
            # for the pairs whose centres are within two reaches).
            if kernels.pair_contacts(cx, cy, np.cos(psi), np.sin(psi), length, width,
                                     2.0 * reach(length, width), depth):
                for k in np.flatnonzero(depth > 0.0):
                    # One contact per pair, under the member further back.
                    i, j = a[k], b[k]
                    self.contacts.seen(t, float(l[j]), ids[j], ids[i], float(depth[k]))
        if peers is not None:
            self._peer_contacts(t, l, x_front, y_front, cx, cy, psi, peers)
        if others:
            members = set(ids)
            found = [(k, other, *body) for k, vid in enumerate(ids)
                     for other, body in sim.nearby(vid).items() if other not in members]
            if found:
                k = np.array([f[0] for f in found])
                ox, oy, angle, olength, owidth = np.array([f[2:] for f in found], float).T
                opsi = np.radians(90.0 - angle)
                ocx, ocy = body_centre(ox, oy, opsi, olength)
                depth = overlap_depth(cx[k], cy[k], psi[k], length, width,
                                      ocx, ocy, opsi, olength, owidth)
                for m in np.flatnonzero(depth > 0.0):
                    self.contacts.seen(t, float(l[k[m]]), ids[k[m]], found[m][1],
                                       float(depth[m]))
        self.contacts.close_stale(t)

    def _peer_contacts(self, t, l, x_front, y_front, cx, cy, psi, peers) -> None:
        """:meth:`check_contacts` with the bodies ``peers`` of other groups' vehicles."""
        ids, p = self.ids, self.config.vehicle
        names, ox, oy, opsi, olength, owidth = peers
        near = np.hypot(ox[None, :] - x_front[:, None], oy[None, :] - y_front[:, None]) \
            < NEARBY_RADIUS
        if not near.any():
            return
        k, m = np.nonzero(near)
        ocx, ocy = body_centre(ox[m], oy[m], opsi[m], olength[m])
        depth = overlap_depth(cx[k], cy[k], psi[k], p.length, p.width,
                              ocx, ocy, opsi[m], olength[m], owidth[m])
        for i in np.flatnonzero(depth > 0.0):
            self.contacts.seen(t, float(l[k[i]]), ids[k[i]], names[m[i]], float(depth[i]))

    def clearance(self, sim: Simulation, width: float, length: float) -> None:
        """Lateral clearance [m] of each platoon vehicle to other vehicles alongside it
        (overlapping it lengthwise), body side to body side; the minimum is kept per vehicle
        in ``min_clearance``."""
        members = set(self.ids)
        for vid in self.ids:
            others = sim.neighbours(vid) - members
            if not others:
                continue
            x, y, angle, _, _ = sim.footprint(vid)
            heading = np.radians(90.0 - angle)
            tx, ty = np.cos(heading), np.sin(heading)
            cx, cy = x - 0.5 * length * tx, y - 0.5 * length * ty
            for other in others:
                ox, oy, oangle, olength, owidth = sim.footprint(other)
                # Centre of the other vehicle, from its front bumper.
                oh = np.radians(90.0 - oangle)
                dx = ox - 0.5 * olength * np.cos(oh) - cx
                dy = oy - 0.5 * olength * np.sin(oh) - cy
                if abs(dx * tx + dy * ty) < 0.5 * (length + olength):
                    gap = abs(-dx * ty + dy * tx) - 0.5 * (width + owidth)
                    self.min_clearance[vid] = min(self.min_clearance.get(vid, np.inf), gap)

    def log(self, t: float, l: float, vehicle: str, kind: str, detail: str) -> None:
        """Record one event."""
        self.events.append({"t": t, "l": l, "vehicle": vehicle, "kind": kind, "detail": detail})

    def visible(self, sim: Simulation, x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
        """Whether each vehicle's sensor sees its predecessor (None when sensing is perfect)."""
        if not self.sensing:
            return None
        c = self.config.sensing
        seen = np.ones(len(self.ids), bool)
        if c.range > 0.0:
            seen[1:] = np.hypot(np.diff(x), np.diff(y)) <= c.range
        if c.occlusion and self.outsiders:
            # Hidden only by a vehicle outside the platoon that is nearer than the predecessor.
            members = set(self.ids)
            distance = np.hypot(np.diff(x), np.diff(y))
            leaders = self._leaders_now(sim)
            seen[1:] &= np.array([lead in members or lead == "" or gap >= d
                                  for (lead, gap), d in zip(leaders, distance)])
        return seen

    def _leaders_now(self, sim: Simulation) -> list[tuple[str, float]]:
        """SUMO's leader of each follower (:meth:`Simulation.leaders`), read once per SUMO
        step: the control steps within a SUMO step share it (SUMO's lanes only change when
        SUMO steps)."""
        now = sim.time()
        if self._leaders is None or self._leaders[0] != now or \
                len(self._leaders[1]) != len(self.ids) - 1:
            self._leaders = (now, sim.leaders(self.ids[1:], SENSING_LOOKAHEAD))
        return self._leaders[1]

    def step(self, sim: Simulation, t: float, l: np.ndarray) -> None:
        """Collisions of platoon members in the last step, and cut-ins that are due."""
        teleports, collisions = sim.teleports(), sim.collisions()
        if self.collided:
            self.collided = set()
        if teleports or collisions:
            self._reported(t, l, teleports, collisions)
        if self.pending:
            self._due_cut_ins(sim, t, l)
        if self.removals:
            self._due_removals(sim, t)

    def _reported(self, t: float, l: np.ndarray, teleports, collisions) -> None:
        """:meth:`step` for the teleports and collisions SUMO reported in the last step."""
        members = set(self.ids)
        for vid in teleports:
            if vid in members:
                self.teleported.add(vid)
                self.log(t, float(l[self.ids.index(vid)]), vid, "teleport",
                         "SUMO teleported it (a jam or a lane end with teleporting on)")
        for collider, victim in collisions:
            self.collided.update((collider, victim))
            pair = [v for v in (collider, victim) if v in members]
            if not pair:
                continue
            # The member further back (or the only member) carries the contact.
            vid = max(pair, key=self.ids.index)
            other = victim if vid == collider else collider
            self.contacts.seen(t, float(l[self.ids.index(vid)]), vid, other,
                               sumo=f"{collider} hit {victim}")

    def _due_cut_ins(self, sim: Simulation, t: float, l: np.ndarray) -> None:
        """:meth:`step` for the cut-ins still to come."""
        for cut in list(self.pending):
            due = (t >= cut.time - 1e-9 if cut.at is None else
                   cut.behind < len(self.ids) and l[cut.behind] >= cut.at)
            if due:
                self.pending.remove(cut)
                self._cut_in(sim, t, l, cut)

    def _due_removals(self, sim: Simulation, t: float) -> None:
        """:meth:`step` for the removals still to come."""
        while self.removals and t >= self.removals[0].time - 1e-9:
            removal = self.removals.pop(0)
            if removal.member > len(self.original):
                raise LatcosimError(f"removals.member = {removal.member}: the platoon has "
                                    f"{len(self.original)} members")
            vid = self.original[removal.member - 1]
            if vid in sim.present():
                self.removed.add(vid)
                sim.remove(vid)

    def watch_gaps(self, sim: Simulation, t: float, l: np.ndarray) -> None:
        """Log a ``cut_in`` when a vehicle from the traffic becomes a follower's leader."""
        members = set(self.ids)
        leaders = [lead for lead, _ in sim.leaders(self.ids[1:], SENSING_LOOKAHEAD)]
        for k, (follower, lead) in enumerate(zip(self.ids[1:], leaders), start=1):
            before = self.ahead_of.get(follower, "")
            if lead and lead not in members and lead != before and not lead.startswith("cut_in"):
                self.log(t, float(l[k]), follower, "cut_in",
                         f"{lead} from the traffic, ahead of {follower} (behind {self.ids[k - 1]})")
            self.ahead_of[follower] = lead

    def _cut_in(self, sim: Simulation, t: float, l: np.ndarray, cut) -> None:
        if cut.behind >= len(self.ids):
            raise LatcosimError(f"cut_ins.behind = {cut.behind}: the platoon has no member "
                                f"behind vehicle {cut.behind} (it has {len(self.ids)})")
        ahead, follower = self.ids[cut.behind - 1], self.ids[cut.behind]
        _, lane, _ = sim.lane_position(follower)
        # The middle of the gap, found on the desired path (the gap may span edges).
        middle = self.path.at(0.5 * (l[cut.behind - 1] + l[cut.behind]))
        place = sim.road_position(float(middle.x), float(middle.y))
        edge, pos = place.edge, place.pos
        if cut.vehicle:
            if cut.vehicle not in sim.present():
                raise LatcosimError(f"cut-in vehicle '{cut.vehicle}' is not in the scenario at "
                                    f"t = {t:.1f} s: fix cut_ins.vehicle or cut_ins.time")
            name, edges = cut.vehicle, None
        else:
            route = sim.route_ahead(follower)
            if edge not in route:
                raise LatcosimError(f"the gap behind {ahead} is on '{edge}', off the platoon's "
                                    f"route at t = {t:.1f} s: move the cut-in")
            name, edges = f"cut_in_{len(self.events)}", route[route.index(edge):]
        lanes = sim.lane_count(edge)
        side = lane + 1 if lane + 1 < lanes else lane - 1
        if edges is not None and side < 0:
            raise LatcosimError(f"no lane beside the platoon on '{edge}' for a cut-in at "
                                f"t = {t:.1f} s: move the cut-in to a multi-lane road")
        speed = float(sim.speeds([follower])[0])
        sim.cut_in(name, edges, side, pos, speed, lane, cut.duration)
        self.log(t, float(l[cut.behind]), follower, "cut_in",
                 f"{name} into the gap between {ahead} and {follower}")
