"""Running a sweep: every point in its own ``latcosim run`` subprocess, locally or on Dask.

libsumo runs one simulation per process, and a SUMO crash must not end the sweep, so
:func:`run_point` (the one task of both backends) starts a fresh
``python -m latcosim.cli run BASE --set ... --out RUN_DIR --quiet``, keeps its stderr in
``RUN_DIR/stderr.txt`` and writes ``RUN_DIR/done.json``: ``status`` (``ok``, ``failed``:
exit status not 0 or killed, ``incomplete``: exit status 2 with ``"complete": false`` in
``meta.json``), ``error`` (the run's message, or the last line of its stderr), wall time.
A point whose folder has ``meta.json`` and ``done.json`` is done and skipped when the sweep
runs again; so an interrupted sweep resumes where it stopped, and a point that failed
before writing results is retried.

Backends: a thread pool of ``workers`` supervising subprocesses on this machine, or a Dask
scheduler (``distributed.Client(address)``); its workers need the same Python environment
and the same filesystem paths (all paths here are absolute). Each Dask worker thread
supervises one subprocess, so ``--nthreads`` is the number of simultaneous runs per worker.

After the points, ``OUT/sweep_summary.csv`` (:func:`summary_table`) has one row per point
and vehicle; ``OUT/sweep.json`` records the sweep, its points and the versions.
"""

from __future__ import annotations

import json
import os
import platform
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from latcosim.cosim.interrupts import PARENT_ENV
from latcosim.exceptions import LatcosimError
from latcosim.studies.sweep_plan import Point, Sweep, expand, load_sweep, render

STATUSES = ("ok", "failed", "incomplete")
"""Outcomes recorded in ``done.json``; ``interrupted`` runs record nothing (they rerun), nor
do ``busy`` ones (their folder is held by another live process: left alone)."""

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

_RUNNING: set[subprocess.Popen] = set()
_LOCK = threading.Lock()
_STOP = threading.Event()  # set on Ctrl-C: runs about to start are not started


def is_done(run_dir: Path) -> bool:
    """The run finished earlier (it has ``meta.json`` and ``done.json``)."""
    return (run_dir / "meta.json").is_file() and (run_dir / "done.json").is_file()


