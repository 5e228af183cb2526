"""Anderson acceleration of a fixed-point iteration (the pad-rim contact's fixed point,
:mod:`hexapod_pin.motion.rim_fixed_point`)."""

from __future__ import annotations

import numpy as np


class Anderson:
    """Anderson acceleration (type II, Walker & Ni 2011) of a fixed-point iteration x = F(x): given the
    iterate x_k and its image F(x_k), the next iterate F(x_k) - dG gamma, with gamma the least-squares
    fit of the residual f_k = F(x_k) - x_k by the last ``depth`` residual differences dF (dG: the
    images' differences). With depth 0 it is the plain iteration x_{k+1} = F(x_k)."""

    def __init__(self, depth: int) -> None:
        self.depth = depth
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (f_k, F(x_k))
        self._d_f: list[np.ndarray] = []
        self._d_g: list[np.ndarray] = []

    def __call__(self, x: np.ndarray, image: np.ndarray) -> np.ndarray:
        residual = image - x
        if self._last is not None:
            self._d_f.append(residual - self._last[0])
            self._d_g.append(image - self._last[1])
            excess = max(0, len(self._d_f) - self.depth)
            del self._d_f[:excess], self._d_g[:excess]
        self._last = (residual, image)
        if not self._d_f:
            return image
        d_f = np.stack(self._d_f, axis=1)
        # the small normal equations of the least-squares fit (depth x depth), pseudo-inverted
        gamma = np.linalg.pinv(d_f.T @ d_f, rcond=1e-12, hermitian=True) @ (d_f.T @ residual)
        return image - np.stack(self._d_g, axis=1) @ gamma


__all__ = ["Anderson"]
