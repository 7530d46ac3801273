"""V2V messages indexed by arc length of the desired path.

Each vehicle broadcasts, every step, its arc length ``l`` [m] and named values (its output
``y``, its arc-length derivative ``y'`` and its learned input ``u_l``); its follower keeps them
and evaluates them at its own arc length by linear interpolation in ``l``.
"""

from __future__ import annotations

import numpy as np

from latcosim.history import History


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
        mask = (l >= h.last("l") + self.min_spacing) | (h.count == 0)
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
            n = int(min(h.count[row], h.capacity))
            samples = np.arange(h.count[row] - n, h.count[row])
            stored = h.values[row, samples % h.capacity, 0]
            self.pointer[row] = samples[max(int(np.searchsorted(stored, l[row])) - 1, 0)]
        self._relocate = set()

    def receive(self, l: np.ndarray):
        """Messages interpolated at the followers' arc lengths ``l`` [m].

        Returns ``(values, valid)``: a dict of arrays over followers and a bool array, false
        where no received message brackets ``l`` (values are then zero).
        """
        h = self.history
        if getattr(self, "_relocate", None):
            self._find(l)
        samples = h.window(self.pointer - 2, self._width)
        ls = h.take("l", samples)
        below = np.sum(ls <= l[:, None], axis=1) - 1
        rows = np.arange(h.rows)
        i0 = np.minimum(np.maximum(below, 0), self._width - 2)
        k0, k1 = samples[rows, i0], samples[rows, i0 + 1]
        both = h.take_all(np.stack((k0, k1), axis=1))
        l0, l1 = both[:, 0, 0], both[:, 1, 0]
        valid = (below >= 0) & (l0 <= l) & (l <= l1) & (l1 > l0)
        f = np.where(valid, (l - l0) / np.where(l1 > l0, l1 - l0, 1.0), 0.0)
        # Follow valid data; when the query ran past the window, slide the window forward.
        beyond = ~valid & (l > ls[:, -1])
        self.pointer = np.where(valid, k0, np.where(beyond, samples[:, -1] - 2, self.pointer))
        mixed = np.where(valid[:, None], both[:, 0, 1:] + f[:, None] * (both[:, 1, 1:]
                                                                        - both[:, 0, 1:]), 0.0)
        return {name: mixed[:, k] for k, name in enumerate(self.channels)}, valid
