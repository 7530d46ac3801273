"""Fixed-size ring buffers of samples, one row per receiving vehicle (vectorised).

Both information channels keep a short history of what a predecessor did: onboard sensing
keeps its travelled path (:mod:`latcosim.sensing`), V2V keeps its messages
(:mod:`latcosim.v2v`). Samples are counted from 0 per row; sample ``k`` of a row lives in
column ``k % capacity``.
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
        self.data = {name: np.zeros((rows, self.capacity)) for name in channels}
        self.count = np.zeros(rows, dtype=np.int64)

    def append(self, mask: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """Append one sample to the rows selected by ``mask`` (values: arrays over all rows)."""
        rows = np.flatnonzero(mask)
        if len(rows) == 0:
            return
        col = self.count[rows] % self.capacity
        for name, array in self.data.items():
            array[rows, col] = values[name][rows]
        self.count[rows] += 1

    def last(self, name: str) -> np.ndarray:
        """Latest sample of channel ``name`` of each row (undefined for empty rows)."""
        return self.data[name][np.arange(self.rows), (self.count - 1) % self.capacity]

    def window(self, start: np.ndarray, width: int) -> np.ndarray:
        """Sample numbers ``start .. start + width - 1`` per row, clipped to the stored ones.

        Returns an (rows x width) int array of sample numbers; clipping repeats the first or
        last stored sample, which callers treat as a zero-length segment.
        """
        oldest = np.maximum(self.count - self.capacity, 0)
        newest = np.maximum(self.count - 1, 0)
        samples = start[:, None] + np.arange(width)[None, :]
        return np.clip(samples, oldest[:, None], newest[:, None])

    def take(self, name: str, samples: np.ndarray) -> np.ndarray:
        """Values of channel ``name`` at sample numbers (rows x k)."""
        rows = np.arange(self.rows)[:, None]
        return self.data[name][rows, samples % self.capacity]
