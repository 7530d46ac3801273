"""How much V2V delay and loss before LFP loses L2 lateral string stability?

Runs the paper's LFP experiment on the test track (``experiments/paper_lfp.toml``: 10 m/s,
20 m spacing, one lap as the L2 window) over a grid of V2V channels, the fixed delay
``v2v.delay`` times the message loss ``v2v.loss`` (independent losses), plus one bursty case
(``v2v.burst`` = 10 messages at loss 0.2). Every run uses SUMO seed 42, which also seeds the
channel. Per run it records:

- ``max_ratio_e_lat``: the largest ``l2_e_lat`` ratio of a follower to its predecessor
  (Definition 1: string stable in e_lat when every ratio is below one);
- ``last_over_first``: ``l2_e_lat`` of the last vehicle over the leader's;
- ``string_stable_e_lat``: the verdict of ``meta.json``;
- ``v2v_fallback_s``: time the followers together spent without a V2V message for their arc
  length (sum of the ``v2v_fallback`` intervals of the events table; from the trajectory's
  ``v2v_valid`` column times the step when a run has no events table). The events count only
  after a follower's first message: a follower that never gets one in time (delay at least
  the time gap spacing/speed) shows no fallback there, hence also
- ``v2v_share``: the fraction of the followers' steps with a message for their arc length
  (the start-up wait, about 2 s of a 140 s lap, included).

It writes ``runs.csv`` (one row per run), ``per_vehicle.csv`` (the summaries),
``max_ratio_vs_delay.png`` (max ratio against delay, one line per loss, the unit line) and
prints the table. Run from anywhere::

    python experiments/mixed_traffic/v2v_study.py [--out DIR] [--vehicles N]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import study as shared

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "paper_lfp.toml"
DEFAULT_OUT = HERE / "../../results/mixed_traffic/v2v_study"
DELAYS = (0.0, 0.1, 0.3, 1.0)
"""Fixed V2V delays [s]."""
LOSSES = (0.0, 0.2, 0.5)
"""Long-run fractions of lost messages."""
BURSTY = (0.2, 10.0)
"""The bursty case: loss 0.2 in bursts of mean length 10 messages."""


def grid(delays=DELAYS, losses=LOSSES, bursty=BURSTY) -> list[dict]:
    """The channels to run: every delay with every independent loss, and the bursty case at
    every delay (``bursty=None`` leaves it out)."""
    cases = [{"delay": d, "loss": p, "burst": 1.0} for p in losses for d in delays]
    if bursty is not None:
        cases += [{"delay": d, "loss": bursty[0], "burst": bursty[1]} for d in delays]
    return cases


def overrides(case: dict, vehicles: int) -> list[str]:
    """``--set`` style overrides of ``paper_lfp.toml`` for one channel."""
    return [f"simulation.seed={shared.SEED}", f"platoon.vehicles={vehicles}", "output.figures=false",
            f"v2v.delay={case['delay']!r}", f"v2v.loss={case['loss']!r}",
            f"v2v.burst={case['burst']!r}"]


def fallback_seconds(results, kind: str = "v2v_fallback", column: str = "v2v_valid") -> tuple:
    """``(seconds, intervals)`` the followers spent in fallback.

    From the events table: the durations in the ``detail`` of its ``kind`` rows. Without one,
    from the trajectory: steps with ``column`` false after a follower's first valid step,
    times the step.
    """
    events = getattr(results, "events", None)
    if events is not None:
        return shared.event_seconds(events, kind)
    step = float(results.meta["config"]["simulation"]["step"])
    seconds, count = 0.0, 0
    for _, log in results.trajectory.groupby("vehicle", sort=False):
        if column not in log or int(log["index"].iloc[0]) == 1:
            continue
        valid = log[column].to_numpy(dtype=bool)
        started = np.flatnonzero(valid)
        if not len(started):
            continue
        lost = ~valid[started[0]:]
        seconds += float(lost.sum()) * step
        count += int(np.sum(np.diff(np.concatenate(([0], lost.astype(np.int8)))) == 1))
    return seconds, count


def tag(case: dict) -> str:
    """Folder name of one run, e.g. ``delay0.3_loss0.2_burst1``."""
    return f"delay{case['delay']:g}_loss{case['loss']:g}_burst{case['burst']:g}"


def v2v_share(trajectory: pd.DataFrame) -> float:
    """Fraction of the followers' logged steps with ``v2v_valid`` true."""
    followers = trajectory[trajectory["index"] > 1]
    if "v2v_valid" not in followers or not len(followers):
        return np.nan
    return float(followers["v2v_valid"].astype(bool).mean())


def measure(case: dict, results) -> tuple[dict, pd.DataFrame]:
    """The row's fields and the per-vehicle summary (with the case's channel) of one
    finished run."""
    summary = results.summary
    seconds, intervals = fallback_seconds(results)
    followers = summary["ratio_e_lat"].iloc[1:] if len(summary) else pd.Series(dtype=float)
    l2_first = float(summary["l2_e_lat"].iloc[0]) if len(summary) else np.nan
    l2_last = float(summary["l2_e_lat"].iloc[-1]) if len(summary) else np.nan
    fields = {
        "max_ratio_e_lat": float(followers.max()) if len(followers) else np.nan,
        "worst_follower": (str(summary.loc[followers.idxmax(), "vehicle"])
                           if len(followers) else ""),
        "l2_first": l2_first,
        "l2_last": l2_last,
        "last_over_first": l2_last / l2_first if l2_first else np.nan,
        "v2v_fallback_s": round(seconds, 2),
        "v2v_fallback_intervals": intervals,
        "v2v_share": round(v2v_share(results.trajectory), 4),
    }
    return fields, summary.assign(**{k: case[k] for k in ("delay", "loss", "burst")})


