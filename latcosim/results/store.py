"""Per-vehicle columns of a run's log, appended in blocks: in memory, then on disk.

A long run must not hold its whole log in memory. The recorder hands its blocks of steps to
a :class:`VehicleStore`: the first block stays in memory; once a second one comes, every
block goes to one raw ``float64``/``bool`` file per column and vehicle in a temporary
folder (removed with the store). Everything afterwards reads one vehicle at a time
(:meth:`VehicleStore.column`), so post-processing and export need memory for one vehicle's
log, not the run's.
"""

from __future__ import annotations

import shutil
import tempfile
import weakref
from pathlib import Path

import numpy as np


class VehicleStore:
    """Columns over steps for each of ``vehicles`` vehicles.

    Parameters
    ----------
    vehicles : int
        Number of vehicles (columns of every block).
    directory : Path, optional
        Where spilled blocks go (default: a new temporary folder, made when needed).
    """

    def __init__(self, vehicles: int, directory: Path | None = None):
        self.vehicles = vehicles
        self.steps = 0
        self._memory: dict[str, list[np.ndarray]] = {}
        self._dtypes: dict[str, np.dtype] = {}
        self._directory = Path(directory) if directory is not None else None
        self._spilled = False
        self._finalizer = None

    @property
    def spilled(self) -> bool:
        """Blocks are on disk."""
        return self._spilled

    def append(self, blocks: dict[str, np.ndarray]) -> None:
        """Append one block of steps: arrays (steps x vehicles) by column name; every call
        gives the same names and the same number of steps for each."""
        steps = len(next(iter(blocks.values())))
        if not self._spilled and self.steps and self._memory:
            self._spill()
        for name, block in blocks.items():
            if name not in self._dtypes:
                self._dtypes[name] = block.dtype
                if self.steps:  # a column first recorded now: earlier steps get the fill
                    fill = np.zeros if block.dtype == bool else (
                        lambda shape: np.full(shape, np.nan))
                    earlier = fill((self.steps, self.vehicles))
                    if self._spilled:
                        self._write(name, earlier)
                    else:
                        self._memory[name] = [earlier]
            if self._spilled:
                self._write(name, block)
            else:
                self._memory.setdefault(name, []).append(np.array(block, copy=True))
        self.steps += steps

    def column(self, name: str, vehicle: int, start: int = 0, stop: int | None = None
               ) -> np.ndarray:
        """Steps ``start .. stop - 1`` (default: all) of column ``name`` for vehicle
        ``vehicle`` (0-based)."""
        stop = self.steps if stop is None else min(stop, self.steps)
        if not self._spilled:
            parts = self._memory.get(name, [])
            if not parts:
                return np.empty(0, dtype=self._dtypes.get(name, float))
            return np.concatenate([p[:, vehicle] for p in parts])[start:stop]
        dtype = self._dtypes[name]
        return np.fromfile(self._file(name, vehicle), dtype=dtype, count=max(stop - start, 0),
                           offset=start * dtype.itemsize)

    @property
    def names(self) -> list[str]:
        """Stored column names, in the order they first came."""
        return list(self._dtypes)

    def close(self) -> None:
        """Remove the spilled files."""
        if self._finalizer is not None:
            self._finalizer()

    # -- disk ----------------------------------------------------------------------------------
    def _spill(self) -> None:
        if self._directory is None:
            self._directory = Path(tempfile.mkdtemp(prefix="latcosim_store_"))
            self._finalizer = weakref.finalize(self, shutil.rmtree, self._directory, True)
        else:
            self._directory.mkdir(parents=True, exist_ok=True)
        self._spilled = True
        memory, self._memory = self._memory, {}
        for name, parts in memory.items():
            for part in parts:
                self._write(name, part)

    def _file(self, name: str, vehicle: int) -> Path:
        return self._directory / f"{name}.{vehicle}.bin"

    def _write(self, name: str, block: np.ndarray) -> None:
        block = np.ascontiguousarray(block.T, dtype=self._dtypes[name])
        for k in range(self.vehicles):
            with open(self._file(name, k), "ab") as file:
                block[k].tofile(file)
