"""Loops in latcosim.road.geometry: a closed polyline given without its closing vertex is
closed whatever its shape, and local smoothing lengths work across the join of a loop.

Closed forms used: the perimeter of a polygon (the smoothed loop is shorter by the corners it
rounds, under a metre per corner for the default smoothing length of 1 m), the direction of
each straight edge, one full turn per lap (its sign that of the polygon's shoelace area), and
a regular polygon of radius R smoothed over more than its side length has curvature 1/R.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.road.geometry import fit_spline, resample_for_fit, sample_spline, smooth_curve

# Polygons whose first and last vertices are on one axis-parallel line (the closing edge is
# horizontal or vertical), starting with an axis-parallel edge, or whose closing edge meets
# the first or last vertices in x or y: the check that closes the loop compares exactly the
# coordinates these share, so it must use the first and the last vertex and nothing else.
POLYGONS = {
    "rectangle about the y axis": ([-20.0, -20.0, 20.0, 20.0], [0.0, 20.0, 20.0, 0.0]),
    "rectangle starting upwards": ([0.0, 0.0, 40.0, 40.0], [0.0, 20.0, 20.0, 0.0]),
    "trapezoid, last-but-one above the start": ([0.0, -20.0, -20.0, 0.0, 20.0],
                                                [0.0, 0.0, 20.0, 20.0, 0.0]),
    "triangle, base split under the apex": ([0.0, 20.0, 40.0, 20.0], [0.0, 20.0, 0.0, 0.0]),
    "rectangle about the x axis": ([0.0, 20.0, 20.0, 0.0], [-20.0, -20.0, 20.0, 20.0]),
    "rectangle starting eastwards": ([0.0, 20.0, 20.0, 0.0], [0.0, 0.0, 40.0, 40.0]),
    "trapezoid, last-but-one beside the start": ([0.0, 0.0, 20.0, 20.0, 0.0],
                                                 [0.0, -20.0, -20.0, 0.0, 20.0]),
    "triangle, side split beside the apex": ([0.0, 20.0, 0.0, 0.0], [0.0, 20.0, 40.0, 20.0]),
}


def _closed(x, y):
    return np.append(x, x[0]), np.append(y, y[0])


def _shoelace_area(x, y):
    """Signed area of the polygon [m^2], positive counter-clockwise."""
    xc, yc = _closed(x, y)
    return 0.5 * np.sum(xc[:-1] * yc[1:] - xc[1:] * yc[:-1])


def _total_turn(heading):
    """Heading change over a lap [rad], from sample to sample and across the join."""
    steps = np.diff(np.append(heading, heading[0]))
    return np.sum((steps + np.pi) % (2.0 * np.pi) - np.pi)


@pytest.mark.parametrize("name", list(POLYGONS))
def test_a_loop_without_its_closing_vertex_is_closed(name):
    """The loop is closed through its closing edge: the last sample is one sample spacing
    from the first, the lap is the perimeter less the rounded corners, one full turn in the
    polygon's sense, the middle of every edge on it and heading along it."""
    x, y = (np.array(v) for v in POLYGONS[name])
    c = smooth_curve(x, y, closed=True)
    spacing = c.l[1] - c.l[0]
    gap = np.hypot(c.x[0] - c.x[-1], c.y[0] - c.y[-1])
    assert gap == pytest.approx(spacing, rel=0.05)
    xc, yc = _closed(x, y)
    edges = np.hypot(np.diff(xc), np.diff(yc))
    direction = np.arctan2(np.diff(yc), np.diff(xc))
    corners = np.count_nonzero(np.abs(np.angle(np.exp(1j * np.diff(np.append(direction,
                                                                              direction[0])))))
                               > 1e-9)
    lap = c.length + spacing
    assert 0.0 < edges.sum() - lap < 1.0 * corners
    assert _total_turn(c.heading) == pytest.approx(np.sign(_shoelace_area(x, y)) * 2 * np.pi,
                                                   abs=1e-6)
    # The middle of each edge (10 m or more from its corners, where the smoothing has died
    # out): the closest sample lies on the edge and heads along it.
    for k in range(len(x)):
        mx, my = 0.5 * (xc[k] + xc[k + 1]), 0.5 * (yc[k] + yc[k + 1])
        i = np.argmin(np.hypot(c.x - mx, c.y - my))
        assert np.hypot(c.x[i] - mx, c.y[i] - my) < 0.6 * spacing
        assert np.angle(np.exp(1j * (c.heading[i] - direction[k]))) == pytest.approx(0.0,
                                                                                   abs=0.01)


