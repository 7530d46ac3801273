"""Build the small urban grid network ``urban`` for SUMO.

A 3 x 3 grid of junctions (columns a, b, c at x = 0, 180, 360 m; rows 0, 1, 2 at
y = 0, 170, 340 m) with 120 m stubs to dead ends on every outer arm. Two main streets,
row 1 (east-west) and column b (north-south), have 2 lanes per direction; the other
streets have 1 lane per direction. All lanes are 3.2 m wide, speed limit 13.89 m/s
(50 km/h). The central junction b1 (main x main) is a static traffic light; the other
junctions are priority junctions (main streets > east-west side streets > north-south
side streets).

Every edge is straight and stops a fixed setback short of the junction centre (14 m at
b1, 12 m at main x side, 9 m at side x side junctions). The junction-internal lanes
are written as custom connection shapes: straight lines for through movements, and for
turns circular arcs tangent to both lanes (plus a straight piece where the two lanes'
distances to the corner differ), sampled by chord error. Turn radii (lane centres) are
7.2-15.6 m, see TURN_RADII printed by this script.

Run (from anywhere)::

    python sumo_nets/urban/build.py

Outputs (next to this script, written through ``sumo_nets/builder.py``): urban.nod.xml,
urban.edg.xml, urban.con.xml, urban.net.xml, urban.rou.xml, urban_traffic.rou.xml,
urban.sumocfg and desired_path.toml.
"""

import itertools
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the repository root, for sumo_nets.builder
from sumo_nets import builder

NAME = "urban"

# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------
LANE_WIDTH = 3.2  # [m]
SPEED = 13.89  # [m/s] speed limit on every street (50 km/h)
SAGITTA = 0.005  # [m] max. distance between a turn arc and the chords of its shape
DS_MAX = 20.0  # [m] max. shape sampling distance of an arc
COLUMNS = {"a": 0.0, "b": 180.0, "c": 360.0}  # [m] x of the junction columns
ROWS = {"0": 0.0, "1": 170.0, "2": 340.0}  # [m] y of the junction rows
STUB = 120.0  # [m] length of the streets from the outer junctions to the dead ends
TLS_NODES = ("b1",)  # static traffic lights
# Junction setback [m] (distance of the edge ends from the junction centre) by the
# number of main streets crossing there.
SETBACK = {2: 14.0, 1: 12.0, 0: 9.0}
MAIN_LANES, SIDE_LANES = 2, 1
# Street priorities: main streets, east-west side streets, north-south side streets.
PRIORITY = {"main": 3, "side_ew": 2, "side_ns": 1}

# Tour of the desired path: node sequence; edge ids are "<from>_<to>".
TOUR_NODES = ["w1", "a1", "b1", "b2", "c2", "c1", "b1", "b0", "a0", "a1", "a2", "w2"]
TOUR_LANE = 1  # start on the left lane of w1_a1 (left turn at b1 follows)
# Lane changes of the desired path: (edge, pos [m], length [m], to_lane).
TOUR_LANE_CHANGES = [
    ("b1_b2", 30.0, 50.0, 0),  # for the right turn b2 -> c2
    ("c1_b1", 30.0, 50.0, 1),  # for the left turn b1 -> b0
    ("b1_b0", 30.0, 50.0, 0),  # for the right turn b0 -> a0
]

# Background traffic (urban_traffic.rou.xml): (flow id, from edge, to edge, veh/h).
FLOWS = [
    ("ew_main", "w1_a1", "c1_e1", 300),
    ("we_main", "e1_c1", "a1_w1", 300),
    ("ns_main", "nb_b2", "b0_sb", 300),
    ("sn_main", "sb_b0", "b2_nb", 300),
    ("ew_side0", "e0_c0", "a0_w0", 100),
    ("we_side2", "w2_a2", "c2_e2", 100),
    ("ns_side_a", "na_a2", "a0_sa", 100),
    ("sn_side_c", "sc_c0", "c2_nc", 100),
]
FLOW_END = 3600.0  # [s]

NETCONVERT_OPTIONS = builder.netconvert_options(
    LANE_WIDTH, corner_detail=5, extra=["--tls.default-type=static"])


# ---------------------------------------------------------------------------
# Network layout
# ---------------------------------------------------------------------------
def streets():
    """Streets as (kind, [node ids]) from one dead end to the opposite one.

    kind is "main", "side_ew" or "side_ns". Dead ends: w<row>, e<row> (x = -STUB,
    x_max + STUB) and s<col>, n<col> (y = -STUB, y_max + STUB).
    """
    out = []
    for row in ROWS:
        kind = "main" if row == "1" else "side_ew"
        out.append((kind, [f"w{row}"] + [f"{c}{row}" for c in COLUMNS] + [f"e{row}"]))
    for col in COLUMNS:
        kind = "main" if col == "b" else "side_ns"
        out.append((kind, [f"s{col}"] + [f"{col}{r}" for r in ROWS] + [f"n{col}"]))
    return out