def _read_json(file: Path) -> dict:
    try:
        data = json.loads(file.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _last_line(file: Path) -> str:
    try:
        lines = [line.strip() for line in file.read_text(errors="replace").splitlines()]
    except OSError:
        return ""
    lines = [line for line in lines if line]
    return lines[-1].removeprefix("latcosim: error: ") if lines else ""


def _outcome(returncode: int, run_dir: Path) -> tuple[str, str]:
    """``(status, error)`` of a finished ``latcosim run`` subprocess."""
    meta = _read_json(run_dir / "meta.json")
    if returncode in (EXIT_INTERRUPTED, -signal.SIGINT):
        return "interrupted", "interrupted"
    if returncode == 0:
        if meta.get("complete") is True:
            return "ok", ""
        return "failed", "the run exited 0 without a complete meta.json"
    if returncode == EXIT_USAGE and meta and meta.get("complete") is False:
        return "incomplete", str(meta.get("message", ""))
    last = _last_line(run_dir / "stderr.txt")
    if last == "KeyboardInterrupt":  # SIGINT while Python was still starting the run
        return "interrupted", "interrupted"
    if returncode < 0:
        name = signal.Signals(-returncode).name
        return "failed", f"killed by {name}" + (f" after: {last}" if last else "")
    return "failed", last or f"exit status {returncode}"


def run_point(point: Point) -> dict:
    """Run one point in a fresh subprocess; returns its record (also ``done.json``).

    The record: ``hash``, ``status``, ``error``, ``returncode``, ``started`` (Unix time
    [s]), ``wall_time_s``, and the ``host`` and ``pid`` of the supervising process (this
    one, or a Dask worker).
    An interrupted run (SIGINT) gets status ``interrupted`` and no ``done.json``.
    """
    from latcosim.results.folder import clear_for_rerun

    run_dir = Path(point.run_dir)
    if _STOP.is_set():
        return {"hash": point.hash, "status": "interrupted", "error": "interrupted"}
    if run_dir.is_dir() and not clear_for_rerun(run_dir):
        return {"hash": point.hash, "status": "busy",
                "error": f"{run_dir} is held by another live latcosim process: left alone"}
    if run_dir.exists() and not run_dir.is_dir():
        run_dir.unlink()
    run_dir.mkdir(parents=True, exist_ok=True)
    command = [sys.executable, "-m", "latcosim.cli", "run", point.base]
    for override in point.overrides:
        command += ["--set", override]
    command += ["--out", str(run_dir), "--quiet"]
    start, started = time.perf_counter(), time.time()
    try:
        with open(run_dir / "stdout.txt", "w") as out, open(run_dir / "stderr.txt", "w") as err:
            process = subprocess.Popen(command, stdout=out, stderr=err, cwd=run_dir,
                                       start_new_session=True,
                                       env={**os.environ, PARENT_ENV: str(os.getpid())})
            with _LOCK:
                _RUNNING.add(process)
                if _STOP.is_set():
                    process.send_signal(signal.SIGINT)
            try:
                returncode = process.wait()
            finally:
                with _LOCK:
                    _RUNNING.discard(process)
        status, error = _outcome(returncode, run_dir)
    except OSError as exc:
        returncode, status, error = -1, "failed", f"cannot start the run: {exc}"
    record = {"hash": point.hash, "status": status, "error": error, "returncode": returncode,
              "started": round(started, 3), "wall_time_s": round(time.perf_counter() - start, 3),
              "host": platform.node(), "pid": os.getpid()}
    if status != "interrupted":
        (run_dir / "done.json").write_text(json.dumps(record, indent=2) + "\n")
    return record


def interrupt_running() -> None:
    """Send SIGINT to the runs of this process (they keep what they recorded, then exit)."""
    with _LOCK:
        _STOP.set()
        for process in list(_RUNNING):
            try:
                process.send_signal(signal.SIGINT)
            except OSError:
                pass


def _progress(total: int, done: int, quiet: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="run", desc="sweep", disable=quiet,
                dynamic_ncols=True, postfix={"failed": 0})


def _run_local(points: list[Point], workers: int, on_record) -> bool:
    """Run ``points`` on a thread pool; returns True if interrupted (Ctrl-C)."""
    from concurrent.futures import ThreadPoolExecutor, as_completed

    _STOP.clear()
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="latcosim-sweep")
    futures = [pool.submit(run_point, point) for point in points]
    handled, interrupted = set(), False
    try:
        for future in as_completed(futures):
            handled.add(future)
            on_record(future.result())
    except KeyboardInterrupt:
        interrupted = True
        for future in futures:
            future.cancel()
        interrupt_running()
        for future in futures:
            if future not in handled and not future.cancelled():
                on_record(future.result())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return interrupted


def _run_dask(points: list[Point], address: str, on_record) -> bool:
    """Run ``points`` on the Dask scheduler at ``address``; returns True if interrupted."""
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise LatcosimError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    futures = {client.submit(run_point, point, pure=False): point for point in points}
    try:
        for future in as_completed(list(futures)):
            try:
                record = future.result()
            except Exception as exc:  # noqa: BLE001 - the worker died, or cannot import latcosim
                record = {"hash": futures[future].hash, "status": "failed",
                          "error": f"Dask task failed: {type(exc).__name__}: {exc}"}
            on_record(record)
        return False
    except KeyboardInterrupt:
        client.cancel(list(futures))
        return True
    finally:
        client.close()


