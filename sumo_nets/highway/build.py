"""Build the motorway network ``highway`` for SUMO.

One carriageway (driving direction only) of a three-lane motorway, about 4.6 km long,
with four long curves (R = 800 m left, 400 m right, 600 m left, 600 m right), each
entered and left through clothoids (curvature linear in arc length), and an on-ramp
(one lane, 25 m/s) that joins the carriageway through a 300 m acceleration lane.

The reference line of every edge is the left edge of its carriageway (median side) and
the lanes spread to its right (SUMO ``spreadType="right"``): the three through lanes keep
their place when the acceleration lane is added on the right, so lane ``i`` of a
three-lane edge continues as lane ``i + 1`` of the four-lane edge ``main_9``.

Run (from anywhere)::

    python sumo_nets/highway/build.py

Outputs (next to this script, written through ``sumo_nets/builder.py``):
highway.nod.xml, highway.edg.xml, highway.con.xml, highway.net.xml, highway.rou.xml,
highway_traffic.rou.xml, highway.sumocfg and desired_path.toml.
"""

import itertools
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the repository root, for sumo_nets.builder
from sumo_nets import builder

NAME = "highway"

# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------
LANE_WIDTH = 3.5  # [m]
NUM_LANES = 3  # through lanes of the main line
SPEED_MAIN = 33.33  # [m/s] speed limit of the main line (120 km/h)
SPEED_RAMP = 25.0  # [m/s] speed limit of the on-ramp (90 km/h)
SAGITTA = 0.005  # [m] max. distance between a curve and the chords of its shape
# [m] max. chord length in curves (straights get no inner shape points). The sagitta
# rule alone gives 4-5.7 m chords on R = 400-800 m; latcosim's path smoothing (1 m
# smoothing length) then leaves a curvature ripple of +-25..90 % at every shape point.
# 2 m chords keep it within +-4 % (measured with latcosim.road.path.DesiredPath).
DS_MAX = 2.0
JUNCTION_GAP = 2.0  # [m] length of the junctions on the main line (edges stop short)
PRIORITY_MAIN = 3
PRIORITY_RAMP = 2

# Main line, in driving order, starting at (0, 0) heading east (+x).
#   ("name", "straight", length [m])
#   ("name", "curve", radius [m], direction (+1 left, -1 right), angle [deg],
#    clothoid length [m])
# A curve is a clothoid from curvature 0 to +-1/R, a circular arc and a clothoid back
# to 0; "angle" is the total heading change of the three.
MAIN_LINE = [
    ("s_1", "straight", 600.0),
    ("c_1", "curve", 800.0, +1, 30.0, 100.0),
    ("s_2", "straight", 800.0),
    ("c_2", "curve", 400.0, -1, 30.0, 80.0),
    ("s_3", "straight", 500.0),
    ("c_3", "curve", 600.0, +1, 40.0, 100.0),
    ("s_4", "straight", 400.0),
    ("c_4", "curve", 600.0, -1, 25.0, 100.0),
    ("s_5", "straight", 600.0),
]

# Nodes of the main line. Besides the dead ends "start" and "end" and the two nodes of
# the acceleration lane (FIXED_NODES: node id, straight, distance into it [m]), nodes
# lie on the straights CURVE_MARGIN before and after every curve, and every curve
# section between them is split into equal edges of at most CURVE_EDGE_MAX. Short
# curved edges keep SUMO's moveToXY fast: its cost grows with the shape points of the
# edges near the vehicle (measured: 3-5 us a call on the straights, 30-120 us in curves
# while a curve was a single 325-560 m edge). The nodes get ids n_1, n_2, ... and the
# edges main_1, main_2, ... in driving order.
FIXED_NODES = [
    ("merge", "s_2", 200.0),
    ("accel_end", "s_2", 500.0),
]
CURVE_MARGIN = 20.0  # [m]
CURVE_EDGE_MAX = 100.0  # [m]

