"""Fixed-size ring buffers of samples, one row per receiving vehicle (vectorised).

Both information channels keep a short history of what a predecessor did: onboard sensing
keeps its travelled path (:mod:`latcosim.sensing`), V2V keeps its messages
(:mod:`latcosim.v2v`). Samples are counted from 0 per row; sample ``k`` of a row lives in
column ``k % capacity``. All channels share one array, so a lookup of every channel at a set
of samples is one indexing operation.
"""

from __future__ import annotations

import numpy as np


class History:
    """Ring buffers of named float channels.

    Parameters
    ----------
    rows : int
        Number of independent buffers (one per following vehicle).
    channels : tuple of str
        Names of the stored quantities.
    capacity : int
        Samples kept per row; older ones are overwritten.
    """

    def __init__(self, rows: int, channels: tuple[str, ...], capacity: int):
        self.rows = rows
        self.capacity = int(capacity)
        self.channels = {name: k for k, name in enumerate(channels)}
        self.values = np.zeros((rows, self.capacity, len(channels)))
        self.count = np.zeros(rows, dtype=np.int64)
        self._rows = np.arange(rows)

    def append(self, mask: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """Append one sample to the rows selected by ``mask`` (values: arrays over all rows)."""
        rows = np.flatnonzero(mask)
        if len(rows) == 0:
            return
        sample = np.stack([values[name] for name in self.channels], axis=-1)
        self.values[rows, self.count[rows] % self.capacity] = sample[rows]
        self.count[rows] += 1

    def remove_row(self, row: int) -> None:
        """Drop one row (a follower that left, or whose predecessor left)."""
        self.values = np.delete(self.values, row, axis=0)
        self.count = np.delete(self.count, row)
        self.rows -= 1
        self._rows = np.arange(self.rows)

    def last(self, name: str) -> np.ndarray:
        """Latest sample of channel ``name`` of each row (undefined for empty rows)."""
        return self.values[self._rows, (self.count - 1) % self.capacity, self.channels[name]]

    def window(self, start: np.ndarray, width: int) -> np.ndarray:
        """Sample numbers ``start .. start + width - 1`` per row, clipped to the stored ones.

        Returns an (rows x width) int array of sample numbers; clipping repeats the first or
        last stored sample, which callers treat as a zero-length segment.
        """
        oldest = np.maximum(self.count - self.capacity, 0)
        newest = np.maximum(self.count - 1, 0)
        samples = start[:, None] + np.arange(width)[None, :]
        return np.minimum(np.maximum(samples, oldest[:, None]), newest[:, None])

    def take(self, name: str, samples: np.ndarray) -> np.ndarray:
        """Values of channel ``name`` at sample numbers (rows x k)."""
        return self.values[self._rows[:, None], samples % self.capacity, self.channels[name]]

    def take_all(self, samples: np.ndarray) -> np.ndarray:
        """Every channel at sample numbers (rows x k): array (rows x k x channels)."""
        return self.values[self._rows[:, None], samples % self.capacity]
