"""The RK4 sub-step count of the bicycle step: the fewest sub-steps ``n`` with
``|lambda| dt / n <= 0.5`` for the faster of the two tyre modes of the linear model, whose
rates are the diagonal of its state matrix (``d vy / d vy = -(Cf + Cr) / (m vx)``,
``d r / d r = -(a^2 Cf + b^2 Cr) / (Iz vx)``), at the slowest vehicle's speed, floored at
1 m/s. Two vehicles make each mode the faster one in turn (the paper's vehicle has the two
within 2 % of each other)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim.vehicle import bicycle as vehicle
from latcosim.vehicle.bicycle import BicycleParameters

# Iz = 1000 kg m^2: the yaw mode (1599 / vx) is 3.9 times the lateral one (412 / vx).
YAW_FAST = BicycleParameters(yaw_inertia=1000.0)
# Iz = 20000 kg m^2: the lateral mode (412 / vx) is 5.2 times the yaw one (80 / vx).
LATERAL_FAST = BicycleParameters(yaw_inertia=20000.0)


def fewest_substeps(slowest: float, dt: float, p: BicycleParameters) -> int:
    v = max(slowest, 1.0)
    lateral = (p.cornering_front + p.cornering_rear) / (p.mass * v)
    yaw = (p.cg_to_front_axle**2 * p.cornering_front
           + p.cg_to_rear_axle**2 * p.cornering_rear) / (p.yaw_inertia * v)
    return max(1, math.ceil(max(lateral, yaw) * dt / 0.5))


@pytest.mark.parametrize("p", [YAW_FAST, LATERAL_FAST], ids=["yaw_fast", "lateral_fast"])
@pytest.mark.parametrize("dt", [0.01, 0.05, 0.2])
def test_substeps_are_the_fewest_for_the_faster_tyre_mode(p, dt):
    for speeds in ([0.3, 4.0], [1.0], [5.0, 2.5, 9.0], [30.0, 40.0], [80.0]):
        vx = np.array(speeds)
        n = vehicle.substeps(vx, dt, p)
        assert n == fewest_substeps(min(speeds), dt, p), speeds
        a, b = p.cg_to_front_axle, p.cg_to_rear_axle
        v = max(min(speeds), 1.0)
        for rate in ((p.cornering_front + p.cornering_rear) / (p.mass * v),
                     (a * a * p.cornering_front + b * b * p.cornering_rear)
                     / (p.yaw_inertia * v)):
            assert rate * dt / n <= 0.5


def test_the_faster_mode_sets_the_count():
    """At 1 m/s and dt = 0.1 s: the yaw mode of YAW_FAST needs ceil(1599 * 0.2) = 320
    sub-steps, where its lateral mode alone would need 83; LATERAL_FAST needs the lateral
    mode's 83, where its yaw mode alone would need 17."""
    assert vehicle.substeps(np.array([1.0]), 0.1, YAW_FAST) == 320
    assert vehicle.substeps(np.array([1.0]), 0.1, LATERAL_FAST) == 83
    # Slower than 1 m/s counts as 1 m/s (the slips' speed floor), and a fast step needs 1.
    assert vehicle.substeps(np.array([0.1]), 0.1, YAW_FAST) == 320
    assert vehicle.substeps(np.array([300.0]), 0.0001, LATERAL_FAST) == 1
