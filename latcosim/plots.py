"""Figures of a results folder, like Figs. 6-9 of the paper.

Reads the CSV tables and ``meta.json`` written by the export step and draws the travelled
paths, the lateral and heading errors along the arc length, and the L2 norms per vehicle.
Matplotlib is imported lazily, inside the functions, so importing this module has no side
effects.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["plot_results"]

DPI = 150  # Resolution of the written PNGs [dots per inch]
ZOOM_HALF_WIDTH = 15.0  # Half width of the zoom window around the largest |e_lat| [m]
CMAP = "viridis"  # Sequential colormap over the vehicle index

_REQUIRED = ("path.csv", "trajectory.csv", "errors.csv", "summary.csv")


def _read_csv(results_dir: Path, name: str) -> pd.DataFrame:
    """Read one table of a results folder, raising a clear error if it is missing."""
    file = results_dir / name
    if not file.is_file():
        raise FileNotFoundError(f"results folder {results_dir} lacks {name} (expected {file})")
    return pd.read_csv(file, low_memory=False)


def _read_meta(results_dir: Path) -> dict[str, Any]:
    """Read ``meta.json`` if present; an empty dict otherwise."""
    file = results_dir / "meta.json"
    if not file.is_file():
        return {}
    meta = json.loads(file.read_text(encoding="utf-8"))
    return meta if isinstance(meta, dict) else {}


def _strategy(meta: dict[str, Any]) -> str | None:
    """Controller strategy (``"lfp"`` or ``"ff"``) from the metadata, if recorded."""
    strategy = meta.get("config", {}).get("controller", {}).get("strategy")
    return str(strategy).upper() if strategy else None


def _verdict(meta: dict[str, Any], output: str) -> str | None:
    """String-stability verdict text for output ``"e_lat"`` or ``"e"``, if recorded."""
    stable = (meta.get("string_stable") or {}).get(output)
    if stable is None:
        return None
    return "string stable" if bool(stable) else "not string stable"


def _title(base: str, meta: dict[str, Any], output: str | None = "e_lat") -> str:
    """Figure title with the strategy and, when known, the verdict for ``output``."""
    parts = [base]
    strategy, verdict = _strategy(meta), _verdict(meta, output) if output else None
    parts += [strategy] if strategy else []
    parts += [f"{output}: {verdict}"] if verdict else []
    if meta.get("complete") is False:
        parts.append("incomplete run")
    return " | ".join(parts)


def _colors(indices: np.ndarray) -> dict[int, Any]:
    """Map each vehicle index to a colour of the sequential colormap."""
    import matplotlib

    cmap = matplotlib.colormaps[CMAP]
    n = len(indices)
    return {int(i): cmap(k / max(n - 1, 1) * 0.9) for k, i in enumerate(sorted(indices))}


def _by_vehicle(df: pd.DataFrame):
    """Iterate ``(index, rows)`` over vehicles, in platoon order."""
    for index, rows in df.groupby("index", sort=True):  # groupby keeps the row (time) order
        yield int(index), rows


def _largest_error_point(trajectory: pd.DataFrame, errors: pd.DataFrame,
                         index: int) -> tuple[float, float, float]:
    """Position ``(x, y)`` [m] and value ``e_lat`` [m] of the largest |e_lat| of a vehicle.

    Searched in the L2 window of ``errors`` and located in ``trajectory`` by the nearest time
    ``t`` [s]; falls back to the ``e_lat`` column of ``trajectory`` when that is not possible.
    """
    rows = trajectory[trajectory["index"] == index]
    window = errors[errors["index"] == index]
    if {"t", "e_lat"} <= set(window) and {"t"} <= set(rows) and window["e_lat"].notna().any():
        peak = window.loc[window["e_lat"].abs().idxmax()]
        at = rows.loc[(rows["t"] - float(peak["t"])).abs().idxmin()]
        return float(at["x"]), float(at["y"]), float(peak["e_lat"])
    if "e_lat" in rows and rows["e_lat"].notna().any():
        at = rows.loc[rows["e_lat"].abs().idxmax()]
        return float(at["x"]), float(at["y"]), float(at["e_lat"])
    return float(rows["x"].iloc[0]), float(rows["y"].iloc[0]), float("nan")


def plot_paths(path: pd.DataFrame, trajectory: pd.DataFrame, errors: pd.DataFrame,
               meta: dict[str, Any], out: Path) -> Path:
    """Travelled paths in X-Y with a zoom around the leader's largest lateral error (Fig. 6).

    Parameters
    ----------
    path : pandas.DataFrame
        Desired path, columns ``x``, ``y`` [m].
    trajectory : pandas.DataFrame
        Time log, columns ``index``, ``t`` [s], ``x``, ``y`` [m] (C.G. position).
    errors : pandas.DataFrame
        Errors on the arc-length grid (L2 window), columns ``index``, ``t`` [s], ``e_lat`` [m];
        the zoom is centred on the largest |e_lat| of the last vehicle there.
    meta : dict
        Contents of ``meta.json`` (possibly empty).
    out : pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    import matplotlib.pyplot as plt

    colors = _colors(trajectory["index"].unique())
    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(13, 6))
    for a in (ax, zoom):
        for index, rows in _by_vehicle(trajectory):
            a.plot(rows["x"], rows["y"], color=colors[index], lw=1.2, label=f"vehicle {index}")
        a.plot(path["x"], path["y"], "k--", lw=1.0, label="desired path")
        a.set_xlabel("X [m]")
        a.set_ylabel("Y [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title("Travelled paths", meta))

    # Zoom where the leader's error is largest: every follower passes there, so the zoom shows
    # how the error changes along the platoon (the paper's Fig. 6 inset).
    leader = int(trajectory["index"].min())
    x0, y0, e_max = _largest_error_point(trajectory, errors, leader)
    zoom.set_aspect("equal", adjustable="box")
    zoom.set_xlim(x0 - ZOOM_HALF_WIDTH, x0 + ZOOM_HALF_WIDTH)
    zoom.set_ylim(y0 - ZOOM_HALF_WIDTH, y0 + ZOOM_HALF_WIDTH)
    zoom.plot([x0], [y0], "rx", ms=8)
    zoom.set_title(f"Zoom at the largest |e_lat| of vehicle {leader} ({e_max:+.3f} m)")
    return _save(fig, out)


def plot_error(errors: pd.DataFrame, column: str, label: str, meta: dict[str, Any],
               out: Path) -> Path:
    """One error versus arc length for every vehicle (Figs. 7 and 8).

    Parameters
    ----------
    errors : pandas.DataFrame
        Errors on the common arc-length grid, columns ``index``, ``l`` [m] and ``column``.
    column : str
        Column to draw: ``"e_lat"`` [m] or ``"e_heading"`` [rad].
    label : str
        Y-axis label, with its unit.
    meta : dict
        Contents of ``meta.json`` (possibly empty).
    out : pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    import matplotlib.pyplot as plt

    colors = _colors(errors["index"].unique())
    fig, ax = plt.subplots(figsize=(11, 4.5))
    for index, rows in _by_vehicle(errors):
        rows = rows.sort_values("l")
        ax.plot(rows["l"], rows[column], color=colors[index], lw=1.0, label=f"vehicle {index}")
    ax.set_xlabel("arc length l [m]")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    output = "e_lat" if column == "e_lat" else "e"
    ax.set_title(_title(f"{column} along the path", meta, output))
    return _save(fig, out)


def plot_l2_norms(summary: pd.DataFrame, meta: dict[str, Any], out: Path) -> Path:
    """L2 norms of ``e_lat`` and of ``e`` per vehicle index, as bar charts (Fig. 9).

    Parameters
    ----------
    summary : pandas.DataFrame
        Per-vehicle summary, columns ``index``, ``l2_e_lat`` [m^1.5] and ``l2_e`` (L2 norms
        over one lap of arc length, ``sqrt(integral of e^2 dl)``).
    meta : dict
        Contents of ``meta.json`` (possibly empty); ``string_stable`` gives the verdicts.
    out : pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    import matplotlib.pyplot as plt

    summary = summary.sort_values("index")
    index = summary["index"].astype(int).to_numpy()
    colors = _colors(index)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    panels = (("l2_e_lat", "e_lat", "||e_lat||_L2 over l [m^1.5]"),
              ("l2_e", "e", "||e||_L2 over l, e = (e_lat [m], e_heading [rad])"))
    for ax, (column, output, label) in zip(axes, panels):
        ax.bar(index, summary[column], color=[colors[i] for i in index])
        ax.set_xticks(index)
        ax.set_xlabel("vehicle index [-]")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
        verdict = _verdict(meta, output) or "verdict unknown"
        ax.set_title(f"y = {output}: {verdict}")
    strategy = _strategy(meta)
    fig.suptitle("L2 norms per vehicle" + (f" | {strategy}" if strategy else ""))
    return _save(fig, out)


def _save(fig: Any, out: Path) -> Path:
    """Write ``fig`` to ``out`` as PNG and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_results(results_dir: Path, out_dir: Path | None = None) -> list[Path]:
    """Draw the figures of a results folder as PNG files.

    Parameters
    ----------
    results_dir : pathlib.Path
        Folder with ``path.csv``, ``trajectory.csv``, ``errors.csv``, ``summary.csv`` and,
        optionally, ``meta.json``.
    out_dir : pathlib.Path, optional
        Folder for the PNGs; ``results_dir / "figures"`` by default. Created if needed.

    Returns
    -------
    list of pathlib.Path
        ``paths.png``, ``lateral_error.png``, ``heading_error.png``, ``l2_norms.png``; for
        a run with several platoons, these four in ``platoon_<k>/`` for each platoon.

    Raises
    ------
    FileNotFoundError
        If ``results_dir`` or one of the required CSV files is missing.
    """
    import matplotlib

    matplotlib.use("Agg")
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(f"results folder {results_dir} does not exist")
    path, trajectory, errors, summary = (_read_csv(results_dir, name) for name in _REQUIRED)
    meta = _read_meta(results_dir)
    out_dir = Path(out_dir) if out_dir is not None else results_dir / "figures"
    out_dir.mkdir(parents=True, exist_ok=True)
    if "platoon" in summary and summary["platoon"].nunique() > 1:
        return _plot_platoons(path, trajectory, errors, summary, meta, out_dir)
    return _plot_tables(path, trajectory, errors, summary, meta, out_dir)


def _plot_platoons(path, trajectory, errors, summary, meta, out_dir: Path) -> list[Path]:
    """One set of figures per platoon of a run with several, in ``platoon_<k>/``."""
    written = []
    info = {p["platoon"]: p for p in meta.get("platoons", [])}
    for number in sorted(summary["platoon"].unique()):
        own = info.get(int(number), {})
        part_meta = dict(meta, string_stable=own.get("string_stable"))
        if own.get("strategy"):
            part_meta["config"] = {**meta.get("config", {}), "controller": {
                **meta.get("config", {}).get("controller", {}), "strategy": own["strategy"]}}
        own_path = path[path["group"] == own.get("group", 1)] if "group" in path else path
        folder = out_dir / f"platoon_{int(number)}"
        folder.mkdir(parents=True, exist_ok=True)
        written += _plot_tables(own_path, trajectory[trajectory["platoon"] == number],
                                errors[errors["platoon"] == number],
                                summary[summary["platoon"] == number], part_meta, folder)
    return written


def _plot_tables(path, trajectory, errors, summary, meta, out_dir: Path) -> list[Path]:
    return [
        plot_paths(path, trajectory, errors, meta, out_dir / "paths.png"),
        plot_error(errors, "e_lat", "lateral error e_lat [m]", meta,
                   out_dir / "lateral_error.png"),
        plot_error(errors, "e_heading", "heading error e_heading [rad]", meta,
                   out_dir / "heading_error.png"),
        plot_l2_norms(summary, meta, out_dir / "l2_norms.png"),
    ]
