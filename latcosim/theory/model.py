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

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from latcosim.controllers.gains import ControllerGains, feedforward_gain
from latcosim.vehicle.bicycle import BicycleParameters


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
        The norm (``inf`` for an unstable system).
    omega_peak : float
        Spatial frequency of the peak [rad/m]; 0 for a peak at DC, ``inf`` when the supremum
        is the limit at infinite frequency.
    limit_infinity, limit_zero : float
        Largest singular value as omega -> inf and at omega = 0 (``inf`` with a pole at 0).
    attained : bool
        The supremum is attained at a finite frequency (false: approached only in a limit).
    method : str
        ``"hamiltonian"`` (certified: no frequency has a larger gain than ``value`` times
        ``1 + 2 tolerance``), ``"unstable"`` or ``"grid"`` (a sampled gain function, not
        certified).
    grid_value : float
        The largest gain on the log grid of the cross-check (never above ``value`` beyond
        the tolerance; ``nan`` when not computed).
    """

    value: float
    omega_peak: float
    limit_infinity: float
    limit_zero: float
    attained: bool
    method: str = "grid"
    grid_value: float = float("nan")


def largest_singular_value(response: np.ndarray) -> np.ndarray:
    """sigma_max of each matrix of a frequency response (n, p, m)."""
    return np.linalg.svd(response, compute_uv=False)[:, 0]


def hinf_norm(gain, lower: float = 1e-5, upper: float = 1e3, points: int = 1500) -> Norm:
    """Supremum of a gain function ``gain(omega) -> sigma_max`` on a log sweep, refined by a
    bounded scalar search around the best sample, plus the limits at 0 and infinity.

    Not certified (a resonance narrower than the grid can be missed): the norm of a
    state-space system comes from :func:`hamiltonian_norm`; this serves as its cross-check
    and for gain functions that are not one system (ratios of responses).
    """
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


HINF_TOLERANCE = 1e-9
"""Relative tolerance of :func:`hamiltonian_norm`: the true norm lies in
``[value, value (1 + 2 HINF_TOLERANCE)]``."""


def _sigma_at(system: StateSpace, omega: float) -> float:
    return float(largest_singular_value(system.response(np.array([omega])))[0])


def _imaginary_axis_frequencies(system: StateSpace, gamma: float) -> np.ndarray:
    """Frequencies ``omega >= 0`` where ``sigma(H(j omega)) = gamma``: the imaginary-axis
    eigenvalues of the Hamiltonian matrix of ``gamma`` (Boyd, Balakrishnan and Kabamba 1989).

    An eigenvalue counts as imaginary when its real part is below 1e-7 of its size (the
    Hamiltonian structure keeps true crossings on the axis; a double crossing at a tangent
    peak splits by O(sqrt(eps)) numerically, which the threshold accepts). Candidates are
    confirmed by evaluating the gain there.
    """
    A, B, C, D = system.A, system.B, system.C, system.D
    p, m = D.shape
    R = D.T @ D - gamma * gamma * np.eye(m)
    S = D @ D.T - gamma * gamma * np.eye(p)
    Rinv = np.linalg.inv(R)
    Ahat = A - B @ Rinv @ D.T @ C
    H = np.block([[Ahat, -gamma * B @ Rinv @ B.T],
                  [gamma * C.T @ np.linalg.inv(S) @ C, -Ahat.T]])
    eig = np.linalg.eigvals(H)
    scale = max(1.0, float(np.max(np.abs(eig)))) if len(eig) else 1.0
    close = np.abs(eig.real) <= 1e-7 * np.maximum(np.abs(eig), 1e-3 * scale)
    return np.unique(np.round(np.abs(eig[close].imag), 12))


def hamiltonian_norm(system: StateSpace, tolerance: float = HINF_TOLERANCE,
                     cross_check: bool = True) -> Norm:
    """Certified Hinf norm of a stable state-space system, with its peak frequency.

    The two-step algorithm of Bruinsma and Steinbuch (1990): from a lower bound ``gamma_lb``
    (the gain at DC, at infinity and at the poles' frequencies), the imaginary-axis
    eigenvalues of the Hamiltonian matrix of ``gamma = (1 + 2 tolerance) gamma_lb`` give the
    frequency intervals where the gain exceeds ``gamma``; the gain at their midpoints is the
    next lower bound. When no interval remains, ``gamma`` bounds the gain at every frequency.
    ``cross_check`` also samples a log grid (:func:`hinf_norm`) and raises if it finds a
    larger gain.
    """
    A, D = system.A, system.D
    poles = np.linalg.eigvals(A) if A.size else np.array([])
    at_inf = float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0
    if np.any(poles.real >= 0.0):
        singular = np.any(np.abs(poles) < 1e-12)
        return Norm(float("inf"), float("nan"), at_inf,
                    float("inf") if singular else _sigma_at(system, 0.0), attained=False,
                    method="unstable")
    at_zero = _sigma_at(system, 0.0)
    candidates = [(at_zero, 0.0)]
    for w in np.unique(np.concatenate((np.abs(poles), np.abs(poles.imag)))):
        if w > 0.0:
            candidates.append((_sigma_at(system, float(w)), float(w)))
    best_value, best_omega = max(candidates)
    interval = None
    for _ in range(100):
        lower = max(best_value, at_inf)
        if lower == 0.0:
            break
        gamma = (1.0 + 2.0 * tolerance) * lower
        omegas = _imaginary_axis_frequencies(system, gamma)
        if len(omegas) == 0:
            break
        edges = np.concatenate(([0.0], omegas)) if len(omegas) % 2 else omegas
        improved = False
        for a, b in itertools.pairwise(edges):
            w = 0.5 * (a + b)
            value = _sigma_at(system, w)
            if value > best_value:
                best_value, best_omega, improved, interval = value, w, True, (a, b)
        if not improved:
            break                      # spurious crossings only: gamma bounds the gain
    else:  # pragma: no cover - the iteration converges quadratically
        raise ArithmeticError("Hamiltonian Hinf iteration did not converge")
    if interval is not None and interval[1] > interval[0]:
        # the value is certified; on a flat peak its frequency is not: maximise inside the
        # last interval above gamma, which holds the peak
        local = minimize_scalar(lambda w: -_sigma_at(system, w), bounds=interval,
                                method="bounded", options={"xatol": 1e-12 * interval[1]})
        if -local.fun >= best_value:
            best_value, best_omega = float(-local.fun), float(local.x)
    if at_inf >= best_value * (1.0 - 1e-12):
        value, omega_peak, attained = at_inf, float("inf"), False
    else:
        value, omega_peak, attained = best_value, best_omega, True
    grid = float("nan")
    if cross_check:
        grid = hinf_norm(lambda w: largest_singular_value(system.response(w))).value
        if grid > value * (1.0 + 1e-6) + 1e-12:
            raise ArithmeticError(f"Hinf cross-check failed: the grid finds {grid:.9g} above "
                                  f"the Hamiltonian bound {value:.9g}")
    return Norm(float(value), float(omega_peak), at_inf, at_zero, attained=attained,
                method="hamiltonian", grid_value=grid)


def system_norm(system: StateSpace, cross_check: bool = True) -> Norm:
    """Hinf norm of a state-space map (:func:`hamiltonian_norm`, certified)."""
    return hamiltonian_norm(system, cross_check=cross_check)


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
