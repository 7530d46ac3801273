"""Figures of a results folder, like Figs. 6-9 of the paper.

Reads the CSV tables and ``meta.json`` written by the export step and draws the travelled
paths, the lateral and heading errors along the arc length, and the L2 norms per vehicle.
Matplotlib is imported lazily, inside the functions, so importing this module has no side
effects.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["plot_results"]

DPI = 150  # Resolution of the written PNGs [dots per inch]
ZOOM_MARGIN = 0.75  # Zoom half width = this x the spread of the traces there [-]
ZOOM_MIN_HALF_WIDTH = 0.002  # ... but at least this [m]
PALETTE = "tab10"  # Qualitative colours, cycled with LINE_STYLES beyond ten vehicles
LINE_STYLES = ("-", "--", "-.", ":")
FORMATS = ("png", "pdf", "svg")  # File formats of the figures
OUTPUT_NAMES = {"e_lat": "y = e_lat", "e": "y = e = (e_lat, e_heading)"}
"""The outputs of the string-stability verdicts, named in full."""

_REQUIRED = ("path.csv", "trajectory.csv", "errors.csv", "summary.csv")


def _read_csv(results_dir: Path, name: str) -> pd.DataFrame:
    """Read one table of a results folder; one-line :class:`ResultsError` if it is missing
    or damaged."""
    from latcosim.results.readback import read_table

    return read_table(results_dir, name, rows=name != "trajectory.csv")


def _read_meta(results_dir: Path) -> dict[str, Any]:
    """Read ``meta.json`` if present (an empty dict otherwise: the figures then carry no
    verdict); raise if it is damaged."""
    from latcosim.results.readback import read_meta

    return read_meta(results_dir, required=(results_dir / "meta.json").exists())


def _strategy(meta: dict[str, Any]) -> str | None:
    """Controller strategy (``"lfp"`` or ``"ff"``) from the metadata, if recorded."""
    strategy = meta.get("config", {}).get("controller", {}).get("strategy")
    return str(strategy).upper() if strategy else None


def _verdict(meta: dict[str, Any], output: str) -> str | None:
    """String-stability verdict text for output ``"e_lat"`` or ``"e"``, if recorded (a run
    whose chain broke has none, and says so)."""
    stable = (meta.get("string_stable") or {}).get(output)
    if stable is None:
        reason = meta.get("verdict_reason", "")
        return "no verdict (chain broken)" if reason.startswith("chain broken") else None
    return "string stable" if bool(stable) else "not string stable"


def _title(base: str, meta: dict[str, Any], output: str | None = "e_lat") -> str:
    """Figure title with the strategy and, when known, the verdict for ``output``."""
    parts = [base]
    strategy, verdict = _strategy(meta), _verdict(meta, output) if output else None
    parts += [strategy] if strategy else []
    parts += [f"{OUTPUT_NAMES.get(output, output)}: {verdict}"] if verdict else []
    if meta.get("complete") is False:
        parts.append("incomplete run")
    return " | ".join(parts)


def _colors(indices: np.ndarray) -> dict[int, Any]:
    """Map each vehicle index to a colour of the qualitative palette (in platoon order)."""
    return {i: style["color"] for i, style in _styles(indices).items()}


def _styles(indices) -> dict[int, dict[str, Any]]:
    """Colour and line style of each vehicle index: ten colours, then the next line style,
    so neighbours differ in colour and 40 vehicles stay distinct."""
    import matplotlib

    cmap = matplotlib.colormaps[PALETTE]
    out = {}
    for i in sorted(int(v) for v in indices):     # keyed on the index: the same in every
        k = max(i - 1, 0)                          # figure, members that left included
        out[i] = {"color": cmap(k % 10), "linestyle": LINE_STYLES[(k // 10) % len(LINE_STYLES)]}
    return out


def _by_vehicle(df: pd.DataFrame):
    """Iterate ``(index, rows)`` over vehicles, in platoon order."""
    for index, rows in df.groupby("index", sort=True):  # groupby keeps the row (time) order
        yield int(index), rows


def _path_point(path: pd.DataFrame, l: float, meta: dict[str, Any]) -> tuple[float, float]:
    """Point ``(x, y)`` [m] of the desired path at arc length ``l`` [m] (a circuit's arc
    length wraps around its lap)."""
    lap = float(path["l"].iloc[-1])
    closed = (meta.get("path") or {}).get("closed")
    if closed and lap > 0.0:
        length = float((meta.get("path") or {}).get("length") or lap)
        l = l % length
    return float(np.interp(l, path["l"], path["x"])), float(np.interp(l, path["l"], path["y"]))


def _path_heading(path: pd.DataFrame, l: float, meta: dict[str, Any]) -> float:
    """Heading [rad] of the desired path at arc length ``l`` [m] (from its drawn points)."""
    x1, y1 = _path_point(path, l - 0.5, meta)
    x2, y2 = _path_point(path, l + 0.5, meta)
    return float(np.arctan2(y2 - y1, x2 - x1))


def _zoom_targets(errors: pd.DataFrame, meta: dict[str, Any]) -> list[dict[str, Any]]:
    """Where to zoom: the largest |e_lat| of the followers (FF, whose errors grow down the
    platoon) or of any vehicle, and the leader's largest when it is elsewhere (every
    follower passes there: the paper's Fig. 6 inset). Each target has the vehicle
    ``index``, arc length ``l`` [m], value ``e_lat`` [m] and the zoom ``half`` width [m],
    sized to the spread of every vehicle's e_lat (and the path's 0) within a few metres of
    that arc length, and the ``offset`` [m] of that band's middle from the path."""
    valid = errors.dropna(subset=["e_lat"])
    if valid.empty:
        return []
    leader = int(valid["index"].min())
    followers = valid[valid["index"] > leader]
    pool = followers if _strategy(meta) == "FF" and len(followers) else valid
    targets = []
    for rows, why in ((pool, "largest"), (valid[valid["index"] == leader], "leader")):
        peak = rows.iloc[int(np.argmax(rows["e_lat"].abs().to_numpy()))]
        l = float(peak["l"])
        near = valid[(valid["l"] - l).abs() <= 5.0]["e_lat"]
        low, high = min(float(near.min()), 0.0), max(float(near.max()), 0.0)  # path: 0
        half = max(ZOOM_MARGIN * (high - low), ZOOM_MIN_HALF_WIDTH)
        if targets and abs(targets[0]["l"] - l) < 2.0 * targets[0]["half"] + 5.0:
            continue                             # the same place: one zoom is enough
        targets.append({"index": int(peak["index"]), "l": l, "e_lat": float(peak["e_lat"]),
                        "half": half, "why": why, "offset": 0.5 * (low + high)})
    return targets


