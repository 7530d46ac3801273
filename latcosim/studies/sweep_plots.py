"""Verdict maps of a sweep folder (``latcosim plot SWEEP_OUT``).

Per point the worst vehicle-to-vehicle ratio ``max_ratio`` of ``e_lat`` (and of ``e``) and
the run's string-stability verdict; over seeds (and over swept keys beyond the first two) the
points of one cell are aggregated: the worst ratio, and the fraction of runs string stable.
Two swept keys: a heatmap, colour = worst ratio (diverging at 1), a cross where a run was not
string stable, grey where every run failed. One key: the worst ratio against it. No swept key:
one bar per point.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from latcosim.results.plots import DPI

OUTPUTS = ("e_lat", "e")


def _as_bool(value) -> float:
    """A CSV verdict cell as 1.0 / 0.0, NaN if not recorded."""
    if isinstance(value, bool | np.bool_):
        return float(value)
    if isinstance(value, str) and value.lower() in ("true", "false"):
        return float(value.lower() == "true")
    return np.nan


def per_point(summary: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """One row per point: ``keys``, ``seed``, ``status``, ``max_ratio_<y>``, ``stable_<y>``."""
    rows = []
    for digest, rows_ in summary.groupby("hash", sort=False):
        first = rows_.iloc[0]
        row = {key: first[key] for key in keys}
        row.update(hash=digest, seed=first.get("seed"), status=first["status"])
        for y in OUTPUTS:
            ratios = pd.to_numeric(rows_.get(f"ratio_{y}", pd.Series(dtype=float)),
                                   errors="coerce")
            row[f"max_ratio_{y}"] = ratios.max() if ratios.notna().any() else np.nan
            stable = _as_bool(first.get(f"string_stable_{y}"))
            row[f"stable_{y}"] = stable if first["status"] == "ok" else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def aggregate(points: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Cells over ``keys``: worst ratio, fraction of runs string stable, runs, failed runs."""
    def cell(group: pd.DataFrame) -> pd.Series:
        out = {"runs": len(group), "failed": int((group["status"] != "ok").sum())}
        for y in OUTPUTS:
            ratio = group[f"max_ratio_{y}"]
            out[f"max_ratio_{y}"] = ratio.max() if ratio.notna().any() else np.nan
            stable = group[f"stable_{y}"]
            out[f"stable_{y}"] = stable.mean() if stable.notna().any() else np.nan
        return pd.Series(out)

    if not keys:
        return points.assign(runs=1, failed=(points["status"] != "ok").astype(int))
    cells = [(name, cell(group)) for name, group in
             points.groupby([points[k].astype(str) for k in keys], sort=False)]
    table = pd.DataFrame([s for _, s in cells])
    for i, key in enumerate(keys):
        table.insert(i, key, [(name if isinstance(name, tuple) else (name,))[i]
                              for name, _ in cells])
    return table.reset_index(drop=True)


def _axis_values(points: pd.DataFrame, key: str) -> list[str]:
    """The values of a key as labels, sorted numerically when they are numbers."""
    values = points[key].drop_duplicates()
    numeric = pd.to_numeric(values, errors="coerce")
    if numeric.notna().all():
        values = values.iloc[np.argsort(numeric.to_numpy(), kind="stable")]
    return [str(v) for v in values]


def _norm(values: np.ndarray):
    from matplotlib.colors import TwoSlopeNorm

    finite = values[np.isfinite(values)]
    low = min(float(finite.min()) if finite.size else 0.5, 0.99)
    high = max(float(finite.max()) if finite.size else 1.5, 1.01)
    return TwoSlopeNorm(vmin=low, vcenter=1.0, vmax=high)


