"""Build the closed two-lane test circuit ``test_track`` for SUMO.

The track mimics the test circuit of the paper "Lateral String Stability for
Vehicle Platoons": a counter-clockwise loop whose desired path (driven by a
platoon at 10 m/s) contains four lane changes per lap and absolute turning
radii from 7.4 m (left lane of a 9 m hairpin) up to 2.9e4 m ("straights").

The road centre line is a chain of circular arcs.  "Straights" are arcs with
radius 2.9e4 m (turning left, i.e. in the direction of the loop), so the
smallest curvature on the track is 1/2.9e4 1/m.  The lengths of two straights
(segments ``s_east`` and ``s_back``) are solved so that the loop closes exactly
in position; the angle of curve ``c_turn2`` is reduced by the small turning of
all the near-straight arcs so that the total turning is exactly 2*pi.

Run (from anywhere)::

    python sumo_nets/test_track/build.py

Outputs (next to this script, written through ``sumo_nets/builder.py``):
test_track.nod.xml, test_track.edg.xml, test_track.net.xml, test_track.rou.xml,
desired_path.toml.
"""

import itertools
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the repository root, for sumo_nets.builder
from sumo_nets import builder

NAME = "test_track"

# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------
R_STRAIGHT = 2.9e4  # [m] radius of the near-straight arcs ("straights")
LANE_WIDTH = 3.2  # [m]
NUM_LANES = 2
SPEED = 13.89  # [m/s] lane speed limit
SAGITTA = 0.005  # [m] max. distance between an arc and the chords of its shape
DS_MAX = 20.0  # [m] max. shape sampling distance

# Segments of the road centre line, traversed counter-clockwise from the
# start/finish line.  Each is (name, kind, radius [m], direction, size) with
#   kind "straight": radius R_STRAIGHT turning left, size = length [m]
#                    (None -> solved for position closure)
#   kind "arc":      direction +1 = left, -1 = right, size = angle [deg]
#                    (the angle of the arc named in HEADING_ARC is corrected so
#                    that the total turning is exactly 360 deg)
SEGMENTS = [
    ("s_start", "straight", R_STRAIGHT, +1, 180.0),
    ("c_turn1", "arc", 40.0, +1, 90.0),
    ("s_east", "straight", R_STRAIGHT, +1, None),
    ("c_turn2", "arc", 25.0, +1, 100.0),
    ("s_back", "straight", R_STRAIGHT, +1, None),
    ("c_sbend_left", "arc", 150.0, +1, 40.0),
    ("s_sbend", "straight", R_STRAIGHT, +1, 25.0),
    ("c_sbend_right", "arc", 30.0, -1, 50.0),
    ("s_approach", "straight", R_STRAIGHT, +1, 150.0),
    ("c_hairpin", "arc", 9.0, +1, 180.0),
    ("s_main", "straight", R_STRAIGHT, +1, 350.0),
]
SOLVED_STRAIGHTS = ("s_east", "s_back")
HEADING_ARC = "c_turn2"

# Nodes (junctions): (node id, segment name, distance into the segment [m]).
# A negative distance counts from the end of the segment, "mid" is the middle.
# All nodes lie inside straights with >= 15 m straight on both sides.  The
# first node is the start/finish line at the beginning of s_start.
NODES = [
    ("start", "s_start", 0.0),
    ("n_turn1", "s_start", 120.0),
    ("n_east", "s_east", "mid"),
    ("n_back", "s_back", 30.0),
    ("n_sbend", "s_back", -40.0),
    ("n_approach", "s_approach", 30.0),
    ("n_hairpin", "s_approach", -30.0),
    ("n_main", "s_main", 20.0),
]
# Edge names, edge i goes from NODES[i] to NODES[i+1] (the last one back to
# the start node).
EDGES = [
    "start_straight",
    "turn_1",
    "turn_2",
    "back_straight",
    "s_bend",
    "hairpin_approach",
    "hairpin",
    "main_straight",
]
# Lane changes of the desired path: (edge, pos [m], length [m], to_lane).
LANE_CHANGES = [
    ("start_straight", 60.0, 55.0, 1),
    ("back_straight", 30.0, 55.0, 0),
    ("hairpin_approach", 20.0, 55.0, 1),
    ("main_straight", 10.0, 55.0, 0),
]
START_LANE = 0