def _draw_lane_changes(ax: Any, meta: dict[str, Any]) -> None:
    """Mark the desired path's lane changes (``meta["lane_changes"]``): a triangle where
    each starts, a bar where it ends, labelled with the lanes."""
    changes = meta.get("lane_changes") or []
    for k, change in enumerate(changes):
        label = "lane change (start, end)" if k == 0 else None
        ax.plot([change["x_start"]], [change["y_start"]], marker=">", color="tab:purple",
                ms=7, ls="none", label=label)
        ax.plot([change["x_end"]], [change["y_end"]], marker="|", color="tab:purple", ms=10,
                ls="none")
        ax.annotate(f"{change['from_lane']}\u2192{change['to_lane']}"
                    + (" (compressed)" if change.get("compressed") else ""),
                    (change["x_start"], change["y_start"]), fontsize=6, color="tab:purple",
                    xytext=(3, 3), textcoords="offset points")


def plot_paths(path: pd.DataFrame, trajectory: pd.DataFrame, errors: pd.DataFrame,
               meta: dict[str, Any], out: Path) -> Path:
    """Travelled paths in X-Y, with zooms where the errors are largest (Fig. 6).

    The first zoom is at the largest |e_lat| of the followers (FF) or of any vehicle
    (LFP), the second, where it is elsewhere, at the leader's largest; each is sized to the
    errors there (a 1 cm error gets a window of a few centimetres), centred on the band of
    traces and the desired path there, and marked on the overview. The overview marks the path's lane changes.

    Parameters
    ----------
    path : pandas.DataFrame
        Desired path, columns ``l``, ``x``, ``y`` [m].
    trajectory : pandas.DataFrame
        Time log, columns ``index``, ``t`` [s], ``x``, ``y`` [m] (C.G. position).
    errors : pandas.DataFrame
        Errors on the arc-length grid (L2 window), columns ``index``, ``l`` [m], ``e_lat`` [m].
    meta : dict
        Contents of ``meta.json`` (possibly empty).
    out : pathlib.Path
        Figure file to write (its suffix gives the format).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    styles = _styles(trajectory["index"].unique())
    targets = _zoom_targets(errors, meta)
    fig, axes = plt.subplots(1, 1 + len(targets), figsize=(6.5 * (1 + len(targets)), 6.5),
                             squeeze=False)
    axes = axes[0]
    for a in axes:
        for index, rows in _by_vehicle(trajectory):
            a.plot(rows["x"], rows["y"], lw=1.2, label=f"vehicle {index}", **styles[index])
        a.plot(path["x"], path["y"], color="k", ls=(0, (1, 1)), lw=1.0, label="desired path")
        a.set_xlabel("X [m]")
        a.set_ylabel("Y [m]")
        a.grid(True, alpha=0.3)
    _mark_line_ends(axes, trajectory, meta)
    overview = axes[0]
    _draw_lane_changes(overview, meta)
    overview.set_aspect("equal", adjustable="datalim")
    overview.legend(loc="best", fontsize=7, ncol=2 if len(styles) > 8 else 1)
    overview.set_title(_title("Travelled paths", meta))
    for k, (zoom, target) in enumerate(zip(axes[1:], targets), start=1):
        x0, y0 = _path_point(path, target["l"], meta)     # centred on the traces' band:
        heading = _path_heading(path, target["l"], meta)  # offset along the left normal
        x0 -= target["offset"] * np.sin(heading)
        y0 += target["offset"] * np.cos(heading)
        half = target["half"]
        zoom.set_aspect("equal", adjustable="box")
        zoom.set_xlim(x0 - half, x0 + half)
        zoom.set_ylim(y0 - half, y0 + half)
        extent = float(max(np.ptp(path["x"]), np.ptp(path["y"]), 1.0))
        marker = max(half, 0.012 * extent)
        overview.add_patch(Rectangle((x0 - marker, y0 - marker), 2 * marker, 2 * marker,
                                     fill=False, color="red", lw=1.0))
        overview.annotate(str(k), (x0 + marker, y0 + marker), color="red", fontsize=9)
        who = ("followers" if target["why"] == "largest" and _strategy(meta) == "FF" else
               "any vehicle" if target["why"] == "largest" else "the leader")
        zoom.set_title(f"zoom {k}: largest |e_lat| of {who}: vehicle {target['index']}, "
                       f"{target['e_lat']:+.3g} m at l = {target['l']:.1f} m\n"
                       f"window {2 * half:.3g} m wide", fontsize=9)
        zoom.ticklabel_format(useOffset=False)            # absolute coordinates on the axes
        zoom.locator_params(nbins=5)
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

    styles = _styles(errors["index"].unique())
    fig, ax = plt.subplots(figsize=(11, 4.5))
    for index, rows in _by_vehicle(errors):
        rows = rows.sort_values("l")
        ax.plot(rows["l"], rows[column], lw=1.0, label=f"vehicle {index}", **styles[index])
    ax.set_xlabel("arc length l [m]")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              ncol=2 if len(styles) > 14 else 1)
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
    # bars in the vehicles' colours, the ratio to the predecessor above each follower
    for ax, (column, output, label) in zip(axes, panels):
        ax.bar(index, summary[column], color=[colors[i] for i in index])
        ax.set_xticks(index)
        ax.set_xlabel("vehicle index [-]")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
        ratio = "ratio_" + output
        if ratio in summary:
            for i, height, value in zip(index, summary[column], summary[ratio]):
                if np.isfinite(value):
                    ax.annotate(f"{value:.2f}", (i, height), ha="center", va="bottom",
                                fontsize=7, color="red" if value >= 1.0 else "black")
        _hatch_missing(ax, summary, meta)
        verdict = _verdict(meta, output) or "verdict unknown"
        ax.set_title(f"{OUTPUT_NAMES[output]}: {verdict} (ratios above the bars)", fontsize=10)
        _mark_contacts(ax, summary, column, meta)
    strategy = _strategy(meta)
    fig.suptitle("L2 norms per vehicle" + (f" | {strategy}" if strategy else ""))
    return _save(fig, out)


def _departed(meta: dict[str, Any]) -> dict[str, dict]:
    """Members that left the run (``lost`` or ``removed``) from ``meta["members"]``."""
    return {v: f for v, f in (meta.get("members") or {}).items()
            if f.get("fate") in ("lost", "removed")}


def _fate_text(fate: dict) -> str:
    return fate["fate"] + (f": {fate['reason']}" if fate.get("fate") == "lost" else "")


def _mark_line_ends(axes, trajectory: pd.DataFrame, meta: dict[str, Any]) -> None:
    """A cross where a lost or removed member's travelled path ends, with its fate."""
    for vid, fate in _departed(meta).items():
        rows = trajectory[(trajectory["vehicle"] == vid) & trajectory["x"].notna()]
        if rows.empty:
            continue
        end = rows.sort_values("t").iloc[-1]
        color = "red" if fate["fate"] == "lost" else "grey"
        for a in axes:
            a.plot([end["x"]], [end["y"]], marker="X", ms=9, color=color, mec="k", mew=0.6,
                   ls="none", zorder=5)
            a.annotate(f"{vid} {_fate_text(fate)}", (end["x"], end["y"]),
                       textcoords="offset points", xytext=(6, 6), fontsize=7, color=color,
                       clip_on=True)


