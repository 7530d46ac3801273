"""Tests of latcosim.vehicle.tracking: the error rates of a rigid body against a curve.

Reference: a body moving in the plane with body velocities (vx, vy) and yaw rate r against a
circle of radius R about the origin, driven counter-clockwise (curvature 1/R) or clockwise
(-1/R), or a straight line. Its errors are computed from the pose by plane geometry
(e_lat = R - |p| for the counter-clockwise circle, path heading = polar angle + pi/2,
l = R * polar angle) and differentiated by central differences of the exact motion; the
rates must equal error_rates'.
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.vehicle.tracking import ErrorRates, error_rates


def pose_at(t, x0, y0, psi0, vx, vy, r):
    """Exact pose of a body with constant body velocities and yaw rate after t."""
    if r == 0.0:
        c, s = np.cos(psi0), np.sin(psi0)
        return x0 + t * (vx * c - vy * s), y0 + t * (vx * s + vy * c), psi0
    psi = psi0 + r * t
    # integral of R(psi) (vx, vy) dt
    x = x0 + (vx * (np.sin(psi) - np.sin(psi0)) + vy * (np.cos(psi) - np.cos(psi0))) / r
    y = y0 + (-vx * (np.cos(psi) - np.cos(psi0)) + vy * (np.sin(psi) - np.sin(psi0))) / r
    return x, y, psi


def circle_errors(x, y, psi, radius, direction):
    """(e_lat, e_heading, l) against a circle about the origin, direction +1 counter-clockwise,
    -1 clockwise (plane geometry only)."""
    polar = np.arctan2(y, x)
    distance = np.hypot(x, y)
    heading = polar + direction * np.pi / 2
    e_lat = direction * (radius - distance)  # left of the direction of travel is positive
    e_heading = np.angle(np.exp(1j * (psi - heading)))
    return e_lat, e_heading, direction * radius * polar


CASES = [  # radius, direction, e_lat, e_heading, vx, vy, r
    (20.0, +1, 5.0, 0.3, 12.0, 0.4, 0.5),
    (20.0, +1, -6.0, -0.4, 15.0, -0.7, 0.9),
    (35.0, -1, 4.0, 0.2, 10.0, 0.2, -0.2),
    (35.0, -1, -8.0, -0.5, 8.0, -0.3, 0.1),
    (1000.0, +1, 0.5, 0.01, 30.0, 0.1, 0.03),
]


@pytest.mark.parametrize(("radius", "direction", "e_lat", "e_heading", "vx", "vy", "r"), CASES)
def test_error_rates_equal_central_differences_against_a_circle(
        radius, direction, e_lat, e_heading, vx, vy, r):
    """Large offsets (|curvature e_lat| up to 0.3) and angles, so d l/dt differs from vx by
    tens of per cent: the terms 1 / (1 - curvature e_lat), the vy terms and curvature * dl/dt
    (not curvature * vx) all matter."""
    polar = 0.7
    distance = radius - direction * e_lat
    x, y = distance * np.cos(polar), distance * np.sin(polar)
    psi = polar + direction * np.pi / 2 + e_heading
    h = 1e-5
    before = circle_errors(*pose_at(-h, x, y, psi, vx, vy, r), radius, direction)
    after = circle_errors(*pose_at(h, x, y, psi, vx, vy, r), radius, direction)
    reference = [(b - a) / (2 * h) for a, b in zip(before, after)]
    now = circle_errors(x, y, psi, radius, direction)
    assert now[0] == pytest.approx(e_lat) and now[1] == pytest.approx(e_heading)
    rates = error_rates(np.array([e_lat]), np.array([e_heading]),
                        np.array([direction / radius]), np.array([vx]), np.array([vy]),
                        np.array([r]))
    np.testing.assert_allclose(rates.e_lat, reference[0], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(rates.e_heading, reference[1], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(rates.l, reference[2], rtol=1e-7, atol=1e-9)
    # Negative control: d l/dt differs from vx by far more than the tolerance.
    assert abs(reference[2] - vx) > 1e-4 * vx


def test_error_rates_on_a_straight_line():
    """Curvature 0: d e_lat/dt = vx sin + vy cos, d l/dt = vx cos - vy sin, d e_heading = r."""
    e_heading, vx, vy, r = 0.2, 14.0, 0.5, 0.05
    rates = error_rates(np.array([1.5]), np.array([e_heading]), np.zeros(1), np.array([vx]),
                        np.array([vy]), np.array([r]))
    h = 1e-5
    (x0, y0, _), (x1, y1, _) = (pose_at(s, 0.0, 1.5, e_heading, vx, vy, r) for s in (-h, h))
    np.testing.assert_allclose(rates.e_lat, (y1 - y0) / (2 * h), rtol=1e-8)
    np.testing.assert_allclose(rates.l, (x1 - x0) / (2 * h), rtol=1e-8)
    np.testing.assert_allclose(rates.e_heading, r, rtol=1e-15)


def test_rates_per_arc_length():
    rates = ErrorRates(e_lat=np.array([2.0, 1.0, 3.0]), e_heading=np.array([0.4, 0.1, 5.0]),
                       l=np.array([10.0, -4.0, 0.0]))
    per_l_lat, per_l_heading = rates.per_arc_length()
    np.testing.assert_array_equal(per_l_lat, [0.2, -0.25, 0.0])
    np.testing.assert_array_equal(per_l_heading, [0.04, -0.025, 0.0])
    # A point creeping at 1e-6 m/s or less counts as standing.
    creeping = ErrorRates(e_lat=np.array([1.0, 1.0]), e_heading=np.array([1.0, 1.0]),
                          l=np.array([1e-6, 2e-6]))
    np.testing.assert_array_equal(creeping.per_arc_length()[0], [0.0, 5e5])