@dataclass
class Outcome:
    """What a sweep did.

    Attributes
    ----------
    points : list of Point
        All points of the sweep.
    ran, skipped : int
        Points run now; points done before and skipped.
    records : dict
        ``done.json`` contents by hash, of every finished point (earlier ones included).
    interrupted : bool
        Ctrl-C stopped the sweep.
    summary : Path or None
        ``sweep_summary.csv``.
    """

    points: list[Point]
    ran: int = 0
    skipped: int = 0
    records: dict = field(default_factory=dict)
    interrupted: bool = False
    summary: Path | None = None
    busy: list = field(default_factory=list)

    def count(self, status: str) -> int:
        """Finished points with ``status``."""
        return sum(r.get("status") == status for r in self.records.values())

    @property
    def exit_status(self) -> int:
        """130 if interrupted, 1 if a point failed or is incomplete, else 0."""
        if self.interrupted:
            return EXIT_INTERRUPTED
        return 1 if self.count("failed") or self.count("incomplete") or self.busy else 0

    def report(self) -> str:
        """One line of counts."""
        return (f"sweep: {len(self.points)} points: {self.ran} ran, {self.skipped} skipped "
                f"(done before), {self.count('failed')} failed, "
                f"{self.count('incomplete')} incomplete"
                + (f", {len(self.busy)} left alone (held by another process)"
                   if self.busy else ""))


