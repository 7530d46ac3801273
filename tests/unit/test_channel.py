"""Tests of the imperfect information channels (latcosim.information.channel) and how the
controllers use them, without SUMO.

References: losses are Bernoulli(loss) (binomial bounds) or a two-state Gilbert-Elliott chain
with P(bad) = loss and mean bad run ``burst`` (geometric runs, the Markov-chain variance
p (1 - p) (1 + lam) / (1 - lam) / N of the loss fraction, lam = 1 - enter - leave); delays are
``delay + U(0, jitter)`` (Kolmogorov-Smirnov against the uniform law); kept V2V messages are
interpolated in l (np.interp over the messages the follower kept, reconstructed from what the
channel handed over); sensor noise is Gaussian (chi-square bound on its variance). All seeded.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from latcosim.controllers.base import Observation
from latcosim.controllers.feedback_feedforward import FeedbackFeedforward
from latcosim.controllers.gains import ControllerGains, feedforward_gain
from latcosim.controllers.learn_from_predecessor import LearnFromPredecessor
from latcosim.information.channel import (
    Channel,
    ChannelConfig,
    Information,
    SensingConfig,
    Sensor,
    channel_warnings,
)
from latcosim.information.v2v import MessageBuffers
from latcosim.vehicle.bicycle import BicycleParameters

P = BicycleParameters()
DT = 0.01  # Step [s]


class Spy:
    """Stands in for MessageBuffers (or wraps one): records what the channel hands over."""

    def __init__(self, inner: MessageBuffers | None = None):
        self.inner = inner
        self.t = np.nan
        self.calls: list[tuple[float, np.ndarray, dict, np.ndarray]] = []

    def send(self, l, values, delivered=None):
        mask = np.ones(len(l), bool) if delivered is None else np.asarray(delivered, bool)
        self.calls.append((self.t, l.copy(), {k: v.copy() for k, v in values.items()},
                           mask.copy()))
        if self.inner is not None:
            self.inner.send(l, values, delivered)

    def receive(self, l):
        return self.inner.receive(l)

    def __getattr__(self, name):  # anything else MessageBuffers offers
        inner = self.__dict__.get("inner")
        if inner is None:
            raise AttributeError(name)
        return getattr(inner, name)


def deliver(channel: Channel, spy: Spy, t: float) -> None:
    spy.t = t
    channel.deliver(t, spy)


def loss_pattern(config: ChannelConfig, rows: int, steps: int, seed: int) -> np.ndarray:
    """(steps x rows) bool: message of step k to row j lost. Zero delay: each step's message is
    delivered at that step or never; none is delivered twice."""
    channel = Channel(config, rows, seed)
    spy = Spy()
    delivered = np.zeros((steps, rows), bool)
    for k in range(steps):
        channel.transmit(k * DT, np.full(rows, float(k)), {"k": np.full(rows, float(k))})
        deliver(channel, spy, k * DT)
    for _t, _l, values, mask in spy.calls:
        k = int(values["k"][0])
        assert not delivered[k, mask].any()
        delivered[k, mask] = True
    lost = ~delivered
    assert channel.sent == steps * rows
    assert channel.lost == int(lost.sum())
    assert not channel.pending
    return lost


def run_lengths(lost: np.ndarray, value: bool = True) -> np.ndarray:
    """Lengths of the runs of ``value`` along each row (column of ``lost``)."""
    return np.array([len(list(g)) for column in lost.T
                     for v, g in itertools.groupby(column) if v == value])


def after(lost: np.ndarray) -> tuple[int, int]:
    """(number of lost messages followed by another, how many of those were lost too)."""
    previous, following = lost[:-1], lost[1:]
    return int(previous.sum()), int((previous & following).sum())


# -- ChannelConfig and SensingConfig ---------------------------------------------------------
@pytest.mark.parametrize("kwargs", [
    {"loss": -0.01}, {"loss": 1.0}, {"loss": 1.5}, {"delay": -0.1}, {"jitter": -1e-3},
    {"burst": 0.99}, {"burst": 0.0}, {"rate": -1.0},
])
def test_channel_config_validation(kwargs):
    with pytest.raises(ValueError):
        ChannelConfig(**kwargs)


@pytest.mark.parametrize("kwargs", [
    {"position_noise": -0.1}, {"heading_noise": -1e-3}, {"range": -5.0},
])
def test_sensing_config_validation(kwargs):
    with pytest.raises(ValueError):
        SensingConfig(**kwargs)


def test_valid_configs_and_ideal():
    ChannelConfig(loss=0.0, burst=1.0, delay=0.0, jitter=0.0, rate=0.0)
    ChannelConfig(loss=0.999, delay=1.0, jitter=0.5, rate=10.0)
    SensingConfig(position_noise=0.0, heading_noise=0.0, range=0.0, occlusion=False)
    assert ChannelConfig().ideal and ChannelConfig(burst=5.0).ideal
    for kwargs in ({"delay": 0.1}, {"jitter": 0.1}, {"loss": 0.1}, {"rate": 10.0}):
        assert not ChannelConfig(**kwargs).ideal


# -- loss ------------------------------------------------------------------------------------
STEPS, ROWS = 5000, 16  # 80000 messages per case


@pytest.mark.parametrize("loss", [0.05, 0.2, 0.5])
def test_independent_loss_is_bernoulli(loss):
    lost = loss_pattern(ChannelConfig(loss=loss), ROWS, STEPS, seed=11)
    n = lost.size
    assert abs(lost.mean() - loss) < 4.0 * np.sqrt(loss * (1 - loss) / n)
    # No memory: P(lost | previous lost) = loss.
    m, both = after(lost)
    assert abs(both / m - loss) < 4.0 * np.sqrt(loss * (1 - loss) / m)
    # Runs of losses are geometric: mean 1 / (1 - loss), variance loss / (1 - loss)^2.
    runs = run_lengths(lost)
    sigma = np.sqrt(loss / (1 - loss) ** 2 / len(runs))
    assert abs(runs.mean() - 1.0 / (1.0 - loss)) < 4.0 * sigma


@pytest.mark.parametrize(("loss", "burst"), [(0.2, 5.0), (0.1, 3.0), (0.5, 4.0)])
def test_bursty_loss_is_a_gilbert_elliott_chain(loss, burst):
    lost = loss_pattern(ChannelConfig(loss=loss, burst=burst), ROWS, STEPS, seed=5)
    leave = 1.0 / burst
    enter = loss * leave / (1.0 - loss)
    lam = 1.0 - enter - leave
    # Long-run fraction: Markov-chain variance of the mean of a stationary two-state chain.
    sigma = np.sqrt(loss * (1 - loss) * (1 + lam) / (1 - lam) / lost.size)
    assert abs(lost.mean() - loss) < 4.0 * sigma
    runs = run_lengths(lost)
    assert runs.mean() == pytest.approx(burst, rel=0.1)
    # Geometric runs: their standard deviation sqrt(1 - leave) / leave too.
    assert runs.std() == pytest.approx(np.sqrt(1 - leave) / leave, rel=0.1)
    # Received runs have mean 1 / enter; a loss is followed by a loss with 1 - leave.
    assert run_lengths(lost, False).mean() == pytest.approx(1.0 / enter, rel=0.1)
    m, both = after(lost)
    assert abs(both / m - (1 - leave)) < 4.0 * np.sqrt(leave * (1 - leave) / m)


@pytest.mark.parametrize("config", [
    ChannelConfig(), ChannelConfig(burst=5.0), ChannelConfig(rate=100.0),
])
def test_no_loss_loses_nothing(config):
    assert not loss_pattern(config, ROWS, 2000, seed=3).any()


def test_no_loss_with_delay_delivers_every_message_once():
    channel = Channel(ChannelConfig(delay=0.05, jitter=0.02, burst=5.0), ROWS, seed=1)
    spy = Spy()
    steps = 500
    for k in range(steps + 10):
        deliver(channel, spy, k * DT)
        if k < steps:
            channel.transmit(k * DT, np.full(ROWS, float(k)), {"k": np.full(ROWS, float(k))})
    count = np.zeros((steps, ROWS), int)
    for _t, _l, values, mask in spy.calls:
        count[int(values["k"][0])] += mask
    np.testing.assert_array_equal(count, 1)
    assert channel.lost == 0 and not channel.pending


@pytest.mark.parametrize(("loss", "burst"), [(0.8, 2.0), (0.51, 1.01), (0.9, 8.0)])
def test_infeasible_loss_and_burst_are_rejected(loss, burst):
    """Mean bursts of ``burst`` lost messages with a lost fraction ``loss`` need a good
    state between bursts: loss <= burst / (1 + burst)."""
    assert loss > burst / (1.0 + burst)
    with pytest.raises(ValueError, match="cannot come in bursts"):
        ChannelConfig(loss=loss, burst=burst)


@pytest.mark.parametrize(("loss", "burst"), [(0.6, 2.0), (2.0 / 3.0 - 1e-9, 2.0),
                                            (0.75, 3.0)])  # 0.75 (1 + 3) = 3 exactly
def test_loss_and_burst_at_the_feasible_limit_are_honoured(loss, burst):
    lost = loss_pattern(ChannelConfig(loss=loss, burst=burst), ROWS, 5000, seed=2)
    assert lost.mean() == pytest.approx(loss, abs=0.02)
    assert run_lengths(lost).mean() == pytest.approx(burst, rel=0.1)


@pytest.mark.parametrize("config", [ChannelConfig(loss=0.3), ChannelConfig(loss=0.3, burst=4)])
def test_loss_pattern_is_determined_by_the_seed(config):
    a = loss_pattern(config, 4, 1000, seed=42)
    b = loss_pattern(config, 4, 1000, seed=42)
    c = loss_pattern(config, 4, 1000, seed=43)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert 0.2 < c.mean() < 0.4


# -- delay -----------------------------------------------------------------------------------
@pytest.mark.parametrize(("offsets", "first"), [
    ([0.0, 0.05, 0.0999, 0.1, 0.2], 3),
    ([0.03, 0.07, 0.13, 0.17], 2),
    ([0.1 - 1e-6, 0.1 + 1e-6], 1),
])
def test_fixed_delay_delivers_at_the_first_call_after_the_delay(offsets, first):
    channel = Channel(ChannelConfig(delay=0.1), 2, seed=0)
    spy = Spy()
    t0 = 0.5
    channel.transmit(t0, np.array([1.0, 2.0]), {"u": np.array([3.0, 4.0])})
    for offset in offsets:
        deliver(channel, spy, t0 + offset)
    assert len(spy.calls) == 1
    t, l, values, mask = spy.calls[0]
    assert t == t0 + offsets[first]
    np.testing.assert_array_equal(mask, [True, True])
    np.testing.assert_array_equal(l, [1.0, 2.0])
    np.testing.assert_array_equal(values["u"], [3.0, 4.0])
    assert not channel.pending


def test_fixed_delay_on_a_stream_of_messages():
    """Deliver, then transmit, every step (as LFP does): message k arrives at step k + 10."""
    channel = Channel(ChannelConfig(delay=0.1), 3, seed=0)
    spy = Spy()
    for k in range(300):
        deliver(channel, spy, k * DT)
        channel.transmit(k * DT, np.full(3, float(k)), {})
    steps = np.array([round(t / DT) for t, *_ in spy.calls])
    sent = np.array([l[0] for _t, l, _v, _m in spy.calls])
    np.testing.assert_array_equal(steps - sent, 10)
    np.testing.assert_array_equal(sent, np.arange(290))
    assert all(mask.all() for *_, mask in spy.calls)


def test_jitter_is_uniform_on_delay_to_delay_plus_jitter():
    delay, jitter, rows, h = 0.1, 0.05, 200, 1e-4
    channel = Channel(ChannelConfig(delay=delay, jitter=jitter), rows, seed=9)
    spy = Spy()
    observed = []
    for m in range(20):
        t0 = 0.2 * m
        channel.transmit(t0, np.full(rows, float(m)), {})
        spy.calls.clear()
        for j in range(round(0.2 / h)):  # fine grid of deliver() calls until the next message
            deliver(channel, spy, t0 + j * h)
        at = np.full(rows, np.nan)
        for t, _l, _v, mask in spy.calls:
            assert np.all(np.isnan(at[mask]))
            at[mask] = t
        observed.append(at - t0)
    d = np.concatenate(observed)
    assert not np.isnan(d).any()
    assert d.min() >= delay - 1e-9 and d.max() <= delay + jitter + h
    d = d - h / 2.0  # a grid of step h delivers up to h late
    assert abs(d.mean() - (delay + jitter / 2)) < 4.0 * jitter / np.sqrt(12.0 * len(d))
    assert stats.kstest(d, stats.uniform(loc=delay, scale=jitter).cdf).pvalue > 0.01
    assert d.std() == pytest.approx(jitter / np.sqrt(12.0), rel=0.05)


# -- rate ------------------------------------------------------------------------------------
def send_times(rate: float, t0: float = 0.0, duration: float = 10.0) -> np.ndarray:
    channel = Channel(ChannelConfig(rate=rate), ROWS, seed=0)
    times = []
    for k in range(round(duration / DT)):
        before = channel.sent
        channel.transmit(t0 + k * DT, np.zeros(ROWS), {})
        if channel.sent > before:
            assert channel.sent - before == ROWS
            times.append(t0 + k * DT)
    return np.array(times)


@pytest.mark.parametrize(("rate", "count"), [(10.0, 100), (30.0, 300), (7.0, 70),
                                             (0.0, 1000), (100.0, 1000), (250.0, 1000),
                                             (1.0, 10), (0.5, 5)])
def test_rate_limits_the_messages_per_second(rate, count):
    times = send_times(rate)
    assert len(times) == count
    if 0.0 < rate < 1.0 / DT:
        # Phase-locked schedule: message k goes at the first step at or after k / rate.
        expected = np.ceil(np.arange(count) / rate / DT - 1e-6) * DT
        np.testing.assert_allclose(times, expected, atol=1e-9)


def test_rate_when_the_run_starts_late():
    times = send_times(10.0, t0=5.0)
    np.testing.assert_allclose(np.diff(times), 0.1, atol=1e-9)
    assert len(times) == 100


# -- out-of-order arrivals into MessageBuffers -----------------------------------------------
def test_jittered_messages_keep_l_increasing_and_interpolate_what_was_kept():
    rows, lag, min_spacing = 3, 2.0, 0.05
    speed = 8.0 + np.arange(rows)  # [m/s]: l advances 0.08..0.1 m >= min_spacing per step
    buffers = MessageBuffers(rows, ("u",), min_spacing=min_spacing)
    spy = Spy(buffers)
    channel = Channel(ChannelConfig(delay=0.02, jitter=0.05, loss=0.1), rows, seed=4)
    kept_l = [[] for _ in range(rows)]
    kept_u = [[] for _ in range(rows)]
    newest = np.full(rows, -np.inf)
    handed, dropped, checked = 0, 0, 0
    for k in range(1000):
        t = k * DT
        spy.calls.clear()
        deliver(channel, spy, t)
        # Independent: a message is kept iff it is newer than everything delivered before.
        for _t, l, values, mask in spy.calls:
            for j in np.flatnonzero(mask):
                handed += 1
                if l[j] > newest[j]:
                    kept_l[j].append(l[j])
                    kept_u[j].append(values["u"][j])
                    newest[j] = l[j]
                else:
                    dropped += 1
        l_now = speed * t + 3.0 * np.arange(rows)
        query = l_now - lag
        values, valid = buffers.receive(query)
        for j in range(rows):
            ls = kept_l[j]
            covered = len(ls) >= 2 and ls[0] <= query[j] <= ls[-1]
            assert bool(valid[j]) == covered
            if covered:
                assert values["u"][j] == pytest.approx(np.interp(query[j], ls, kept_u[j]),
                                                       rel=1e-12, abs=1e-14)
                checked += 1
            else:
                assert values["u"][j] == 0.0
        channel.transmit(t, l_now, {"u": np.sin(l_now / 2.0) + np.arange(rows)})
    assert dropped > 100 and handed > 2000 and checked > 2500
    h = buffers.history
    np.testing.assert_array_equal(h.count, [len(ls) for ls in kept_l])
    for j in range(rows):
        stored = h.take("l", np.arange(h.count[j])[None, :].repeat(rows, axis=0))[j]
        np.testing.assert_array_equal(stored, kept_l[j])
        assert np.all(np.diff(stored) >= min_spacing)


# -- LFP over the channel --------------------------------------------------------------------
def observation(t, l, e_lat, e_heading, l_rate, dlat_dl, dhead_dl, curvature, vx=10.0,
                visible=None, x=None, y=None, psi=None):
    """An Observation with given desired-path errors and arc-length slopes."""
    n = len(l)
    zeros = np.zeros(n)
    return Observation(
        t=t, x=zeros if x is None else np.asarray(x, float),
        y=zeros if y is None else np.asarray(y, float),
        psi=zeros if psi is None else np.asarray(psi, float), vx=np.full(n, vx), vy=zeros,
        r=zeros, l=np.asarray(l, float), e_lat=np.asarray(e_lat, float),
        e_heading=np.asarray(e_heading, float), e_lat_rate=np.asarray(dlat_dl) * l_rate,
        e_heading_rate=np.asarray(dhead_dl) * l_rate, l_rate=np.full(n, float(l_rate)),
        curvature=np.asarray(curvature, float), visible=visible)


def lfp_step_obs(k: int) -> Observation:
    """Three vehicles 1 m apart in l, 0.37 m per step; smooth errors of the senders."""
    l = 0.37 * k + np.array([2.0, 1.0, 0.0])
    return observation(k * DT, l, 0.1 * np.sin(l / 3.0), 0.02 * np.cos(l / 5.0), 8.0,
                       0.1 / 3.0 * np.cos(l / 3.0), -0.02 / 5.0 * np.sin(l / 5.0),
                       [0.01, 0.012, 0.015])


def test_lfp_falls_back_to_the_feedforward_where_no_message_covers_its_arc_length():
    gains = ControllerGains(strategy="lfp")
    k_ff = float(feedforward_gain(P, 10.0, 0.96))
    controller = LearnFromPredecessor(gains, P, 3, 20.0,
                                      Information(v2v=ChannelConfig(loss=0.4), seed=8))
    assert isinstance(controller.channel, Channel)
    spy = Spy(controller.messages)
    controller.messages = spy
    kept = [{"l": [], "u_l": [], "y0": [], "dy0": []} for _ in range(2)]
    fallbacks = checked = 0
    for k in range(400):
        obs = lfp_step_obs(k)
        spy.calls.clear()
        cmd = controller.steer(obs)
        for _t, l, values, mask in spy.calls:  # zero delay: handed over in order, all kept
            for j in np.flatnonzero(mask):
                kept[j]["l"].append(l[j])
                for name in ("u_l", "y0", "dy0"):
                    kept[j][name].append(values[name][j])
        u_l, valid = cmd.columns["u_l"], cmd.columns["v2v_valid"]
        assert valid[0] and u_l[0] == pytest.approx(k_ff * obs.curvature[0], rel=1e-12)
        for j in range(2):
            q, m = obs.l[j + 1], kept[j]
            covered = len(m["l"]) >= 2 and m["l"][0] <= q <= m["l"][-1]
            assert bool(valid[j + 1]) == covered
            if covered:
                expected = (np.interp(q, m["l"], m["u_l"])
                            + gains.k_lp[0] * np.interp(q, m["l"], m["y0"])
                            + gains.k_ld[0] * np.interp(q, m["l"], m["dy0"]))
                assert u_l[j + 1] == pytest.approx(expected, rel=1e-10, abs=1e-14)
                checked += 1
            else:
                assert u_l[j + 1] == pytest.approx(k_ff * obs.curvature[j + 1], rel=1e-12)
                fallbacks += len(m["l"]) > 0
    assert checked > 400 and fallbacks > 30
    assert 0.3 < controller.channel.lost / controller.channel.sent < 0.5


@pytest.mark.parametrize("information", [None, Information(), Information(seed=3),
                                         Information(v2v=ChannelConfig(burst=5.0))])
def test_lfp_with_the_ideal_channel_builds_no_channel(information):
    controller = LearnFromPredecessor(ControllerGains(), P, 3, 20.0, information)
    assert controller.channel is None


def test_lfp_ideal_channel_equals_a_channel_that_sends_every_step():
    """A Channel with no delay, no loss and one message per step delivers each message at the
    next step, which is what the direct send of the ideal channel amounts to."""
    ideal = LearnFromPredecessor(ControllerGains(), P, 3, 20.0, Information())
    every_step = LearnFromPredecessor(ControllerGains(), P, 3, 20.0,
                                      Information(v2v=ChannelConfig(rate=1.0 / DT)))
    assert ideal.channel is None and every_step.channel is not None
    for k in range(200):
        a, b = ideal.steer(lfp_step_obs(k)), every_step.steer(lfp_step_obs(k))
        np.testing.assert_array_equal(a.steer, b.steer)
        np.testing.assert_array_equal(a.columns["u_l"], b.columns["u_l"])
        np.testing.assert_array_equal(a.columns["v2v_valid"], b.columns["v2v_valid"])
    assert a.columns["v2v_valid"].all()
    assert every_step.channel.lost == 0


# -- the sensor ------------------------------------------------------------------------------
@pytest.mark.parametrize(("position", "heading"), [(0.1, 0.01), (0.5, 0.0), (0.0, 0.02),
                                                  (1.0, 0.0), (0.0, 1.0)])
def test_sensor_noise_is_gaussian_with_the_configured_std(position, heading):
    rows, samples = 8, 5000
    sensor = Sensor(SensingConfig(position_noise=position, heading_noise=heading), rows, seed=1)
    x, y, psi = np.linspace(-40, 0, rows), np.linspace(1, 2, rows), np.linspace(0, 0.3, rows)
    truth = [a.copy() for a in (x, y, psi)]
    err = np.array([[s - a for s, a in zip(sensor.sense(x, y, psi), truth)]
                    for _ in range(samples)])  # samples x 3 x rows
    for a, b in zip((x, y, psi), truth):
        np.testing.assert_array_equal(a, b)  # inputs untouched
    n = samples * rows
    for axis, std in enumerate((position, position, heading)):
        e = err[:, axis].ravel()
        if std == 0.0:
            np.testing.assert_array_equal(e, 0.0)
            continue
        assert abs(e.mean()) < 4.0 * std / np.sqrt(n)
        assert abs(e.var() / std**2 - 1.0) < 4.0 * np.sqrt(2.0 / (n - 1))
        assert stats.kstest(e / std, "norm").pvalue > 0.01
    # Independent axes (every pair whose noise is on).
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if min((position, position, heading)[i], (position, position, heading)[j]) > 0.0:
            corr = np.corrcoef(err[:, i].ravel(), err[:, j].ravel())[0, 1]
            assert abs(corr) < 4.0 / np.sqrt(n)


def test_sensor_without_noise_returns_the_true_pose():
    sensor = Sensor(SensingConfig(), 3, seed=0)
    x, y, psi = np.array([1.0, 2.0, 3.0]), np.array([-1.0, 0.5, 0.0]), np.array([0.1, 0, -3])
    for got, true in zip(sensor.sense(x, y, psi), (x, y, psi)):
        np.testing.assert_array_equal(got, true)


def test_sensor_noise_is_determined_by_the_seed():
    config = SensingConfig(position_noise=0.2, heading_noise=0.01)
    pose = (np.zeros(4), np.ones(4), np.full(4, 0.5))

    def draws(seed):
        sensor = Sensor(config, 4, seed)
        return np.array([sensor.sense(*pose) for _ in range(50)])

    np.testing.assert_array_equal(draws(7), draws(7))
    assert not np.array_equal(draws(7), draws(8))


# -- FF while the predecessor is hidden ------------------------------------------------------
HIDDEN = range(50, 450)
"""Steps during which vehicle 2 cannot see vehicle 1."""


def ff_run(steps: int):
    """Three FF vehicles 20 m apart driving east at 10 m/s along y = 0, 0, 0.2; vehicle 1
    shifts to y = 0.5 at step 60, while vehicle 2 cannot see it. Yields (k, controller,
    command, counts before the step)."""
    controller = FeedbackFeedforward(ControllerGains(strategy="ff"), P, 3, 20.0)
    for k in range(steps):
        x = -20.0 * np.arange(3) + 0.1 * k
        y = np.array([0.0, 0.0 if k < 60 else 0.5, 0.2])
        visible = np.array([True, True, k not in HIDDEN])
        counts = controller.paths.history.count.copy()
        obs = observation(k * DT, x, np.zeros(3), np.zeros(3), 10.0, np.zeros(3), np.zeros(3),
                          np.zeros(3), visible=visible, x=x, y=y, psi=np.zeros(3))
        yield k, controller, controller.steer(obs), counts


def test_ff_records_nothing_while_the_predecessor_is_hidden():
    hidden_checked = 0
    for k, controller, cmd, before in ff_run(240):  # vehicle 2 is still on its recorded path
        after = controller.paths.history.count
        valid = cmd.columns["sensing_valid"]
        assert np.all(np.isfinite(cmd.steer))
        if k == 0:
            np.testing.assert_array_equal(valid, True)
            continue
        assert after[0] == before[0] + 1  # vehicle 1 moved 0.1 m >= 0.05 m: recorded
        if k in HIDDEN:
            assert after[1] == before[1]
            np.testing.assert_array_equal(valid, [True, True, False])
            hidden_checked += 1
        else:
            assert after[1] == before[1] + 1
            np.testing.assert_array_equal(valid, True)
        # Vehicle 2 tracks the path vehicle 1 drove along y = 0 (not its hidden shift).
        assert cmd.columns["e_lat_ref"][2] == pytest.approx(0.2, abs=1e-9)
        assert cmd.steer[2] == pytest.approx(-0.06 * 0.2, abs=1e-9)
    assert hidden_checked == 190


def test_ff_follower_past_the_end_of_its_recorded_path_tracks_its_straight_extension():
    for k, _controller, cmd, _before in ff_run(450):
        if k >= 300:  # vehicle 2 is 10 m or more past the last recorded pose
            assert np.isfinite(cmd.steer[2])
            assert cmd.columns["e_lat_ref"][2] == pytest.approx(0.2, abs=1e-6)
            assert cmd.steer[2] == pytest.approx(-0.06 * 0.2, abs=1e-6)


def test_removing_a_link_drops_its_messages_in_flight_and_keeps_the_others():
    """Three links with a 0.05 s delay; link 1 is removed while messages are in flight: the
    two remaining receivers get exactly what links 0 and 2 sent, in order, and nothing of
    link 1; the burst state of the remaining links is kept."""
    channel = Channel(ChannelConfig(delay=0.05, loss=0.3, burst=3.0), 3, seed=5)
    spy = Spy()
    sent = []
    for k in range(10):
        t = k * DT
        values = {"k": np.full(3, float(k)), "who": np.array([0.0, 1.0, 2.0])}
        channel.transmit(t, np.full(3, float(k)), values)
        sent.append(values)
    bad = channel.bad.copy()
    alive = [m.copy() for _, m, _, _ in channel.pending]
    channel.remove_row(1)
    assert channel.rows == 2
    np.testing.assert_array_equal(channel.bad, bad[[0, 2]])
    for k in range(10, 30):
        spy.t = k * DT
        channel.deliver(k * DT, spy)
    got = {0: [], 1: []}
    for _, _, values, mask in spy.calls:
        assert len(mask) == 2
        for row in (0, 1):
            if mask[row]:
                got[row].append((values["who"][row], values["k"][row]))
    for row, old in ((0, 0), (1, 2)):
        expected = [(float(old), float(k)) for k in range(10) if alive[k][old]]
        assert got[row] == expected
    assert not channel.pending


# -- ranges, the run's time limit and the warnings -------------------------------------------
@pytest.mark.parametrize(("make", "key", "high", "message"), [
    (ChannelConfig, "delay", 10.0, "v2v.delay must be in [0, 10] s"),
    (ChannelConfig, "jitter", 10.0, "v2v.jitter must be in [0, 10] s"),
    (ChannelConfig, "burst", 1000.0, "v2v.burst must be in [1, 1000] messages"),
    (ChannelConfig, "rate", 1e4, "v2v.rate must be in [0, 10000] Hz (0: every control step)"),
    (SensingConfig, "position_noise", 10.0, "sensing.position_noise must be in [0, 10] m"),
    (SensingConfig, "heading_noise", 3.1416, "sensing.heading_noise must be in [0, 3.1416] rad"),
    (SensingConfig, "range", 1e5, "sensing.range must be in [0, 100000] m (0: unlimited)"),
])
def test_config_upper_bounds_are_inclusive_and_named(make, key, high, message):
    assert getattr(make(**{key: high}), key) == high
    with pytest.raises(ValueError) as raised:
        make(**{key: high * (1.0 + 1e-9)})
    assert str(raised.value).startswith(message)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"loss": -0.01}, "v2v.loss must be in [0, 1), got -0.01"),
    ({"loss": 1.0}, "v2v.loss must be in [0, 1), got 1.0"),
    ({"delay": -0.1}, "v2v.delay and v2v.jitter must not be negative [s]"),
    ({"jitter": -1e-3}, "v2v.delay and v2v.jitter must not be negative [s]"),
    ({"burst": 0.99}, "v2v.burst is a mean run length, at least 1, got 0.99"),
    ({"rate": -1.0}, "v2v.rate must not be negative [Hz]"),
    ({"loss": 0.8, "burst": 2.0}, ("v2v.loss = 0.8 cannot come in bursts of 2.0: mean bursts "
                                  "need loss <= burst / (1 + burst)")),
])
def test_channel_config_errors_say_what_is_wrong(kwargs, message):
    with pytest.raises(ValueError) as raised:
        ChannelConfig(**kwargs)
    assert str(raised.value) == message


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"position_noise": -0.1}, "sensing noise must not be negative"),
    ({"heading_noise": -1e-3}, "sensing noise must not be negative"),
    ({"range": -5.0}, "sensing.range must not be negative [m] (0: unlimited)"),
])
def test_sensing_config_errors_say_what_is_wrong(kwargs, message):
    with pytest.raises(ValueError) as raised:
        SensingConfig(**kwargs)
    assert str(raised.value) == message


def test_the_feasible_burst_limit_is_loss_at_most_burst_over_one_plus_burst():
    """The limit 2/3 for bursts of 2 is accepted (just below it in floating point), and any
    loss is accepted for independent losses (burst = 1)."""
    ChannelConfig(loss=0.6666666, burst=2.0)
    ChannelConfig(loss=0.99, burst=1.0)
    with pytest.raises(ValueError):
        ChannelConfig(loss=0.6667, burst=2.0)


def test_messages_arriving_after_the_time_limit_are_never_kept():
    """horizon = 1 s, delay 0.5 s: a message sent at 0.5 s arrives at the limit and is
    delivered; with jitter, a message is kept while any of its rows can arrive in time (and
    those rows are delivered); one whose every row arrives later is not kept."""
    channel = Channel(ChannelConfig(delay=0.5), 2, seed=0, horizon=1.0)
    spy = Spy()
    channel.transmit(0.5, np.array([1.0, 2.0]), {"u": np.array([3.0, 4.0])})
    channel.transmit(0.5 + 1e-6, np.array([1.5, 2.5]), {"u": np.array([5.0, 6.0])})
    assert len(channel.pending) == 1 and channel.sent == 4
    deliver(channel, spy, 1.0)
    assert len(spy.calls) == 1 and not channel.pending
    np.testing.assert_array_equal(spy.calls[0][2]["u"], [3.0, 4.0])

    rows = 64
    channel = Channel(ChannelConfig(delay=0.5, jitter=0.2), rows, seed=3, horizon=1.0)
    channel.transmit(0.4, np.zeros(rows), {})  # arrivals in [0.9, 1.1]: some in time
    assert len(channel.pending) == 1
    arrival = channel.pending[0][0]
    assert arrival.min() < 1.0 < arrival.max()
    channel.transmit(0.81, np.ones(rows), {})  # arrivals in [1.31, 1.51]: none in time
    assert len(channel.pending) == 1
    spy = Spy()
    deliver(channel, spy, 1.0)
    np.testing.assert_array_equal(spy.calls[0][3], arrival <= 1.0)
    assert Channel(ChannelConfig(delay=9.0), 1, seed=0).horizon == np.inf


def test_rate_restarts_its_schedule_from_a_late_first_message():
    """Rate 10 Hz, the first message at t = 0.1 s (exactly one period late): the schedule
    restarts there, the next messages at 0.2, 0.3, ... s."""
    channel = Channel(ChannelConfig(rate=10.0), 1, seed=0)
    times = []
    for k in range(10, 60):
        before = channel.sent
        channel.transmit(k / 100.0, np.zeros(1), {})
        if channel.sent > before:
            times.append(k / 100.0)
    np.testing.assert_allclose(times, [0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-12)


@pytest.mark.parametrize(("v2v", "duration", "found"), [
    (ChannelConfig(), 60.0, []),
    (ChannelConfig(delay=0.5, rate=10.0), 60.0, []),
    (ChannelConfig(delay=10.0), 10.0, [("v2v.delay = 10 s is not shorter than the run's time "
                                        "limit (10 s): no V2V message arrives")]),
    (ChannelConfig(delay=10.0), 10.001, []),
    (ChannelConfig(delay=8.0, rate=0.05), 20.0,
     [("v2v.rate = 0.05 Hz sends one message in the run's time limit (20 s): LFP followers "
       "use their fallback almost throughout")]),
    (ChannelConfig(rate=0.1), 10.0, ["v2v.rate = 0.1 Hz sends one message"]),
    (ChannelConfig(rate=0.1), 10.5, []),
    (ChannelConfig(delay=10.0, rate=0.01), 5.0, ["v2v.delay = 10 s"]),  # one, the delay
])
def test_channel_warnings_for_settings_that_let_at_most_one_message_arrive(v2v, duration, found):
    warnings = channel_warnings(v2v, duration)
    assert len(warnings) == len(found)
    for text, start in zip(warnings, found):
        assert text.startswith(start)
    if found and "delay" in found[0]:
        assert warnings[0].endswith("LFP followers use their fallback u_l = k_ff kappa "
                                    "throughout")


def test_removing_a_link_before_any_message():
    """A vehicle that leaves before the first message was sent (bursty channel): the other
    links go on."""
    channel = Channel(ChannelConfig(loss=0.3, burst=3.0), 3, seed=5)
    channel.remove_row(1)
    assert channel.rows == 2 and len(channel.bad) == 2 and not channel.bad.any()
    spy = Spy()
    channel.transmit(0.0, np.array([1.0, 2.0]), {"u": np.array([3.0, 4.0])})
    deliver(channel, spy, 0.0)
    assert channel.sent == 2
    assert sum(mask.sum() for *_, mask in spy.calls) == 2 - channel.lost
