"""The vehicle parameters' documented ranges (``BicycleParameters``' docstring): every bound
is inclusive and holds exactly (the bound itself is accepted, the next float beyond it is
rejected), and each rejection names its key, its range and the value; the model / tyres /
friction rules name the key and the fix. No SUMO, no stepping."""

from __future__ import annotations

import math
import re

import pytest

from latcosim.ranges import check_range
from latcosim.vehicle.bicycle import BicycleParameters

# The docstring's ranges: key, low, high, how the message prints them. A body long enough
# for any front axle distance and overhang, so only the key under test can be out of range.
RANGES = [
    ("mass", 1.0, 1e5, "1", "100000"),
    ("yaw_inertia", 1.0, 1e6, "1", "1e+06"),
    ("cornering_front", 100.0, 1e7, "100", "1e+07"),
    ("cornering_rear", 100.0, 1e7, "100", "1e+07"),
    ("cg_to_front_axle", 0.05, 10.0, "0.05", "10"),
    ("cg_to_rear_axle", 0.05, 10.0, "0.05", "10"),
    ("length", 0.5, 30.0, "0.5", "30"),
    ("width", 0.3, 5.0, "0.3", "5"),
]


def vehicle(**values) -> BicycleParameters:
    """A valid vehicle but for ``values``: 30 m long, so that the front axle and overhang
    always fit (a short body gets a short front axle and no overhang)."""
    body = {"length": 30.0}
    if values.get("length", 30.0) < 2.0:
        body.update(cg_to_front_axle=0.3, front_overhang=0.2)
    return BicycleParameters(**{**body, **values})


@pytest.mark.parametrize(("name", "low", "high", "low_text", "high_text"), RANGES)
def test_each_range_is_inclusive_at_both_ends(name, low, high, low_text, high_text):
    assert getattr(vehicle(**{name: low}), name) == low
    assert getattr(vehicle(**{name: high}), name) == high
    for outside in (math.nextafter(low, 0.0), math.nextafter(high, math.inf), high + 0.5):
        message = f"vehicle.{name} must be in [{low_text}, {high_text}], got {outside!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
            vehicle(**{name: outside})


def test_the_shortest_body_has_room_for_its_front_axle_and_overhang():
    # 0.3 + 0.2 = 0.5 exactly: the shortest length with the front axle and overhang inside.
    assert vehicle(length=0.5).cg_to_front_bumper == pytest.approx(0.5)
    assert vehicle(length=1.0).length == 1.0


def test_front_overhang_range_is_in_metres():
    assert vehicle(front_overhang=5.0).cg_to_front_bumper == pytest.approx(1.2682 + 5.0)
    for outside in (math.nextafter(5.0, math.inf), 5.5):
        message = f"vehicle.front_overhang must be in [0, 5] m, got {outside!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
            vehicle(front_overhang=outside)


def test_max_steer_is_a_road_wheel_angle_below_1_2_rad():
    assert vehicle(max_steer=0.01).max_steer == 0.01
    assert vehicle(max_steer=math.nextafter(1.2, 0.0)).max_steer < 1.2
    for outside in (1.2, 1.5):
        message = (f"vehicle.max_steer is a road-wheel angle in rad, below 1.2 (69 degrees), "
                   f"got {outside}")
        with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
            vehicle(max_steer=outside)
    # the range printed is the one accepted: 1.2 itself is refused, so the bracket is open
    with pytest.raises(ValueError, match=r"^vehicle\.max_steer must be in \[0\.01, 1\.2\) rad, "
                                         r"got 0\.0099$"):
        vehicle(max_steer=0.0099)


def test_a_range_open_at_the_top_refuses_its_bound_and_says_so():
    check_range("x", math.nextafter(1.2, 0.0), 0.01, 1.2, high_open=True)
    check_range("x", 1.2, 0.01, 1.2)
    with pytest.raises(ValueError, match=r"^x must be in \(0, 1\.2\) m, got 1\.2$"):
        check_range("x", 1.2, 0.0, 1.2, "m", low_open=True, high_open=True)
    with pytest.raises(ValueError, match=r"^x must be in \(0, 1\.2\) m, got 0\.0$"):
        check_range("x", 0.0, 0.0, 1.2, "m", low_open=True, high_open=True)


def test_unknown_model_and_tyres_are_named_with_the_choices():
    with pytest.raises(ValueError, match=re.escape(
            "vehicle.tyres must be one of ('linear', 'fiala'), got 'pacejka'")):
        vehicle(tyres="pacejka")
    with pytest.raises(ValueError, match=re.escape(
            "vehicle.model must be one of ('dynamic', 'kinematic'), got 'unicycle'")):
        vehicle(model="unicycle")


def test_fiala_tyres_need_a_friction_coefficient():
    message = ("vehicle.tyres = 'fiala' needs vehicle.friction (e.g. 0.9 on dry asphalt, "
               "0.5 on a wet road)")
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        vehicle(tyres="fiala")
    assert vehicle(tyres="fiala", friction=0.9).friction == 0.9


def test_the_kinematic_model_has_no_tyres():
    message = "vehicle.model = 'kinematic' has no tyres: drop vehicle.tyres"
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        vehicle(model="kinematic", tyres="fiala", friction=0.9)
    # Linear tyres (the default) are accepted with it, with or without a friction (for the
    # tyre usage of the log).
    assert vehicle(model="kinematic").model == "kinematic"
    assert vehicle(model="kinematic", friction=0.5).friction == 0.5


@pytest.mark.parametrize("friction", [0.0, -0.1, math.nextafter(2.0, math.inf), math.nan,
                                      math.inf])
def test_friction_is_in_the_half_open_interval_zero_to_two(friction):
    message = f"vehicle.friction must be in (0, 2], got {friction}"
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        vehicle(friction=friction)


def test_friction_limits():
    assert vehicle(friction=2.0).friction == 2.0
    assert vehicle(friction=1e-6).friction == 1e-6
