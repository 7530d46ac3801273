"""Design maps: the LFP lateral map over learning gains and over speed.

For y = e_lat the map is ``H = 1 + G(s) (K_LP + K_LD s)`` with ``G = C1 T_u`` the vehicle's
lateral response to its learned input. ``H(j omega) -> 1`` as omega -> inf for all gains, so
the Hinf norm of a string-stable design is exactly 1, approached only at infinity; what
separates designs is

- ``string_stable``: ``|H(j omega)| < 1`` at every finite frequency (checked on a dense grid
  up to 1e4 rad/m) — Definition 1 then holds for every nonzero input;
- ``peak``: ``max |H|`` over the grid (above 1: not string stable, by how much);
- ``attenuation``: ``max |H|`` over spatial frequencies up to ``BAND`` rad/m, the band of
  curvature-driven errors at road speeds (wavelengths above ~6 m): how much each follower
  shrinks the error it inherits. The best gains minimise it among string-stable designs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from latcosim.controllers.gains import ControllerGains
from latcosim.exceptions import LatcosimError
from latcosim.theory.model import closed_loop
from latcosim.vehicle.bicycle import BicycleParameters

BAND = 1.0
"""Upper spatial frequency [rad/m] of the attenuation measure."""

OMEGA = np.concatenate(([0.0], np.logspace(-4, 4, 600)))
"""Spatial frequencies [rad/m] of the maps, DC included (K_LP = 0 leaves |H(0)| = 1)."""


def parse_range(text: str) -> np.ndarray:
    """``"start:stop:count"`` -> ``np.linspace(start, stop, count)``."""
    try:
        start, stop, count = text.split(":")
        values = np.linspace(float(start), float(stop), int(count))
    except ValueError:
        raise LatcosimError(f"range '{text}' must be start:stop:count, e.g. -0.2:0:81") from None
    if len(values) < 1 or not np.all(np.isfinite(values)):
        raise LatcosimError(f"range '{text}' needs finite bounds and a count of at least 1")
    return values


def parse_grid(text: str) -> dict[str, np.ndarray]:
    """``"KLP=-0.2:0:81,KLD=-1:0:81"`` -> ``{"KLP": ..., "KLD": ...}``."""
    grid = {}
    for part in text.split(","):
        name, _, values = part.partition("=")
        name = name.strip().upper()
        if name not in ("KLP", "KLD"):
            raise LatcosimError(f"--grid takes KLP and KLD, got '{name}'")
        grid[name] = parse_range(values)
    if set(grid) != {"KLP", "KLD"}:
        raise LatcosimError('--grid needs both, e.g. "KLP=-0.2:0:81,KLD=-1:0:81"')
    return grid


def lateral_response(p: BicycleParameters, vx: float, gains: ControllerGains,
                     omega: np.ndarray = OMEGA) -> np.ndarray:
    """``G(j omega) = C1 (j omega I - A)^-1 B_u``, the lateral error per unit learned input."""
    loop = closed_loop(p, vx, gains)
    n = loop.A.shape[0]
    shifted = 1j * omega[:, None, None] * np.eye(n)[None] - loop.A[None]
    return np.linalg.solve(shifted, np.broadcast_to(loop.B_u, (len(omega), n))[..., None])[:, 0, 0]


def gain_map(p: BicycleParameters, vx: float, gains: ControllerGains, k_lp: np.ndarray,
             k_ld: np.ndarray, omega: np.ndarray = OMEGA) -> pd.DataFrame:
    """``peak``, ``attenuation``, ``string_stable`` for every (K_LP, K_LD) pair."""
    g = lateral_response(p, vx, gains, omega)
    klp, kld = np.meshgrid(k_lp, k_ld, indexing="ij")
    h = np.abs(1.0 + g[None, None, :] * (klp[..., None] + 1j * omega[None, None, :]
                                          * kld[..., None]))
    band = omega <= BAND
    peak = h.max(axis=-1)
    return pd.DataFrame({
        "speed": vx,
        "k_lp": klp.ravel(),
        "k_ld": kld.ravel(),
        "peak": peak.ravel(),
        "attenuation": h[..., band].max(axis=-1).ravel(),
        "string_stable": (peak < 1.0).ravel(),
    })


def best(table: pd.DataFrame) -> pd.Series | None:
    """The string-stable row with the smallest attenuation (None if there is none)."""
    stable = table[table["string_stable"]]
    return None if stable.empty else stable.loc[stable["attenuation"].idxmin()]


def speed_sweep(p: BicycleParameters, gains: ControllerGains, speeds: np.ndarray,
                k_lp: np.ndarray, k_ld: np.ndarray) -> pd.DataFrame:
    """At each speed: the given gains' verdict and the best gains of the grid (scheduling).

    ``k_ff`` is recomputed at each speed unless the config fixes it.
    """
    rows = []
    for vx in speeds:
        loop_stable = closed_loop(p, float(vx), gains).stable()
        fixed = gain_map(p, float(vx), gains, np.array([gains.k_lp[0]]),
                         np.array([gains.k_ld[0]])).iloc[0]
        grid = gain_map(p, float(vx), gains, k_lp, k_ld)
        top = best(grid)
        rows.append({
            "speed": float(vx),
            "closed_loop_stable": loop_stable,
            "string_stable": bool(fixed["string_stable"]) and loop_stable,
            "peak": fixed["peak"],
            "attenuation": fixed["attenuation"],
            "best_k_lp": np.nan if top is None else top["k_lp"],
            "best_k_ld": np.nan if top is None else top["k_ld"],
            "best_attenuation": np.nan if top is None else top["attenuation"],
        })
    return pd.DataFrame(rows)


def with_learning_gains(gains: ControllerGains, k_lp: float, k_ld: float) -> ControllerGains:
    """``gains`` with scalar lateral learning gains."""
    return replace(gains, output="e_lat", k_lp=(float(k_lp),), k_ld=(float(k_ld),))
