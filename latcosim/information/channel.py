"""Imperfect information: the V2V channel of LFP and the onboard sensor of FF.

Both are deterministic under their seed. A V2V message is sent at ``rate`` (or every control step),
lost with probability ``loss`` (independently, or in bursts of mean length ``burst``
following a two-state Gilbert-Elliott chain), and arrives ``delay + U(0, jitter)`` seconds
later; a message that arrives after a newer one is dropped (the follower keeps messages in
arc-length order). The sensor adds Gaussian noise to the sensed pose of the predecessor and
sees it only within ``range`` and, with ``occlusion``, only when no other vehicle is between.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcosim.ranges import check_range


@dataclass(frozen=True)
class ChannelConfig:
    """The V2V channel ([v2v]).

    Attributes
    ----------
    delay : float
        Fixed delay of every message [s], [0, 10].
    jitter : float
        Extra random delay, uniform in [0, jitter] [s]; jitter in [0, 10].
    loss : float
        Long-run fraction of lost messages, in [0, 1).
    burst : float
        Mean length of a run of lost messages [messages]; 1 means independent losses;
        [1, 1000].
    rate : float
        Messages per second [Hz]; 0 sends one every control step
        (``simulation.control_step``); [0, 10000].
    """

    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    burst: float = 1.0
    rate: float = 0.0

    def __post_init__(self):
        if self.delay < 0.0 or self.jitter < 0.0:
            raise ValueError("v2v.delay and v2v.jitter must not be negative [s]")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"v2v.loss must be in [0, 1), got {self.loss}")
        if self.burst < 1.0:
            raise ValueError(f"v2v.burst is a mean run length, at least 1, got {self.burst}")
        if self.rate < 0.0:
            raise ValueError("v2v.rate must not be negative [Hz]")
        check_range("v2v.delay", self.delay, 0.0, 10.0, "s")
        check_range("v2v.jitter", self.jitter, 0.0, 10.0, "s")
        check_range("v2v.burst", self.burst, 1.0, 1000.0, "messages")
        check_range("v2v.rate", self.rate, 0.0, 1e4, "Hz (0: every control step)")
        if self.burst > 1.0 and self.loss * (1.0 + self.burst) > self.burst:
            raise ValueError(f"v2v.loss = {self.loss} cannot come in bursts of {self.burst}: "
                             "mean bursts need loss <= burst / (1 + burst)")

    @property
    def ideal(self) -> bool:
        """No delay, no loss, every step."""
        return self.delay == 0.0 and self.jitter == 0.0 and self.loss == 0.0 and self.rate == 0.0


class Channel:
    """V2V links of ``rows`` sender-receiver pairs (row ``j``: vehicle ``j`` to ``j + 1``)."""

    def __init__(self, config: ChannelConfig, rows: int, seed: int,
                 horizon: float = float("inf")):
        self.config = config
        self.horizon = horizon  # [s] messages arriving later can never be received
        self.rows = rows
        self.rng = np.random.default_rng(seed)
        self.bad = np.zeros(rows, dtype=bool)
        self.next_send = 0.0
        self.pending: list[tuple[np.ndarray, np.ndarray, np.ndarray, dict]] = []
        self.sent = 0
        self.lost = 0

    def _lost(self) -> np.ndarray:
        c = self.config
        if c.loss == 0.0:
            return np.zeros(self.rows, dtype=bool)
        u = self.rng.random(self.rows)
        if c.burst <= 1.0:
            return u < c.loss
        leave = 1.0 / c.burst
        enter = c.loss * leave / (1.0 - c.loss)
        self.bad = np.where(self.bad, u >= leave, u < enter)
        return self.bad.copy()

    def transmit(self, t: float, l: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """Send this step's messages (arrays over rows), if the rate allows."""
        c = self.config
        if c.rate > 0.0:
            if t < self.next_send - 1e-9:
                return
            following = self.next_send + 1.0 / c.rate
            self.next_send = following if following > t else t + 1.0 / c.rate
        lost = self._lost()
        self.sent += self.rows
        self.lost += int(lost.sum())
        arrival = t + c.delay + (self.rng.random(self.rows) * c.jitter if c.jitter else 0.0)
        if np.min(arrival) > self.horizon:
            return  # arrives after the run's time limit: never received, not kept
        self.pending.append((np.broadcast_to(arrival, (self.rows,)).copy(), ~lost, l.copy(),
                             {k: v.copy() for k, v in values.items()}))

    def remove_row(self, row: int) -> None:
        """Drop one link (its messages in flight too)."""
        self.rows -= 1
        self.bad = np.delete(self.bad, row)
        self.pending = [(np.delete(a, row), np.delete(m, row), np.delete(l, row),
                         {k: np.delete(v, row) for k, v in values.items()})
                        for a, m, l, values in self.pending]

    def deliver(self, t: float, buffers) -> None:
        """Hand the messages that have arrived by ``t`` to the receivers' ``buffers``."""
        keep = []
        for arrival, alive, l, values in self.pending:
            ready = alive & (arrival <= t + 1e-9)
            if ready.any():
                buffers.send(l, values, ready)
                alive = alive & ~ready
            if alive.any():
                keep.append((arrival, alive, l, values))
        self.pending = keep


