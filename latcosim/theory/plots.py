"""Figures of the theory: Bode magnitudes, the learning-gain map, the speed sweep."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from latcosim.controllers.gains import ControllerGains
from latcosim.theory.analysis import ff_lateral_gain, ff_maps, learning_gains
from latcosim.theory.model import closed_loop, largest_singular_value, learned_map
from latcosim.vehicle.bicycle import BicycleParameters


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def bode(p: BicycleParameters, vx: float, gains: ControllerGains, out: Path) -> Path:
    """sigma_max of the four predecessor-to-follower maps against spatial frequency [rad/m],
    with the unit line (string stability needs the curve below it)."""
    plt = _pyplot()
    loop = closed_loop(p, vx, gains)
    omega = np.logspace(-4, 3, 800)
    curves = {}
    for output in ("e_lat", "e"):
        k_lp, k_ld, c_out = learning_gains(gains, output)
        curves[f"lfp/{output}"] = largest_singular_value(
            learned_map(loop, k_lp, k_ld, c_out).response(omega))
    first, _ = ff_maps(loop, gains)
    curves["ff/e"] = largest_singular_value(first.response(omega))
    curves["ff/e_lat"] = ff_lateral_gain(loop, gains)(omega)
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, values in curves.items():
        ax.loglog(omega, values, lw=1.5, label=name)
    ax.axhline(1.0, color="k", ls="--", lw=1.0, label="|H| = 1")
    ax.set_xlabel("spatial frequency omega [rad/m]  (time: x vx rad/s)")
    ax.set_ylabel("largest singular value of H(j omega)")
    ax.set_title(f"Predecessor-to-follower maps at vx = {vx:g} m/s")
    ax.set_ylim(0.1, 1e3)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return _save(fig, out)


def gain_map_figure(table: pd.DataFrame, chosen: tuple[float, float] | None,
                    top: pd.Series | None, out: Path) -> Path:
    """Heat map of the attenuation over (K_LP, K_LD), the string-stable region outlined and
    the rest hatched, the configured and the best gains."""
    plt = _pyplot()
    k_lp = np.sort(table["k_lp"].unique())
    k_ld = np.sort(table["k_ld"].unique())

    def grid(column):
        return table.pivot(index="k_ld", columns="k_lp", values=column).loc[k_ld, k_lp].to_numpy()

    attenuation, stable = grid("attenuation"), grid("string_stable").astype(float)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    image = ax.pcolormesh(k_lp, k_ld, np.clip(attenuation, 0.0, 1.5), shading="auto",
                          cmap="viridis")
    fig.colorbar(image, ax=ax, label="attenuation: max |H| for omega <= 1 rad/m (clipped 1.5)")
    if 0.0 < stable.mean() < 1.0:
        ax.contour(k_lp, k_ld, stable, levels=[0.5], colors="w", linewidths=1.5)
        ax.contourf(k_lp, k_ld, stable, levels=[-0.5, 0.5], colors="none", hatches=["//"])
    if chosen is not None:
        ax.plot(*chosen, "r^", ms=9, label=f"config ({chosen[0]:g}, {chosen[1]:g})")
    if top is not None:
        ax.plot(top["k_lp"], top["k_ld"], "w*", ms=12,
                label=f"best ({top['k_lp']:.4g}, {top['k_ld']:.4g})")
    ax.set_xlabel("K_LP [rad/m]")
    ax.set_ylabel("K_LD [rad]")
    ax.set_title(f"LFP, y = e_lat, vx = {table['speed'].iloc[0]:g} m/s "
                 "(hatched: not string stable)")
    ax.legend(loc="lower left", fontsize=8)
    return _save(fig, out)


def speed_sweep_figure(table: pd.DataFrame, out: Path) -> Path:
    """Attenuation of the configured and of the best (scheduled) gains against speed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.plot(table["speed"], table["attenuation"], "o-", label="configured gains")
    ax.plot(table["speed"], table["best_attenuation"], "s-", label="best gains per speed")
    lost = table[~table["string_stable"]]
    if not lost.empty:
        ax.axvspan(lost["speed"].min(), lost["speed"].max(), color="r", alpha=0.1,
                   label="configured gains not string stable")
    ax.axhline(1.0, color="k", ls="--", lw=1.0)
    ax.set_xlabel("speed vx [m/s]")
    ax.set_ylabel("max |H| for omega <= 1 rad/m")
    ax.set_title("LFP, y = e_lat: attenuation per follower against speed")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return _save(fig, out)


def _save(fig, out: Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=150)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return out