# On-ramp, in driving order, ending parallel to the main line at the merge node:
#   ("name", "straight", length [m]) / ("name", "arc", radius [m], direction, angle [deg])
# It starts with heading (main heading + RAMP_ANGLE) and its lane ends where the
# acceleration lane begins.
RAMP_ANGLE = 20.0  # [deg] heading of the first ramp straight relative to the main line
RAMP = [
    ("r_approach", "straight", 150.0),
    ("r_curve", "arc", 300.0, -1, RAMP_ANGLE),
    ("r_parallel", "straight", 30.0),
]
RAMP_EDGE, RAMP_NODE = "ramp", "ramp_start"

DESIRED_LANE = 1  # middle lane

# Background traffic (highway_traffic.rou.xml): (flow id, from ("main" = first main-line
# edge, or the ramp), veh/h); all flows run to the last main-line edge.
FLOWS = [
    ("bg_main", "main", 600),
    ("bg_ramp", RAMP_EDGE, 300),
]
FLOW_END = 3600.0  # [s]

NETCONVERT_OPTIONS = builder.netconvert_options(LANE_WIDTH, corner_detail=0)


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------
def advance(x, y, heading, k0, k1, length, s):
    """Pose after driving ``s`` [m] into a segment of ``length`` [m].

    The curvature varies linearly from k0 to k1 [1/m] over the segment (constant for an
    arc or straight, a clothoid otherwise; positive = left). x, y [m], heading [rad]
    (0 = east, counter-clockwise positive). Returns (x, y, heading).
    """
    dk = (k1 - k0) / length if length > 0 else 0.0
    if dk == 0.0:  # straight or arc
        return builder.arc_end(x, y, heading, k0, s)
    h1 = heading + k0 * s + 0.5 * dk * s * s
    # Clothoid: composite Simpson rule, 0.5 m steps (error << 1e-9 m here).
    n = max(8, 2 * math.ceil(s / 1.0))
    t = np.linspace(0.0, s, n + 1)
    h = heading + k0 * t + 0.5 * dk * t * t
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    step = s / n / 3.0
    return x + step * float(w @ np.cos(h)), y + step * float(w @ np.sin(h)), h1


def expand(spec, heading0=0.0):
    """Turn a MAIN_LINE / RAMP style list into segments with start poses.

    Returns a list of dicts with name, kind ("straight", "clothoid", "arc"), k0, k1
    [1/m], length [m], s0 [m] (station of the segment start), x0, y0, heading0.
    The first segment starts at (0, 0) with ``heading0`` [rad].
    """
    raw = []
    for item in spec:
        name, kind = item[0], item[1]
        if kind == "straight":
            raw.append((name, "straight", 0.0, 0.0, item[2]))
        elif kind == "arc":
            _n, _k, radius, direction, angle = item
            raw.append((name, "arc", direction / radius, direction / radius,
                        math.radians(angle) * radius))
        else:  # curve with clothoids
            _n, _k, radius, direction, angle, lc = item
            k = direction / radius
            arc = math.radians(angle) * radius - lc  # the clothoids turn lc / (2 R) each
            if arc <= 0:
                raise ValueError(f"curve {name}: clothoids longer than the curve")
            raw += [
                (f"{name}_in", "clothoid", 0.0, k, lc),
                (name, "arc", k, k, arc),
                (f"{name}_out", "clothoid", k, 0.0, lc),
            ]
    segs, x, y, h, s = [], 0.0, 0.0, heading0, 0.0
    for name, kind, k0, k1, length in raw:
        segs.append({"name": name, "kind": kind, "k0": k0, "k1": k1, "length": length,
                     "s0": s, "x0": x, "y0": y, "heading0": h})
        x, y, h = advance(x, y, h, k0, k1, length, length)
        s += length
    return segs


def total_length(segs):
    """Length [m] of a segment chain."""
    return segs[-1]["s0"] + segs[-1]["length"]


