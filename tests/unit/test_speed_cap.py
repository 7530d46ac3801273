"""The curvature speed cap (latcosim.cosim.speed_cap), without SUMO: the lateral-acceleration
bound, the preview deceleration, and what is sent to SUMO."""

from __future__ import annotations

import numpy as np
import pytest

from latcosim import kernels
from latcosim.cosim.speed_cap import CHANGE, SpeedCap, cap_profile

A_LAT, DECEL, H = 2.5, 2.0, 0.2


def straight_arc_straight(radius=10.0, before=200.0, arc=30.0, after=100.0):
    l = np.arange(0.0, before + arc + after, H)
    kappa = np.where((l >= before) & (l < before + arc), 1.0 / radius, 0.0)
    return l, kappa


def test_cap_keeps_lateral_acceleration_and_brakes_at_the_preview_deceleration():
    l, kappa = straight_arc_straight()
    cap = cap_profile(kappa, H, False, A_LAT, DECEL)
    # Never more than a_lat in the curve: v^2 |kappa| <= a_lat, equal on the arc.
    assert np.all(cap**2 * np.abs(kappa) <= A_LAT * (1 + 1e-12))
    on_arc = kappa > 0
    np.testing.assert_allclose(cap[on_arc], np.sqrt(A_LAT * 10.0))
    # Before the arc: the closed form sqrt(v_arc^2 + 2 d (distance to the arc)).
    before = (l < 200.0) & (l > 150.0)
    expected = np.sqrt(A_LAT * 10.0 + 2.0 * DECEL * (200.0 - l[before]))
    np.testing.assert_allclose(cap[before], expected, rtol=1e-9)
    # Braking along the profile never exceeds the preview deceleration: d(v^2)/dl >= -2 d.
    assert np.min(np.diff(cap**2) / H) >= -2.0 * DECEL * (1 + 1e-9)
    # After the arc the cap is lifted at once (SUMO's car-following accelerates).
    assert np.all(np.isinf(cap[l >= 230.0]) | (cap[l >= 230.0] > 30.0))


def test_closed_path_previews_the_next_lap():
    """On a circuit, the last samples of a lap see the first curve of the next one."""
    l = np.arange(0.0, 500.0, H)
    kappa = np.where(l < 20.0, 1.0 / 8.0, 0.0)
    cap = cap_profile(kappa, H, True, A_LAT, DECEL)
    assert cap[-1] == pytest.approx(np.sqrt(A_LAT * 8.0 + 2.0 * DECEL * H), rel=1e-6)
    open_cap = cap_profile(kappa, H, False, A_LAT, DECEL)
    assert open_cap[-1] > 30.0


class FakeSim:
    """Records setMaxSpeed calls (what latcosim.cosim.sumo.Simulation would send to SUMO)."""

    def __init__(self, own):
        self.own, self.calls = dict(own), []

    def max_speeds(self, ids):
        return np.array([self.own[i] for i in ids])

    def set_max_speeds(self, ids, speeds):
        self.calls.append(dict(zip(ids, np.asarray(speeds).tolist())))


def test_apply_sends_only_material_changes_and_restores_the_own_maximum():
    l, kappa = straight_arc_straight()
    cap = SpeedCap(l, cap_profile(kappa, H, False, A_LAT, DECEL))
    sim = FakeSim({"v1": 12.0, "v2": 12.0})
    # Far before the curve: nothing to send.
    out = cap.apply(sim, ["v1", "v2"], np.array([50.0, 30.0]))
    np.testing.assert_array_equal(out, [12.0, 12.0])
    assert sim.calls == []
    # v1 enters the preview zone: its cap is sent, v2's not.
    out = cap.apply(sim, ["v1", "v2"], np.array([190.0, 170.0]))
    assert list(sim.calls[-1]) == ["v1"]
    assert sim.calls[-1]["v1"] == pytest.approx(np.sqrt(25.0 + 2 * DECEL * 10.0))
    # A move of less than CHANGE is not sent again.
    calls = len(sim.calls)
    step = CHANGE / 4 / (DECEL / out[0])  # dl that changes v1's cap by CHANGE / 4
    cap.apply(sim, ["v1", "v2"], np.array([190.0 + step, 170.0]))
    assert len(sim.calls) == calls
    # After the curve v1 gets its own 12 m/s back exactly.
    cap.apply(sim, ["v1", "v2"], np.array([260.0, 240.0]))
    assert sim.calls[-1]["v1"] == 12.0


@pytest.mark.parametrize("length", [0.0, 260.0])
def test_the_kernel_gives_numpys_caps_and_changes_exactly(length):
    """``kernels.speed_cap`` (what :meth:`SpeedCap.apply` calls) against the numpy
    expressions it replaced: interpolation (at samples, between them, beyond the ends, on
    a wrapped circuit), the own maximum, and which caps changed, bit for bit."""
    rng = np.random.default_rng(3)
    profile_l = np.append(np.arange(0.0, 260.0, 0.5), 260.0)
    profile_cap = rng.uniform(3.0, 30.0, len(profile_l))
    for _ in range(50):
        l = np.concatenate((rng.uniform(-20.0, 600.0, 20), profile_l[rng.integers(0, 520, 4)]))
        base = rng.choice([12.0, 20.0, 35.0], len(l))
        sent = np.where(rng.random(len(l)) < 0.3, base, rng.uniform(3.0, 35.0, len(l)))
        at = np.interp(np.mod(l, length) if length else l, profile_l, profile_cap)
        expected = np.minimum(at, base)
        moved = (np.abs(expected - sent) > CHANGE) | ((expected == base) & (sent != base))
        cap, changed, told = np.empty(len(l)), np.empty(len(l), bool), sent.copy()
        count = kernels.speed_cap(l, length, profile_l, profile_cap, base, told, CHANGE, cap,
                                  changed)
        np.testing.assert_array_equal(cap, expected)
        np.testing.assert_array_equal(changed, moved)
        assert count == moved.sum()
        np.testing.assert_array_equal(told, np.where(moved, expected, sent))