@dataclass(frozen=True)
class SensingConfig:
    """The onboard sensor of FF followers ([sensing]).

    Attributes
    ----------
    position_noise : float
        Standard deviation of the sensed predecessor position, per axis [m], [0, 10].
    heading_noise : float
        Standard deviation of the sensed predecessor yaw [rad], [0, 3.1416].
    range : float
        Farthest the predecessor can be seen, C.G. to C.G. [m]; 0 means no limit;
        [0, 100000].
    occlusion : bool
        The predecessor is hidden while another vehicle is between it and the follower.
    """

    position_noise: float = 0.0
    heading_noise: float = 0.0
    range: float = 0.0
    occlusion: bool = True

    def __post_init__(self):
        if self.position_noise < 0.0 or self.heading_noise < 0.0:
            raise ValueError("sensing noise must not be negative")
        if self.range < 0.0:
            raise ValueError("sensing.range must not be negative [m] (0: unlimited)")
        check_range("sensing.position_noise", self.position_noise, 0.0, 10.0, "m")
        check_range("sensing.heading_noise", self.heading_noise, 0.0, 3.1416, "rad")
        check_range("sensing.range", self.range, 0.0, 1e5, "m (0: unlimited)")


class Sensor:
    """Noisy sensing of the predecessors' poses by ``rows`` followers."""

    def __init__(self, config: SensingConfig, rows: int, seed: int):
        self.config = config
        self.rng = np.random.default_rng(seed + 7919)
        self.rows = rows

    def sense(self, x, y, psi):
        """Sensed ``(x, y, psi)`` of the predecessors (true pose plus noise)."""
        c = self.config
        if c.position_noise == 0.0 and c.heading_noise == 0.0:
            return x, y, psi
        noise = self.rng.standard_normal((3, self.rows))
        return (x + c.position_noise * noise[0], y + c.position_noise * noise[1],
                psi + c.heading_noise * noise[2])


@dataclass(frozen=True)
class Information:
    """What the information channels of a run are like, and their seed; ``path`` is the
    desired path (a :class:`latcosim.road.path.DesiredPath`) for laws that look ahead along it
    (pure pursuit, Stanley), None where no law needs it."""

    v2v: ChannelConfig = ChannelConfig()
    sensing: SensingConfig = SensingConfig()
    seed: int = 42
    path: object = None
    horizon: float = float("inf")
    """Time limit of the run [s]: V2V messages arriving after it are dropped when sent."""


def channel_warnings(v2v: ChannelConfig, duration: float) -> list[str]:
    """What a V2V setting means for a run of ``duration`` seconds when it lets no message
    (or at most one) arrive; one sentence each."""
    found = []
    if v2v.delay >= duration:
        found.append(f"v2v.delay = {v2v.delay:g} s is not shorter than the run's time limit "
                     f"({duration:.0f} s): no V2V message arrives, LFP followers use their "
                     "fallback u_l = k_ff kappa throughout")
    elif v2v.rate > 0.0 and 1.0 / v2v.rate >= duration:
        found.append(f"v2v.rate = {v2v.rate:g} Hz sends one message in the run's time limit "
                     f"({duration:.0f} s): LFP followers use their fallback almost throughout")
    return found
