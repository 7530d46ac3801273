"""Comparison study: every lateral control law on the test track and on a real network,
with linear and Fiala tyres (friction 0.9 and 0.5); one command.

    python experiments/comparison/compare.py [--workers 2] [--table-only]

Runs the two sweeps (``test_track.toml``, ``racing.toml``; resumable: finished points are
skipped) with ``latcosim sweep``, then writes ``results/comparison/comparison.csv`` and
``comparison.md`` (one row per run: L2 norms of e_lat of the first and last vehicle, largest
ratio, measured verdict, the theory's verdict, leader max |e_lat|, longest tyre saturation,
vehicles that finished) and one figure per track (``l2_<track>.png``: L2 norm of e_lat per
vehicle, a panel per tyre setting, a line per law).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = ROOT / "results" / "comparison"
TRACKS = {"test_track": HERE / "test_track.toml", "racing": HERE / "racing.toml"}
LAWS = ["ff", "lfp", "pure_pursuit", "stanley", "look_ahead"]


def theory_verdicts() -> dict[str, str]:
    """The linear theory's e_lat verdict per law at Table I/II, 10 m/s, 20 m spacing."""
    from latcosim.controllers.gains import ControllerGains
    from latcosim.theory.analysis import analyze
    from latcosim.theory.baselines import analyze_baseline
    from latcosim.vehicle.bicycle import BicycleParameters

    p, out = BicycleParameters(), {}
    cases = analyze(p, 10.0, ControllerGains())["cases"]
    for law in ("ff", "lfp"):
        out[law] = "stable" if cases[f"{law}/e_lat"]["string_stable"] else "not stable"
    for law in ("pure_pursuit", "stanley", "look_ahead"):
        case = analyze_baseline(law, p, 10.0, ControllerGains(strategy=law))["cases"]
        verdict = case[f"{law}/e_lat"]["string_stable"]
        out[law] = "no map" if verdict is None else "stable" if verdict else "not stable"
    return out


def run_row(track: str, params: dict, run: Path) -> dict:
    """One table row from a run folder."""
    row = {"track": track, "strategy": params["controller.strategy"],
           "tyres": params["vehicle.tyres"], "friction": params["vehicle.friction"]}
    if not (run / "meta.json").is_file() or not (run / "summary.csv").is_file():
        return {**row, "status": "no results"}
    meta = json.loads((run / "meta.json").read_text())
    summary = pd.read_csv(run / "summary.csv").sort_values("index")
    events = pd.read_csv(run / "events.csv") if (run / "events.csv").is_file() else None
    kinds = events["kind"].value_counts() if events is not None else pd.Series(dtype=int)
    leader = summary[summary["index"] == 1]
    saturation = meta.get("tyre_saturation_s", {})
    verdict = (meta.get("string_stable") or {}).get("e_lat")
    left = (events[events["kind"] == "member_left"] if events is not None else pd.DataFrame())
    row.update({
        "left": " ".join(f"{r.vehicle}@{r.l:.0f}m" for r in left.itertuples()),
        "finished": f"{len(summary)}/{len(summary) + len(meta.get('left', []))}",
        "l2_first": float(summary["l2_e_lat"].iloc[0]) if len(summary) else np.nan,
        "l2_last": float(summary["l2_e_lat"].iloc[-1]) if len(summary) else np.nan,
        "largest_ratio": float(summary["ratio_e_lat"].max()) if len(summary) > 1 else np.nan,
        "verdict": "n/a" if verdict is None else "stable" if verdict else "not stable",
        "leader_max_e_lat": float(leader["max_abs_e_lat"].iloc[0]) if len(leader) else np.nan,
        "saturation_s": max(saturation.values()) if saturation else 0.0,
        "lane_departures": int(kinds.get("lane_departure", 0)),
        "collision_rows": int(kinds.get("collision", 0)),
        "complete": bool(meta.get("complete")),
        "status": "ok" if meta.get("complete") else f"incomplete: {meta.get('message', '')}",
    })
    return row


