"""Real and realistic networks: an OSM-derived race track from the eclipse-sumo wheel, the
urban grid with a traffic light, and the geometry of every network the tests drive on."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.cosim import loop as cosim
from latcosim.road.network import read_network, route_polyline
from tests.integration.conftest import assert_roster, ids, paper_config


@pytest.fixture(scope="module")
def racing():
    """LFP and FF, 4 vehicles, one lap of the Spreewaldring (OSM, 2.55 km) at 10 m/s."""
    return {s: cosim.run(paper_config("racing_lfp", "platoon.vehicles=4",
                                      f"controller.strategy={s}"), progress=False)
            for s in ("lfp", "ff")}


def test_lfp_on_a_real_osm_track_is_bounded_and_string_stable(racing):
    result = racing["lfp"]
    assert_roster(result, ids(4))
    assert result.meta["window"]["end"] == pytest.approx(result.meta["path"]["length"])
    assert 2500.0 < result.meta["path"]["length"] < 2600.0
    errors = result.errors
    assert np.isfinite(errors[["e_lat", "e_heading", "steer"]].to_numpy()).all()
    assert errors["e_lat"].abs().max() < 0.5
    norms = result.summary["l2_e_lat"].to_numpy()
    assert np.all(np.diff(norms) < 0.0), norms
    assert result.meta["string_stable"]["e_lat"] is True
    assert result.meta["off_road"] == []


def test_ff_on_a_real_osm_track_is_not_string_stable(racing):
    result = racing["ff"]
    assert_roster(result, ids(4))
    summary = result.summary
    assert np.all(np.diff(summary["l2_e_lat"].to_numpy()) > 0.0)
    assert result.meta["string_stable"] == {"e_lat": False, "e": False}


@pytest.fixture(scope="module")
def urban():
    """LFP, 3 vehicles through the urban grid: SUMO stops them at red twice."""
    return cosim.run(paper_config("urban_lfp", "platoon.vehicles=3"), progress=False)


def test_platoon_stops_at_red_without_drift_and_recovers(urban):
    assert_roster(urban, ids(3))
    log = urban.trajectory
    assert np.isfinite(log[["x", "y", "heading", "steer", "e_lat", "e_heading"]].to_numpy()).all()
    for _, rows in log.groupby("vehicle"):
        standing = rows["speed"].to_numpy() < 1e-6
        assert standing.sum() > 1000  # more than 10 s at red
        # While standing, the pose does not move (no drift of the dynamics at vx = 0).
        x, y, heading = (rows[c].to_numpy() for c in ("x", "y", "heading"))
        moving = np.diff(np.flatnonzero(standing)) == 1
        still = np.flatnonzero(standing)[1:][moving]
        assert np.max(np.abs(np.diff(x)[still - 1])) < 1e-9
        assert np.max(np.abs(np.diff(y)[still - 1])) < 1e-9
        assert np.max(np.abs(np.diff(heading)[still - 1])) < 1e-12
        # Errors stay bounded through the turns, and recover after the tour's last turn.
        assert rows["e_lat"].abs().max() < 0.3
        assert rows["e_lat"].abs().iloc[-100:].max() < 0.05
    assert urban.meta["route_repairs"] == 0


@pytest.mark.parametrize("name", ["paper_lfp", "urban_lfp", "highway_lfp", "racing_lfp"])
def test_path_curvature_has_no_spike_beyond_the_polyline(name):
    """The smoothed curvature never exceeds what the raw lane polyline implies geometrically:
    the curvature of the circle through points 5 m apart along it (plus 10 % for the
    smoothing's overshoot at curvature steps)."""
    config = paper_config(name)
    road = config.road
    net = read_network(road.net)
    raw = route_polyline(net, list(road.route), road.lane, list(road.lane_changes))
    path = cosim.build_path(config)
    x, y = raw.x, raw.y
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
    grid = np.arange(5.0, s[-1] - 5.0, 0.5)
    points = [np.column_stack((np.interp(grid + d, s, x), np.interp(grid + d, s, y)))
              for d in (-5.0, 0.0, 5.0)]
    a, b, c = points
    ab, bc, ca = (np.linalg.norm(p - q, axis=1) for p, q in ((a, b), (b, c), (c, a)))
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    implied = 2.0 * np.abs(cross) / np.maximum(ab * bc * ca, 1e-9)
    smoothed = np.abs(path.curve.curvature)
    assert smoothed.max() <= 1.1 * implied.max(), (name, smoothed.max(), implied.max())
    assert np.isfinite(path.curve.curvature).all()
