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

Outputs (next to this script): highway.nod.xml, highway.edg.xml, highway.con.xml,
highway.net.xml, highway.rou.xml, highway_traffic.rou.xml, highway.sumocfg and
desired_path.toml. The README.md is written by hand; the numbers in it are printed by
this script.
"""

import itertools
import math
import subprocess
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import sumolib

HERE = Path(__file__).resolve().parent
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
# 2 m chords keep it within +-4 % (measured with latcosim.path.DesiredPath).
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

NETCONVERT_OPTIONS = [
    "--no-turnarounds=true",
    "--offset.disable-normalization=true",  # keep our coordinates
    "--geometry.remove=false",  # keep the sampled shapes and all nodes
    "--no-internal-links=false",  # build internal (junction) lanes
    "--junctions.corner-detail=0",
    f"--default.lanewidth={LANE_WIDTH}",
    "--precision=4",  # default 0.01 m rounding causes heading noise
]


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
    h1 = heading + k0 * s + 0.5 * dk * s * s
    if dk == 0.0:
        if k0 == 0.0:
            return x + s * math.cos(heading), y + s * math.sin(heading), h1
        return (
            x + (math.sin(h1) - math.sin(heading)) / k0,
            y + (math.cos(heading) - math.cos(h1)) / k0,
            h1,
        )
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
def fmt(v):
    """Format a coordinate [m] with 0.1 mm resolution."""
    return f"{v:.4f}"


def shape_attr(points):
    """SUMO shape attribute value from (x, y) points."""
    return quoteattr(" ".join(f"{fmt(x)},{fmt(y)}" for x, y in points))


def header(root):
    """XML declaration, comment and root opening tag."""
    return ['<?xml version="1.0" encoding="UTF-8"?>',
            "<!-- generated by build.py, do not edit -->", f"<{root}>"]


def write_plain_xml(main, nodes, edges, ramp, shift):
    """Write NAME.nod.xml, NAME.edg.xml and NAME.con.xml.

    ``nodes``: main_nodes(), ``edges``: main_edges(). Edges of the main line stop
    JUNCTION_GAP / 2 short of every inner node, so each junction has JUNCTION_GAP of
    drawn extent (no zero-size junctions, whose internal lanes SUMO gives a length of
    0.1 m and no extent). Returns a list of edge rows (id, from, to, lanes, speed,
    reference-line length [m]).
    """
    lines = header("nodes")
    for node_id, s in nodes:
        x, y, _h = pose_at(main, s)
        kind = "dead_end" if node_id in ("start", "end") else "priority"
        lines.append(f'    <node id="{node_id}" x="{fmt(x)}" y="{fmt(y)}" type="{kind}"/>')
    rx, ry, _h = pose_at(ramp, 0.0, shift=shift)
    lines.append(f'    <node id="{RAMP_NODE}" x="{fmt(rx)}" y="{fmt(ry)}" type="dead_end"/>')
    lines.append("</nodes>")
    (HERE / f"{NAME}.nod.xml").write_text("\n".join(lines) + "\n")

    station = dict(nodes)
    rows = []
    lines = header("edges")
    for edge_id, frm, to, lanes in edges:
        s0 = station[frm] + (0.0 if frm == "start" else JUNCTION_GAP / 2)
        s1 = station[to] - (0.0 if to == "end" else JUNCTION_GAP / 2)
        pts = [pose_at(main, s)[:2] for s in sample_stations(main, s0, s1)]
        lines.append(
            f'    <edge id="{edge_id}" from="{frm}" to="{to}" '
            f'priority="{PRIORITY_MAIN}" numLanes="{lanes}" speed="{SPEED_MAIN}" '
            f'width="{LANE_WIDTH}" spreadType="right" shape={shape_attr(pts)}/>'
        )
        rows.append((edge_id, frm, to, lanes, SPEED_MAIN, s1 - s0))
    length = total_length(ramp)
    pts = [pose_at(ramp, s, shift=shift)[:2] for s in sample_stations(ramp, 0.0, length)]
    lines.append(
        f'    <edge id="{RAMP_EDGE}" from="{RAMP_NODE}" to="merge" priority="{PRIORITY_RAMP}" '
        f'numLanes="1" speed="{SPEED_RAMP}" width="{LANE_WIDTH}" spreadType="right" '
        f"shape={shape_attr(pts)}/>"
    )
    rows.append((RAMP_EDGE, RAMP_NODE, "merge", 1, SPEED_RAMP, length))
    lines.append("</edges>")
    (HERE / f"{NAME}.edg.xml").write_text("\n".join(lines) + "\n")

    # Connections: through lanes keep their place (lane index +1 onto the four-lane edge,
    # -1 off it); the ramp feeds the acceleration lane, which ends without a connection
    # (its vehicles must change to the left before accel_end).
    lines = header("connections")
    for (e_in, _f, _t, n_in), (e_out, _f2, _t2, n_out) in itertools.pairwise(edges):
        for lane in range(n_in):
            to = lane + n_out - n_in
            if 0 <= to < n_out:
                lines.append(f'    <connection from="{e_in}" to="{e_out}" '
                             f'fromLane="{lane}" toLane="{to}"/>')
    accel = next(e[0] for e in edges if e[1] == "merge")
    lines.append(f'    <connection from="{RAMP_EDGE}" to="{accel}" fromLane="0" toLane="0"/>')
    lines.append("</connections>")
    (HERE / f"{NAME}.con.xml").write_text("\n".join(lines) + "\n")
    return rows


def run_netconvert():
    """Call netconvert on the plain-XML files, writing NAME.net.xml.

    netconvert runs inside this folder with relative file names, so that the
    configuration header of the net file contains no absolute paths.
    """
    cmd = [
        sumolib.checkBinary("netconvert"),
        f"--node-files={NAME}.nod.xml",
        f"--edge-files={NAME}.edg.xml",
        f"--connection-files={NAME}.con.xml",
        f"--output-file={NAME}.net.xml",
        *NETCONVERT_OPTIONS,
    ]
    subprocess.run(cmd, check=True, cwd=HERE)


def write_routes(route_map):
    """Write NAME.rou.xml (vType "car", routes "main" and "ramp_to_main")."""
    lines = header("routes")
    lines.append(f'    <vType id="car" length="4.9" width="1.9" minGap="2.5" '
                 f'maxSpeed="{SPEED_MAIN}"/>')
    for route_id, edges in route_map.items():
        lines.append(f'    <route id="{route_id}" edges="{" ".join(edges)}"/>')
    lines.append("</routes>")
    (HERE / f"{NAME}.rou.xml").write_text("\n".join(lines) + "\n")


def write_traffic(route_map):
    """Write NAME_traffic.rou.xml: background flows of passenger cars (FLOWS)."""
    lines = header("routes")
    lines.append('    <vType id="passenger" vClass="passenger" length="4.5" minGap="2.5" '
                 'speedFactor="normc(1,0.1,0.8,1.2)"/>')
    main_ids = route_map["main"]
    for flow_id, frm, rate in FLOWS:
        frm, to = (main_ids[0] if frm == "main" else frm), main_ids[-1]
        lines.append(f'    <flow id="{flow_id}" type="passenger" begin="0" end="{FLOW_END:g}" '
                     f'vehsPerHour="{rate}" from="{frm}" to="{to}" departLane="best" '
                     f'departSpeed="max"/>')
    lines.append("</routes>")
    (HERE / f"{NAME}_traffic.rou.xml").write_text("\n".join(lines) + "\n")


def write_sumocfg():
    """Write NAME.sumocfg: the net, the routes and the background traffic."""
    text = f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- generated by build.py, do not edit -->
<configuration>
    <input>
        <net-file value="{NAME}.net.xml"/>
        <route-files value="{NAME}.rou.xml,{NAME}_traffic.rou.xml"/>
    </input>
    <time>
        <begin value="0"/>
    </time>
</configuration>
"""
    (HERE / f"{NAME}.sumocfg").write_text(text)