def pose_at(segs, s, offset=0.0, shift=(0.0, 0.0)):
    """Pose (x, y, heading) at station s [m], ``offset`` [m] to the left, translated by shift."""
    for seg in segs:
        if s <= seg["s0"] + seg["length"] + 1e-9:
            break
    x, y, h = advance(seg["x0"], seg["y0"], seg["heading0"], seg["k0"], seg["k1"],
                      seg["length"], min(max(s - seg["s0"], 0.0), seg["length"]))
    return x - offset * math.sin(h) + shift[0], y + offset * math.cos(h) + shift[1], h


def sample_stations(segs, s0, s1):
    """Stations [m] of the shape points between s0 and s1 (both included).

    Every segment boundary is a shape point. Straights get no inner points; in curves
    the points are equally spaced with chords within SAGITTA of the curve (spacing
    sqrt(8 R_min SAGITTA), at most DS_MAX, R_min the segment's smallest radius). Few
    shape points keep SUMO's moveToXY fast: its cost grows with the number of lane-shape
    points near the vehicle.
    """
    out = [s0]
    for seg in segs:
        lo, hi = max(seg["s0"], s0), min(seg["s0"] + seg["length"], s1)
        if hi - lo <= 1e-9:
            continue
        kmax = max(abs(seg["k0"]), abs(seg["k1"]))
        if kmax == 0.0:
            out.append(hi)
            continue
        ds = min(DS_MAX, math.sqrt(8.0 * SAGITTA / kmax))
        n = max(1, math.ceil((hi - lo) / ds - 1e-9))
        out.extend(lo + (hi - lo) * k / n for k in range(1, n + 1))
    return out


def main_nodes(segs):
    """Nodes of the main line as a list of (node id, station [m]) in driving order.

    See FIXED_NODES, CURVE_MARGIN and CURVE_EDGE_MAX. Raises ValueError if a fixed node
    is not on a straight or lies within CURVE_MARGIN of a curve.
    """
    index = {seg["name"]: seg for seg in segs}
    curves = []  # (first station, last station) of each curve (clothoid, arc, clothoid)
    for seg in segs:
        if seg["kind"] == "straight":
            continue
        a, b = seg["s0"], seg["s0"] + seg["length"]
        if curves and abs(curves[-1][1] - a) < 1e-9:
            curves[-1] = (curves[-1][0], b)
        else:
            curves.append((a, b))
    auto = []
    for a, b in curves:
        a, b = a - CURVE_MARGIN, b + CURVE_MARGIN
        n = math.ceil((b - a) / CURVE_EDGE_MAX - 1e-9)
        auto.extend(a + (b - a) * k / n for k in range(n + 1))
    fixed = []
    for node_id, seg_name, dist in FIXED_NODES:
        seg = index[seg_name]
        s = seg["s0"] + dist
        if seg["kind"] != "straight" or any(a - CURVE_MARGIN < s < b + CURVE_MARGIN
                                            for a, b in curves):
            raise ValueError(f"node {node_id} is not on a straight, clear of the curves")
        fixed.append((node_id, s))
    auto = sorted({round(s, 9) for s in auto})
    nodes = [(f"n_{k}", s) for k, s in enumerate(auto, start=1)]
    nodes = sorted(nodes + fixed + [("start", 0.0), ("end", total_length(segs))],
                   key=lambda n: n[1])
    return nodes


def main_edges(nodes):
    """Main-line edges as (edge id, from node, to node, number of lanes) in driving order.

    The edge leaving "merge" carries the acceleration lane (NUM_LANES + 1 lanes).
    """
    edges = []
    for k, ((frm, _s0), (to, _s1)) in enumerate(itertools.pairwise(nodes), start=1):
        lanes = NUM_LANES + 1 if frm == "merge" else NUM_LANES
        edges.append((f"main_{k}", frm, to, lanes))
    return edges


def routes(edges):
    """The routes "main" (whole main line) and "ramp_to_main": dict id -> edge ids."""
    ids = [e[0] for e in edges]
    accel = next(k for k, e in enumerate(edges) if e[1] == "merge")
    return {"main": ids, "ramp_to_main": [RAMP_EDGE] + ids[accel:]}