def versions() -> dict:
    """Versions of the packages a sweep depends on."""
    from importlib import metadata

    found = {"python": platform.python_version()}
    for name in ("latcosim", "eclipse-sumo", "libsumo", "numpy", "pandas", "distributed"):
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def write_definition(sweep: Sweep, points: list[Point]) -> Path:
    """``OUT/sweep.json``: the sweep resolved, its points with hashes, the versions."""
    sweep.out.mkdir(parents=True, exist_ok=True)
    data = {
        "sweep": sweep.definition(),
        "points": [{"hash": p.hash, "seed": p.seed, "params": dict(p.params),
                    "overrides": list(p.overrides), "run_dir": p.run_dir} for p in points],
        "versions": versions(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    file = sweep.out / "sweep.json"
    try:
        earlier = json.loads(file.read_text()).get("sweep")
    except (OSError, ValueError, AttributeError):
        earlier = None
    if file.is_file() and earlier != json.loads(json.dumps(data["sweep"], default=str)):
        # Another sweep's definition (or a changed one): kept beside, never overwritten.
        kept = file.with_name(f"sweep.previous-{time.strftime('%Y%m%dT%H%M%S')}.json")
        os.replace(file, kept)
        print(f"latcosim: {file} described another sweep: kept as {kept.name}", file=sys.stderr)
    _write_text(file, json.dumps(data, indent=2, default=str) + "\n")
    return file


def _write_text(file: Path, text: str) -> None:
    """Write a file atomically (a temporary file beside it, then moved into place)."""
    temporary = file.with_name(f".{file.name}.{os.getpid()}.partial")
    temporary.write_text(text)
    os.replace(temporary, file)


def _claim_out(out: Path):
    """Check and lock the sweep folder: refused if it is a file, not writable, another
    sweep holds it, or it holds files that are not a sweep's."""
    from latcosim.results.folder import claim

    if out.is_dir() and any(out.iterdir()) and not (out / "sweep.json").is_file() \
            and not (out / "runs").is_dir():
        names = sorted(p.name for p in out.iterdir())
        raise LatcosimError(f"sweep folder {out} holds files that are not a latcosim sweep "
                            f"({', '.join(names[:3])}{', ...' if len(names) > 3 else ''}): "
                            "choose another out (or --out)")
    return claim(out, overwrite=True, what="sweep folder")


def _verdict(stable, output: str):
    """``meta["string_stable"][output]``: a bool, or the AND over a dict of platoons' verdicts;
    None if not recorded."""
    if not isinstance(stable, dict):
        return None
    if output in stable:
        value = stable[output]
        return bool(value) if isinstance(value, bool | np.bool_) else None
    parts = [_verdict(v, output) for v in stable.values() if isinstance(v, dict)]
    if not parts or any(p is None for p in parts):
        return None
    return all(parts)


def _read_summary(run_dir: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(run_dir / "summary.csv")
    except (OSError, pd.errors.EmptyDataError, pd.errors.ParserError):
        return pd.DataFrame()


def summary_table(points: list[Point], records: dict) -> pd.DataFrame:
    """One row per (finished point, vehicle): the swept keys, ``seed``, ``hash``, ``status``,
    ``error``, ``wall_time_s``, the run's ``summary.csv`` columns (a run column named like
    one of these gets the prefix ``run_``), ``string_stable_e_lat``, ``string_stable_e`` and
    ``max_ratio_e_lat`` from the run; a point without a summary gets one row."""
    frames = []
    for point in points:
        record = records.get(point.hash)
        if record is None:
            continue
        head = {key: render(value) for key, value in point.params}
        head.update(seed=point.seed, hash=point.hash, status=record.get("status"),
                    error=record.get("error", ""), wall_time_s=record.get("wall_time_s"))
        run_dir = Path(point.run_dir)
        meta = _read_json(run_dir / "meta.json")
        table = _read_summary(run_dir)
        table = table.rename(columns={c: f"run_{c}" for c in table.columns if c in head})
        ratios = pd.to_numeric(table.get("ratio_e_lat", pd.Series(dtype=float)),
                               errors="coerce")
        tail = {"string_stable_e_lat": _verdict(meta.get("string_stable"), "e_lat"),
                "string_stable_e": _verdict(meta.get("string_stable"), "e"),
                "max_ratio_e_lat": float(ratios.max()) if ratios.notna().any() else np.nan}
        if table.empty:
            frames.append(pd.DataFrame([{**head, **tail}]))
            continue
        frame = pd.concat([pd.DataFrame([head] * len(table)), table.reset_index(drop=True)],
                          axis=1)
        frames.append(frame.assign(**tail))
    if not frames:
        keys = [key for key, _ in points[0].params] if points else []
        return pd.DataFrame(columns=[*keys, "seed", "hash", "status", "error"])
    return pd.concat(frames, ignore_index=True)


def run_sweep(file: Path, out: Path | None = None, workers: int | None = None,
              scheduler: str | None = None, quiet: bool = False,
              dry_run: bool = False) -> Outcome:
    """Load, validate, run what is not done yet and write the summary of a sweep file."""
    if workers is not None and workers < 1:
        raise LatcosimError(f"--workers must be at least 1, got {workers}")
    if workers is not None and scheduler:
        raise LatcosimError("give --workers (this machine) or --scheduler (Dask), not both")
    if scheduler:
        from distributed.comm.addressing import parse_address
        from distributed.comm.registry import get_backend

        try:
            get_backend(parse_address(scheduler)[0])
        except (ValueError, TypeError) as exc:
            raise LatcosimError(f"--scheduler {scheduler!r} is not a Dask address ({exc}): "
                                "give e.g. tcp://10.0.0.1:8786") from None
    sweep = load_sweep(file, out)
    points = expand(sweep)
    outcome = Outcome(points)
    if dry_run:
        return outcome
    held = _claim_out(sweep.out)
    try:
        return _run_claimed(sweep, points, outcome, workers, scheduler, quiet)
    finally:
        held.written = True  # a sweep folder stays, even if nothing ran
        held.release()


def _run_claimed(sweep: Sweep, points: list[Point], outcome: Outcome, workers: int | None,
                 scheduler: str | None, quiet: bool) -> Outcome:
    """:func:`run_sweep` once its folder is claimed."""
    write_definition(sweep, points)
    todo = []
    for point in points:
        if is_done(Path(point.run_dir)):
            outcome.records[point.hash] = _read_json(Path(point.run_dir) / "done.json")
            outcome.skipped += 1
        else:
            todo.append(point)
    bar = _progress(len(points), outcome.skipped, quiet)
    bar.set_postfix(failed=outcome.count("failed"))

    def on_record(record: dict) -> None:
        if record.get("status") == "interrupted":
            return
        if record.get("status") == "busy":
            outcome.busy.append(record["hash"])
            print(f"latcosim: sweep point {record['hash']}: {record['error']}", file=sys.stderr)
            return
        outcome.records[record["hash"]] = record
        outcome.ran += 1
        bar.set_postfix(failed=outcome.count("failed"), refresh=False)
        bar.update(1)

    try:
        if todo and scheduler:
            outcome.interrupted = _run_dask(todo, scheduler, on_record)
        elif todo:
            outcome.interrupted = _run_local(todo, workers or os.cpu_count() or 1, on_record)
    finally:
        bar.close()
        outcome.summary = sweep.out / "sweep_summary.csv"
        _write_text(outcome.summary, summary_table(points, outcome.records).to_csv(index=False))
    return outcome
