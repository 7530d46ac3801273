"""V2V messages indexed by arc length of the desired path.

Each vehicle broadcasts, every step, its arc length ``l`` [m] and named values (its output
``y``, its arc-length derivative ``y'`` and its learned input ``u_l``); its follower keeps them
and evaluates them at its own arc length by linear interpolation in ``l``.
"""

from __future__ import annotations

import numpy as np

from latcosim import kernels
from latcosim.information.history import History

WIDTH = 64
"""Messages searched from two before each follower's pointer (the pointer moves about one
message per step, so the search stops after a few)."""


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
        self._width = WIDTH
        self._relocate: set[int] = set()

    def send(self, l: np.ndarray, values: dict[str, np.ndarray],
             delivered: np.ndarray | None = None) -> None:
        """Deliver the senders' messages (arrays over followers: row ``j`` from vehicle ``j``),
        to the rows ``delivered`` only if given; a message older than the last kept is
        dropped."""
        h = self.history
        sample = np.empty((h.rows, len(h.channels)))
        sample[:, 0] = l
        for name in self.channels:
            sample[:, h.channels[name]] = values[name]
        self.send_rows(sample, delivered)

    def everyone(self) -> np.ndarray:
        """The mask that delivers a message to every row."""
        return np.full(self.history.rows, True)

    def send_rows(self, sample: np.ndarray, delivered: np.ndarray | None = None) -> None:
        """:meth:`send` of packed messages (rows x (l, channels...))."""
        h = self.history
        if delivered is None:
            delivered = self.everyone()
        h.counted(*kernels.send_messages(h.values, h.count, h.newest, sample,
                                         self.min_spacing, delivered))

    def relink(self, remove: int, relocate: int | None) -> None:
        """Drop row ``remove``; row ``relocate`` now serves a follower farther back, so its
        search pointer is found again from all its stored messages."""
        self.history.remove_row(remove)
        self.pointer = np.delete(self.pointer, remove)
        self._relocate = {r - (r > remove) for r in self._relocate if r != remove}
        if relocate is not None:
            self._relocate.add(relocate)

    def _find(self, l: np.ndarray) -> None:
        """Global search of the pointer of rows marked by :meth:`relink`."""
        h = self.history
        for row in self._relocate:
            samples, stored = h.stored(row)
            self.pointer[row] = samples[max(int(np.searchsorted(stored[:, 0], l[row])) - 1, 0)]
        self._relocate = set()

    @property
    def width(self) -> int:
        """Messages searched from two before each pointer."""
        return self._width

    @property
    def relocating(self) -> bool:
        """Some row's pointer is to be found again (:meth:`relink`) before a receive."""
        return bool(self._relocate)

    def locate(self, l: np.ndarray) -> None:
        """Find the pointers of rows marked by :meth:`relink` (before a receive)."""
        if self._relocate:
            self._find(l)

    def receive(self, l: np.ndarray):
        """Messages interpolated at the followers' arc lengths ``l`` [m]
        (:func:`latcosim.kernels.receive_messages`).

        Returns ``(values, valid)``: a dict of arrays over followers and a bool array, false
        where no received message brackets ``l`` (values are then zero).
        """
        self.locate(l)
        h = self.history
        mixed, valid = kernels.receive_messages(h.values, h.count, self.pointer,
                                                np.ascontiguousarray(l, dtype=float),
                                                self._width)
        return {name: mixed[:, k] for k, name in enumerate(self.channels, start=1)}, valid