def _hatch_missing(ax: Any, summary: pd.DataFrame, meta: dict[str, Any]) -> None:
    """A hatched bar, labelled with the fate and reason, for each member of the figure's
    platoon(s) that left the run and so has no norm."""
    platoons = set(summary["platoon"].astype(int)) if "platoon" in summary else {1}
    missing = [(v, f) for v, f in _departed(meta).items()
               if f.get("index") is not None and f.get("platoon", 1) in platoons]
    if not missing:
        return
    top = ax.get_ylim()[1]
    for vid, fate in missing:
        color = "red" if fate["fate"] == "lost" else "grey"
        ax.bar(fate["index"], top, fill=False, hatch="//", edgecolor=color, lw=0.8)
        ax.annotate(f"{vid} {_fate_text(fate)}\nl = {fate['l']:.0f} m", (fate["index"], 0.5 * top),
                    rotation=90, ha="center", va="center", fontsize=7, color=color)
    ticks = sorted({int(t) for t in ax.get_xticks()} | {f["index"] for _, f in missing})
    ax.set_xticks(ticks)
    ax.set_ylim(top=top)


def _mark_contacts(ax: Any, summary: pd.DataFrame, column: str, meta: dict[str, Any]) -> None:
    """Write "contact" (peak overlap) and negative clearances above the bars of the vehicles
    whose bodies overlapped another vehicle's."""
    contacts = (meta.get("contacts") or {}).get("vehicles", {})
    negative = meta.get("negative_clearance") or {}
    for vid, i, height in zip(summary["vehicle"], summary["index"], summary[column]):
        notes = []
        if vid in contacts:
            peak = contacts[vid]["peak_overlap_m"]
            notes.append(f"contact {peak:.2f} m" if peak is not None else "contact")
        if vid in negative:
            notes.append(f"clearance {negative[vid]:.2f} m")
        if notes:
            ax.annotate("\n".join(notes), (int(i), float(height)), textcoords="offset points",
                        xytext=(0, 10), ha="center", va="bottom", fontsize=7, color="red")


