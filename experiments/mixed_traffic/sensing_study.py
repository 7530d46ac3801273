"""How does sensor noise change FF's error growth along the platoon?

Runs the paper's FF experiment on the test track (``experiments/paper_ff.toml``: 10 m/s,
20 m spacing, one lap as the L2 window) over the noise of the followers' onboard sensor,
``sensing.position_noise`` (standard deviation of the sensed predecessor position per axis,
[m]) times ``sensing.heading_noise`` (of its sensed yaw, [rad]). Every run uses SUMO seed 42,
which also seeds the sensor. Per run it records:

- ``l2_e_lat`` of every vehicle (``per_vehicle.csv``), of the first (leader) and the last;
- ``growth``: last over first, and ``max_ratio_e_lat``: the largest follower-to-predecessor
  ratio (string stable in e_lat when every ratio is below one);
- ``lane_departures``: rows of kind ``lane_departure`` in the events table (|e_lat| beyond half
  the lane width minus half the vehicle width), and the largest |e_lat|;
- ``sensing_fallback_s``: time the followers together spent without a view of their
  predecessor (``sensing_fallback`` rows). On the test track there is no other traffic: these
  are the platoon's own members, flagged as occluding whenever the predecessor is on another
  SUMO lane than its follower (desired lane changes, large lateral errors) and SUMO's leader
  of the follower is a member farther ahead; ``--no-occlusion`` switches the check off.

It writes ``runs.csv``, ``per_vehicle.csv``, ``l2_along_platoon.png`` (``l2_e_lat`` against
the vehicle index, one line per noise setting, log scale) and prints the table. Run from
anywhere::

    python experiments/mixed_traffic/sensing_study.py [--out DIR] [--vehicles N]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import study as shared

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "paper_ff.toml"
DEFAULT_OUT = HERE / "../../results/mixed_traffic/sensing_study"
POSITION_NOISE = (0.0, 0.05, 0.2)
"""Standard deviations of the sensed position, per axis [m]."""
HEADING_NOISE = (0.0, 0.01)
"""Standard deviations of the sensed yaw [rad]."""


def grid(position=POSITION_NOISE, heading=HEADING_NOISE) -> list[dict]:
    """Every position noise with every heading noise."""
    return [{"position_noise": p, "heading_noise": h} for h in heading for p in position]


def overrides(case: dict, vehicles: int, occlusion: bool | None = None) -> list[str]:
    """``--set`` style overrides of ``paper_ff.toml`` for one sensor (``occlusion`` None
    keeps the config's ``sensing.occlusion``)."""
    extra = [] if occlusion is None else [f"sensing.occlusion={str(occlusion).lower()}"]
    return [f"simulation.seed={shared.SEED}", f"platoon.vehicles={vehicles}", "output.figures=false",
            f"sensing.position_noise={case['position_noise']!r}",
            f"sensing.heading_noise={case['heading_noise']!r}", *extra]


def tag(case: dict) -> str:
    """Folder name of one run, e.g. ``position0.05_heading0.01``."""
    return f"position{case['position_noise']:g}_heading{case['heading_noise']:g}"


def measure(case: dict, results) -> tuple[dict, pd.DataFrame]:
    """The row's fields and the per-vehicle summary (with the case's values and
    ``complete``) of one finished run."""
    summary = results.summary
    events = results.events
    if events is None:
        events = pd.DataFrame(columns=["kind", "detail"])
    l2 = summary["l2_e_lat"].to_numpy() if len(summary) else np.array([np.nan])
    ratios = summary["ratio_e_lat"].iloc[1:] if len(summary) else pd.Series(dtype=float)
    fields = {
        "l2_first": float(l2[0]),
        "l2_last": float(l2[-1]),
        "growth": float(l2[-1] / l2[0]) if l2[0] else np.nan,
        "max_ratio_e_lat": float(ratios.max()) if len(ratios) else np.nan,
        "max_abs_e_lat": float(summary["max_abs_e_lat"].max()) if len(summary) else np.nan,
        "lane_departures": int((events["kind"] == "lane_departure").sum()),
        "sensing_fallback_s": round(shared.event_seconds(events, "sensing_fallback")[0], 2),
        "off_road": len(results.meta.get("off_road", [])),
    }
    return fields, summary.assign(**case, complete=results.complete)


def run_case(case: dict, vehicles: int, keep: Path | None = None,
             occlusion: bool | None = None) -> tuple[dict, pd.DataFrame]:
    """Run one sensor setting; returns its row and its per-vehicle summary. With ``keep``, the
    run's whole results folder is written to ``keep/<tag>``."""
    return shared.run_case(case, CONFIG, overrides(case, vehicles, occlusion), measure,
                           None if keep is None else keep / tag(case))


def plot(per_vehicle: pd.DataFrame, path: Path) -> Path:
    """``l2_e_lat`` against the vehicle index, one line per noise setting."""
    fig, ax = shared.figure()
    if len(per_vehicle):
        for (p, h), group in per_vehicle.groupby(["position_noise", "heading_noise"], sort=True):
            group = group.sort_values("index")
            partial = "complete" in group and not bool(group["complete"].all())
            ax.plot(group["index"], group["l2_e_lat"], marker="o" if h == 0.0 else "s",
                    linestyle="-" if h == 0.0 else "--",
                    label=f"position {p:g} m, heading {h:g} rad"
                    + (" (incomplete: part of the lap)" if partial else ""))
        ax.set_xticks(sorted(per_vehicle["index"].unique()))
    ax.set_yscale("log")
    ax.set_xlabel("vehicle index (1 = leader)")
    ax.set_ylabel(r"$\|e_{lat}\|_2$ [m$^{3/2}$]")
    ax.set_title("FF, test track, 10 m/s, 20 m apart: sensor noise")
    ax.grid(True, which="both", alpha=0.3)
    return shared.save_figure(fig, ax, path)


COLUMNS = ["position_noise", "heading_noise", "complete", "string_stable_e_lat", "l2_first",
           "l2_last", "growth", "max_ratio_e_lat", "max_abs_e_lat", "lane_departures",
           "sensing_fallback_s", "off_road", "wall_s", "message"]


def describe(case: dict, row: dict) -> str:
    """Progress line of one run."""
    return (f"position noise {case['position_noise']:g} m, heading noise "
            f"{case['heading_noise']:g} rad: growth {row.get('growth', np.nan):.3g}")


def study(out: Path, vehicles: int, position=POSITION_NOISE, heading=HEADING_NOISE,
          quiet: bool = False, keep_runs: bool = False,
          occlusion: bool | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run the grid, write ``runs.csv``, ``per_vehicle.csv`` and the figure into ``out``
    (with ``keep_runs``, every run's results folder into ``out/runs``)."""
    keep = out / "runs" if keep_runs else None
    table, per_vehicle = shared.run_grid(
        grid(position, heading), lambda case: run_case(case, vehicles, keep, occlusion),
        describe, COLUMNS, quiet)
    shared.write_tables(out, table, per_vehicle)
    plot(per_vehicle, out / "l2_along_platoon.png")
    return table, per_vehicle


AXES = [
    ("--position-noise", POSITION_NOISE,
     "position noise standard deviations [m] (default 0 0.05 0.2)"),
    ("--heading-noise", HEADING_NOISE,
     "heading noise standard deviations [rad] (default 0 0.01)"),
]
"""The grid's command-line options: flag, default values, help."""
SWITCH = ("--no-occlusion", "set sensing.occlusion = false (only noise, no hidden predecessor)")


def show(table: pd.DataFrame, per_vehicle: pd.DataFrame) -> None:
    """Print the table of runs and ``l2_e_lat`` per vehicle."""
    print(table.drop(columns=["message"]).to_string(index=False,
                                                    float_format=lambda v: f"{v:.4g}"))
    if len(per_vehicle):
        wide = per_vehicle.pivot_table(index=["position_noise", "heading_noise"],
                                       columns="index", values="l2_e_lat")
        wide.columns = [f"v{i}" for i in wide.columns]
        print("\nl2_e_lat per vehicle [m^1.5]:")
        print(wide.to_string(float_format=lambda v: f"{v:.4g}"))


def main(argv=None) -> int:
    """Run the study and print its tables; status 1 when a run did not complete."""
    args = shared.parse_args(argv, __doc__.split("\n\n")[0], DEFAULT_OUT,
                             "results/mixed_traffic/sensing_study", AXES, SWITCH)
    return shared.main(
        args, lambda out, a: study(out, a.vehicles, tuple(a.position_noise),
                                   tuple(a.heading_noise), a.quiet, a.keep_runs,
                                   False if a.no_occlusion else None),
        show, lambda row: f"position noise {row['position_noise']:g}, heading noise "
                          f"{row['heading_noise']:g}")


if __name__ == "__main__":
    sys.exit(main())
