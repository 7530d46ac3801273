"""The four cases of the paper (strategy ff/lfp x output e_lat/e): relations, norms, verdicts.

Used by ``latcosim analyze``; see :mod:`latcosim.theory.model` for the derivations.
"""

from __future__ import annotations

import numpy as np

from latcosim.controllers.gains import ControllerGains
from latcosim.theory.model import (
    ClosedLoop,
    Norm,
    StateSpace,
    closed_loop,
    curvature_response,
    ff_increment_map,
    hinf_norm,
    largest_singular_value,
    learned_map,
    rank_deficient_identity_bound,
    steady_state_error,
    system_norm,
)
from latcosim.vehicle.bicycle import BicycleParameters

LATERAL = np.array([[1.0, 0.0]])
THEOREM_OMEGA = np.logspace(-4, 3, 300)


def learning_gains(gains: ControllerGains, output: str):
    """``(K_LP, K_LD, C_out)`` of the LFP map for ``output``; scalar e_lat gains of a config
    are used as ``[K, 0]`` for the vector output and vice versa."""
    if output == "e_lat":
        return gains.k_lp[0], gains.k_ld[0], LATERAL
    k_lp = list(gains.k_lp) + [0.0] * (2 - len(gains.k_lp))
    k_ld = list(gains.k_ld) + [0.0] * (2 - len(gains.k_ld))
    return k_lp, k_ld, np.eye(2)


def ff_maps(loop: ClosedLoop, gains: ControllerGains):
    """``(I + A_ff, A_ff)``: the first follower's map and the FF increment map."""
    increment = ff_increment_map(loop, gains.k_p, gains.k_d)
    first = StateSpace(increment.A, increment.B, increment.C, np.eye(2))
    return first, increment


def ff_lateral_gain(loop: ClosedLoop, gains: ControllerGains):
    """``|y_2 / y_1|`` for y = e_lat and curvature-driven errors:
    ``C1 (I + A_ff) G_kappa / (C1 G_kappa)``, as a function of omega [rad/m]."""
    first, _ = ff_maps(loop, gains)
    leader = curvature_response(loop)

    def gain(omega):
        g = leader.response(omega)[:, :, 0]
        follower = np.einsum("wij,wj->wi", first.response(omega), g)
        return np.abs(follower[:, 0] / g[:, 0])

    return gain


def _norm_entry(norm: Norm, vx: float) -> dict:
    """JSON fields of a norm; a supremum reached only as omega -> inf has omega_peak null.

    ``method`` says how the value was found: ``hamiltonian`` (certified, the grid's largest
    sample in ``grid_hinf`` as a cross-check) or ``grid`` (a ratio of responses, sampled).
    """
    if norm.method == "unstable":          # no finite norm: say so, no numbers
        return {"hinf": None, "omega_peak": None, "omega_peak_time": None,
                "supremum_at": "unstable", "attained": False, "limit_zero": None,
                "limit_infinity": norm.limit_infinity, "peak_at_finite_frequency": None,
                "method": "unstable", "grid_hinf": None}
    finite_max = norm.value if norm.attained else None
    at_infinity = not np.isfinite(norm.omega_peak)
    return {
        "hinf": norm.value,
        "omega_peak": None if at_infinity else norm.omega_peak,
        "omega_peak_time": None if at_infinity else norm.omega_peak * vx,
        "supremum_at": "infinity" if at_infinity else "dc" if norm.omega_peak == 0.0 else "peak",
        "attained": norm.attained,
        "limit_zero": norm.limit_zero,
        "limit_infinity": norm.limit_infinity,
        "peak_at_finite_frequency": finite_max,
        "method": norm.method,
        "grid_hinf": None if np.isnan(norm.grid_value) else norm.grid_value,
    }


def _unbounded_entry(entry: dict) -> dict:
    """The fields of a relation without a finite norm (a pole at DC): no value, no peak."""
    return {**entry, "hinf": None, "omega_peak": 0.0, "omega_peak_time": 0.0,
            "supremum_at": "dc", "attained": False, "limit_zero": None,
            "peak_at_finite_frequency": None, "grid_hinf": None}


def _strictly_below_one(gain, norm: Norm) -> bool:
    """|H| < 1 at every finite frequency (the supremum may be 1, approached at infinity)."""
    omega = np.logspace(-6, 6, 4000)
    return bool(np.all(gain(omega) < 1.0) and norm.value <= 1.0 + 1e-9
                and (norm.attained is False or norm.value < 1.0))