def node_positions():
    """Dict node id -> (x, y) [m] of the junctions and dead ends."""
    pos = {f"{c}{r}": (x, y) for c, x in COLUMNS.items() for r, y in ROWS.items()}
    x0, x1 = min(COLUMNS.values()), max(COLUMNS.values())
    y0, y1 = min(ROWS.values()), max(ROWS.values())
    for r, y in ROWS.items():
        pos[f"w{r}"], pos[f"e{r}"] = (x0 - STUB, y), (x1 + STUB, y)
    for c, x in COLUMNS.items():
        pos[f"s{c}"], pos[f"n{c}"] = (x, y0 - STUB), (x, y1 + STUB)
    return pos


def build_edges():
    """Edges as dicts: id, from, to, kind, lanes, priority, start/end point, direction.

    Every street segment gives one edge per direction (id "<from>_<to>"). An edge's
    shape is the road centre line (lanes spread to its right) from SETBACK after its
    from-junction to SETBACK before its to-junction (0 at dead ends).
    """
    pos = node_positions()
    mains = {}
    for kind, nodes in streets():
        for n in nodes:
            mains[n] = mains.get(n, 0) + (kind == "main")
    setback = {n: (SETBACK[mains[n]] if n[0] in COLUMNS and n[1] in ROWS else 0.0)
               for n in pos}
    edges = {}
    for kind, nodes in streets():
        lanes = MAIN_LANES if kind == "main" else SIDE_LANES
        for p, q in list(itertools.pairwise(nodes)) + list(zip(nodes[1:], nodes[:-1])):
            (px, py), (qx, qy) = pos[p], pos[q]
            length = math.hypot(qx - px, qy - py)
            ux, uy = (qx - px) / length, (qy - py) / length
            edges[f"{p}_{q}"] = {
                "id": f"{p}_{q}", "from": p, "to": q, "kind": kind, "lanes": lanes,
                "priority": PRIORITY[kind], "dir": (ux, uy),
                "start": (px + setback[p] * ux, py + setback[p] * uy),
                "end": (qx - setback[q] * ux, qy - setback[q] * uy),
            }
    return pos, setback, edges


def lane_point(edge, lane, at_end):
    """Start (at_end False) or end point [m] of the centre of ``lane`` of an edge."""
    ux, uy = edge["dir"]
    offset = (edge["lanes"] - lane - 0.5) * LANE_WIDTH  # to the right of the centre line
    x, y = edge["end"] if at_end else edge["start"]
    return x + offset * uy, y - offset * ux


def turn_direction(e_in, e_out):
    """'s' (straight), 'l' (left) or 'r' (right) for a movement between two edges."""
    (ax, ay), (bx, by) = e_in["dir"], e_out["dir"]
    cross = ax * by - ay * bx
    if abs(cross) < 1e-9:
        return "s" if ax * bx + ay * by > 0 else "t"
    return "l" if cross > 0 else "r"


def lane_pairs(e_in, e_out, direction):
    """(from lane, to lane) pairs of a movement: right turns from the right lane into
    the right lane, left turns from the left lane into the left lane, straight lane by
    lane."""
    n_in, n_out = e_in["lanes"], e_out["lanes"]
    if direction == "s":
        return [(i, i) for i in range(min(n_in, n_out))]
    if direction == "r":
        return [(0, 0)]
    return [(n_in - 1, n_out - 1)]


def turn_shape(p, u_in, q, u_out):
    """Points [m] of a turn from point p (heading u_in) to point q (heading u_out).

    The path is tangent to both headings: a circular arc of the largest radius that
    fits, preceded or followed by a straight piece where the distances of p and q to
    the corner (intersection of the two lines) differ. Arcs are sampled with chords
    within SAGITTA. Returns (points, radius [m]); radius is inf for a straight line.
    """
    cross = u_in[0] * u_out[1] - u_in[1] * u_out[0]
    if abs(cross) < 1e-9:
        return [p, q], math.inf
    # corner c = p + t1 u_in = q - t2 u_out
    dx, dy = q[0] - p[0], q[1] - p[1]
    t1 = (dx * u_out[1] - dy * u_out[0]) / cross
    t2 = (u_in[0] * dy - u_in[1] * dx) / cross
    if t1 <= 0 or t2 <= 0:
        raise ValueError("turn geometry: the lanes do not meet ahead")
    angle = math.atan2(cross, u_in[0] * u_out[0] + u_in[1] * u_out[1])  # signed
    tan_half = math.tan(abs(angle) / 2)
    radius = min(t1, t2) / tan_half
    c = (p[0] + t1 * u_in[0], p[1] + t1 * u_in[1])
    a = (c[0] - radius * tan_half * u_in[0], c[1] - radius * tan_half * u_in[1])
    b = (c[0] + radius * tan_half * u_out[0], c[1] + radius * tan_half * u_out[1])
    side = 1.0 if angle > 0 else -1.0  # centre to the left for a left turn
    centre = (a[0] - side * radius * u_in[1], a[1] + side * radius * u_in[0])
    phi0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
    ds = min(DS_MAX, math.sqrt(8.0 * radius * SAGITTA))
    n = max(1, math.ceil(radius * abs(angle) / ds))
    pts = [p] if math.dist(p, a) > 1e-6 else []
    pts += [(centre[0] + radius * math.cos(phi0 + angle * k / n),
             centre[1] + radius * math.sin(phi0 + angle * k / n)) for k in range(n + 1)]
    if math.dist(b, q) > 1e-6:
        pts.append(q)
    pts[-1] = q
    if math.dist(pts[0], p) < 1e-6:
        pts[0] = p
    return pts, radius


