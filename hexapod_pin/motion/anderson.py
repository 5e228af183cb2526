"""Anderson acceleration of a fixed-point iteration (the pad-rim contact's fixed point,
:mod:`hexapod_pin.motion.rim_fixed_point`)."""

from __future__ import annotations

import numpy as np


def _dot(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.einsum("i,i->", x, y))


def _pseudo_solve(gram: np.ndarray, rhs: np.ndarray, rcond: float = 1e-12) -> np.ndarray:
    """``pinv(gram) rhs`` for a small symmetric ``gram`` by its eigendecomposition, the eigenvalues
    below ``rcond`` times the largest (in magnitude) dropped, as ``np.linalg.pinv(..., hermitian=True)``
    does (without its general-purpose overhead, ~10x the eigendecomposition's on 3 x 3)."""
    w, v = np.linalg.eigh(gram)
    size = np.abs(w)
    keep = size > rcond * size.max(initial=0.0)
    return v[:, keep] @ ((v[:, keep].T @ rhs) / w[keep])


class Anderson:
    """Anderson acceleration (type II, Walker & Ni 2011) of a fixed-point iteration x = F(x): given the
    iterate x_k and its image F(x_k), the next iterate F(x_k) - dG gamma, with gamma the least-squares
    fit of the residual f_k = F(x_k) - x_k by the last ``depth`` residual differences dF (dG: the
    images' differences). With depth 0 it is the plain iteration x_{k+1} = F(x_k). The differences
    are kept as the rows of two (depth, size) arrays, overwritten in turn (the fit does not depend on
    their order)."""

    def __init__(self, depth: int) -> None:
        self.depth = depth
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (f_k, F(x_k))
        self._d_f: np.ndarray | None = None
        self._d_g: np.ndarray | None = None
        self._count = 0  # differences stored so far

    def __call__(self, x: np.ndarray, image: np.ndarray) -> np.ndarray:
        residual = image - x
        last, self._last = self._last, (residual, image)
        if last is None or self.depth == 0:
            return image
        if self._d_f is None or self._d_g is None:
            self._d_f, self._d_g = np.empty((self.depth, x.size)), np.empty((self.depth, x.size))
        row = self._count % self.depth
        np.subtract(residual, last[0], out=self._d_f[row])
        np.subtract(image, last[1], out=self._d_g[row])
        self._count += 1
        m = min(self._count, self.depth)
        d_f, d_g = self._d_f[:m], self._d_g[:m]
        # the small normal equations of the least-squares fit (m x m), pseudo-inverted; the products
        # by einsum, which keeps to one thread (the BLAS products' threads cost more than they gain here)
        gram = np.array([[_dot(d_f[i], d_f[j]) for j in range(m)] for i in range(m)])
        gamma = _pseudo_solve(gram, np.array([_dot(d, residual) for d in d_f]))
        out = image.copy()
        for weight, d in zip(gamma, d_g):
            out -= weight * d
        return out


__all__ = ["Anderson"]