def _save(fig: Any, out: Path) -> Path:
    """Write ``fig`` to ``out`` (format from its suffix: png, pdf or svg) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_results(results_dir: Path, out_dir: Path | None = None,
                 file_format: str = "png") -> list[Path]:
    """Draw the figures of a results folder as PNG, PDF or SVG files.

    Parameters
    ----------
    results_dir : pathlib.Path
        Folder with ``path.csv``, ``trajectory.csv``, ``errors.csv``, ``summary.csv`` and,
        optionally, ``meta.json``.
    out_dir : pathlib.Path, optional
        Folder for the figures; ``results_dir / "figures"`` by default. Created if needed.
    file_format : str
        ``"png"``, ``"pdf"`` or ``"svg"``.

    Returns
    -------
    list of pathlib.Path
        ``paths.png``, ``lateral_error.png``, ``heading_error.png``, ``l2_norms.png``; for
        a run with several platoons, these four in ``platoon_<k>/`` for each platoon.

    Raises
    ------
    FileNotFoundError
        If ``results_dir`` does not exist.
    latcosim.results.readback.ResultsError
        If a required CSV file is missing or damaged, or ``meta.json`` is damaged (one line
        naming the file and what is wrong).
    """
    import matplotlib

    matplotlib.use("Agg")
    if file_format not in FORMATS:
        raise ValueError(f"figure format '{file_format}' is not one of {', '.join(FORMATS)}")
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(f"results folder {results_dir} does not exist")
    from latcosim.results.readback import ResultsError

    meta = _read_meta(results_dir)
    path, trajectory, errors, summary = (_read_csv(results_dir, name) for name in _REQUIRED)
    out_dir = Path(out_dir) if out_dir is not None else results_dir / "figures"
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        if "platoon" in summary and summary["platoon"].nunique() > 1:
            return _plot_platoons(path, trajectory, errors, summary, meta, out_dir, file_format)
        return _plot_tables(path, trajectory, errors, summary, meta, out_dir, file_format)
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ResultsError(f"cannot plot {results_dir}: its tables do not fit together "
                           f"({type(exc).__name__}: {exc})".splitlines()[0]) from None


def _plot_platoons(path, trajectory, errors, summary, meta, out_dir: Path,
                   file_format: str = "png") -> list[Path]:
    """One set of figures per platoon of a run with several, in ``platoon_<k>/``."""
    written = []
    info = {p["platoon"]: p for p in meta.get("platoons", [])}
    for number in sorted(summary["platoon"].unique()):
        own = info.get(int(number), {})
        part_meta = dict(meta, string_stable=own.get("string_stable"), lane_changes=[
            c for c in meta.get("lane_changes", []) if c.get("group", 1) == own.get("group", 1)])
        if own.get("strategy"):
            part_meta["config"] = {**meta.get("config", {}), "controller": {
                **meta.get("config", {}).get("controller", {}), "strategy": own["strategy"]}}
        own_path = path[path["group"] == own.get("group", 1)] if "group" in path else path
        folder = out_dir / f"platoon_{int(number)}"
        folder.mkdir(parents=True, exist_ok=True)
        written += _plot_tables(own_path, trajectory[trajectory["platoon"] == number],
                                errors[errors["platoon"] == number],
                                summary[summary["platoon"] == number], part_meta, folder,
                                file_format)
    return written


def _plot_tables(path, trajectory, errors, summary, meta, out_dir: Path,
                 file_format: str = "png") -> list[Path]:
    return [
        plot_paths(path, trajectory, errors, meta, out_dir / f"paths.{file_format}"),
        plot_error(errors, "e_lat", "lateral error e_lat [m]", meta,
                   out_dir / f"lateral_error.{file_format}"),
        plot_error(errors, "e_heading", "heading error e_heading [rad]", meta,
                   out_dir / f"heading_error.{file_format}"),
        plot_l2_norms(summary, meta, out_dir / f"l2_norms.{file_format}"),
    ]
