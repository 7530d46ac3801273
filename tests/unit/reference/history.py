"""Fixed-size ring buffers of samples, one row per receiving vehicle (vectorised).

Both information channels keep a short history of what a predecessor did: onboard sensing
keeps its travelled path (:mod:`latcosim.information.sensing`), V2V keeps its messages
(:mod:`latcosim.information.v2v`). Samples are counted from 0 per row; sample ``k`` of a row lives
in slot ``k % capacity``. All channels share one array, so a lookup of every channel at a set
of samples is one indexing operation; a slot holds every row, so that the usual append (every
row, all rows equally long) writes one contiguous block.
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
        self.values = np.zeros((self.capacity, rows, len(channels)))
        """Slot x row x channel."""
        self.count = np.zeros(rows, dtype=np.int64)
        self._newest = np.zeros((rows, len(channels)))
        self._ranges: dict[int, np.ndarray] = {}
        self._index_rows()

    def _index_rows(self) -> None:
        """Lookup helpers for the current rows."""
        self._rows = np.arange(self.rows)
        # The values as one table of (slot, row) entries: entry slot * rows + row.
        self._table = self.values.reshape(-1, self.values.shape[-1])
        self._none = np.zeros((self.rows, 1), dtype=np.int64)
        self._counted()

    def _counted(self) -> None:
        """The fewest and most samples of any row (Python ints)."""
        self._fewest = int(self.count.min()) if self.rows else 0
        self._most = int(self.count.max()) if self.rows else 0
        self._bounds = None

    def _stored(self) -> tuple[np.ndarray, np.ndarray]:
        """Oldest and newest stored sample number of each row, as columns (0 if empty)."""
        if self._bounds is None:
            count = self.count[:, None]
            oldest = (np.maximum(count - self.capacity, 0) if self._most > self.capacity else
                      self._none)
            newest = count - 1 if self._fewest > 0 else np.maximum(count - 1, 0)
            self._bounds = (oldest, newest)
        return self._bounds

    def append(self, mask: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """Append one sample to the rows selected by ``mask`` (values: arrays over all rows)."""
        sample = np.array([values[name] for name in self.channels], dtype=float).T
        if mask.all():
            if self._fewest == self._most:
                self.values[self._most % self.capacity] = sample
            else:
                self.values[self.count % self.capacity, self._rows] = sample
            self.count += 1
            self._newest = sample
            self._fewest += 1
            self._most += 1
            self._bounds = None
            return
        rows = np.flatnonzero(mask)
        if len(rows) == 0:
            return
        sample = sample[rows]
        self.values[self.count[rows] % self.capacity, rows] = sample
        self.count[rows] += 1
        self._newest = self._newest.copy()
        self._newest[rows] = sample
        self._counted()

    def remove_row(self, row: int) -> None:
        """Drop one row (a follower that left, or whose predecessor left)."""
        self.values = np.delete(self.values, row, axis=1)
        self.count = np.delete(self.count, row)
        self._newest = np.delete(self._newest, row, axis=0)
        self.rows -= 1
        self._index_rows()

    @property
    def row_numbers(self) -> np.ndarray:
        """``0 .. rows - 1`` (do not modify)."""
        return self._rows

    @property
    def filled(self) -> bool:
        """Every row holds at least one sample."""
        return self._fewest > 0

    def last(self, name: str) -> np.ndarray:
        """Latest sample of channel ``name`` of each row (undefined for empty rows)."""
        return self._newest[:, self.channels[name]]

    def stored(self, row: int) -> tuple[np.ndarray, np.ndarray]:
        """All samples kept of one row, oldest first: ``(sample numbers, values)``, the
        values (samples x channels)."""
        n = int(min(self.count[row], self.capacity))
        samples = np.arange(self.count[row] - n, self.count[row])
        return samples, self.values[samples % self.capacity, row]

    def window(self, start: np.ndarray, width: int) -> np.ndarray:
        """Sample numbers ``start .. start + width - 1`` per row, clipped to the stored ones.

        Returns an (rows x width) int array of sample numbers; clipping repeats the first or
        last stored sample, which callers treat as a zero-length segment.
        """
        offsets = self._ranges.get(width)
        if offsets is None:
            offsets = self._ranges[width] = np.arange(width)
        return self.clip(start[:, None] + offsets, out=True)

    def clip(self, samples: np.ndarray, out: bool = False) -> np.ndarray:
        """Sample numbers (rows x k) clipped to each row's stored ones (``out``: in place)."""
        oldest, newest = self._stored()
        samples = np.maximum(samples, oldest, out=samples if out else None)
        return np.minimum(samples, newest, out=samples)

    def take(self, name: str, samples: np.ndarray) -> np.ndarray:
        """Values of channel ``name`` at sample numbers (rows x k)."""
        return self.values[samples % self.capacity, self._rows[:, None], self.channels[name]]

    def take_all(self, samples: np.ndarray) -> np.ndarray:
        """Every channel at sample numbers (rows x k): array (rows x k x channels)."""
        return self._table.take(samples % self.capacity * self.rows + self._rows[:, None],
                                axis=0)