def table() -> pd.DataFrame:
    """All runs of both sweeps, laws in a fixed order."""
    rows = []
    for track in TRACKS:
        folder = OUT / track
        definition = json.loads((folder / "sweep.json").read_text())
        for point in definition["points"]:
            rows.append(run_row(track, point["params"], folder / "runs" / point["hash"]))
    frame = pd.DataFrame(rows)
    verdicts = theory_verdicts()
    frame.insert(4, "theory", frame["strategy"].map(verdicts))
    frame["strategy"] = pd.Categorical(frame["strategy"], LAWS, ordered=True)
    return frame.sort_values(["track", "tyres", "friction", "strategy"],
                             ascending=[False, False, False, True]).reset_index(drop=True)


def markdown(frame: pd.DataFrame) -> str:
    """The README's table."""
    head = ("| track | tyres | mu | law | finished | L2 e_lat first [m^1.5] | last | largest "
            "ratio | verdict | theory | leader max abs e_lat [m] | saturated [s], worst vehicle | left (at l) |")
    lines = [head, "|" + "---|" * 13]
    for r in frame.itertuples():
        if getattr(r, "status", "") == "no results":
            lines.append(f"| {r.track} | {r.tyres} | {r.friction:g} | {r.strategy} | "
                         "no results |" + " |" * 8)
            continue
        lines.append(
            f"| {r.track} | {r.tyres} | {r.friction:g} | {r.strategy} | {r.finished} | "
            f"{r.l2_first:.3g} | {r.l2_last:.3g} | {r.largest_ratio:.3g} | {r.verdict} | "
            f"{r.theory} | {r.leader_max_e_lat:.3g} | {r.saturation_s:.2f} | "
            f"{r.left or '-'}{'' if r.complete else ' (run incomplete)'} |")
    return "\n".join(lines) + "\n"


def figures(frame: pd.DataFrame) -> list[Path]:
    """``l2_<track>.png``: L2 norm of e_lat per vehicle, a panel per tyre setting."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    settings = [("linear", 0.9), ("fiala", 0.9), ("fiala", 0.5)]
    for track in TRACKS:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
        definition = json.loads((OUT / track / "sweep.json").read_text())
        for ax, (tyres, mu) in zip(axes, settings):
            for point in definition["points"]:
                params = point["params"]
                if (params["vehicle.tyres"], params["vehicle.friction"]) != (tyres, mu):
                    continue
                summary = OUT / track / "runs" / point["hash"] / "summary.csv"
                if not summary.is_file():
                    continue
                s = pd.read_csv(summary).sort_values("index")
                ax.semilogy(s["index"], s["l2_e_lat"], "o-", label=params["controller.strategy"])
            ax.set_title(f"{track}: {tyres} tyres" + (f", mu {mu:g}" if tyres != "linear"
                                                       else ""))
            ax.set_xlabel("vehicle (1 = leader)")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel("L2 norm of e_lat over the lap [m^1.5]")
        axes[0].legend()
        fig.tight_layout()
        path = OUT / f"l2_{track}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="simultaneous runs (default 2)")
    parser.add_argument("--table-only", action="store_true",
                        help="do not run the sweeps; tabulate what is there")
    args = parser.parse_args(argv)
    status = 0
    if not args.table_only:
        for sweep_file in TRACKS.values():
            done = subprocess.run(["latcosim", "sweep", str(sweep_file), "--workers",
                                   str(args.workers), "--quiet"], check=False)
            status = max(status, done.returncode)
    frame = table()
    OUT.mkdir(parents=True, exist_ok=True)
    frame.to_csv(OUT / "comparison.csv", index=False)
    (OUT / "comparison.md").write_text(markdown(frame))
    print(markdown(frame))
    for path in figures(frame):
        print(f"figure: {path}")
    print(f"table: {OUT / 'comparison.csv'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
