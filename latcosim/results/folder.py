"""Result folders that cannot lose a user's file: claimed before the run, locked during it,
written atomically at its end.

A results folder is *latcosim's* when its ``meta.json`` carries the marker
(:data:`MARKER`, written by every export; folders of earlier versions are recognised by
their ``versions.latcosim`` entry). :func:`claim` accepts a folder that does not exist yet
(it is created, parents included), an empty one, or one of latcosim's; anything else is
refused before SUMO starts unless the user asks (``overwrite``), and even then only the
files of the results contract are replaced: a ``config.toml`` latcosim did not write stays,
and the resolved config goes to :data:`RESOLVED_CONFIG` instead. The claim holds an
exclusive lock (``.latcosim.lock`` in the folder, ``flock``) until the run is written, so a
second run into the same folder is refused with one line.

:func:`write_atomically` writes every file into a temporary folder beside the target and
then moves them into place, ``meta.json`` last and the old ``meta.json`` removed first: at
any moment the folder holds the old complete result, or the new one, or files without a
``meta.json`` (which readers report as an unfinished write), never a ``meta.json`` over
tables of another run.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from latcosim.exceptions import LatcosimError

MARKER = "latcosim_results"
"""Key of ``meta.json`` that marks a latcosim results folder (its value: the format number)."""

FORMAT = 1
"""Format number written under :data:`MARKER`."""

LOCK_NAME = ".latcosim.lock"
"""The lock file inside a claimed folder."""

RESOLVED_CONFIG = "config.resolved.toml"
"""Where the resolved config goes when ``config.toml`` is the user's own file."""

OWN_FILES = ("path.csv", "trajectory.csv", "errors.csv", "summary.csv", "events.csv",
             "path.parquet", "trajectory.parquet", "errors.parquet", "summary.parquet",
             "events.parquet", "fcd.xml", "meta.json", "config.toml", RESOLVED_CONFIG,
             "theory_check.csv", "theory_check.json")
"""Files of a results folder that latcosim writes (and may replace)."""

IGNORED = {LOCK_NAME, "stdout.txt", "stderr.txt", "done.json", "sumo.log"}
"""Files that do not make a folder someone else's (the lock, a sweep point's logs)."""


class FolderError(LatcosimError):
    """A results folder that must not be written, or cannot be."""


def is_latcosim_meta(data) -> bool:
    """``meta.json`` content written by latcosim (this version's marker, or an earlier
    version's ``versions.latcosim``)."""
    if not isinstance(data, dict):
        return False
    versions = data.get("versions")
    return MARKER in data or (isinstance(versions, dict) and "latcosim" in versions)


def read_meta(folder: Path) -> dict | None:
    """The folder's ``meta.json`` as a dict, or None if it is missing or not latcosim's."""
    try:
        data = json.loads((Path(folder) / "meta.json").read_text())
    except (OSError, ValueError):
        return None
    return data if is_latcosim_meta(data) else None


def config_file_name(meta: dict) -> str:
    """Name of the resolved config file of a result with this ``meta.json``."""
    marker = meta.get(MARKER)
    name = marker.get("config_file") if isinstance(marker, dict) else None
    return name if name in ("config.toml", RESOLVED_CONFIG) else "config.toml"


def _foreign(folder: Path) -> list[str]:
    """Names in ``folder`` that make it someone else's (empty for latcosim's folders)."""
    names = sorted(p.name for p in folder.iterdir() if p.name not in IGNORED)
    if not names or read_meta(folder) is not None:
        return []
    return names


