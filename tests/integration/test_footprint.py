"""Traffic sees a platoon vehicle's whole body: compared with SUMO's own sublane vehicles.

On a straight two-lane road (3.2 m lanes, lateral resolution 0.4) a vehicle ``p`` drives on
lane 0 at 5 m/s while a car or a truck comes from behind on lane 1 at 15 m/s. The *native
twin* moves ``p`` sideways with SUMO's own sublane model (``changeSublane``); the latcosim
run places ``p`` at the same lateral offsets step by step as latcosim does (``moveToXY`` of
the exact pose after SUMO's longitudinal move, :class:`latcosim.cosim.footprint.Footprints`).
The traffic behind must do the same in both.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from latcosim.cosim.footprint import CHECK_INTERVAL, Footprints
from latcosim.cosim.sumo import Simulation, steps_every

STEP = 0.01
LANE = 3.2


@pytest.fixture(scope="module")
def two_lanes(tmp_path_factory):
    """A straight 1.5 km road with two 3.2 m lanes, built by netconvert."""
    import sumolib

    folder = tmp_path_factory.mktemp("two_lanes")
    (folder / "r.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="1500" y="0"/></nodes>')
    (folder / "r.edg.xml").write_text(
        '<edges><edge id="E" from="a" to="b" numLanes="2" speed="30" width="3.2"/></edges>')
    net = folder / "r.net.xml"
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(folder / "r.nod.xml"),
                    "-e", str(folder / "r.edg.xml"), "-o", str(net),
                    "--no-turnarounds", "true"], check=True, capture_output=True)
    return net


CHECK_EVERY = steps_every(CHECK_INTERVAL, STEP)


def _start(net, follower: str, steered: bool = True):
    """The road with ``p`` and the follower ``f``; ``p`` steered as latcosim steers its
    vehicles (:meth:`Simulation.take_over`), or left to SUMO (lane change mode 0, SUMO's
    sublane model moving it on request)."""
    sim = Simulation(net, STEP, 1, 0.4)
    sumo = sim._sumo
    sumo.route.add("r", ["E"])
    sumo.vehicletype.copy("DEFAULT_VEHTYPE", "slow")
    sumo.vehicletype.setMaxSpeed("slow", 5.0)
    sumo.vehicletype.setImperfection("slow", 0.0)
    sumo.vehicletype.copy("DEFAULT_VEHTYPE", "behind")
    sumo.vehicletype.setImperfection("behind", 0.0)
    if follower == "truck":
        sumo.vehicletype.setVehicleClass("behind", "truck")
        sumo.vehicletype.setWidth("behind", 2.55)
        sumo.vehicletype.setLength("behind", 12.0)
    sumo.vehicle.add("p", "r", typeID="slow", departLane="0", departPos="150", departSpeed="5")
    sumo.vehicle.add("f", "r", typeID="behind", departLane="1", departPos="20",
                     departSpeed="15")
    sumo.vehicle.setLaneChangeMode("f", 0)
    sim.step()
    if steered:
        sim.take_over(["p"])
    else:
        sumo.vehicle.setLaneChangeMode("p", 0)
        sumo.vehicle.setLateralAlignment("p", "arbitrary")
    return sim, sumo


def _observe(sim, sumo):
    """Follower's speed [m/s] and the gap [m] from its front to p's back."""
    p, f = sumo.vehicle.getPosition("p")[0], sumo.vehicle.getPosition("f")[0]
    return sumo.vehicle.getSpeed("f"), p - 5.0 - f


def native(net, follower: str, targets: list[tuple[float, float]], steps: int):
    """SUMO moves p sideways itself: ``targets`` ``(time, offset from lane 0's centre)``
    requested with ``changeSublane``; returns p's offsets and the follower's speeds and gaps."""
    sim, sumo = _start(net, follower, steered=False)
    sumo.vehicle.setMaxSpeedLat("p", 2.0)
    centre = sumo.lane.getShape("E_0")[0][1]
    pending = list(targets)
    offsets, speed, gap = [], [], []
    try:
        for _ in range(steps):
            if pending and sim.time() >= pending[0][0] - 1e-9:
                _, target = pending.pop(0)
                now = sumo.vehicle.getPosition("p")[1] - centre
                sumo.vehicle.changeSublane("p", target - now)
            sim.step()
            offsets.append(sumo.vehicle.getPosition("p")[1] - centre)
            s, g = _observe(sim, sumo)
            speed.append(s)
            gap.append(g)
    finally:
        sim.close()
    return np.array(offsets), np.array(speed), np.array(gap)


def coupled(net, follower: str, offsets: np.ndarray, register: bool = True):
    """p placed as latcosim places its vehicles: SUMO's longitudinal move, then moveToXY of
    the pose at ``offsets[k]`` (exact lateral position), and the footprint registration."""
    sim, sumo = _start(net, follower)
    centre = sumo.lane.getShape("E_0")[0][1]
    footprints = Footprints(1.8)
    speed, gap, shadows = [], [], []
    try:
        for k, offset in enumerate(offsets):
            sim.execute_move()
            x = sumo.vehicle.getPosition("p")[0]
            sim.move(["p"], np.array([x]), np.array([centre + offset]), np.array([90.0]))
            if register:
                footprints.register(sim)
            sim.step()
            if (k + 1) % CHECK_EVERY == 0:
                footprints.check(sim, ["p"], sim.lanes(["p"]))
            s, g = _observe(sim, sumo)
            speed.append(s)
            gap.append(g)
            shadows.append(sim.shadow_lanes(["p"])[0])
    finally:
        sim.close()
    return np.array(speed), np.array(gap), shadows


@pytest.mark.parametrize("follower", ["car", "truck"])
def test_traffic_behind_an_offset_vehicle_brakes_as_behind_sumos_own(two_lanes, follower):
    steps = 4000
    offsets, speed, gap = native(two_lanes, follower, [(0.0, 1.5)], steps)
    assert abs(offsets[-1] - 1.5) < 0.01
    mine_speed, mine_gap, shadows = coupled(two_lanes, follower, offsets)
    # SUMO's own vehicle makes the follower brake to p's 5 m/s and follow it ...
    assert speed[-1] == pytest.approx(5.0, abs=0.05) and 0.0 < gap[-1] < 15.0
    # ... and so does latcosim's: within a few per cent at every step after the approach.
    late = slice(1000, steps)
    assert np.max(np.abs(mine_speed[late] - speed[late]) / speed[late]) < 0.03
    assert np.max(np.abs(mine_gap[late] - gap[late]) / gap[late]) < 0.03
    assert shadows[-1] == "E_1"


def test_without_the_registration_the_truck_drives_through(two_lanes):
    """The defect the registration removes: moveToXY alone leaves lane 1 blind to p."""
    offsets = np.full(3000, 1.5)
    speed, gap, shadows = coupled(two_lanes, "truck", offsets, register=False)
    assert speed.max() > 14.0 and gap.min() < -10.0 and set(shadows) == {""}


def test_a_vehicle_that_crosses_into_the_next_lane_and_returns_is_followed(two_lanes):
    """p moves fully onto lane 1 in front of the truck, stays, and returns to lane 0: the
    truck follows it while it is on lane 1 (or reaches into it) and speeds up once it left,
    as behind SUMO's own vehicle doing the same."""
    steps = 6000
    targets = [(0.0, LANE), (30.0, 0.0)]
    offsets, speed, gap = native(two_lanes, "truck", targets, steps)
    assert offsets.max() == pytest.approx(LANE, abs=0.01) and abs(offsets[-1]) < 0.01
    mine_speed, mine_gap, shadows = coupled(two_lanes, "truck", offsets)
    on_lane_1 = slice(2500, 3000)
    assert np.max(np.abs(speed[on_lane_1] - 5.0)) < 0.1   # it follows p on lane 1
    assert speed[-1] > 10.0                               # and leaves it behind afterwards
    assert np.max(np.abs(mine_speed - speed) / speed) < 0.03
    close = np.abs(gap) < 50.0
    assert np.max(np.abs(mine_gap[close] - gap[close])) < 0.3
    # The shadow follows p across: lane 1 while p reaches into it from lane 0, lane 0 while
    # p, on lane 1, still reaches back into it, none once p is back.
    assert "E_0" in shadows and "E_1" in shadows and shadows[-1] == ""


def test_an_overlap_is_one_contact_interval_with_its_peak(two_lanes):
    """p, on lane 0 beside a truck on lane 1 at the same speed, moves 1.5 m left into the
    truck for 2 s and back: one ``collision`` interval, with the truck, over those 2 s, and
    a peak overlap of the closed form (half widths) - (lateral distance of the centres),
    (0.95 + 1.275) - (3.2 - 1.5) = 0.525 m (p is wholly beside the truck lengthwise)."""
    from latcosim.config import run_config as configuration
    from latcosim.cosim.surroundings import NEARBY_RADIUS, Surroundings

    config = configuration.load({"road": {"net": str(two_lanes), "route": ["E"]},
                                 "platoon": {"vehicles": 1, "speed": 5.0}}, two_lanes.parent)
    sim = Simulation(two_lanes, STEP, 1, 0.4)
    sumo = sim._sumo
    try:
        sumo.route.add("r", ["E"])
        p = config.vehicle
        for name, width, length in (("car", p.width, p.length), ("lorry", 2.55, 12.0)):
            sumo.vehicletype.copy("DEFAULT_VEHTYPE", name)
            sumo.vehicletype.setMaxSpeed(name, 5.0)
            sumo.vehicletype.setWidth(name, width)
            sumo.vehicletype.setLength(name, length)
        sumo.vehicle.add("p", "r", typeID="car", departLane="0", departPos="100",
                         departSpeed="5")
        sumo.vehicle.add("t", "r", typeID="lorry", departLane="1", departPos="104",
                         departSpeed="5")
        sim.step()
        sim.take_over(["p", "t"])
        surroundings = Surroundings(config, ["p"])
        footprints = Footprints(p.width)
        sim.watch_nearby(["p"], NEARBY_RADIUS)
        centre = sumo.lane.getShape("E_0")[0][1]
        overlap = []
        for k in range(600):
            offset = 1.5 if 200 <= k < 400 else 0.0
            sim.execute_move()
            x = sumo.vehicle.getPosition("p")[0]
            sim.move(["p"], np.array([x]), np.array([centre + offset]), np.array([90.0]))
            footprints.register(sim)
            sim.step()
            t = sim.time()
            overlap.append(p.width / 2 + 1.275 - (sumo.vehicle.getPosition("t")[1] - centre - offset))
            surroundings.step(sim, t, np.array([x]))
            if (k + 1) % CHECK_EVERY == 0:
                footprints.check(sim, ["p"], sim.lanes(["p"]))
            if (k + 1) % surroundings.contact_steps == 0:
                surroundings.check_contacts(sim, t, np.array([x]), np.array([x]),
                                            np.array([centre + offset]), np.array([0.0]),
                                            others=True)
    finally:
        sim.close()
    rows = surroundings.contacts.finish()
    assert [(r["vehicle"], r["kind"]) for r in rows] == [("p", "collision")]
    detail = rows[0]["detail"]
    peak = float(detail.split("peak overlap ")[1].split(" m")[0])
    assert "with t," in detail
    assert peak == pytest.approx(max(overlap), abs=0.006) and peak > 0.4
    start, end = rows[0]["t"], float(detail.split("until t = ")[1].split(" s")[0])
    assert start == pytest.approx(2.0 + 2 * STEP, abs=0.06)
    assert end - start == pytest.approx(2.0, abs=0.06)