def build_connections(edges):
    """All connections: dicts from, to, fromLane, toLane, dir, shape points, radius."""
    incoming, outgoing = {}, {}
    for e in edges.values():
        incoming.setdefault(e["to"], []).append(e)
        outgoing.setdefault(e["from"], []).append(e)
    cons = []
    for node in sorted(incoming):
        for e_in in incoming[node]:
            for e_out in outgoing.get(node, []):
                direction = turn_direction(e_in, e_out)
                if direction == "t":
                    continue  # no U-turns
                for lane_in, lane_out in lane_pairs(e_in, e_out, direction):
                    p = lane_point(e_in, lane_in, at_end=True)
                    q = lane_point(e_out, lane_out, at_end=False)
                    pts, radius = turn_shape(p, e_in["dir"], q, e_out["dir"])
                    cons.append({"from": e_in["id"], "to": e_out["id"], "fromLane": lane_in,
                                 "toLane": lane_out, "dir": direction, "shape": pts,
                                 "radius": radius, "node": node})
    return cons


# ---------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------
def write_plain_xml(pos, setback, edges, cons):
    """Write NAME.nod.xml, NAME.edg.xml and NAME.con.xml."""
    nodes = []
    for node_id, (x, y) in sorted(pos.items()):
        if setback[node_id] == 0.0:
            nodes.append(builder.node(node_id, x, y, "dead_end"))
        elif node_id in TLS_NODES:
            nodes.append(builder.node(node_id, x, y, "traffic_light", tlType="static"))
        else:
            nodes.append(builder.node(node_id, x, y, "priority"))
    builder.write_xml(HERE / f"{NAME}.nod.xml", "nodes", nodes)

    lines = [builder.edge(e["id"], e["from"], e["to"], e["priority"], e["lanes"], SPEED,
                          LANE_WIDTH, [e["start"], e["end"]])
             for e in edges.values()]
    builder.write_xml(HERE / f"{NAME}.edg.xml", "edges", lines)

    lines = [builder.connection(c["from"], c["to"], c["fromLane"], c["toLane"], c["shape"])
             for c in cons]
    builder.write_xml(HERE / f"{NAME}.con.xml", "connections", lines)


def tour_edges():
    """Edge ids of the tour."""
    return [f"{p}_{q}" for p, q in itertools.pairwise(TOUR_NODES)]


def write_desired_path():
    """Write desired_path.toml (tour, start lane, lane changes)."""
    comment = [
        "# Desired path of the platoon on urban (generated by build.py).",
        "#",
        "# route:        the tour, from the west dead end of main street row 1 (w1) to",
        "#               the west dead end of side street row 2 (w2); edge ids are",
        "#               <from junction>_<to junction>. Turns: a1 straight, b1 left",
        "#               (traffic light), b2 right, c2 right, c1 right, b1 left (traffic",
        "#               light), b0 right, a0 right, a1 straight, a2 left.",
        "# lane:         1 = left lane of the two-lane main street w1_a1 (lanes 3.2 m",
        "#               wide); side streets have one lane (index 0).",
        "# lane_changes: in driving order; each starts at 'pos' [m] along 'edge' (SUMO",
        "#               lane position from the edge's start) and moves the path to lane",
        "#               'to_lane' over 'length' [m]: a right turn needs lane 0, a left",
        "#               turn lane 1 of a two-lane edge.",
    ]
    builder.write_desired_path(HERE, comment, tour_edges(), TOUR_LANE, TOUR_LANE_CHANGES)