class Claim:
    """An exclusive hold on a results folder (see :func:`claim`); release with
    :meth:`release` or use as a context manager."""

    def __init__(self, folder: Path, created: bool, own_config: bool, handle):
        self.folder, self.created, self.own_config = folder, created, own_config
        self._handle = handle
        self.written = False

    @property
    def config_name(self) -> str:
        """File name of the resolved config in this folder."""
        return "config.toml" if self.own_config else RESOLVED_CONFIG

    def release(self) -> None:
        """Drop the lock; a folder created by the claim and never written is removed."""
        if self._handle is None:
            return
        lock = self.folder / LOCK_NAME
        if self.created and not self.written:
            try:
                lock.unlink()
                log = self.folder / "sumo.log"
                if log.is_file() and log.stat().st_size == 0:
                    log.unlink()
                self.folder.rmdir()  # only if nothing else is in it (a SUMO log stays)
            except OSError:
                pass
        self._handle.close()
        self._handle = None

    def __enter__(self) -> Claim:  # noqa: PYI034
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _lock(folder: Path, what: str):
    """Open and lock ``folder/.latcosim.lock`` (non-blocking); raise if another process
    holds it."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on POSIX: no lock
        fcntl = None
    try:
        handle = open(folder / LOCK_NAME, "a+")  # noqa: SIM115 - held until release()
    except OSError as exc:
        raise FolderError(f"cannot write into {what} {folder}: {exc.strerror}: choose a "
                          "writable folder") from None
    if fcntl is not None:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            handle.close()
            raise FolderError(f"{what} {folder} is in use by another latcosim process (pid "
                              f"{holder}): wait for it to finish, or choose another "
                              "folder") from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return handle


def locked_by_other(folder: Path) -> bool:
    """Another live process holds ``folder``'s lock (without taking it)."""
    try:
        handle = _lock(Path(folder), "folder")
    except FolderError as exc:
        return "in use" in str(exc)
    handle.close()
    return False


def clear_for_rerun(folder: Path) -> bool:
    """Empty ``folder`` (its lock file stays) while holding its lock; False, touching
    nothing, if another live process holds it."""
    folder = Path(folder)
    try:
        handle = _lock(folder, "folder")
    except FolderError:
        return False
    try:
        for entry in folder.iterdir():
            if entry.name == LOCK_NAME:
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    finally:
        handle.close()
    return True


def claim(folder: Path, overwrite: bool = False, what: str = "results folder") -> Claim:
    """Check, create and lock a results folder before a run (see the module docstring).

    Raises :class:`FolderError` (one line naming the folder and the fix) for a path that is
    a file, cannot be created or written, holds someone else's files (without
    ``overwrite``), or is locked by another run.
    """
    folder = Path(folder)
    if str(folder).strip() == "":
        raise FolderError(f"the {what} is empty: give a folder name")
    folder = folder.expanduser().absolute()
    if folder.exists() and not folder.is_dir():
        raise FolderError(f"{what} {folder} is a file, not a folder: choose another path")
    for parent in folder.parents:
        if parent.exists() and not parent.is_dir():
            raise FolderError(f"cannot create {what} {folder}: {parent} is a file")
        if parent.exists():
            break
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FolderError(f"cannot create {what} {folder}: {exc.strerror}: choose a writable "
                          "place") from None
    if not os.access(folder, os.W_OK | os.X_OK) or not os.access(folder.parent, os.W_OK):
        raise FolderError(f"{what} {folder} (or its parent, where the results are first "
                          "written) is not writable: choose a writable place")
    foreign = [] if created else _foreign(folder)
    if foreign and not overwrite:
        shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        raise FolderError(f"{what} {folder} holds files that are not a latcosim result "
                          f"({shown}): choose another folder, or give --overwrite to replace "
                          "only latcosim's own files there")
    handle = _lock(folder, what)
    meta = read_meta(folder)
    own_config = not (folder / "config.toml").exists() or (
        meta is not None and config_file_name(meta) == "config.toml")
    return Claim(folder, created, own_config, handle)


def write_atomically(folder: Path, writers: dict[str, Callable[[Path], object]],
                     stale: tuple[str, ...] = ()) -> None:
    """Write files into ``folder`` through a temporary folder beside it.

    ``writers`` maps a file name to a function writing that file at the path it is given;
    ``meta.json``, if among them, is moved into place last, after the old one is removed.
    Files named in ``stale`` (latcosim's own files of an earlier result that this one does
    not write) are removed too.
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        temporary = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".partial",
                                          dir=folder.parent))
    except OSError as exc:
        raise FolderError(f"cannot write results into {folder}: {exc.strerror}: choose a "
                          "writable place") from None
    try:
        for name, write in writers.items():
            write(temporary / name)
        try:
            (folder / "meta.json").unlink(missing_ok=True)
            for name in stale:
                if name not in writers:
                    (folder / name).unlink(missing_ok=True)
            for name in sorted(writers, key=lambda n: n == "meta.json"):
                os.replace(temporary / name, folder / name)
        except OSError as exc:
            raise FolderError(f"cannot move the results into {folder}: {exc.strerror}") from None
    finally:
        shutil.rmtree(temporary, ignore_errors=True)