def run_case(case: dict, vehicles: int, keep: Path | None = None) -> tuple[dict, pd.DataFrame]:
    """Run one channel; returns its row and its per-vehicle summary. With ``keep``, the run's
    whole results folder is written to ``keep/<tag>``."""
    return shared.run_case(case, CONFIG, overrides(case, vehicles), measure,
                           None if keep is None else keep / tag(case))


def time_gap(vehicles: int) -> float:
    """``platoon.spacing / platoon.speed`` of the study's config [s]: a message sent at arc
    length ``l`` reaches the follower in time for ``l`` only if its delay is shorter."""
    from latcosim.config import run_config as configuration

    platoon = configuration.load_file(CONFIG, overrides(grid()[0], vehicles)).platoon
    return platoon.spacing / platoon.speed


def plot(table: pd.DataFrame, path: Path) -> Path:
    """Max follower ratio against delay, one line per loss, with the unit line."""
    fig, ax = shared.figure()
    for (loss, burst), group in table.groupby(["loss", "burst"], sort=True):
        group = group.sort_values("delay")
        label = f"loss {loss:g}" + (f", bursts of {burst:g}" if burst > 1.0 else "")
        ax.plot(group["delay"], group["max_ratio_e_lat"], marker="o" if burst <= 1.0 else "s",
                linestyle="-" if burst <= 1.0 else "--", label=label)
    ax.axhline(1.0, color="k", linewidth=1.0, linestyle=":", label="ratio 1 (stability limit)")
    gap = table.attrs.get("time_gap")
    if gap:
        ax.axvline(gap, color="grey", linewidth=1.0, linestyle="-.",
                   label=f"time gap spacing/speed = {gap:g} s")
    ax.set_xlabel("V2V delay [s]")
    ax.set_ylabel(r"max$_i$ $\|e_{lat,i}\|_2 / \|e_{lat,i-1}\|_2$")
    vehicles = int(table.attrs.get("vehicles", 0))
    ax.set_title(f"LFP, test track, {vehicles} vehicles at 10 m/s, 20 m apart")
    ax.grid(True, alpha=0.3)
    return shared.save_figure(fig, ax, path)


COLUMNS = ["delay", "loss", "burst", "complete", "string_stable_e_lat", "max_ratio_e_lat",
           "worst_follower", "l2_first", "l2_last", "last_over_first", "v2v_fallback_s",
           "v2v_fallback_intervals", "v2v_share", "wall_s", "message"]


def describe(case: dict, row: dict) -> str:
    """Progress line of one run."""
    return (f"delay {case['delay']:g} s, loss {case['loss']:g}, burst {case['burst']:g}: "
            f"max ratio {row.get('max_ratio_e_lat', np.nan):.4f}")


def study(out: Path, vehicles: int, delays=DELAYS, losses=LOSSES, bursty=BURSTY,
          quiet: bool = False, keep_runs: bool = False) -> pd.DataFrame:
    """Run the grid, write ``runs.csv``, ``per_vehicle.csv`` and the figure into ``out``
    (with ``keep_runs``, every run's results folder into ``out/runs``)."""
    keep = out / "runs" if keep_runs else None
    table, per_vehicle = shared.run_grid(
        grid(delays, losses, bursty), lambda case: run_case(case, vehicles, keep), describe,
        COLUMNS, quiet)
    table.attrs["vehicles"] = vehicles
    table.attrs["time_gap"] = time_gap(vehicles)
    shared.write_tables(out, table, per_vehicle)
    plot(table, out / "max_ratio_vs_delay.png")
    return table


AXES = [
    ("--delays", DELAYS, "fixed V2V delays [s] (default 0 0.1 0.3 1.0)"),
    ("--losses", LOSSES, "independent loss fractions (default 0 0.2 0.5)"),
]
"""The grid's command-line options: flag, default values, help."""
SWITCH = ("--no-bursty", "leave out the bursty case (loss 0.2, bursts of 10)")


def show(table: pd.DataFrame, _per_vehicle=None) -> None:
    """Print the table of runs and where string stability in e_lat was lost first."""
    shown = table.drop(columns=["message", "l2_first", "l2_last"])
    print(shown.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    unstable = table[table["string_stable_e_lat"].map(lambda v: v is False)]
    if len(unstable):
        first = unstable.sort_values(["delay", "loss"]).iloc[0]
        print(f"string stability in e_lat lost first at delay {first['delay']:g} s, "
              f"loss {first['loss']:g} (burst {first['burst']:g})")
    else:
        print("string stable in e_lat in every run of the grid")


def main(argv=None) -> int:
    """Run the study and print its table; status 1 when a run did not complete."""
    args = shared.parse_args(argv, __doc__.split("\n\n")[0], DEFAULT_OUT,
                             "results/mixed_traffic/v2v_study", AXES, SWITCH)
    return shared.main(
        args, lambda out, a: (study(out, a.vehicles, tuple(a.delays), tuple(a.losses),
                                    None if a.no_bursty else BURSTY, a.quiet, a.keep_runs),
                              None),
        show, lambda row: f"delay {row['delay']:g}, loss {row['loss']:g}")


if __name__ == "__main__":
    sys.exit(main())