def ramp_geometry(main, nodes):
    """Ramp segments and the translation that puts the ramp's end at the merge point.

    The ramp's reference line (the left edge of its lane) ends JUNCTION_GAP / 2 before
    the merge node, NUM_LANES * LANE_WIDTH to the right of the main reference line, i.e.
    on the left edge of the acceleration lane, parallel to the main line.
    Returns (segments, shift).
    """
    s_merge = dict(nodes)["merge"]
    ex, ey, eh = pose_at(main, s_merge - JUNCTION_GAP / 2, -NUM_LANES * LANE_WIDTH)
    ramp = expand(RAMP, eh + math.radians(RAMP_ANGLE))
    rx, ry, rh = pose_at(ramp, total_length(ramp))
    if abs(rh - eh) > 1e-12:
        raise ValueError("the ramp does not end parallel to the main line")
    return ramp, (ex - rx, ey - ry)


# ---------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------
def write_plain_xml(main, nodes, edges, ramp, shift):
    """Write NAME.nod.xml, NAME.edg.xml and NAME.con.xml.

    ``nodes``: main_nodes(), ``edges``: main_edges(). Edges of the main line stop
    JUNCTION_GAP / 2 short of every inner node, so each junction has JUNCTION_GAP of
    drawn extent (no zero-size junctions, whose internal lanes SUMO gives a length of
    0.1 m and no extent). Returns a list of edge rows (id, from, to, lanes, speed,
    reference-line length [m]).
    """
    lines = []
    for node_id, s in nodes:
        x, y, _h = pose_at(main, s)
        kind = "dead_end" if node_id in ("start", "end") else "priority"
        lines.append(builder.node(node_id, x, y, kind))
    rx, ry, _h = pose_at(ramp, 0.0, shift=shift)
    lines.append(builder.node(RAMP_NODE, rx, ry, "dead_end"))
    builder.write_xml(HERE / f"{NAME}.nod.xml", "nodes", lines)

    station = dict(nodes)
    rows = []
    lines = []
    for edge_id, frm, to, lanes in edges:
        s0 = station[frm] + (0.0 if frm == "start" else JUNCTION_GAP / 2)
        s1 = station[to] - (0.0 if to == "end" else JUNCTION_GAP / 2)
        pts = [pose_at(main, s)[:2] for s in sample_stations(main, s0, s1)]
        lines.append(builder.edge(edge_id, frm, to, PRIORITY_MAIN, lanes, SPEED_MAIN,
                                  LANE_WIDTH, pts, spreadType="right"))
        rows.append((edge_id, frm, to, lanes, SPEED_MAIN, s1 - s0))
    length = total_length(ramp)
    pts = [pose_at(ramp, s, shift=shift)[:2] for s in sample_stations(ramp, 0.0, length)]
    lines.append(builder.edge(RAMP_EDGE, RAMP_NODE, "merge", PRIORITY_RAMP, 1, SPEED_RAMP,
                              LANE_WIDTH, pts, spreadType="right"))
    rows.append((RAMP_EDGE, RAMP_NODE, "merge", 1, SPEED_RAMP, length))
    builder.write_xml(HERE / f"{NAME}.edg.xml", "edges", lines)

    # Connections: through lanes keep their place (lane index +1 onto the four-lane edge,
    # -1 off it); the ramp feeds the acceleration lane, which ends without a connection
    # (its vehicles must change to the left before accel_end).
    lines = []
    for (e_in, _f, _t, n_in), (e_out, _f2, _t2, n_out) in itertools.pairwise(edges):
        for lane in range(n_in):
            to = lane + n_out - n_in
            if 0 <= to < n_out:
                lines.append(builder.connection(e_in, e_out, lane, to))
    accel = next(e[0] for e in edges if e[1] == "merge")
    lines.append(builder.connection(RAMP_EDGE, accel, 0, 0))
    builder.write_xml(HERE / f"{NAME}.con.xml", "connections", lines)
    return rows


