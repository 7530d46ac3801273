"""V2V messages indexed by arc length of the desired path.

Each vehicle broadcasts, every step, its arc length ``l`` [m] and named values (its output
``y``, its arc-length derivative ``y'`` and its learned input ``u_l``); its follower keeps them
and evaluates them at its own arc length by linear interpolation in ``l``.
"""

from __future__ import annotations

import numpy as np

from tests.unit.reference.history import History

NARROW = 8
"""Messages searched first from each follower's pointer (the pointer moves about one message
per step); the full window (64 messages) only where these do not decide."""


class MessageBuffers:
    """Received messages of ``followers`` vehicles (row ``j``: follower ``j + 1``).

    Parameters
    ----------
    followers : int
        Number of receiving vehicles.
    channels : tuple of str
        Names of the values in a message (``l`` is added).
    min_spacing : float
        A message is kept once the sender's ``l`` advanced this far [m].
    history_length : float
        Arc length of messages kept [m]; must exceed the spacing between vehicles.
    """

    def __init__(self, followers: int, channels: tuple[str, ...], min_spacing: float = 0.05,
                 history_length: float = 400.0):
        capacity = int(2 ** np.ceil(np.log2(history_length / min_spacing + 1)))
        self.channels = channels
        self.history = History(followers, ("l", *channels), capacity)
        self.min_spacing = min_spacing
        self.pointer = np.zeros(followers, dtype=np.int64)
        self._width = 64

    def send(self, l: np.ndarray, values: dict[str, np.ndarray],
             delivered: np.ndarray | None = None) -> None:
        """Deliver the senders' messages (arrays over followers: row ``j`` from vehicle ``j``),
        to the rows ``delivered`` only if given; a message older than the last kept is
        dropped."""
        h = self.history
        mask = l >= h.last("l") + self.min_spacing
        if not h.filled:
            mask |= h.count == 0
        if delivered is not None:
            mask &= delivered
        h.append(mask, {"l": l, **values})

    def relink(self, remove: int, relocate: int | None) -> None:
        """Drop row ``remove``; row ``relocate`` now serves a follower farther back, so its
        search pointer is found again from all its stored messages."""
        self.history.remove_row(remove)
        self.pointer = np.delete(self.pointer, remove)
        self._relocate = getattr(self, "_relocate", set())
        self._relocate = {r - (r > remove) for r in self._relocate if r != remove}
        if relocate is not None:
            self._relocate.add(relocate)

    def _find(self, l: np.ndarray) -> None:
        """Global search of the pointer of rows marked by :meth:`relink`."""
        h = self.history
        for row in getattr(self, "_relocate", ()):
            samples, stored = h.stored(row)
            self.pointer[row] = samples[max(int(np.searchsorted(stored[:, 0], l[row])) - 1, 0)]
        self._relocate = set()

    def receive(self, l: np.ndarray):
        """Messages interpolated at the followers' arc lengths ``l`` [m].

        Returns ``(values, valid)``: a dict of arrays over followers and a bool array, false
        where no received message brackets ``l`` (values are then zero).
        """
        if getattr(self, "_relocate", None):
            self._find(l)
        found = self._bracket(l, NARROW)
        if found is None:
            found = self._bracket(l, self._width)
        mixed, valid = found
        return {name: mixed[:, k] for k, name in enumerate(self.channels, start=1)}, valid

    def _bracket(self, l: np.ndarray, width: int):
        """The stored messages that bracket ``l`` among ``width`` from two before each row's
        pointer, interpolated at ``l``: ``(messages, valid)``, the messages (rows x (l,
        channels...)). Moves the pointers.

        A search narrower than the full window (``self._width``) looks at the first ``width``
        messages of the full window, so what it decides is what the full window decides; it
        returns None (and changes nothing) where it cannot decide, for ``l`` at or past its
        last message on some row.
        """
        h = self.history
        samples = h.window(self.pointer - 2, width)
        both = h.take_all(samples)  # (rows, width, 1 + channels)
        ls = both[:, :, 0]
        # Messages at or before l (ls is sorted): the pair is (at - 1, at).
        at = np.add.reduce(ls <= l[:, None], axis=1)
        rows = h.row_numbers
        if width < self._width and len(at):
            if at.max() == width:
                return None
            if at.min() > 0:
                # Inside the window on every row: l0 <= l < l1, all valid.
                below = at - 1
                first, second = both[rows, below], both[rows, at]
                self.pointer = samples[rows, below]
                l0 = first[:, 0]
                f = (l - l0) / (second[:, 0] - l0)
                return first + f[:, None] * (second - first), np.ones(len(l), bool)
        below = at - 1
        # The pair ends at the newest message at the latest (a query at its l is valid).
        last = np.maximum(h.count - 1, 0) - (self.pointer - 2) - 1
        i0 = np.maximum(np.minimum(np.minimum(below, width - 2), last), 0)
        first, second = both[rows, i0], both[rows, i0 + 1]
        l0, l1 = first[:, 0], second[:, 0]
        valid = (below >= 0) & (l0 <= l) & (l <= l1) & (l1 > l0)
        f = np.where(valid, (l - l0) / np.where(l1 > l0, l1 - l0, 1.0), 0.0)
        # Follow valid data; when the query ran past the window, slide the window forward.
        beyond = ~valid & (l > ls[:, -1])
        k0 = samples[rows, i0]
        self.pointer = np.where(valid, k0, np.where(beyond, samples[:, -1] - 2, self.pointer))
        mixed = np.where(valid[:, None], first + f[:, None] * (second - first), 0.0)
        return mixed, valid