def analyze(p: BicycleParameters, vx: float, gains: ControllerGains) -> dict:
    """Closed loop, k_ff and the four cases at speed ``vx`` [m/s] (JSON-serialisable)."""
    loop = closed_loop(p, vx, gains)
    poles = loop.poles()
    steady = steady_state_error(loop)
    out = {
        "vx": vx,
        "kff": loop.k_ff,
        "kff_meaning": "feedforward u = k_ff kappa that leaves zero steady lateral error on a "
                       "constant curvature: steady e per unit curvature = "
                       f"[{steady[0]:.3g} m, {steady[1]:.4g} rad] / (1/m)",
        "steady_error_per_curvature": {"e_lat": float(steady[0]), "e_heading": float(steady[1])},
        "closed_loop": {
            "poles": [[float(z.real), float(z.imag)] for z in poles],
            "poles_time": [[float(z.real * vx), float(z.imag * vx)] for z in poles],
            "stable": loop.stable(),
        },
        "cases": {},
    }
    cases = out["cases"]

    k_lp, k_ld, c_out = learning_gains(gains, "e_lat")
    lateral = learned_map(loop, k_lp, k_ld, c_out)
    norm = system_norm(lateral)
    gain = lambda w: largest_singular_value(lateral.response(w))
    below = _strictly_below_one(gain, norm)
    cases["lfp/e_lat"] = {
        **_norm_entry(norm, vx),
        "string_stable": below,
        "strict_at_every_finite_frequency": below,
        "relation": "pure map, same for every follower: y_i = H(s) y_i-1, "
                    "H = 1 + C1 T_u (K_LP + K_LD s)",
        "note": ("sup |H| = 1 is approached only as omega -> inf (H(inf) = 1); |H(j omega)| < 1 "
                 "at every finite frequency, so ||y_i|| < ||y_i-1|| for every nonzero y_i-1"
                 if below and not norm.attained else ""),
    }

    k_lp, k_ld, c_out = learning_gains(gains, "e")
    vector = learned_map(loop, k_lp, k_ld, c_out)
    norm = system_norm(vector)
    theorem = rank_deficient_identity_bound(vector, THEOREM_OMEGA)
    cases["lfp/e"] = {
        **_norm_entry(norm, vx),
        "string_stable": bool(norm.value < 1.0),
        "relation": "pure map: e_i = (I + R(s)) e_i-1, R = T_u (K_LP + K_LD s) of rank 1",
        "theorem_2": theorem,
    }

    first, increment = ff_maps(loop, gains)
    norm = system_norm(first)
    increment_norm = system_norm(increment)
    cases["ff/e"] = {
        **_norm_entry(norm, vx),
        "string_stable": bool(norm.value < 1.0),
        "relation": "not a pure map beyond the first follower: e_i = e_1 + A_ff(s) e_i-1, "
                    "e_2 = (I + A_ff) e_1, e_i = (I + A_ff + ... + A_ff^(i-1)) e_1; hinf is "
                    "that of I + A_ff (first follower)",
        "increment_map_hinf": increment_norm.value,
        "increment_map_dc": increment.response(np.array([1e-9]))[0].real.tolist(),
        "theorem_2": rank_deficient_identity_bound(first, THEOREM_OMEGA),
        "growth": "A_ff(0) maps a lateral offset to itself: a predecessor's lateral offset "
                  "is inherited undamped and the followers' errors accumulate",
    }
    gain = ff_lateral_gain(loop, gains)
    norm = hinf_norm(gain)
    entry = _norm_entry(norm, vx)
    first_dc = first.response(np.array([1e-9]))[0].real
    leader_dc = steady_state_error(loop)
    unbounded = bool(abs(leader_dc[0]) < 1e-9 * abs(leader_dc[1]) and abs(first_dc[0, 1]) > 1e-9)
    if unbounded:
        entry = _unbounded_entry(entry)
    cases["ff/e_lat"] = {
        **entry,
        "unbounded": unbounded,
        "string_stable": False if unbounded else bool(norm.value < 1.0),
        "relation": "not a map of y_i-1 alone (e_lat of the follower depends on the "
                    "predecessor's heading error too); for curvature-driven errors "
                    "y_2 = [C1 (I + A_ff) G_kappa / (C1 G_kappa)] y_1, G_kappa the leader's "
                    "curvature response; hinf is that of this ratio",
        "note": ("unbounded at DC: with k_ff the leader's steady lateral error on a constant "
                 "curvature is zero, while the first follower's is "
                 f"{first_dc[0, 1]:.4g} x the leader's steady heading error (k_theta / k_elat "
                 "= the lateral error that replaces the heading feedback the follower lacks)"
                 if unbounded else ""),
    }
    return out


def report(result: dict) -> str:
    """Plain-text summary of :func:`analyze`."""
    lines = [f"vx = {result['vx']:g} m/s, k_ff = {result['kff']:.4f} m ({result['kff_meaning']})"]
    cl = result["closed_loop"]
    poles = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in cl["poles"])
    lines.append(f"closed loop {'stable' if cl['stable'] else 'UNSTABLE'}; poles [1/m]: {poles}")
    for name, case in result["cases"].items():
        peak = case["omega_peak"]
        where = ("as omega -> inf" if case["supremum_at"] == "infinity" else
                 "at DC" if case["supremum_at"] == "dc" else
                 "(closed loop unstable)" if case["supremum_at"] == "unstable" else
                 f"at {peak:.4g} rad/m ({case['omega_peak_time']:.4g} rad/s)")
        value = "unbounded" if case["hinf"] is None else f"{case['hinf']:.6g}"
        how = {"hamiltonian": ", certified", "grid": ", sampled"}.get(case.get("method"), "")
        lines.append(f"{name:10s} hinf = {value} {where}{how if case['hinf'] is not None else ''}"
                     f"; string stable: {str(case['string_stable']).lower()}")
        lines.append(f"{'':10s} {case['relation']}")
        if case.get("note"):
            lines.append(f"{'':10s} {case['note']}")
    return "\n".join(lines)