def write_desired_path(route_map, edges):
    """Write desired_path.toml (main line, middle lane, no lane changes)."""
    k = next(i for i, e in enumerate(edges) if e[1] == "merge")
    before, accel, after = edges[k - 1][0], edges[k][0], edges[k + 1][0]
    comment = [
        "# Desired path of the platoon on highway (generated by build.py).",
        "#",
        "# route:        the whole main line, start to end (open path, about 4.6 km).",
        f"# lane:         1 = middle of the three through lanes (3.5 m wide). On {accel},",
        "#               which carries the acceleration lane as lane 0, the same lane",
        "#               has index 2; the path follows the SUMO connections",
        f"#               {before}_1 -> {accel}_2 -> {after}_1, so no lane change is needed.",
        "# lane_changes: none.",
    ]
    builder.write_desired_path(HERE, comment, route_map["main"], DESIRED_LANE)


# ---------------------------------------------------------------------------
# Summary
# ---------------------------------------------------------------------------
def print_summary(main, nodes, ramp, rows, route_map):
    """Print Markdown tables of the segments and edges and the route lengths."""
    print("\n| segment | type | radius [m] | angle [deg] | length [m] | station [m] |")
    print("|---|---|---:|---:|---:|---:|")
    for seg in main + ramp:
        k = seg["k0"] if seg["kind"] == "arc" else (seg["k1"] or seg["k0"])
        r = "inf" if k == 0 else f"{1 / k:.1f}"
        if seg["kind"] == "clothoid":
            r = f"inf..{r}" if seg["k0"] == 0 else f"{r}..inf"
        angle = math.degrees(0.5 * (seg["k0"] + seg["k1"]) * seg["length"])
        print(f"| {seg['name']} | {seg['kind']} | {r} | {angle:.3f} | {seg['length']:.3f} "
              f"| {seg['s0']:.3f} |")
    print("\nnode stations [m]: " + ", ".join(f"{n} {s:.1f}" for n, s in nodes))
    net = builder.read_net(HERE, NAME)
    print("\n| edge | from | to | lanes | speed [m/s] | length [m] | shape points |")
    print("|---|---|---|---:|---:|---:|---:|")
    for edge_id, frm, to, lanes, speed, _length in rows:
        edge = net.getEdge(edge_id)
        print(f"| {edge_id} | {frm} | {to} | {lanes} | {speed} | {edge.getLength():.3f} "
              f"| {len(edge.getShape())} |")
    for route_id, edges in route_map.items():
        lane = DESIRED_LANE if route_id == "main" else 0
        print(f"route {route_id}: {builder.route_length(net, edges, lane):.3f} m "
              f"(SUMO lane lengths from lane {lane}, junctions included)")
    print(f"main line reference length {total_length(main):.3f} m, "
          f"ramp {total_length(ramp):.3f} m")


def main():
    """Build all files of the highway network."""
    main_line = expand(MAIN_LINE)
    nodes = main_nodes(main_line)
    edges = main_edges(nodes)
    route_map = routes(edges)
    ramp, shift = ramp_geometry(main_line, nodes)
    rows = write_plain_xml(main_line, nodes, edges, ramp, shift)
    builder.run_netconvert(HERE, NAME, NETCONVERT_OPTIONS)
    builder.write_routes(HERE, NAME, SPEED_MAIN, route_map)
    main_ids = route_map["main"]
    flows = [(flow_id, main_ids[0] if frm == "main" else frm, main_ids[-1], rate)
             for flow_id, frm, rate in FLOWS]
    builder.write_traffic(HERE, NAME, flows, FLOW_END, speed_factor="normc(1,0.1,0.8,1.2)")
    builder.write_sumocfg(HERE, NAME)
    write_desired_path(route_map, edges)
    print_summary(main_line, nodes, ramp, rows, route_map)


if __name__ == "__main__":
    main()
