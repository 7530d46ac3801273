"""The log of a run: per-step values of every platoon vehicle, in blocks handed to a store.

The recorder fills a block of a fixed number of steps in memory (about 2^17 values per
column, at most 8192 steps) and hands every full block to its :class:`VehicleStore`, which
keeps the first block in memory and spills everything to disk once a run outgrows it: the
memory a run holds stays bounded however long it runs.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from latcosim.results.store import VehicleStore


def block_steps(vehicles: int) -> int:
    """Steps per block for ``vehicles`` vehicles: about 2^17 values per column."""
    return int(min(max(2**17 // max(vehicles, 1), 256), 8192))


class Recorder:
    """Collects named per-vehicle arrays step by step and turns them into tidy tables.

    Parameters
    ----------
    ids : list of str
        Vehicle ids, leader first.
    labels : dict of arrays, optional
        Per-vehicle labels of the table (default ``index`` 1, 2, ...).
    chunk : int, optional
        Steps per block (default :func:`block_steps`).
    """

    def __init__(self, ids: list[str], labels: dict[str, np.ndarray] | None = None,
                 chunk: int | None = None):
        self.ids = list(ids)
        self.labels = {"index": np.arange(1, len(self.ids) + 1)} if labels is None else {
            name: np.asarray(values) for name, values in labels.items()}
        self.chunk = chunk or block_steps(len(self.ids))
        self.store = VehicleStore(len(self.ids))
        self.steps = 0
        self._filled = 0
        self._t = np.empty(self.chunk)
        self._columns: dict[str, np.ndarray] = {}
        self._packed: dict[tuple[str, ...], np.ndarray] = {}
        """Blocks of packed columns (:meth:`record`): each column is a view of one."""

    def record(self, t: float, values: dict[str, np.ndarray],
               rows: list[int] | None = None,
               packed: tuple[tuple[str, ...], np.ndarray] | None = None) -> None:
        """Store one step: time ``t`` [s] and arrays over vehicles (over the vehicles
        ``rows`` only, if given: the others, which left the platoon, stay NaN).

        ``packed``: ``(names, array)``, further float columns as the rows of one 2-D array
        (row ``i``: column ``names[i]``), stored in one block and written in one assignment
        a step (the columns come before those of ``values``)."""
        k = self._filled
        if k == self.chunk:
            self.flush()
            k = 0
        self._t[k] = t
        every = rows is None or len(rows) == len(self.ids)
        if packed is not None:
            names, array = packed
            block = self._packed.get(names)
            if block is None:
                block = self._packed[names] = np.full((len(names), self.chunk, len(self.ids)),
                                                      np.nan)
                for i, name in enumerate(names):
                    self._columns[name] = block[i]
            if every:
                block[:, k] = array
            else:
                block[:, k, rows] = array
        for name, value in values.items():
            array = self._columns.get(name)
            if array is None:
                array = self._new_block(np.asarray(value).dtype == bool)
                self._columns[name] = array
            if every:
                array[k] = value
            else:
                array[k, rows] = value
        self._filled = k + 1
        self.steps += 1

    def _new_block(self, boolean: bool) -> np.ndarray:
        if boolean:
            return np.zeros((self.chunk, len(self.ids)), dtype=bool)
        return np.full((self.chunk, len(self.ids)), np.nan)

    def flush(self) -> None:
        """Hand the steps recorded since the last flush to the store."""
        k = self._filled
        if k == 0:
            return
        blocks = {"t": np.repeat(self._t[:k, None], len(self.ids), axis=1)}
        blocks.update({name: array[:k] for name, array in self._columns.items()})
        self.store.append(blocks)
        for array in self._columns.values():
            array[:k] = False if array.dtype == bool else np.nan
        self._filled = 0

    @property
    def names(self) -> list[str]:
        """Recorded column names (``t`` not included)."""
        return list(self._columns)

    def column(self, name: str) -> np.ndarray:
        """Recorded values of ``name`` as a (steps x vehicles) array."""
        self.flush()
        return np.stack([self.store.column(name, k) for k in range(len(self.ids))], axis=1)

    @property
    def times(self) -> np.ndarray:
        """Recorded times [s]."""
        self.flush()
        return self.store.column("t", 0) if self.ids else np.empty(0)

    def vehicle_frame(self, k: int, order: list[str], names: list[str] | None = None,
                      start: int = 0, stop: int | None = None) -> pd.DataFrame:
        """Tidy table of vehicle ``k`` (0-based) over steps ``start .. stop - 1`` (default:
        all): ``t, vehicle, index``, the columns ``names`` (default: ``order`` first, then
        every other recorded column), then the other labels."""
        self.flush()
        if names is None:
            names = [c for c in order if c in self._columns]
            names += [c for c in self._columns if c not in names]
        t = self.store.column("t", k, start, stop) if self.steps else np.empty(0)
        data = {"t": t, "vehicle": np.full(len(t), self.ids[k], dtype=object)}
        if "index" in self.labels:
            data["index"] = np.full(len(t), self.labels["index"][k])
        for name in names:
            # A column another group records but this one does not: missing values (of the
            # contract's type, so a boolean column stays true/false/empty in the files).
            data[name] = (self.store.column(name, k, start, stop) if name in self._columns
                          else _missing(name, len(t)))
        # Further labels (``platoon``) come last, so the contract's column order stays.
        for label, values in self.labels.items():
            data.setdefault(label, np.full(len(t), values[k]))
        return pd.DataFrame(data)

    def frames(self, order: list[str], names: list[str] | None = None,
               steps: int | None = None, vehicles=None):
        """:meth:`vehicle_frame` of every vehicle (or of ``vehicles``), leader first; with
        ``steps``, each vehicle's log in pieces of that many steps."""
        self.flush()
        size = steps or max(self.steps, 1)
        for k in range(len(self.ids)) if vehicles is None else vehicles:
            for start in range(0, max(self.steps, 1), size):
                yield self.vehicle_frame(k, order, names, start, start + size)

    def to_frame(self, order: list[str]) -> pd.DataFrame:
        """Tidy table of all vehicles, one row per step and vehicle (vehicle after vehicle,
        each in time order)."""
        frames = list(self.frames(order))
        if not frames:
            return pd.DataFrame({"t": [], "vehicle": []})
        return pd.concat(frames, ignore_index=True)


def _missing(name: str, rows: int):
    """``rows`` missing values of trajectory column ``name``: nullable booleans for the
    contract's boolean columns, NaN otherwise."""
    from latcosim.results.contract import FILES

    if any(c.name == name and c.type == "bool" for c in FILES["trajectory.csv"]):
        return pd.array([pd.NA] * rows, dtype="boolean")
    return np.full(rows, np.nan)
