"""The control laws' kernels (``lfp_steer``, ``lfp_steer_send``, ``ff_steer`` and their
``_feedback``) called directly on small hand-made inputs (no path, no SUMO, no controller
object), against the laws of the paper written out here with the hand-chosen numbers:

- feedback ``-(k_p0 e_lat + k_p1 e_heading + k_d0 e_lat' + k_d1 e_heading')``, a zero
  derivative gain skipping its term (so an infinite rate does not give NaN);
- LFP: the leader's learned term ``k_ff kappa``; a follower's
  ``u_l,prev + k_lp y + k_ld y'`` of its predecessor's messages interpolated linearly in
  ``l`` at its own ``l`` (the fallback ``k_ff kappa`` and ``valid`` false where no pair of
  messages brackets it); each sender's outgoing message ``(l, y.., y/l'.., u_l)``;
- FF: the leader on the desired-path errors, a follower on its recorded reference
  (``e_lat, e_heading, kappa``) with the error rates of the Frenet frame
  ``e_lat' = vx sin e + vy cos e``, ``l' = (vx cos e - vy sin e) / (1 - kappa e_lat)``,
  ``e' = r - kappa l'``;
- ``k_ff`` given, or the steady-state cornering gain ``L + m vx^2 / L (b/Cf - a/Cr + a/Cr
  k_theta) - b k_theta`` with ``k_theta = k_p1``.

Fast as Python too (a few kernel calls each), so it is in the kernels' mutation run
(tests/README.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from latcosim import kernels as K

VEHICLE = np.array([1.2, 1.6, 8.0e4, 9.0e4, 1500.0, 2500.0])   # a, b, Cf, Cr, m, Iz


def _k_ff(vx, k_theta):
    a, b, cf, cr, m, _ = VEHICLE
    length = a + b
    return length + m * vx * vx / length * (b / cf - a / cr + a / cr * k_theta) - b * k_theta


def _obs(**rows):
    """A packed observation of 3 vehicles: the named rows given, the rest zero."""
    obs = np.zeros((K.OBS_ROWS, 3))
    for name, value in rows.items():
        obs[getattr(K, "OBS_" + name.upper())] = value
    return obs


def _fb(g, e, eh, de, deh):
    return -(g[0] * e + g[1] * eh + g[2] * de + g[3] * deh)


# A platoon of three at l = 30, 21, 12 m; the followers 1, 2 receive from 0, 1.
OBS = {"l": [30.0, 21.0, 12.0], "vx": [10.0, 12.0, 8.0], "e_lat": [0.3, -0.2, 0.5],
       "e_heading": [0.02, -0.05, 0.01], "e_lat_rate": [0.1, 0.4, -0.3],
       "e_heading_rate": [-0.02, 0.03, 0.05], "l_rate": [10.0, 12.5, 8.0],
       "curvature": [0.01, 0.02, -0.015], "vy": [0.2, -0.1, 0.05], "r": [0.1, 0.25, -0.1]}
GAINS1 = np.array([0.5, 2.0, 0.1, 0.3, -0.04, -0.3])           # k_p, k_d, k_lp, k_ld (e_lat)
GAINS2 = np.array([0.5, 0.8, 0.1, 0.3, -0.04, -0.1, -0.3, -0.2])   # output e (two channels)


def _buffers(width, capacity=8):
    """Ring buffers of 2 rows, channels (l, y.., dy.., u_l). Row 0 (follower 1, from vehicle
    0): six messages at l = 18..23 m, sample k in slot k % capacity, pointer at 2; row 1:
    empty."""
    channels = 2 + 2 * width
    values = np.zeros((capacity, 2, channels))
    messages = []
    for k in range(6):
        m = [18.0 + k] + [0.1 * (k + 1) * (c + 1) for c in range(2 * width)] + [0.01 * k * k]
        values[k % capacity, 0] = m
        messages.append(m)
    return values, np.array([6, 0], np.int64), np.array([2, 0], np.int64), messages


@pytest.mark.parametrize("width, gains", [(1, GAINS1), (2, GAINS2)])
@pytest.mark.parametrize("k_ff", [3.0, math.nan])
def test_lfp_steer_is_feedback_plus_the_learned_term(width, gains, k_ff):
    obs = _obs(**OBS)
    values, count, pointer, messages = _buffers(width, capacity=4 if width == 1 else 8)
    if width == 1:
        # A wrapped ring: capacity 4 keeps samples 2..5 (l = 20..23) only.
        values = np.zeros((4, 2, 4))
        for k in range(2, 6):
            values[k % 4, 0] = messages[k]
    out, valid = np.full((2, 3), np.nan), np.zeros(3, bool)
    outgoing = np.full((2, 2 + 2 * width), np.nan)
    K.lfp_steer(obs, np.array([1, 2]), np.array([0, 1]), gains, VEHICLE, k_ff, width, values,
                count, pointer, 16, out, valid, outgoing)
    ff = [k_ff if math.isfinite(k_ff) else _k_ff(v, gains[1]) for v in OBS["vx"]]
    kappa = OBS["curvature"]
    # Follower 1 at l = 21: between the messages at 21 and 22 (f = 0), i.e. message 3.
    # Follower 2: no message (row 1 empty): k_ff kappa, invalid.
    m = messages[3]
    learned = m[-1] + sum(gains[4 + k] * m[1 + k] + gains[4 + width + k] * m[1 + width + k]
                          for k in range(width))
    u_l = [ff[0] * kappa[0], learned, ff[2] * kappa[2]]
    assert out[1].tolist() == pytest.approx(u_l, rel=1e-14, abs=1e-15)
    assert valid.tolist() == [True, True, False]
    assert pointer[0] == 3              # the lower message of the pair
    steer = [_fb(gains, OBS["e_lat"][j], OBS["e_heading"][j], OBS["e_lat_rate"][j],
                 OBS["e_heading_rate"][j]) + u_l[j] for j in range(3)]
    assert out[0].tolist() == pytest.approx(steer, rel=1e-14, abs=1e-15)
    # The senders' messages: l, y (e_lat, then e_heading), y' = rate / l', u_l.
    ys = ("e_lat", "e_heading")
    rates = ("e_lat_rate", "e_heading_rate")
    for row, s in enumerate((0, 1)):
        want = [OBS["l"][s]] + [OBS[ys[k]][s] for k in range(width)] \
            + [OBS[rates[k]][s] / OBS["l_rate"][s] for k in range(width)] + [u_l[s]]
        assert outgoing[row].tolist() == pytest.approx(want, rel=1e-14, abs=1e-15)


def test_lfp_interpolates_between_two_messages_and_a_standing_sender_sends_zero_slope():
    obs = _obs(**OBS)
    obs[K.OBS_L, 1] = 20.25              # between the messages at 20 and 21 m
    obs[K.OBS_L_RATE, 0] = -1e-6         # sender 0 stands still (|l'| not above 1e-6): y' = 0
    obs[K.OBS_L_RATE, 1] = 0.5           # sender 1 crawls: y' = 0.4 / 0.5
    values, count, pointer, messages = _buffers(1)
    out, valid = np.zeros((2, 3)), np.zeros(3, bool)
    outgoing = np.zeros((2, 4))
    K.lfp_steer(obs, np.array([1, 2]), np.array([0, 1]), GAINS1, VEHICLE, 2.5, 1, values,
                count, pointer, 16, out, valid, outgoing)
    m0, m1 = np.array(messages[2]), np.array(messages[3])
    m = m0 + 0.25 * (m1 - m0)
    learned = m[3] + GAINS1[4] * m[1] + GAINS1[5] * m[2]
    assert out[1, 1] == pytest.approx(learned, rel=1e-14)
    assert pointer[0] == 2
    assert outgoing[:, 2].tolist() == [0.0, pytest.approx(0.8, rel=1e-14)]
    assert outgoing[1, 3] == pytest.approx(learned, rel=1e-14)
    assert outgoing[0, 3] == pytest.approx(2.5 * OBS["curvature"][0], rel=1e-14)


def test_lfp_without_followers_is_feedback_plus_feedforward_and_valid():
    obs = _obs(**OBS)
    out, valid = np.zeros((2, 3)), np.zeros(3, bool)
    empty = np.zeros(0, np.int64)
    K.lfp_steer(obs, empty, empty, GAINS1, VEHICLE, math.nan, 1, np.zeros((4, 0, 4)), empty,
                empty.copy(), 16, out, valid, np.zeros((0, 4)))
    for j in range(3):
        u_l = _k_ff(OBS["vx"][j], GAINS1[1]) * OBS["curvature"][j]
        assert out[1, j] == pytest.approx(u_l, rel=1e-14)
        assert out[0, j] == pytest.approx(_fb(GAINS1, OBS["e_lat"][j], OBS["e_heading"][j],
                                              OBS["e_lat_rate"][j],
                                              OBS["e_heading_rate"][j]) + u_l, rel=1e-14)
    assert valid.tolist() == [True] * 3


def test_a_zero_derivative_gain_skips_its_term():
    obs = _obs(**OBS)
    obs[K.OBS_E_LAT_RATE] = math.inf
    obs[K.OBS_E_HEADING_RATE] = -math.inf
    out, valid = np.zeros((2, 3)), np.zeros(3, bool)
    empty = np.zeros(0, np.int64)
    gains = np.array([0.5, 2.0, 0.0, 0.0, 0.0, 0.0])
    K.lfp_steer(obs, empty, empty, gains, VEHICLE, 0.0, 1, np.zeros((4, 0, 4)), empty,
                empty.copy(), 16, out, valid, np.zeros((0, 4)))
    want = [-(0.5 * e + 2.0 * h) for e, h in zip(OBS["e_lat"], OBS["e_heading"])]
    assert out[0].tolist() == pytest.approx(want, rel=1e-14)
    # Each derivative gain on its own.
    for c, row in ((2, K.OBS_E_LAT_RATE), (3, K.OBS_E_HEADING_RATE)):
        obs = _obs(**OBS)
        obs[K.OBS_E_LAT_RATE + K.OBS_E_HEADING_RATE - row] = math.nan   # the other rate
        gains = np.array([0.5, 2.0, 0.0, 0.0, 0.0, 0.0])
        gains[c] = 0.7
        K.lfp_steer(obs, empty, empty, gains, VEHICLE, 0.0, 1, np.zeros((4, 0, 4)), empty,
                    empty.copy(), 16, out, valid, np.zeros((0, 4)))
        want = [-(0.5 * e + 2.0 * h + 0.7 * d) for e, h, d in
                zip(OBS["e_lat"], OBS["e_heading"], obs[row])]
        assert out[0].tolist() == pytest.approx(want, rel=1e-14)


@pytest.mark.parametrize("k_ff", [3.0, math.nan])
def test_lfp_steer_send_appends_the_outgoing_messages_that_advanced(k_ff):
    obs = _obs(**OBS)
    values, count, pointer, messages = _buffers(1)
    newest = np.zeros((2, 4))
    newest[0] = messages[5]              # l = 23: sender 0 at l = 30 advanced
    newest[1, 0] = 100.0                 # row 1 empty: kept whatever its newest l
    out, valid, outgoing = np.zeros((2, 3)), np.zeros(3, bool), np.zeros((2, 4))
    fewest, most = K.lfp_steer_send(obs, np.array([1, 2]), np.array([0, 1]), GAINS1, VEHICLE,
                                    k_ff, 1, values, count, pointer, 16, out, valid, outgoing,
                                    newest, 0.05, np.ones(2, bool))
    assert (fewest, most) == (1, 7)
    assert count.tolist() == [7, 1]
    assert values[6, 0].tolist() == outgoing[0].tolist()
    assert values[0, 1].tolist() == outgoing[1].tolist()
    assert newest.tolist() == outgoing.tolist()
    assert outgoing[0, 0] == 30.0 and outgoing[1, 0] == 21.0
    ff = k_ff if math.isfinite(k_ff) else _k_ff(OBS["vx"][0], GAINS1[1])
    assert outgoing[0, 3] == pytest.approx(ff * OBS["curvature"][0], rel=1e-14)   # u_l
    # Again at the same l: nothing new is kept (the l did not advance by 0.05 m).
    fewest, most = K.lfp_steer_send(obs, np.array([1, 2]), np.array([0, 1]), GAINS1, VEHICLE,
                                    k_ff, 1, values, count, pointer, 16, out, valid, outgoing,
                                    newest, 0.05, np.ones(2, bool))
    assert (fewest, most) == (1, 7) and count.tolist() == [7, 1]


@pytest.mark.parametrize("k_ff", [2.5, math.nan])
def test_ff_steer_leaders_on_the_path_followers_on_their_recorded_reference(k_ff):
    obs = _obs(**OBS)
    gains = GAINS1[:4]
    # Follower rows: s, e_lat, e_heading, curvature on the recorded paths.
    reference = np.array([[5.0, 6.0], [0.4, -0.3], [0.05, -0.1], [0.02, -0.01]])
    steer = np.full(3, np.nan)
    K.ff_steer(obs, np.array([0]), np.array([1, 2]), np.array([0, 1]), gains, VEHICLE, k_ff,
               reference, steer)
    ff = [k_ff if math.isfinite(k_ff) else _k_ff(v, gains[1]) for v in OBS["vx"]]
    want = [_fb(gains, OBS["e_lat"][0], OBS["e_heading"][0], OBS["e_lat_rate"][0],
                OBS["e_heading_rate"][0]) + ff[0] * OBS["curvature"][0]]
    for row, i in enumerate((1, 2)):
        e, eh, kappa = reference[1, row], reference[2, row], reference[3, row]
        vx, vy, r = OBS["vx"][i], OBS["vy"][i], OBS["r"][i]
        de = vx * math.sin(eh) + vy * math.cos(eh)
        dl = (vx * math.cos(eh) - vy * math.sin(eh)) / (1.0 - kappa * e)
        deh = r - kappa * dl
        want.append(_fb(gains, e, eh, de, deh) + ff[i] * kappa)
    assert steer.tolist() == pytest.approx(want, rel=1e-14, abs=1e-15)


def test_ff_steer_writes_only_the_vehicles_it_is_given():
    obs = _obs(**OBS)
    steer = np.full(3, np.nan)
    K.ff_steer(obs, np.array([1]), np.zeros(0, np.int64), np.zeros(0, np.int64), GAINS1[:4],
               VEHICLE, 2.0, np.zeros((4, 0)), steer)
    assert math.isnan(steer[0]) and math.isnan(steer[2])
    assert steer[1] == pytest.approx(_fb(GAINS1, OBS["e_lat"][1], OBS["e_heading"][1],
                                         OBS["e_lat_rate"][1], OBS["e_heading_rate"][1])
                                     + 2.0 * OBS["curvature"][1], rel=1e-14)


def test_ff_steer_two_platoons_and_zero_derivative_gains():
    obs = _obs(**OBS)
    obs[K.OBS_E_LAT_RATE] = math.inf      # not read with k_d = 0
    gains = np.array([0.5, 2.0, 0.0, 0.0])
    reference = np.array([[5.0], [0.4], [0.05], [0.02]])
    steer = np.full(3, np.nan)
    K.ff_steer(obs, np.array([0, 2]), np.array([1]), np.array([0]), gains, VEHICLE, 1.5,
               reference, steer)
    want = [-(0.5 * OBS["e_lat"][0] + 2.0 * OBS["e_heading"][0]) + 1.5 * OBS["curvature"][0],
            -(0.5 * 0.4 + 2.0 * 0.05) + 1.5 * 0.02,
            -(0.5 * OBS["e_lat"][2] + 2.0 * OBS["e_heading"][2]) + 1.5 * OBS["curvature"][2]]
    assert steer.tolist() == pytest.approx(want, rel=1e-14)
