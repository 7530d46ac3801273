"""latcosim.controllers.base: the feedback law with one derivative gain zero, the feedforward gain's
shape, and the gains as the kernels take them.

References: ``-(k_elat e_lat + k_theta e_heading + k_elat_dot e_lat_dot + k_theta_dot
e_heading_dot)`` with the numbers of each case written out; a zero gain's rate may be
undefined (NaN: a law that does not estimate it), its term is then skipped, not NaN.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim.controllers.base import feedback, feedforward, kernel_gains
from latcosim.controllers.gains import ControllerGains
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()


@pytest.mark.parametrize("k_d, rates, expected", [
    # only k_elat_dot: the heading rate is NaN and skipped
    ((0.5, 0.0), (0.4, math.nan), -(0.1 * 0.3 + 0.9 * -0.02 + 0.5 * 0.4)),
    # only k_theta_dot: the lateral rate is NaN and skipped
    ((0.0, 0.2), (math.nan, 0.05), -(0.1 * 0.3 + 0.9 * -0.02 + 0.2 * 0.05)),
    # both
    ((0.5, 0.2), (0.4, 0.05), -(0.1 * 0.3 + 0.9 * -0.02 + 0.5 * 0.4 + 0.2 * 0.05)),
])
def test_feedback_with_each_derivative_gain_alone(k_d, rates, expected):
    gains = ControllerGains(k_p=(0.1, 0.9), k_d=k_d)
    value = feedback(gains, np.array([0.3]), np.array([-0.02]), np.array([rates[0]]),
                     np.array([rates[1]]))
    assert value[0] == pytest.approx(expected, rel=1e-12)


def test_a_configured_feedforward_gain_has_one_value_per_vehicle():
    vx = np.array([5.0, 10.0, 20.0])
    k_ff = feedforward(ControllerGains(k_ff=1.2), P, vx)
    assert k_ff.shape == (3,)
    np.testing.assert_array_equal(k_ff, 1.2)


def test_the_kernels_take_the_gains_as_floats_in_the_documented_order():
    """``k_p[0], k_p[1], k_d[0], k_d[1], k_lp..., k_ld...`` as float64, also for integer
    gains from a TOML file (an integer array would compile the kernels a second time)."""
    gains = ControllerGains(output="e", k_p=(1, 2), k_d=(3, 4), k_lp=(5, 6), k_ld=(7, 8))
    row = kernel_gains(gains)
    assert row.dtype == np.float64
    assert row.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