NETCONVERT_OPTIONS = builder.netconvert_options(
    LANE_WIDTH, corner_detail=0, extra=["--default.spreadtype=center"])


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------
def build_segments(solved_lengths):
    """Return the list of segment dicts for given lengths of the solved straights.

    solved_lengths: dict name -> length [m] of the SOLVED_STRAIGHTS.
    Each dict has name, kind, radius [m], curvature [1/m] (signed),
    length [m], angle [rad] (signed).  The angle of HEADING_ARC is corrected
    so that the sum of all signed angles is exactly 2*pi.
    """
    segs = []
    for name, kind, radius, direction, size in SEGMENTS:
        curvature = direction / radius
        if kind == "straight":
            length = solved_lengths[name] if size is None else size
        else:
            length = math.radians(size) * radius
        segs.append(
            {
                "name": name,
                "kind": kind,
                "radius": radius,
                "curvature": curvature,
                "length": length,
                "angle": curvature * length,
            }
        )
    rest = sum(s["angle"] for s in segs if s["name"] != HEADING_ARC)
    adj = next(s for s in segs if s["name"] == HEADING_ARC)
    adj["angle"] = 2.0 * math.pi - rest
    adj["length"] = adj["angle"] / adj["curvature"]
    return segs


def end_pose(segs):
    """Integrate the centre line from (0, 0, heading 0); return the end pose."""
    x, y, h = 0.0, 0.0, 0.0
    for s in segs:
        x, y, h = builder.arc_end(x, y, h, s["curvature"], s["length"])
    return x, y, h


def solve_closure(tol=1e-9):
    """Solve the lengths [m] of SOLVED_STRAIGHTS so that the loop closes.

    Newton iteration on the 2x2 system "end position = start position" with
    a finite-difference Jacobian (the problem is almost linear, the only
    non-linearity is the tiny turning of the near-straight arcs).
    Returns the segment list.
    """
    a, b = SOLVED_STRAIGHTS
    lengths = {a: 100.0, b: 100.0}
    for _ in range(50):
        x, y, _h = end_pose(build_segments(lengths))
        if math.hypot(x, y) < tol:
            break
        jac = []
        for name in (a, b):
            pert = dict(lengths)
            pert[name] += 1.0
            xp, yp, _ = end_pose(build_segments(pert))
            jac.append((xp - x, yp - y))
        (j11, j21), (j12, j22) = jac  # columns: d(x,y)/dLa, d(x,y)/dLb
        det = j11 * j22 - j12 * j21
        lengths[a] -= (j22 * x - j12 * y) / det
        lengths[b] -= (-j21 * x + j11 * y) / det
    else:
        raise RuntimeError("closure did not converge")
    return build_segments(lengths)


def pose_at(segs, s):
    """Centre-line pose (x, y, heading) at arc length s [m] from the start line."""
    x, y, h = 0.0, 0.0, 0.0
    for seg in segs:
        if s <= seg["length"]:
            return builder.arc_end(x, y, h, seg["curvature"], s)
        s -= seg["length"]
        x, y, h = builder.arc_end(x, y, h, seg["curvature"], seg["length"])
    return builder.arc_end(x, y, h, segs[-1]["curvature"], s)  # only rounding overshoot


def segment_starts(segs):
    """Cumulative arc length [m] at the start of each segment (plus lap end)."""
    out = [0.0]
    for seg in segs:
        out.append(out[-1] + seg["length"])
    return out


def node_stations(segs):
    """Arc length [m] of every node (same order as NODES)."""
    starts = segment_starts(segs)
    index = {seg["name"]: i for i, seg in enumerate(segs)}
    stations = []
    for node_id, seg_name, dist in NODES:
        i = index[seg_name]
        seg = segs[i]
        if seg["kind"] != "straight":
            raise ValueError(f"node {node_id} is not on a straight")
        d = seg["length"] / 2 if dist == "mid" else (dist if dist >= 0 else seg["length"] + dist)
        stations.append(starts[i] + d)
        if min(straight_clearance(segs, stations[-1])) < 15.0:
            raise ValueError(f"node {node_id} closer than 15 m to a curve")
    return stations


