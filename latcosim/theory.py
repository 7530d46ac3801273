"""Frequency-domain theory of the paper (Section III), in the arc-length domain.

Plant (the paper's eq. for vehicle i, prime = d/dl, ``l`` arc length [m]):
``vx^2 M e'' + vx C e' + L e = B u - F kappa`` with ``e = [e_lat, e_heading]``.
Control ``u = -K_P e - vx K_D e' + u_ext``. Laplace variable ``s`` [rad/m] is a spatial
frequency; the time-domain frequency is ``vx s`` [rad/s].

Closed loop of one vehicle, state ``x = [e_lat, e_heading, e_lat', e_heading']``::

    x' = A x + B_u u_ext + B_kappa kappa + B_dkappa kappa',     e = C_e x

The ``kappa'`` term is the yaw acceleration of the path, ``-Iz theta_des'' = -Iz vx^2 kappa'``
on the right of the yaw equation (Rajamani's ``-Iz psi_des_ddot``), which the paper's model
leaves out. It does not enter any predecessor-to-follower map (every vehicle sees the same
path), but it shapes the transients at curvature changes: without it the linear model
overestimates the errors of a straight-to-arc entry by about 14 %.

Predecessor-to-follower relations derived from the control laws (see :func:`cases`):

- LFP: ``u_l,i = u_l,i-1 + K_LP y_i-1 + K_LD y_i-1'`` gives ``e_i - e_i-1 = T_u Lambda(s) y_i-1``
  with ``T_u = C_e (sI - A)^-1 B_u`` and ``Lambda = K_LP + K_LD s``, so
  ``y_i = (I + C_out T_u Lambda) y_i-1``: a pure map, the same for every follower.
- FF: ``u_i = -K (e_i - e_i-1) + k_ff (kappa + e_heading,i-1')`` gives
  ``e_i = e_1 + A_ff e_i-1`` with ``A_ff = T_u (K_P + (vx K_D + k_ff [0 1]) s)``: not a pure map
  beyond the first follower (``e_2 = (I + A_ff) e_1``); in general
  ``e_i = (I + A_ff + ... + A_ff^(i-1)) e_1`` and the increments obey ``d_i = A_ff d_i-1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from controllers.gains import ControllerGains, feedforward_gain
from latcosim.vehicle import BicycleParameters


@dataclass(frozen=True)
class Plant:
    """Matrices of the arc-length error model at speed ``vx`` [m/s] (the paper's II-A)."""

    M: np.ndarray
    C: np.ndarray
    L: np.ndarray
    B: np.ndarray
    F: np.ndarray
    vx: float


def plant(p: BicycleParameters, vx: float) -> Plant:
    """``M, C, L, B, F`` of the linear error model for parameters ``p`` at speed ``vx``."""
    m, iz, cf, cr = p.mass, p.yaw_inertia, p.cornering_front, p.cornering_rear
    a, b = p.cg_to_front_axle, p.cg_to_rear_axle
    return Plant(
        M=np.diag([m, iz]),
        C=np.array([[cf + cr, a * cf - b * cr], [a * cf - b * cr, a * a * cf + b * b * cr]]) / vx,
        L=np.array([[0.0, -(cf + cr)], [0.0, -(a * cf - b * cr)]]),
        B=np.array([cf, a * cf]),
        F=np.array([m * vx * vx + a * cf - b * cr, a * a * cf + b * b * cr]),
        vx=vx,
    )


@dataclass(frozen=True)
class ClosedLoop:
    """One vehicle under ``u = -K_P e - vx K_D e' + u_ext``, in arc length.

    Attributes
    ----------
    A : ndarray (4, 4)
        State matrix [1/m] of ``x = [e_lat, e_heading, e_lat', e_heading']``.
    B_u, B_kappa, B_dkappa : ndarray (4,)
        Input vectors of ``u_ext`` [rad], of the curvature ``kappa`` [1/m] and of its
        arc-length derivative ``kappa'`` [1/m^2].
    C_e : ndarray (2, 4)
        Selects ``e`` from ``x``.
    vx, k_ff : float
        Speed [m/s] and feedforward gain [m].
    """

    A: np.ndarray
    B_u: np.ndarray
    B_kappa: np.ndarray
    B_dkappa: np.ndarray
    C_e: np.ndarray
    vx: float
    k_ff: float

    def poles(self) -> np.ndarray:
        """Closed-loop poles in arc length [1/m] (times ``vx`` gives [1/s])."""
        return np.sort_complex(np.linalg.eigvals(self.A))

    def stable(self) -> bool:
        """All poles in the open left half plane."""
        return bool(np.all(self.poles().real < 0.0))


def closed_loop(p: BicycleParameters, vx: float, gains: ControllerGains) -> ClosedLoop:
    """The single-vehicle closed loop at speed ``vx`` [m/s] with ``gains``."""
    pl = plant(p, vx)
    kp, kd = np.asarray(gains.k_p, float), np.asarray(gains.k_d, float)
    inv = np.linalg.inv(vx * vx * pl.M)
    stiffness = pl.L + np.outer(pl.B, kp)
    damping = vx * pl.C + vx * np.outer(pl.B, kd)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-inv @ stiffness, -inv @ damping]])
    B_u = np.concatenate(([0.0, 0.0], inv @ pl.B))
    B_kappa = np.concatenate(([0.0, 0.0], -inv @ pl.F))
    B_dkappa = np.concatenate(([0.0, 0.0], -inv @ np.array([0.0, p.yaw_inertia * vx * vx])))
    k_ff = gains.k_ff if gains.k_ff is not None else float(feedforward_gain(p, vx, kp[1]))
    return ClosedLoop(A=A, B_u=B_u, B_kappa=B_kappa, B_dkappa=B_dkappa,
                      C_e=np.hstack((np.eye(2), np.zeros((2, 2)))), vx=vx, k_ff=k_ff)


