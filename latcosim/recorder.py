"""In-memory log of a run: per-step values of every platoon vehicle, grown in chunks."""

from __future__ import annotations

import numpy as np
import pandas as pd


class Recorder:
    """Collects named per-vehicle arrays step by step and turns them into a tidy table.

    Parameters
    ----------
    ids : list of str
        Vehicle ids, leader first.
    labels : dict of arrays, optional
        Per-vehicle labels of the table (default ``index`` 1, 2, ...).
    chunk : int
        Steps allocated at a time.
    """

    def __init__(self, ids: list[str], labels: dict[str, np.ndarray] | None = None,
                 chunk: int = 8192):
        self.ids = list(ids)
        self.labels = {"index": np.arange(1, len(self.ids) + 1)} if labels is None else {
            name: np.asarray(values) for name, values in labels.items()}
        self.chunk = chunk
        self.steps = 0
        self._t = np.empty(chunk)
        self._columns: dict[str, np.ndarray] = {}

    def record(self, t: float, values: dict[str, np.ndarray],
               rows: list[int] | None = None) -> None:
        """Store one step: time ``t`` [s] and arrays over vehicles (over the vehicles
        ``rows`` only, if given: the others, which left the platoon, stay NaN)."""
        k = self.steps
        if k == len(self._t):
            self._t = np.concatenate((self._t, np.empty(self.chunk)))
            for name, array in self._columns.items():
                grown = np.full((len(self._t), len(self.ids)), np.nan, dtype=array.dtype)
                grown[:k] = array[:k]
                self._columns[name] = grown
        self._t[k] = t
        for name, value in values.items():
            array = self._columns.get(name)
            if array is None:
                dtype = bool if np.asarray(value).dtype == bool else float
                fill = False if dtype is bool else np.nan
                array = np.full((len(self._t), len(self.ids)), fill, dtype=dtype)
                self._columns[name] = array
            if rows is None or len(rows) == len(self.ids):
                array[k] = value
            else:
                array[k, rows] = value
        self.steps = k + 1

    def column(self, name: str) -> np.ndarray:
        """Recorded values of ``name`` as a (steps x vehicles) array."""
        return self._columns[name][: self.steps]

    @property
    def times(self) -> np.ndarray:
        """Recorded times [s]."""
        return self._t[: self.steps]

    def to_frame(self, order: list[str]) -> pd.DataFrame:
        """Tidy table, one row per step and vehicle: ``t, vehicle``, the labels (``platoon,
        index``), then ``order`` and any further recorded columns."""
        n = self.steps
        data = {
            "t": np.repeat(self.times, len(self.ids)),
            "vehicle": np.tile(np.array(self.ids, dtype=object), n),
        }
        for name, values in self.labels.items():
            data[name] = np.tile(values, n)
        names = [c for c in order if c in self._columns]
        names += [c for c in self._columns if c not in names]
        for name in names:
            data[name] = self.column(name).reshape(-1)
        return pd.DataFrame(data)