def sample_stations(segs, s0, s1):
    """Arc lengths [m] of the shape points between s0 and s1 (both included).

    Every segment boundary is a shape point; inside a segment the points are
    equally spaced, with chords that stay within SAGITTA of the arc
    (spacing sqrt(8 R SAGITTA), at most DS_MAX). Few shape points keep SUMO's
    moveToXY fast: its cost grows with the number of lane-shape points nearby.
    """
    starts = segment_starts(segs)
    out = [s0]
    for seg, a, b in zip(segs, starts[:-1], starts[1:]):
        lo, hi = max(a, s0), min(b, s1)
        if hi - lo <= 1e-9:
            continue
        ds = min(DS_MAX, math.sqrt(8.0 * seg["radius"] * SAGITTA))
        n = max(1, math.ceil((hi - lo) / ds - 1e-9))
        out.extend(lo + (hi - lo) * k / n for k in range(1, n + 1))
    return out


def straight_clearance(segs, s):
    """Distances [m] (behind, ahead) from station s [m] to the nearest curve."""
    starts = segment_starts(segs)
    lap = starts[-1]
    curves = [
        (a, b) for seg, a, b in zip(segs, starts[:-1], starts[1:]) if seg["kind"] != "straight"
    ]
    behind = min((s - b) % lap for _a, b in curves)
    ahead = min((a - s) % lap for a, _b in curves)
    return behind, ahead


def offset_length(segs, offset):
    """Length [m] of the curve at constant lateral ``offset`` [m] (left > 0)."""
    return sum(seg["length"] * (1.0 - seg["curvature"] * offset) for seg in segs)


def edge_starts(segs):
    """Dict edge id -> station [m] of its start node."""
    return dict(zip(EDGES, node_stations(segs)))


def desired_offset(edge_start, s):
    """Lateral offset [m] (left > 0) of the desired path at station s [m].

    Lane 0 is at -LANE_WIDTH/2, lane 1 at +LANE_WIDTH/2.  Lane changes follow
    a cosine profile; this is only used for the length statistics printed by
    this script (the consumer of desired_path.toml may use another profile).
    """
    lane = START_LANE
    for edge, pos, length, to_lane in LANE_CHANGES:
        a = edge_start[edge] + pos
        if s < a:
            break
        if s < a + length:
            u = 0.5 - 0.5 * math.cos(math.pi * (s - a) / length)
            return (lane + u * (to_lane - lane) - 0.5) * LANE_WIDTH
        lane = to_lane
    return (lane - 0.5) * LANE_WIDTH


def desired_path_stats(segs, ds=0.05):
    """Statistics of the desired path.

    Returns a dict with
      length:     lap length [m] of the desired path (polyline sampled every
                  ds [m], cosine lane-change profile),
      r_min/r_max: min/max |turning radius| [m] outside the lane changes
                  (radius of the occupied lane on each segment),
      r_min_lc:   min |radius| [m] inside a lane change (cosine profile on a
                  straight, approximately R = 2 L^2 / (pi^2 w)).
    """
    starts = segment_starts(segs)
    edge_start = edge_starts(segs)
    radii = []
    for seg, a, b in zip(segs, starts[:-1], starts[1:]):
        for s in (a + 1e-6, 0.5 * (a + b), b - 1e-6):
            d = desired_offset(edge_start, s)
            if abs(abs(d) - LANE_WIDTH / 2) < 1e-9:  # on a lane centre
                radii.append(abs(1.0 / seg["curvature"] - d))
    n = math.ceil(starts[-1] / ds)
    pts = []
    for k in range(n + 1):
        s = starts[-1] * k / n
        x, y, h = pose_at(segs, s)
        d = desired_offset(edge_start, s)
        pts.append((x - d * math.sin(h), y + d * math.cos(h)))
    length = sum(math.dist(p, q) for p, q in itertools.pairwise(pts))
    k_lc = max(0.5 * LANE_WIDTH * (math.pi / lc[2]) ** 2 for lc in LANE_CHANGES)
    return {"length": length, "r_min": min(radii), "r_max": max(radii), "r_min_lc": 1.0 / k_lc}


# ---------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------
def write_plain_xml(segs):
    """Write NAME.nod.xml and NAME.edg.xml; return list of (edge, from, to, s0, s1)."""
    stations = node_stations(segs)
    lap = segment_starts(segs)[-1]
    nodes_xml = []
    for (node_id, _seg, _d), s in zip(NODES, stations):
        x, y, _h = pose_at(segs, s)
        nodes_xml.append(builder.node(node_id, x, y, "priority"))
    builder.write_xml(HERE / f"{NAME}.nod.xml", "nodes", nodes_xml)

    edges = []
    edges_xml = []
    for i, edge_id in enumerate(EDGES):
        s0 = stations[i]
        s1 = stations[i + 1] if i + 1 < len(stations) else lap
        frm, to = NODES[i][0], NODES[(i + 1) % len(NODES)][0]
        pts = [pose_at(segs, s)[:2] for s in sample_stations(segs, s0, s1)]
        if i + 1 == len(stations):  # snap the lap end onto the start node
            pts[-1] = pose_at(segs, 0.0)[:2]
        edges_xml.append(builder.edge(edge_id, frm, to, 1, NUM_LANES, SPEED, LANE_WIDTH, pts,
                                      spreadType="center"))
        edges.append((edge_id, frm, to, s0, s1))
    builder.write_xml(HERE / f"{NAME}.edg.xml", "edges", edges_xml)
    return edges


