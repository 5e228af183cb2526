"""The previous solve's active set, tried first: its equality-constrained QP from one KKT solve, batched.

At h = 1 ms consecutive samples of a support pattern almost always have the same active set (Case I:
two or three torque-limit rows at nearly every sample, docs/qp.md "Active-set guess"). For a guess
``side`` (per row of C: +1 held at its upper bound, -1 at its lower bound, 0 free) the KKT system

    [ H    A^T  C_W^T ] [x]   [ -g  ]
    [ A    0    0     ] [y] = [  b  ]
    [ C_W  0    0     ] [w]   [ c_W ]          (c_W: the held rows' bounds)

is solved for G samples of one pattern at once (one batched LAPACK ``gesv``). A sample's point is kept
only where the KKT conditions of the convex QP hold, checked as the polish (:mod:`hexapod_pin.qp.polish`)
checks its own: every row of C and A met to 1e-10 (scaled), the held rows' multipliers of the right sign
(``w >= 0`` at an upper bound, ``w <= 0`` at a lower one, to 1e-9 of the largest), a finite solution of a
KKT matrix that is not near-singular (entries below 1e8), and H positive definite on the null space of A
(a Cholesky factor of ``H + A^T A`` exists; with H positive semidefinite this is the same condition),
so the optimum is unique. Such a point is the QP's optimum: the backend is not called for it. The
others are solved by the backend as before.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: accepted violation of any row at a kept point (scaled units, the polish's)
FEASIBILITY = 1e-10
#: accepted wrong-sign multiplier, relative to the largest (the polish's)
SIGN = 1e-9
#: a KKT solution with an entry above this comes from a (near-)singular matrix: not kept (the polish's)
LARGEST = 1e8


class ActiveSetPoints(NamedTuple):
    """Per sample (leading axis G): x (G, n), multipliers y (G, n_eq) and z (G, n_in) in ProxSuite's
    convention (``H x + g + A^T y + C^T z = 0``, z = 0 on the free rows) and ``ok`` (G,): the point
    passed every check (it is the QP's optimum)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    ok: np.ndarray


def active_side(z: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The active set read off multipliers z (n_in,) as the polish reads it: +1 where z > 1e-9 max(1, |z|)
    and the upper bound is finite, -1 where z < -1e-9 max(1, |z|), else 0 (int8)."""
    thr = SIGN * max(1.0, float(np.abs(z).max())) if z.size else 0.0
    side = np.zeros(z.shape, dtype=np.int8)
    side[(z > thr) & np.isfinite(upper)] = 1
    side[z < -thr] = -1
    return side


def _kkt(h: np.ndarray, a: np.ndarray, c_held: np.ndarray) -> np.ndarray:
    """The KKT matrices (G, n + m, n + m) of H (G, n, n) with the rows [A; C_W] (G, m, n)."""
    g, n = h.shape[0], h.shape[-1]
    rows = np.concatenate([a, c_held], axis=1)
    m = rows.shape[1]
    kkt = np.zeros((g, n + m, n + m))
    kkt[:, :n, :n] = h
    kkt[:, n:, :n] = rows
    kkt[:, :n, n:] = rows.transpose(0, 2, 1)
    return kkt


def _solve(kkt: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched ``gesv``; a sample whose LU has an exactly zero pivot gets NaN (numpy raises for the batch)."""
    try:
        return np.linalg.solve(kkt, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full_like(rhs, np.nan)
        for i in range(len(kkt)):
            try:
                out[i] = np.linalg.solve(kkt[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _positive_definite_on_null_space(h: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(G,) bool: ``H + A^T A`` has a Cholesky factor (H positive definite on the null space of A)."""
    m = h + np.matmul(a.transpose(0, 2, 1), a)
    try:
        np.linalg.cholesky(m)
        return np.ones(len(m), dtype=bool)
    except np.linalg.LinAlgError:
        ok = np.zeros(len(m), dtype=bool)
        for i in range(len(m)):
            try:
                np.linalg.cholesky(m[i])
                ok[i] = True
            except np.linalg.LinAlgError:
                pass
        return ok


def solve_on_active_set(
    h: np.ndarray, g: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, lower: np.ndarray,
    upper: np.ndarray, side: np.ndarray,
) -> ActiveSetPoints:  # fmt: skip
    """The equality-constrained optima of G scaled problems (H (G, n, n), g (G, n), A (G, n_eq, n), b,
    C (G, n_in, n), l, u) on the rows ``side`` (n_in,) holds, and which of them are the QPs' optima."""
    n_s, n = g.shape
    n_eq = a.shape[1]
    held = np.flatnonzero(side)
    z = np.zeros((n_s, c.shape[1]))
    if n_eq + held.size > n:  # more held rows than variables: not a vertex the KKT system can give
        return ActiveSetPoints(np.zeros((n_s, n)), np.zeros((n_s, n_eq)), z, np.zeros(n_s, dtype=bool))
    is_upper = side[held] > 0
    rhs = np.concatenate([-g, b, np.where(is_upper, upper[:, held], lower[:, held])], axis=1)
    sol = _solve(_kkt(h, a, c[:, held]), rhs)
    with np.errstate(invalid="ignore"):
        ok = np.abs(sol).max(axis=1) < LARGEST  # NaN compares False
    sol[~ok] = 0.0
    x, y, w = sol[:, :n], sol[:, n : n + n_eq], sol[:, n + n_eq :]
    cx = np.matmul(c, x[..., None])[..., 0]
    residual = np.abs(np.matmul(a, x[..., None])[..., 0] - b)
    viol = np.maximum(np.maximum(cx - upper, lower - cx).max(axis=1, initial=0.0), residual.max(axis=1, initial=0.0))
    ok &= viol < FEASIBILITY
    if held.size:
        thr = SIGN * np.maximum(1.0, np.abs(w).max(axis=1))
        ok &= np.where(is_upper, -w, w).max(axis=1) <= thr
    if ok.any():
        ok &= _positive_definite_on_null_space(h, a)
    z[:, held] = w
    return ActiveSetPoints(x, y, z, ok)