@pytest.mark.parametrize("name", list(POLYGONS))
def test_repeating_the_closing_vertex_changes_nothing(name):
    """The same loop with its first vertex repeated at the end gives the same curve."""
    x, y = (np.array(v) for v in POLYGONS[name])
    a = smooth_curve(x, y, closed=True)
    b = smooth_curve(*_closed(x, y), closed=True)
    assert len(a.l) == len(b.l)
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    np.testing.assert_allclose(a.y, b.y, atol=1e-9)
    np.testing.assert_allclose(a.curvature, b.curvature, atol=1e-9)


def test_local_smoothing_lengths_on_a_loop():
    """A 36-gon of radius 50 m (sides of 8.7 m) smoothed over 6 m on its upper half and
    1.5 m on its lower half: the upper half has curvature 1/R without bumps (as a uniform
    6 m would give), the lower half keeps the bumps of 1.5 m smoothing at its kinks (peaks
    about 2/R), and the lap still turns once (mean curvature 2 pi / lap)."""
    radius = 50.0
    angle = np.linspace(0.0, 2.0 * np.pi, 36, endpoint=False) + np.radians(5.0)
    chord = resample_for_fit(radius * np.cos(angle), radius * np.sin(angle), True)
    lengths = np.where(chord.y > 0.0, 6.0, 1.5)
    c = sample_spline(fit_spline(chord, lengths), chord, 0.2)
    polar = np.arctan2(c.y, c.x)
    upper = (polar > 0.5) & (polar < np.pi - 0.5)
    lower = (polar < -0.5) & (polar > -np.pi + 0.5)
    assert np.max(np.abs(c.curvature[upper] * radius - 1.0)) < 0.03
    assert np.max(c.curvature[lower] * radius) > 1.5
    lap = c.length + (c.l[1] - c.l[0])
    assert np.mean(c.curvature) == pytest.approx(2.0 * np.pi / lap, rel=1e-4)
    assert _total_turn(c.heading) == pytest.approx(2.0 * np.pi, abs=1e-6)


def test_a_symmetric_loop_with_symmetric_smoothing_lengths_is_smoothed_symmetrically():
    """The 36-gon starting at its top vertex is symmetric about the y axis, and so are its
    fit samples and the lengths (6 m above y = 0.25 m, 1.5 m below): the smoothed loop is
    its own mirror image, sample l of it mirroring sample lap - l, to rounding. (A smoothing
    length applied one sample off along the loop would turn the change of length, and the
    curve, asymmetric by centimetres.)"""
    radius = 50.0
    angle = np.radians(90.0 + 10.0 * np.arange(36))
    chord = resample_for_fit(radius * np.cos(angle), radius * np.sin(angle), True)
    np.testing.assert_allclose(chord.x, -chord.x[::-1], atol=1e-9)
    np.testing.assert_allclose(chord.y, chord.y[::-1], atol=1e-9)
    lengths = np.where(chord.y > 0.25, 6.0, 1.5)
    c = sample_spline(fit_spline(chord, lengths), chord, 0.2)
    mirror = (len(c.l) - np.arange(len(c.l))) % len(c.l)
    np.testing.assert_allclose(c.x, -c.x[mirror], atol=1e-6)
    np.testing.assert_allclose(c.y, c.y[mirror], atol=1e-6)
    np.testing.assert_allclose(c.curvature, c.curvature[mirror], atol=1e-6)
    assert np.max(np.abs(c.curvature[c.y > 25.0] * radius - 1.0)) < 0.03
