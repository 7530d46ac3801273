"""Co-simulated verdicts of a speed x K_LP sweep against the theory's, point by point.

Usage::

    python experiments/sweeps/compare_design.py results/sweeps/lfp_speed_gain

Reads ``SWEEP/sweep_summary.csv`` (swept keys ``platoon.speed`` and ``controller.k_lp``) and
each run's resolved ``config.toml``; for each point the theory's verdict on the LFP lateral
map ``H = 1 + G (K_LP + K_LD s)`` at that speed (``latcosim.theory.design.gain_map``: ``|H| < 1`` at
every finite spatial frequency, and the closed loop stable), next to the co-simulation's
(every vehicle-to-vehicle ratio of ``l2_e_lat`` below 1). Writes ``SWEEP/compare_design.csv``
and ``SWEEP/figures/compare_design.png``, and prints the agreement.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from latcosim.config import run_config as configuration
from latcosim.theory import design
from latcosim.theory.model import closed_loop

X, Y = "platoon.speed", "controller.k_lp"


def theory_row(run_dir: Path) -> dict:
    """The theory's verdict for the config of one run."""
    config = configuration.load_file(run_dir / "config.toml", require_road=False)
    p, gains, vx = config.vehicle, config.controller, config.platoon.speed
    row = design.gain_map(p, vx, gains, np.array(gains.k_lp[:1]), np.array(gains.k_ld[:1])).iloc[0]
    loop_stable = bool(closed_loop(p, vx, gains).stable())
    dc = abs(1.0 + design.lateral_response(p, vx, gains, np.array([0.0]))[0] * gains.k_lp[0])
    return {"k_ld": gains.k_ld[0], "closed_loop_stable": loop_stable,
            "theory_peak": float(row["peak"]), "theory_dc_gain": float(dc),
            "theory_attenuation": float(row["attenuation"]),
            "theory_stable": bool(row["string_stable"]) and loop_stable}


def compare(folder: Path) -> pd.DataFrame:
    """One row per point: its keys, the theory's and the co-simulation's verdicts."""
    summary = pd.read_csv(folder / "sweep_summary.csv")
    rows = []
    for digest, runs in summary.groupby("hash", sort=False):
        first = runs.iloc[0]
        row = {X: first[X], Y: first[Y], "hash": digest, "status": first["status"]}
        row.update(theory_row(folder / "runs" / digest))
        ratios = runs["ratio_e_lat"].dropna()
        row["cosim_max_ratio"] = ratios.max() if len(ratios) else np.nan
        row["cosim_first_ratio"] = ratios.iloc[0] if len(ratios) else np.nan
        row["cosim_last_ratio"] = ratios.iloc[-1] if len(ratios) else np.nan
        ok = first["status"] == "ok"
        row["cosim_stable"] = bool(first["string_stable_e_lat"]) if ok else None
        row["agree"] = (row["cosim_stable"] == row["theory_stable"]) if ok else None
        rows.append(row)
    return pd.DataFrame(rows).sort_values([Y, X]).reset_index(drop=True)


def _is_false(value) -> bool:
    """A verdict cell that says no (not a missing one)."""
    return value is not None and not pd.isna(value) and not bool(value)


def figure(table: pd.DataFrame, out: Path) -> Path:
    """Theory's peak |H| and the co-simulation's worst ratio side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    xs, ys = sorted(table[X].unique()), sorted(table[Y].unique())
    panels = (("theory_peak", "theory_stable", "theory: max |H(j omega)|, omega < inf"),
              ("cosim_max_ratio", "cosim_stable", "co-simulation: worst l2_e_lat ratio"))
    values = table[["theory_peak", "cosim_max_ratio"]].to_numpy(dtype=float)
    finite = values[np.isfinite(values)]
    norm = TwoSlopeNorm(vmin=min(finite.min(), 0.99), vcenter=1.0, vmax=max(finite.max(), 1.01))
    fig, axes = plt.subplots(1, 2, figsize=(13, 0.7 * len(ys) + 3), sharey=True)
    for ax, (value, stable, title) in zip(axes, panels):
        grid = np.full((len(ys), len(xs)), np.nan)
        ax.set_facecolor("0.75")
        for _, row in table.iterrows():
            i, j = ys.index(row[Y]), xs.index(row[X])
            grid[i, j] = row[value]
            if np.isfinite(row[value]):
                ax.text(j, i + 0.25, f"{row[value]:.3f}", ha="center", fontsize=8)
            if _is_false(row[stable]):
                ax.plot(j, i - 0.1, "x", color="black", markersize=12, mew=2)
            if _is_false(row["agree"]):
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="blue",
                                           lw=3))
        image = ax.imshow(grid, cmap="RdYlGn_r", norm=norm, origin="lower", aspect="auto")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set_xlabel("platoon speed [m/s]")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("K_LP (K_LD fixed)")
    fig.colorbar(image, ax=axes, label="peak |H| / worst ratio")
    agree = table["agree"].dropna()
    fig.suptitle(f"LFP e_lat: x = not string stable; blue = verdicts differ "
                 f"({int(agree.sum())} of {len(agree)} points agree)", fontsize=11)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path, help="sweep folder (has sweep_summary.csv)")
    args = parser.parse_args(argv)
    if not (args.sweep / "sweep_summary.csv").is_file():
        print(f"compare_design: no sweep_summary.csv in {args.sweep}", file=sys.stderr)
        return 2
    table = compare(args.sweep)
    table.to_csv(args.sweep / "compare_design.csv", index=False)
    png = figure(table, args.sweep / "figures" / "compare_design.png")
    agree = table["agree"].dropna()
    print(table[[X, Y, "theory_peak", "theory_stable", "cosim_max_ratio", "cosim_stable",
                 "agree"]].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"agreement: {int(agree.sum())} of {len(agree)} points "
          f"({len(table) - len(agree)} without a co-simulated verdict)")
    print(f"written: {args.sweep / 'compare_design.csv'}, {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