def write_desired_path(route_map, edges):
    """Write desired_path.toml (main line, middle lane, no lane changes)."""
    k = next(i for i, e in enumerate(edges) if e[1] == "merge")
    before, accel, after = edges[k - 1][0], edges[k][0], edges[k + 1][0]
    lines = [
        "# Desired path of the platoon on highway (generated by build.py).",
        "#",
        "# route:        the whole main line, start to end (open path, about 4.6 km).",
        f"# lane:         1 = middle of the three through lanes (3.5 m wide). On {accel},",
        "#               which carries the acceleration lane as lane 0, the same lane",
        "#               has index 2; the path follows the SUMO connections",
        f"#               {before}_1 -> {accel}_2 -> {after}_1, so no lane change is needed.",
        "# lane_changes: none.",
        "",
        "route = [" + ", ".join(f'"{e}"' for e in route_map["main"]) + "]",
        f"lane = {DESIRED_LANE}",
        "lane_changes = []",
    ]
    (HERE / "desired_path.toml").write_text("\n".join(lines) + "\n")


# ---------------------------------------------------------------------------
# Summary
# ---------------------------------------------------------------------------
def sumo_route_length(net, edges, lane):
    """Length [m] of a route in SUMO lane-length units, internal lanes included.

    Follows the connections lane by lane from ``lane`` of the first edge; where the
    lane has no connection to the next edge (the acceleration lane), the vehicle is
    assumed to change to the nearest lane that has one.
    """
    total = 0.0
    for k, edge_id in enumerate(edges):
        edge = net.getEdge(edge_id)
        total += edge.getLanes()[lane].getLength()
        if k + 1 < len(edges):
            cons = sorted(edge.getOutgoing()[net.getEdge(edges[k + 1])],
                          key=lambda c: abs(c.getFromLane().getIndex() - lane))
            con = cons[0]
            via = con.getViaLaneID()
            while via:
                vlane = net.getLane(via)
                total += vlane.getLength()
                nxt = [c for c in vlane.getOutgoing() if c.getViaLaneID()]
                via = nxt[0].getViaLaneID() if nxt else ""
            lane = con.getToLane().getIndex()
    return total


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
    net = sumolib.net.readNet(str(HERE / f"{NAME}.net.xml"), withInternal=True)
    print("\n| edge | from | to | lanes | speed [m/s] | length [m] | shape points |")
    print("|---|---|---|---:|---:|---:|---:|")
    for edge_id, frm, to, lanes, speed, _length in rows:
        edge = net.getEdge(edge_id)
        print(f"| {edge_id} | {frm} | {to} | {lanes} | {speed} | {edge.getLength():.3f} "
              f"| {len(edge.getShape())} |")
    for route_id, edges in route_map.items():
        lane = DESIRED_LANE if route_id == "main" else 0
        print(f"route {route_id}: {sumo_route_length(net, edges, lane):.3f} m "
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
    run_netconvert()
    write_routes(route_map)
    write_traffic(route_map)
    write_sumocfg()
    write_desired_path(route_map, edges)
    print_summary(main_line, nodes, ramp, rows, route_map)


if __name__ == "__main__":
    main()