def steady_state_error(loop: ClosedLoop, kappa: float = 1.0) -> np.ndarray:
    """Steady ``e`` on constant curvature ``kappa`` under ``u_ext = k_ff kappa``."""
    x = np.linalg.solve(loop.A, -(loop.B_u * loop.k_ff + loop.B_kappa) * kappa)
    return loop.C_e @ x


@dataclass(frozen=True)
class StateSpace:
    """``H(s) = C (sI - A)^-1 B + D`` (arc length): a predecessor-to-follower map."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def response(self, omega: np.ndarray) -> np.ndarray:
        """Frequency response at ``s = j omega`` [rad/m]: array (len(omega), p, m)."""
        omega = np.atleast_1d(np.asarray(omega, float))
        n = self.A.shape[0]
        shifted = 1j * omega[:, None, None] * np.eye(n)[None] - self.A[None]
        rhs = np.broadcast_to(self.B, (len(omega), *self.B.shape))
        return self.C[None] @ np.linalg.solve(shifted, rhs) + self.D[None]

    def to_control(self):
        """The same system as a python-control ``StateSpace``."""
        import control

        return control.ss(self.A, self.B, self.C, self.D)


def learned_map(loop: ClosedLoop, k_lp, k_ld, c_out: np.ndarray) -> StateSpace:
    """LFP map ``y_i = (I + C_out T_u (K_LP + K_LD s)) y_i-1`` as a state-space system.

    The derivative in ``K_LD s`` is absorbed exactly: ``s T_u = C_e A (sI-A)^-1 B_u`` because
    ``C_e B_u = 0`` (the input enters the second derivatives only).
    """
    k_lp, k_ld = np.atleast_1d(k_lp).astype(float), np.atleast_1d(k_ld).astype(float)
    n, p = loop.A.shape[0], c_out.shape[0]
    A = np.block([[loop.A, np.zeros((n, n))], [np.zeros((n, n)), loop.A]])
    B = np.vstack((np.outer(loop.B_u, k_lp), np.outer(loop.B_u, k_ld)))
    C = np.hstack((c_out @ loop.C_e, c_out @ loop.C_e @ loop.A))
    return StateSpace(A=A, B=B, C=C, D=np.eye(p))


def ff_increment_map(loop: ClosedLoop, k_p, k_d) -> StateSpace:
    """FF increment map ``A_ff = T_u (K_P + (vx K_D + k_ff [0 1]) s)`` (2 x 2): the part of a
    follower's error that its predecessor's error causes, ``e_i = e_1 + A_ff e_i-1``."""
    proportional = np.asarray(k_p, float)
    derivative = loop.vx * np.asarray(k_d, float) + loop.k_ff * np.array([0.0, 1.0])
    n = loop.A.shape[0]
    A = np.block([[loop.A, np.zeros((n, n))], [np.zeros((n, n)), loop.A]])
    B = np.vstack((np.outer(loop.B_u, proportional), np.outer(loop.B_u, derivative)))
    C = np.hstack((loop.C_e, loop.C_e @ loop.A))
    return StateSpace(A=A, B=B, C=C, D=np.zeros((2, 2)))


def curvature_response(loop: ClosedLoop) -> StateSpace:
    """Leader's error response to curvature, ``e_1 = G_kappa kappa`` (2 x 1), the yaw
    acceleration term included (``s C_e (sI-A)^-1 B_dkappa = C_e A (sI-A)^-1 B_dkappa``)."""
    n = loop.A.shape[0]
    A = np.block([[loop.A, np.zeros((n, n))], [np.zeros((n, n)), loop.A]])
    B = np.concatenate((loop.B_u * loop.k_ff + loop.B_kappa, loop.B_dkappa))[:, None]
    C = np.hstack((loop.C_e, loop.C_e @ loop.A))
    return StateSpace(A=A, B=B, C=C, D=np.zeros((2, 1)))


@dataclass(frozen=True)
class Norm:
    """An Hinf norm (supremum over frequency of the largest singular value).

    Attributes
    ----------
    value : float
        The norm.
    omega_peak : float
        Spatial frequency of the peak [rad/m]; 0 for a peak at DC, ``inf`` when the supremum
        is the limit at infinite frequency.
    limit_infinity, limit_zero : float
        Largest singular value as omega -> inf and as omega -> 0 (at the sweep's ends,
        stretched by 1e6 and 1e-2).
    attained : bool
        The supremum is attained at a finite frequency (false: approached only in a limit).
    """

    value: float
    omega_peak: float
    limit_infinity: float
    limit_zero: float
    attained: bool


def largest_singular_value(response: np.ndarray) -> np.ndarray:
    """sigma_max of each matrix of a frequency response (n, p, m)."""
    return np.linalg.svd(response, compute_uv=False)[:, 0]


def hinf_norm(gain, lower: float = 1e-5, upper: float = 1e3, points: int = 1500) -> Norm:
    """Hinf norm of a map given by ``gain(omega) -> sigma_max``: a log sweep, then a bounded
    scalar refinement around the best sample, plus the limits at 0 and infinity."""
    omega = np.logspace(np.log10(lower), np.log10(upper), points)
    values = gain(omega)
    k = int(np.argmax(values))
    lo, hi = omega[max(k - 1, 0)], omega[min(k + 1, points - 1)]
    best = minimize_scalar(lambda u: -gain(np.array([np.exp(u)]))[0],
                           bounds=(np.log(lo), np.log(hi)), method="bounded",
                           options={"xatol": 1e-10})
    peak_value, peak_omega = max((-best.fun, float(np.exp(best.x))), (values[k], omega[k]))
    at_inf = float(gain(np.array([upper * 1e6]))[0])
    at_zero = float(gain(np.array([lower * 1e-2]))[0])
    if at_inf >= peak_value - 1e-12:
        return Norm(at_inf, float("inf"), at_inf, at_zero, attained=False)
    if at_zero >= peak_value - 1e-9:
        return Norm(at_zero, 0.0, at_inf, at_zero, attained=True)
    return Norm(float(peak_value), peak_omega, at_inf, at_zero, attained=True)


def system_norm(system: StateSpace) -> Norm:
    """Hinf norm of a state-space map (sweep and refinement)."""
    return hinf_norm(lambda w: largest_singular_value(system.response(w)))


def rank_deficient_identity_bound(system: StateSpace, omega: np.ndarray,
                                  tolerance: float = 1e-9) -> dict:
    """Theorem 2: for ``H = I + R(s)`` with ``R`` rank-deficient at every frequency,
    ``sigma_max(H(j omega)) >= 1`` everywhere (a null vector ``v`` of ``R`` has ``H v = v``).

    Returns the numerical evidence: the largest relative smallest singular value of ``R`` over
    ``omega`` (0 for rank deficiency) and the smallest ``sigma_max(H)`` (>= 1 expected).
    """
    response = system.response(omega)
    eye = np.eye(response.shape[1])
    remainder = response - eye[None]
    singular = np.linalg.svd(remainder, compute_uv=False)
    relative = singular[:, -1] / np.maximum(singular[:, 0], 1e-300)
    rank_deficient = bool(np.all(relative < tolerance)) and response.shape[1] > 1
    min_gain = float(np.min(largest_singular_value(response)))
    return {"rank_deficient": rank_deficient, "max_relative_smallest_singular": float(relative.max()),
            "min_sigma_max": min_gain, "bound_holds": bool(min_gain >= 1.0 - 1e-12)}