def heatmap(cells: pd.DataFrame, x: str, y: str, output: str, title: str, out: Path) -> Path:
    """Worst ratio over ``x`` x ``y``, crosses where not every run was string stable."""
    import matplotlib.pyplot as plt

    xs, ys = _axis_values(cells, x), _axis_values(cells, y)
    grid = np.full((len(ys), len(xs)), np.nan)
    fig, ax = plt.subplots(figsize=(1.3 * len(xs) + 3.0, 0.8 * len(ys) + 2.5))
    ax.set_facecolor("0.75")  # failed / missing cells stay grey
    lookup = {(str(r[x]), str(r[y])): r for _, r in cells.iterrows()}
    for (i, vy), (j, vx) in ((a, b) for a in enumerate(ys) for b in enumerate(xs)):
        if (vx, vy) in lookup:
            grid[i, j] = lookup[(vx, vy)][f"max_ratio_{output}"]
    image = ax.imshow(grid, cmap="RdYlGn_r", norm=_norm(grid), origin="lower", aspect="auto")
    fig.colorbar(image, ax=ax, label=f"worst ||{output}_i|| / ||{output}_i-1||")
    for (vx, vy), row in lookup.items():
        j, i = xs.index(vx), ys.index(vy)
        stable, ratio = row[f"stable_{output}"], row[f"max_ratio_{output}"]
        if np.isfinite(ratio):
            label = f"{ratio:.2f}"
            if row["runs"] > 1 and np.isfinite(stable):
                label += f"\n{stable:.0%} stable"
            ax.text(j, i + 0.28, label, ha="center", va="center", fontsize=8)
        if np.isfinite(stable) and stable < 1.0:
            ax.plot(j, i - 0.05, marker="x", color="black", markersize=14, mew=2)
        if row["failed"]:
            ax.text(j, i - 0.35, f"{int(row['failed'])} failed", ha="center", fontsize=7)
    ax.set_xticks(range(len(xs)), xs)
    ax.set_yticks(range(len(ys)), ys)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title + "\nx: not string stable, grey: no result", fontsize=10)
    return _save(fig, out)


def line(cells: pd.DataFrame, x: str, output: str, title: str, out: Path) -> Path:
    """Worst ratio against one key; filled markers string stable, crosses not."""
    import matplotlib.pyplot as plt

    xs = _axis_values(cells, x)
    cells = cells.set_index(cells[x].astype(str)).reindex(xs)
    numeric = pd.to_numeric(pd.Series(xs), errors="coerce")
    position = numeric.to_numpy() if numeric.notna().all() else np.arange(len(xs))
    ratio = cells[f"max_ratio_{output}"].to_numpy(dtype=float)
    stable = cells[f"stable_{output}"].to_numpy(dtype=float)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(position, ratio, color="0.5", lw=1.0)
    ok = stable >= 1.0
    ax.plot(position[ok], ratio[ok], "o", color="tab:green", label="string stable")
    ax.plot(position[~ok & np.isfinite(ratio)], ratio[~ok & np.isfinite(ratio)], "x",
            color="tab:red", mew=2, markersize=9, label="not string stable (in some run)")
    ax.axhline(1.0, color="black", ls="--", lw=0.8)
    if not numeric.notna().all():
        ax.set_xticks(position, xs)
    ax.set_xlabel(x)
    ax.set_ylabel(f"worst ||{output}_i|| / ||{output}_i-1||")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, out)


def _save(fig, out: Path) -> Path:
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_sweep(folder: Path, out_dir: Path | None = None) -> list[Path]:
    """Write the verdict maps of a sweep folder; returns the PNG paths.

    The first two swept keys (``sweep.json``'s ``parameters``) are the axes; other swept keys
    and seeds are aggregated into each cell.
    """
    import matplotlib

    matplotlib.use("Agg")
    folder = Path(folder)
    summary = pd.read_csv(folder / "sweep_summary.csv")
    try:
        keys = list(json.loads((folder / "sweep.json").read_text())["sweep"]["parameters"])
    except (OSError, ValueError, KeyError):
        keys = []
    keys = [k for k in keys if k in summary.columns]
    out_dir = Path(out_dir) if out_dir is not None else folder / "figures"
    if summary.empty:
        return []
    points = per_point(summary, keys)
    axes = keys[:2]
    cells = aggregate(points, axes)
    rest = keys[2:] + (["seeds"] if points["seed"].nunique() > 1 else [])
    written = []
    for y in OUTPUTS:
        if cells[f"max_ratio_{y}"].isna().all():
            continue
        title = f"{folder.name}: worst {y} ratio per point"
        if rest:
            title += f" (over {', '.join(rest)})"
        file = out_dir / f"verdict_{y}.png"
        if len(axes) == 2:
            written.append(heatmap(cells, axes[0], axes[1], y, title, file))
        elif len(axes) == 1:
            written.append(line(cells, axes[0], y, title, file))
        else:
            written.append(line(cells.assign(point=cells["hash"]), "point", y, title, file))
    return written