def write_desired_path():
    """Write desired_path.toml (route, start lane, lane changes)."""
    comment = [
        "# Desired path of the platoon on test_track (generated by build.py).",
        "#",
        "# route:        edges of one lap, starting at the start/finish line",
        "#               (node 'start'); the route can be repeated for more laps.",
        "# lane:         lane index at the start of the lap (0 = right, 1 = left;",
        "#               lanes are 3.2 m wide, lane centres 1.6 m right/left of",
        "#               the road centre line).",
        "# lane_changes: in driving order; each change starts at 'pos' [m] along",
        "#               'edge' (SUMO lane position, measured from the edge's start",
        "#               node) and moves the path laterally to lane 'to_lane' over",
        "#               'length' [m] of travelled distance.  All changes lie on",
        "#               straights (radius 2.9e4 m).  The path is on lane 1 through",
        "#               the 9 m hairpin (lane-1 radius 7.4 m) and on lane 0 at the",
        "#               start and end of the lap.",
    ]
    builder.write_desired_path(HERE, comment, EDGES, START_LANE, LANE_CHANGES)


def check_lane_changes(segs):
    """Check that every lane change lies inside its edge and on a straight."""
    starts = segment_starts(segs)
    stations = node_stations(segs) + [starts[-1]]
    edge_start = edge_starts(segs)
    for edge, pos, length, _to in LANE_CHANGES:
        i = EDGES.index(edge)
        a, b = edge_start[edge] + pos, edge_start[edge] + pos + length
        if pos < 0 or b > stations[i + 1]:
            raise ValueError(f"lane change on {edge} does not fit into the edge")
        for seg, sa, sb in zip(segs, starts[:-1], starts[1:]):
            if sa < b and sb > a and seg["kind"] != "straight":
                raise ValueError(f"lane change on {edge} overlaps curve {seg['name']}")


def print_summary(segs, edges):
    """Print closure error, segment/edge tables (Markdown) and lap lengths."""
    x, y, h = end_pose(segs)
    print(f"closure error: position {math.hypot(x, y):.3e} m, heading {h - 2 * math.pi:.3e} rad")
    print("\n| segment | type | radius [m] | angle [deg] | length [m] |")
    print("|---|---|---:|---:|---:|")
    for seg in segs:
        r = math.copysign(seg["radius"], seg["curvature"])
        print(
            f"| {seg['name']} | {seg['kind']} | {r:.1f} | {math.degrees(seg['angle']):.4f} "
            f"| {seg['length']:.3f} |"
        )
    print("\n| edge | from | to | centre-line length [m] |")
    print("|---|---|---|---:|")
    for edge, frm, to, s0, s1 in edges:
        print(f"| {edge} | {frm} | {to} | {s1 - s0:.3f} |")
    half = LANE_WIDTH / 2
    print(
        f"\nlap length: centre line {offset_length(segs, 0):.3f} m, "
        f"lane 0 {offset_length(segs, -half):.3f} m, lane 1 {offset_length(segs, half):.3f} m"
    )
    st = desired_path_stats(segs)
    print(
        f"desired path: length {st['length']:.3f} m, |R| {st['r_min']:.2f} .. {st['r_max']:.1f} m "
        f"outside lane changes (min |R| in a lane change {st['r_min_lc']:.1f} m, cosine profile)"
    )


def main():
    """Build all files of the test track."""
    segs = solve_closure()
    check_lane_changes(segs)
    edges = write_plain_xml(segs)
    builder.run_netconvert(HERE, NAME, NETCONVERT_OPTIONS, connections=False)
    builder.write_routes(HERE, NAME, SPEED, {"lap": EDGES})
    write_desired_path()
    print_summary(segs, edges)


if __name__ == "__main__":
    main()
