"""The run loop the grid studies here share (``v2v_study.py``, ``sensing_study.py``).

A study is a list of cases (dicts of the swept values). Each case is one ``latcosim`` run
of a TOML config with ``--set`` style overrides; one failed run does not end the study.
Per case the study keeps one row (its values, what it measured, ``complete``,
``string_stable_e_lat``, the wall time ``wall_s`` [s] and the run's ``message``) and the
run's per-vehicle summary, and writes them as ``runs.csv`` and ``per_vehicle.csv``.

The scripts import this module by its plain name: Python puts the folder of the script it
runs on ``sys.path``.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import pandas as pd

SEED = 42
"""SUMO seed of every run (it also seeds the V2V channel and the onboard sensor)."""
DURATION = re.compile(r"\(([0-9.]+) s\)")
"""The duration [s] in the ``detail`` of an interval event, e.g. ``(2.40 s)``."""


def event_seconds(events: pd.DataFrame, kind: str) -> tuple[float, int]:
    """``(seconds, rows)``: the summed durations [s] in the ``detail`` of the events of
    ``kind`` and how many there are."""
    rows = events[events["kind"] == kind]
    found = [DURATION.search(str(d)) for d in rows["detail"]]
    return float(sum(float(m.group(1)) for m in found if m)), len(rows)


def run_case(case: dict, config_file: Path, overrides: list[str], measure,
             keep: Path | None = None) -> tuple[dict, pd.DataFrame]:
    """Run one case; returns its row and its per-vehicle summary.

    ``measure(case, results)`` gives the row's own fields (a dict) and the per-vehicle
    frame of a finished run. A run that raises gives a row with ``complete`` false, the error as
    ``message`` and an empty frame. With ``keep``, the run's whole results folder is
    written there.
    """
    from latcosim.config import run_config as configuration
    from latcosim.cosim import loop as cosim

    row = dict(case)
    wall = time.perf_counter()
    try:
        config = configuration.load_file(config_file, overrides)
        results = cosim.run(config, progress=False)
    except Exception as exc:  # noqa: BLE001 - one failed run must not end the study
        row.update(complete=False, message=f"{type(exc).__name__}: {exc}",
                   wall_s=round(time.perf_counter() - wall, 1))
        return row, pd.DataFrame()
    if keep is not None:
        results.export(keep)
    stable = results.meta.get("string_stable") or {}
    fields, per_vehicle = measure(case, results)
    row.update(complete=results.complete, string_stable_e_lat=stable.get("e_lat"), **fields)
    row.update(wall_s=round(time.perf_counter() - wall, 1),
               message=results.meta.get("message", ""))
    return row, per_vehicle


def run_grid(cases: list[dict], run, describe, columns: list[str],
             quiet: bool = False) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run every case; returns the table of rows (``columns``, in order) and the per-vehicle
    summaries of all runs.

    ``run(case)`` gives a case's row and per-vehicle frame (see :func:`run_case`);
    ``describe(case, row)`` the text of its progress line (none with ``quiet``).
    """
    rows, summaries = [], []
    for k, case in enumerate(cases, 1):
        row, per_vehicle = run(case)
        rows.append(row)
        summaries.append(per_vehicle)
        if not quiet:
            print(f"[{k}/{len(cases)}] {describe(case, row)} ({row['wall_s']:.0f} s)",
                  flush=True)
    return pd.DataFrame(rows).reindex(columns=columns), pd.concat(summaries, ignore_index=True)


def write_tables(out: Path, table: pd.DataFrame, per_vehicle: pd.DataFrame) -> None:
    """Write ``runs.csv`` and ``per_vehicle.csv`` into ``out`` (made if missing)."""
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "runs.csv", index=False)
    per_vehicle.to_csv(out / "per_vehicle.csv", index=False)


def figure():
    """A new matplotlib figure and axes, 6.4 in x 4.2 in, drawn without a display."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(6.4, 4.2))


def save_figure(fig, ax, path: Path) -> Path:
    """Add the legend, write the figure to ``path`` (150 dpi, folder made if missing) and
    close it; returns ``path``."""
    import matplotlib.pyplot as plt

    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def parse_args(argv, description: str, default_out: Path, label: str, axes,
               switch: tuple[str, str]) -> argparse.Namespace:
    """Command-line options of a study.

    ``--out`` (default ``default_out``, shown as ``label``), ``--vehicles``, one option a
    grid axis (``axes``: (flag, default values, help), one or more floats each), the
    study's ``switch`` (flag, help; true when given), ``--keep-runs`` and ``--quiet``.
    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=default_out,
                        help=f"results folder (default: {label})")
    parser.add_argument("--vehicles", type=int, default=6, help="platoon size (default 6)")
    for flag, default, text in axes:
        parser.add_argument(flag, type=float, nargs="+", default=list(default), help=text)
    parser.add_argument(switch[0], action="store_true", help=switch[1])
    parser.add_argument("--keep-runs", action="store_true",
                        help="also write every run's results folder into OUT/runs/")
    parser.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    return parser.parse_args(argv)


def main(args: argparse.Namespace, run, show, name) -> int:
    """Run a study from its options and print its results; returns the exit status.

    ``run(out, args)`` runs the grid into the folder ``out`` and gives its table and
    per-vehicle summaries, ``show(table, per_vehicle)`` prints them, ``name(row)`` names a
    run in the line printed to stderr for each run that did not complete (status 1 when
    there was one, else 0).
    """
    out = args.out.resolve()
    start = time.perf_counter()
    table, per_vehicle = run(out, args)
    show(table, per_vehicle)
    print(f"results: {out} ({time.perf_counter() - start:.0f} s)")
    return report_incomplete(table, name)


def report_incomplete(table: pd.DataFrame, name) -> int:
    """Print a line to stderr for every run that did not complete (``name(row)`` names
    it); returns the exit status, 1 when there was one."""
    failed = table[~table["complete"].map(lambda v: v is True)]
    for _, row in failed.iterrows():
        print(f"incomplete: {name(row)}: {row['message']}", file=sys.stderr)
    return 1 if len(failed) else 0
