"""Linearised theory of the baseline laws: pure pursuit, Stanley, look-ahead following.

Same arc-length error model as :mod:`latcosim.theory.model` (``e = [e_lat, e_heading]``, prime =
d/dl, Laplace variable ``s`` [rad/m]). Each law, linearised about the desired path, is a
feedback ``u = -K_P e - vx K_D e' + u_ext`` on the vehicle's own errors (so
:func:`latcosim.theory.model.closed_loop` gives its poles) plus inputs from the path and, for the
look-ahead follower, from the predecessor:

- Pure pursuit (look-ahead ``L`` = ``L_d`` from the C.G.'s closest point, chord from the
  rear axle ``L + b``): ``rho_y = Y_L - e_lat - L e_heading`` and ``delta = (a+b) 2 rho_y /
  (L+b)^2``, so ``K_P = k [1, L]``, ``K_D = 0``, ``k = 2 (a+b)/(L+b)^2``, and the path's
  offset at the goal point ``Y_L = (e^{sL} - 1 - sL)/s^2 kappa`` enters as ``u_ext = k Y_L``.
- Stanley: ``e_f = e_lat + a e_heading - Y_a``, ``theta_f = e_heading - Theta_a``,
  ``r - vx kappa = vx e_heading'``, so ``K_P = [q, 1 + a q]``, ``q = k/(k_soft+vx)``,
  ``K_D = [0, k_yaw]``, ``u_ext = Theta_a + q Y_a`` with ``Theta_a = (e^{sa}-1)/s kappa``.
- Look-ahead follower (predecessor ``D`` ahead along the path, errors ``e_p`` at ``l + D``,
  i.e. ``e^{sD} e_p(s)``): ``o = e_lat + d e_heading - Y_D - e_p + (D - d)(Theta_D + e_p,heading)``
  and ``delta = -k_y o + k_psi (Theta_D + e_p,heading - e_heading)``, so
  ``K_P = [k_y, k_y d + k_psi]``, ``K_D = 0`` and
  ``e_i = H(s) e^{sD} e_i-1 + W(s) kappa`` with ``H = T_u K_pred``,
  ``K_pred = [k_y, k_psi - k_y (D - d)]`` and the path term
  ``u_path = k_y (Y_D - (D - d) Theta_D) + k_psi Theta_D``.

Pure pursuit and Stanley on the desired path have no predecessor-to-follower map: every
vehicle tracks the same path by itself, ``e_i = G_kappa kappa`` for every ``i`` (the map from
``y_i-1`` to ``y_i`` is zero: nothing a predecessor does reaches its follower, and identical
vehicles on the same path have equal norms, ratio exactly 1). The look-ahead follower's
``H`` has ``H(0) [1, 0]^T = [1, 0]^T`` (a predecessor's lateral offset is copied), so
``||H||_Hinf >= 1`` for ``y = e``, and ``W(0) kappa`` (corner cutting) adds up along the string
on a curve: not string stable.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from latcosim.controllers.gains import ControllerGains
from latcosim.theory.model import ClosedLoop, StateSpace, closed_loop, hinf_norm, system_norm
from latcosim.vehicle.bicycle import BicycleParameters

PATH_TRACKERS = ("pure_pursuit", "stanley")
"""Laws that track the desired path for every vehicle (no predecessor map)."""


def _offset(s, length):
    """``(e^{sL} - 1 - sL)/s^2`` (the path's lateral offset at ``L`` ahead per curvature)
    at complex ``s``; ``L^2/2`` at ``s = 0``."""
    s = np.asarray(s, dtype=complex)
    z = s * length
    small = np.abs(z) < 1e-3
    safe = np.where(small, 1.0, s)
    exact = (np.exp(z) - 1.0 - z) / (safe * safe)
    series = length**2 * (0.5 + z / 6.0 + z * z / 24.0)
    return np.where(small, series, exact)


def _turn(s, length):
    """``(e^{sL} - 1)/s`` (the path's heading change over ``L`` per curvature); ``L`` at 0."""
    s = np.asarray(s, dtype=complex)
    z = s * length
    small = np.abs(z) < 1e-3
    safe = np.where(small, 1.0, s)
    exact = (np.exp(z) - 1.0) / safe
    series = length * (1.0 + z / 2.0 + z * z / 6.0)
    return np.where(small, series, exact)


def pure_pursuit_gain(p: BicycleParameters, gains: ControllerGains, vx: float) -> float:
    """``k = 2 (a + b) / (L_d + b)^2`` [rad/m] of linearised pure pursuit."""
    distance = gains.look_ahead + gains.look_ahead_time * vx
    return 2.0 * p.wheelbase / (distance + p.cg_to_rear_axle) ** 2


def equivalent_gains(strategy: str, p: BicycleParameters, gains: ControllerGains,
                     vx: float) -> ControllerGains:
    """The law's linearised own-error feedback as paper-style gains (``k_p``, ``k_d``;
    ``k_ff = 0``: the path terms are separate, see :func:`path_input`). ``strategy``:
    ``pure_pursuit``, ``stanley``, ``look_ahead`` (its followers) or ``paper``."""
    if strategy == "pure_pursuit":
        k = pure_pursuit_gain(p, gains, vx)
        distance = gains.look_ahead + gains.look_ahead_time * vx
        return dataclasses.replace(gains, k_p=(k, k * distance), k_d=(0.0, 0.0), k_ff=0.0)
    if strategy == "stanley":
        q = gains.stanley_gain / (gains.stanley_softening + vx)
        return dataclasses.replace(gains, k_p=(q, 1.0 + p.cg_to_front_axle * q),
                                   k_d=(0.0, gains.stanley_yaw_damping), k_ff=0.0)
    if strategy == "look_ahead":
        k_y, k_psi = gains.follower_gains
        return dataclasses.replace(gains, k_p=(k_y, k_y * gains.follower_look_ahead + k_psi),
                                   k_d=(0.0, 0.0), k_ff=0.0)
    if strategy == "paper":
        return gains
    raise ValueError(f"no linearisation for strategy '{strategy}'")


def path_input(strategy: str, p: BicycleParameters, gains: ControllerGains, vx: float,
               loop: ClosedLoop, s, spacing: float = 0.0):
    """``u_ext / kappa`` at complex ``s`` [rad/m]: what the path's curvature puts into the
    steering of a law (its feedforward, or the geometry of its look-ahead)."""
    s = np.asarray(s, dtype=complex)
    if strategy == "pure_pursuit":
        distance = gains.look_ahead + gains.look_ahead_time * vx
        return pure_pursuit_gain(p, gains, vx) * _offset(s, distance)
    if strategy == "stanley":
        a = p.cg_to_front_axle
        q = gains.stanley_gain / (gains.stanley_softening + vx)
        return _turn(s, a) + q * _offset(s, a)
    if strategy == "look_ahead":
        k_y, k_psi = gains.follower_gains
        d = gains.follower_look_ahead
        return (k_y * (_offset(s, spacing) - (spacing - d) * _turn(s, spacing))
                + k_psi * _turn(s, spacing))
    if strategy == "paper":
        return np.full(s.shape, loop.k_ff, dtype=complex)
    raise ValueError(f"no linearisation for strategy '{strategy}'")


def curvature_gain(loop: ClosedLoop, u_path, s) -> np.ndarray:
    """``e(s) / kappa(s)`` (n, 2) of a closed loop whose steering gets ``u_path(s) kappa``
    from the path, with the plant's own curvature and yaw-acceleration terms."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    n = loop.A.shape[0]
    rhs = (loop.B_u[None, :] * np.asarray(u_path)[:, None] + loop.B_kappa[None, :]
           + s[:, None] * loop.B_dkappa[None, :])
    x = np.linalg.solve(s[:, None, None] * np.eye(n)[None] - loop.A[None], rhs[..., None])
    return (loop.C_e[None] @ x)[..., 0]


def follower_map(loop: ClosedLoop, gains: ControllerGains, spacing: float) -> StateSpace:
    """Rational part ``H = T_u K_pred`` (2 x 2) of the look-ahead follower's map
    ``e_i = H(s) e^{sD} e_i-1 + W kappa``; ``|e^{j omega D}| = 1``, so the map's Hinf norm is
    that of ``H``."""
    k_y, k_psi = gains.follower_gains
    k_pred = np.array([k_y, k_psi - k_y * (spacing - gains.follower_look_ahead)])
    return StateSpace(A=loop.A, B=np.outer(loop.B_u, k_pred), C=loop.C_e, D=np.zeros((2, 2)))


def steady_chain(leader: np.ndarray, follower: StateSpace, corner: np.ndarray,
                 vehicles: int) -> np.ndarray:
    """Steady errors per unit curvature of a string on a constant curvature: leader
    ``e_1 = leader``, ``e_i = H(0) e_i-1 + W(0)`` (rows: vehicles; columns e_lat, e_heading)."""
    h0 = follower.response(np.array([0.0]))[0].real
    out = [np.asarray(leader, float)]
    for _ in range(vehicles - 1):
        out.append(h0 @ out[-1] + corner)
    return np.array(out)


def _poles(loop: ClosedLoop) -> dict:
    poles = loop.poles()
    return {"poles": [[float(z.real), float(z.imag)] for z in poles],
            "poles_time": [[float(z.real * loop.vx), float(z.imag * loop.vx)] for z in poles],
            "stable": loop.stable()}


def _norm_fields(norm, vx: float) -> dict:
    at_infinity = not np.isfinite(norm.omega_peak)
    return {"hinf": norm.value, "omega_peak": None if at_infinity else norm.omega_peak,
            "omega_peak_time": None if at_infinity else norm.omega_peak * vx,
            "supremum_at": "infinity" if at_infinity else "dc" if norm.omega_peak == 0.0
            else "peak", "attained": norm.attained}


def analyze_baseline(strategy: str, p: BicycleParameters, vx: float, gains: ControllerGains,
                     spacing: float = 20.0, vehicles: int = 6) -> dict:
    """Closed loop(s), relation, norms and verdict of a baseline law at speed ``vx`` [m/s]
    (JSON-serialisable). ``spacing`` [m]: the look-ahead follower's distance to its
    predecessor along the path; ``vehicles``: string length of the steady-state chain."""
    if strategy in PATH_TRACKERS:
        loop = closed_loop(p, vx, equivalent_gains(strategy, p, gains, vx))
        steady = curvature_gain(loop, path_input(strategy, p, gains, vx, loop, [0.0]),
                                [0.0])[0].real
        return {
            "vx": vx, "strategy": strategy,
            "equivalent_gains": {"k_p": list(equivalent_gains(strategy, p, gains, vx).k_p),
                                 "k_d": list(equivalent_gains(strategy, p, gains, vx).k_d)},
            "closed_loop": _poles(loop),
            "steady_error_per_curvature": {"e_lat": float(steady[0]),
                                           "e_heading": float(steady[1])},
            "cases": {f"{strategy}/{output}": {
                "hinf": None, "omega_peak": None, "string_stable": None,
                "predecessor_map": "none",
                "relation": "no predecessor-to-follower map: every vehicle tracks the desired "
                            "path by itself, e_i = G_kappa(s) kappa for every i; the map from "
                            "y_i-1 to y_i is zero (nothing a predecessor does reaches its "
                            "follower) and identical vehicles have equal norms (ratio 1): "
                            "the L2 definition ||y_i|| < ||y_i-1|| is not met strictly, "
                            "nor violated by growth",
            } for output in ("e_lat", "e")},
        }
    if strategy != "look_ahead":
        raise ValueError(f"no baseline analysis for strategy '{strategy}'")
    leader_law = gains.leader
    leader = closed_loop(p, vx, equivalent_gains(leader_law, p, gains, vx))
    follower = closed_loop(p, vx, equivalent_gains("look_ahead", p, gains, vx))
    h = follower_map(follower, gains, spacing)
    norm = system_norm(h)

    def leader_gain(s):
        return curvature_gain(leader, path_input(leader_law, p, gains, vx, leader, s), s)

    def corner_gain(s):
        return curvature_gain(follower, path_input("look_ahead", p, gains, vx, follower, s,
                                                   spacing), s)

    def lateral_ratio(omega):
        s = 1j * np.asarray(omega, float)
        g1 = leader_gain(s)
        shifted = np.exp(s * spacing)[:, None] * g1
        g2 = np.einsum("wij,wj->wi", h.response(omega), shifted) + corner_gain(s)
        return np.abs(g2[:, 0] / g1[:, 0])

    lateral_norm = hinf_norm(lateral_ratio)
    # H = T_u K_pred has rank 1: H^n = T_u (K_pred T_u)^(n-1) K_pred, so along the string the
    # errors grow like the scalar lambda(s) = K_pred T_u(s) = trace H(s) to the power n.
    growth = hinf_norm(lambda w: np.abs(np.trace(h.response(w), axis1=1, axis2=2)))
    h0 = h.response(np.array([0.0]))[0].real
    lead0 = leader_gain(np.array([0.0]))[0].real
    corner0 = corner_gain(np.array([0.0]))[0].real
    chain = steady_chain(lead0, h, corner0, vehicles)
    unbounded = bool(abs(lead0[0]) < 1e-9 * max(abs(lead0[1]), 1e-300) and abs(chain[1, 0]) > 0)
    lateral = {**_norm_fields(lateral_norm, vx),
               "string_stable": False if unbounded else bool(lateral_norm.value < 1.0),
               "unbounded": unbounded,
               "relation": "not a map of y_i-1 alone: e_lat,i depends on the predecessor's "
                           "heading and on the path (corner cutting W kappa); for "
                           "curvature-driven errors y_2 = [C1 (H e^{sD} G_1 + W) / (C1 G_1)] "
                           "y_1 with G_1 the leader's curvature response; hinf is that of this "
                           "ratio"}
    if unbounded:
        lateral.update(hinf=None, omega_peak=0.0, omega_peak_time=0.0, supremum_at="dc")
    return {
        "vx": vx, "strategy": strategy, "leader": leader_law, "spacing": spacing,
        "equivalent_gains": {"leader_k_p": list(equivalent_gains(leader_law, p, gains, vx).k_p),
                             "follower_k_p": list(equivalent_gains("look_ahead", p, gains,
                                                                   vx).k_p)},
        "closed_loop": _poles(follower),
        "leader_closed_loop": _poles(leader),
        "steady_error_per_curvature": {"e_lat": float(lead0[0]), "e_heading": float(lead0[1])},
        "steady_chain_per_curvature": {"e_lat": chain[:, 0].tolist(),
                                       "e_heading": chain[:, 1].tolist()},
        "cases": {
            "look_ahead/e": {**_norm_fields(norm, vx),
                             # H(0) [1, 0]^T = [1, 0]^T exactly: ||H|| >= 1 (the sweep can
                             # land a hair below 1 at DC).
                             "string_stable": bool(norm.value < 1.0 - 1e-9),
                             "predecessor_map": "pure map plus a path term",
                             "relation": "e_i = H(s) e^{sD} e_i-1 + W(s) kappa, H = T_u K_pred "
                                         "of rank 1, |e^{j omega D}| = 1; hinf is that of H",
                             "dc_gain": h0.tolist(),
                             "growth_factor": growth.value,
                             "growth_factor_omega": (None if not np.isfinite(growth.omega_peak)
                                                     else growth.omega_peak),
                             "growth_note": "H has rank 1, H^n = T_u lambda^(n-1) K_pred with "
                                            "lambda = trace H: sup |lambda| > 1 means errors "
                                            "grow geometrically along a long string",
                             "corner_cutting_per_curvature": corner0.tolist()},
            "look_ahead/e_lat": lateral,
        },
    }


def report_baseline(result: dict) -> str:
    """Plain-text summary of :func:`analyze_baseline`."""
    lines = [f"vx = {result['vx']:g} m/s, strategy {result['strategy']}"
             + (f", leader {result['leader']}, spacing {result['spacing']:g} m"
                if "leader" in result else "")]
    for key, name in (("leader_closed_loop", "leader closed loop"),
                      ("closed_loop", "follower closed loop" if "leader" in result
                       else "closed loop")):
        if key in result:
            cl = result[key]
            poles = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in cl["poles"])
            lines.append(f"{name} {'stable' if cl['stable'] else 'UNSTABLE'}; poles [1/m]: "
                         f"{poles}")
    steady = result["steady_error_per_curvature"]
    lines.append(f"steady error per unit curvature (leader): e_lat {steady['e_lat']:.4g} m, "
                 f"e_heading {steady['e_heading']:.4g} rad")
    if "steady_chain_per_curvature" in result:
        chain = ", ".join(f"{v:.3g}" for v in result["steady_chain_per_curvature"]["e_lat"])
        lines.append(f"steady e_lat per unit curvature along the string [m]: {chain}")
    for name, case in result["cases"].items():
        if case.get("predecessor_map") == "none":
            lines.append(f"{name:18s} no predecessor-to-follower map; string stable: n/a")
        else:
            where = ("as omega -> inf" if case["supremum_at"] == "infinity" else
                     "at DC" if case["supremum_at"] == "dc" else
                     f"at {case['omega_peak']:.4g} rad/m ({case['omega_peak_time']:.4g} rad/s)")
            value = "unbounded" if case["hinf"] is None else f"{case['hinf']:.6g}"
            lines.append(f"{name:18s} hinf = {value} {where}; string stable: "
                         f"{str(case['string_stable']).lower()}")
        lines.append(f"{'':18s} {case['relation']}")
        if "growth_factor" in case:
            lines.append(f"{'':18s} growth along the string: sup |trace H| = "
                         f"{case['growth_factor']:.6g} (rank-1 H: errors scale like its powers)")
    return "\n".join(lines)
