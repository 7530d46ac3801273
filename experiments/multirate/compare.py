"""Multi-rate (SUMO at 0.1 s, control at 0.01 s) against single rate (both at 0.01 s).

For each config: both runs, then every vehicle's L2 norms (``l2_e_lat``, ``l2_e``) and
ratios (``ratio_e_lat``, ``ratio_e``), their largest relative difference, the verdicts, and
the wall time per simulated second of the multi-rate run over the single-rate run's (the
whole run, set-up and export included; one process, runs one after the other: a ratio in
one run, meaningful under load too).

    python experiments/multirate/compare.py [CONFIG ...] [--set KEY=VALUE ...]

CONFIG: names in ``experiments/`` (default: the paper's 12-vehicle LFP and FF runs, the
highway LFP run, and the 12-vehicle LFP run with the curvature speed cap on, where SUMO
brakes and accelerates the platoon). Writes ``results/multirate/comparison.md``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from latcosim.config import run_config as configuration
from latcosim.cosim import loop as cosim

HERE = Path(__file__).resolve().parent
EXPERIMENTS = HERE.parent
MULTI_RATE = ["simulation.step=0.1", "simulation.control_step=0.01"]
DEFAULT = [("paper_lfp_12", []), ("paper_ff_12", []), ("highway_lfp", []),
           ("paper_lfp_12", ["platoon.max_lateral_acceleration=2.5"])]
COLUMNS = ["l2_e_lat", "l2_e", "ratio_e_lat", "ratio_e"]


def run(name: str, overrides: list[str]):
    """One run of ``experiments/<name>.toml``: ``(results, wall [s])``."""
    config = configuration.load_file(EXPERIMENTS / f"{name}.toml", [
        "output.figures=false", f"output.directory='/tmp/latcosim_multirate/{name}'",
        *overrides])
    start = time.perf_counter()
    results = cosim.run(config, progress=False)
    return results, time.perf_counter() - start


def compare(name: str, overrides: list[str]) -> dict:
    """Single against multi-rate for one config."""
    (single, wall_single), (multi, wall_multi) = (run(name, overrides),
                                                 run(name, overrides + MULTI_RATE))
    a, b = (r.summary.sort_values("index").set_index("vehicle")[COLUMNS]
            for r in (single, multi))
    relative = ((b - a).abs() / a.abs())
    simulated = [r.trajectory["t"].max() - r.trajectory["t"].min() for r in (single, multi)]
    return {
        "config": name + (" " + " ".join(overrides) if overrides else ""),
        "vehicles": len(a), "complete": (single.complete, multi.complete),
        "norm_max_rel_diff": float(np.nanmax(relative[["l2_e_lat", "l2_e"]].to_numpy())),
        "ratio_max_rel_diff": float(np.nanmax(relative[["ratio_e_lat", "ratio_e"]].to_numpy())),
        "verdicts": (single.meta["string_stable"], multi.meta["string_stable"]),
        "same_verdict": single.meta["string_stable"] == multi.meta["string_stable"],
        "cost_vs_single_rate": (wall_multi / simulated[1]) / (wall_single / simulated[0]),
        "wall_s": (wall_single, wall_multi),
        "speed_range": (float(single.trajectory["speed"].min()),
                        float(single.trajectory["speed"].max())),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("configs", nargs="*")
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    args = parser.parse_args()
    chosen = [(c, args.overrides) for c in args.configs] or DEFAULT
    lines = [("| config | vehicles | speed [m/s] | norms: max rel. diff | ratios: max rel. "
              "diff | verdict single / multi | cost vs single rate | wall single / multi [s] |"),
             "|---|---|---|---|---|---|---|---|"]
    for name, overrides in chosen:
        row = compare(name, overrides)
        print(row, flush=True)
        lines.append(
            f"| {row['config']} | {row['vehicles']} | {row['speed_range'][0]:.1f} .. "
            f"{row['speed_range'][1]:.1f} | {row['norm_max_rel_diff']:.2e} | "
            f"{row['ratio_max_rel_diff']:.2e} | {row['verdicts'][0]} / {row['verdicts'][1]} | "
            f"{row['cost_vs_single_rate']:.3f} | {row['wall_s'][0]:.0f} / "
            f"{row['wall_s'][1]:.0f} |")
    out = Path("results/multirate/comparison.md")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"written: {out}")


if __name__ == "__main__":
    main()
