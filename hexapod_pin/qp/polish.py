"""Exact active-set polish of an approximate (ProxSuite) solution, see docs/qp.md "Polish".

The active set is read off the multipliers (z > 0 upper bound, z < 0 lower bound), then off the rows
that sit on a bound, then both; the equality-constrained QP on it is solved from its KKT system. A
result is kept only if it is feasible to 1e-10 (scaled) and its multipliers have the right signs:
then it satisfies the KKT conditions of the convex QP and is the optimum.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexapod_pin.qp.problem import QPProblem


def _dgesv(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, int]:
    """LAPACK dgesv (LU with partial pivoting, numpy's): x of a x = b and 0, or (NaN, 1) where the LU
    has an exactly zero pivot (LAPACK's info > 0; numpy raises). numpy, not scipy: no scipy import on a run."""
    try:
        return np.linalg.solve(a, b), 0
    except np.linalg.LinAlgError:
        return np.full_like(b, np.nan), 1


class Polished(NamedTuple):
    """An exact optimum and its multipliers (ProxSuite's convention: H x + g + A^T y + C^T z = 0)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray


def polish(p: QPProblem, x: np.ndarray, z: np.ndarray) -> Polished | None:
    """Exact optimum on the active set of (x, z), or None when no guess of that set checks out."""
    cx = p.C @ x
    scale = max(1.0, float(np.abs(z).max())) if z.size else 1.0
    thr = 1e-9 * scale
    upper = (z > thr) & np.isfinite(p.u)  # ProxSuite: z > 0 upper bound, z < 0 lower bound
    lower = z < -thr
    xp = kkt_solve(p, upper, lower, thr)
    if xp is None:  # the rows that sit on a bound (a multiplier can be noise on a degenerate row)
        on_upper = (p.u - cx) < 1e-9
        on_lower = ((cx - p.l) < 1e-9) & ~on_upper
        if (on_upper != upper).any() or (on_lower != lower).any():
            xp = kkt_solve(p, on_upper, on_lower, thr)
    if xp is None:  # both
        on_upper = ((p.u - cx) < 1e-8) | upper
        on_lower = (((cx - p.l) < 1e-8) | lower) & ~on_upper
        xp = kkt_solve(p, on_upper, on_lower, thr)
    return xp


def _kkt_system(p: QPProblem, rows: np.ndarray, is_upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n, n_eq = p.H.shape[0], p.A.shape[0]
    m = n_eq + rows.size
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n] = p.H
    kkt[n : n + n_eq, :n] = p.A
    rhs = np.empty(n + m)
    rhs[:n] = -p.g
    rhs[n : n + n_eq] = p.b
    if rows.size:
        kkt[n + n_eq :, :n] = p.C[rows]
        rhs[n + n_eq :] = np.where(is_upper, p.u[rows], p.l[rows])
    kkt[:n, n:] = kkt[n:, :n].T
    return kkt, rhs


def kkt_solve(p: QPProblem, upper: np.ndarray, lower: np.ndarray, thr: float) -> Polished | None:
    """x of the KKT system on the rows ``upper | lower``, if it checks out (see :func:`polish`).

    With a degenerate active set the multipliers are not unique and the minimum-norm ones may show a
    wrong sign although sign-correct ones exist: then they are searched for with a bound-constrained
    least-squares fit of the stationarity condition, and x is kept only if that fit leaves no residual.
    """
    n, n_eq = p.H.shape[0], p.A.shape[0]
    rows = np.flatnonzero(upper | lower)
    if n_eq + rows.size > n:
        return None
    is_upper = upper[rows]
    kkt, rhs = _kkt_system(p, rows, is_upper)
    sol, info = _dgesv(kkt, rhs)
    degenerate = info != 0 or not np.isfinite(sol).all() or np.abs(sol).max() > 1e8
    if degenerate:
        # a degenerate active set (e.g. friction-pyramid edges of several feet at once) makes the KKT
        # matrix singular but consistent: x stays unique (H positive definite); minimum-norm multipliers
        sol = np.linalg.lstsq(kkt, rhs, rcond=1e-12)[0]
    xp = sol[:n]
    cxp = p.C @ xp
    viol = max(float((cxp - p.u).max(initial=0.0)), float((p.l - cxp).max(initial=0.0)),
               float(np.abs(p.A @ xp - p.b).max(initial=0.0)))  # fmt: skip
    if not viol < 1e-10:
        return None
    mult = sol[n:]  # H x + g + A^T y + C_a^T w = 0: upper rows need w >= 0, lower rows w <= 0
    if rows.size and float(np.where(is_upper, -mult[n_eq:], mult[n_eq:]).max()) > thr:
        if not degenerate:  # unique multipliers with a wrong sign: not the optimum
            return None
        fitted = _sign_correct_multipliers(p, kkt, xp, is_upper, thr)
        if fitted is None:
            return None
        mult = fitted
    z = np.zeros(p.C.shape[0])
    z[rows] = mult[n_eq:]
    return Polished(xp, mult[:n_eq].copy(), z)


def _sign_correct_multipliers(
    p: QPProblem, kkt: np.ndarray, xp: np.ndarray, is_upper: np.ndarray, thr: float
) -> np.ndarray | None:
    from scipy.optimize import lsq_linear

    n, n_eq = p.H.shape[0], p.A.shape[0]
    basis = kkt[n:, :n].T  # [A^T, C_a^T], (n, m)
    lo = np.concatenate([np.full(n_eq, -np.inf), np.where(is_upper, 0.0, -np.inf)])
    hi = np.concatenate([np.full(n_eq, np.inf), np.where(is_upper, np.inf, 0.0)])
    target = -(p.H @ xp + p.g)
    fit = lsq_linear(basis, target, bounds=(lo, hi), tol=1e-14, lsmr_tol="auto")
    if not float(np.abs(basis @ fit.x - target).max()) < thr:
        return None
    return np.asarray(fit.x)