# ---------------------------------------------------------------------------
# Checks and summary
# ---------------------------------------------------------------------------
def check_net(edges, cons):
    """Check the built net: lanes as designed and internal lanes joining them seamlessly.

    Returns the sumolib net (with internal lanes).
    """
    net = builder.read_net(HERE, NAME, programs=True)
    gap = 0.0
    for c in cons:
        e_in, e_out = net.getEdge(c["from"]), net.getEdge(c["to"])
        found = [k for k in e_in.getOutgoing().get(e_out, [])
                 if k.getFromLane().getIndex() == c["fromLane"]
                 and k.getToLane().getIndex() == c["toLane"]]
        if len(found) != 1:
            raise RuntimeError(f"connection {c['from']}_{c['fromLane']} -> {c['to']} missing")
        shapes = [lane.getShape() for lane in builder.via_lanes(net, found[0])]
        gap = max(gap,
                  math.dist(e_in.getLanes()[c["fromLane"]].getShape()[-1], shapes[0][0]),
                  math.dist(shapes[-1][-1], e_out.getLanes()[c["toLane"]].getShape()[0]))
        for a, b in itertools.pairwise(shapes):
            gap = max(gap, math.dist(a[-1], b[0]))
    for e in edges.values():
        for lane in range(e["lanes"]):
            got = net.getEdge(e["id"]).getLanes()[lane].getShape()
            want = (lane_point(e, lane, False), lane_point(e, lane, True))
            gap = max(gap, math.dist(got[0], want[0]), math.dist(got[-1], want[1]))
    if gap > 1e-3:
        raise RuntimeError(f"lane shapes deviate from the design by {gap:.4f} m")
    print(f"check: all {len(cons)} connections built; lane and internal-lane ends "
          f"within {gap * 1000:.2f} mm of the design")
    return net


def print_summary(net, edges, cons):
    """Print the turn radii, the tour's edges and movements and its length."""
    radii = {}
    for c in cons:
        if c["dir"] != "s":
            radii.setdefault((c["dir"], c["fromLane"], c["toLane"], edges[c["from"]]["lanes"],
                              edges[c["to"]]["lanes"]), set()).add(round(c["radius"], 2))
    print("\nTURN_RADII (dir, from lane/of lanes -> to lane/of lanes: radius [m])")
    for (d, fl, tl, nf, nt), rs in sorted(radii.items()):
        print(f"  {d} {fl}/{nf} -> {tl}/{nt}: {sorted(rs)}")
    tour = tour_edges()
    print("\n| edge | lanes | priority | length [m] |")
    print("|---|---:|---:|---:|")
    for e in tour:
        edge = net.getEdge(e)
        print(f"| {e} | {edge.getLaneNumber()} | {edge.getPriority()} | {edge.getLength():.2f} |")
    lane = TOUR_LANE
    print("\ntour movements:")
    for a, b in itertools.pairwise(tour):
        for c_edge, _p, _l, to_lane in TOUR_LANE_CHANGES:
            if c_edge == a:
                lane = to_lane
        c = next(c for c in cons if c["from"] == a and c["to"] == b and c["fromLane"] == lane)
        print(f"  {a}_{lane} -> {b}_{c['toLane']}: {c['dir']} at {c['node']}, "
              f"R = {c['radius']:.2f} m")
        lane = c["toLane"]
    print(f"tour length: {builder.route_length(net, tour, TOUR_LANE, TOUR_LANE_CHANGES):.2f} m "
          "(SUMO lane lengths, junctions included)")
    for tls in net.getTrafficLights():
        for prog_id, prog in tls.getPrograms().items():
            print(f"\ntraffic light {tls.getID()} ({prog.getType()}) program {prog_id}, "
                  f"offset {prog.getOffset()} s:")
            for ph in prog.getPhases():
                print(f"  {ph.duration:5.1f} s  {ph.state}")
        for lane_in, lane_out, index in sorted(tls.getConnections(), key=lambda t: t[2]):
            print(f"  link {index:2d}: {lane_in.getID()} -> {lane_out.getID()}")
    n_edges = len(net.getEdges(withInternal=False))
    print(f"\nnet: {n_edges} edges, {sum(e.getLaneNumber() for e in net.getEdges(False))} lanes,"
          f" {len(net.getEdges(withInternal=True)) - n_edges} internal edges, "
          f"{len(cons)} connections")


def main():
    """Build all files of the urban network."""
    pos, setback, edges = build_edges()
    cons = build_connections(edges)
    write_plain_xml(pos, setback, edges, cons)
    builder.run_netconvert(HERE, NAME, NETCONVERT_OPTIONS)
    builder.write_routes(HERE, NAME, SPEED, {"tour": tour_edges()})
    builder.write_traffic(HERE, NAME, FLOWS, FLOW_END)
    builder.write_sumocfg(HERE, NAME)
    write_desired_path()
    net = check_net(edges, cons)
    print_summary(net, edges, cons)


if __name__ == "__main__":
    main()
