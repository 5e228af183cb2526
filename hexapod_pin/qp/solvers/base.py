"""The solver interface: a backend takes a :class:`~hexapod_pin.qp.problem.QPProblem` and returns x.

One solver instance serves one workspace (one support pattern), so a backend may keep a warm start
between the steps of that pattern. Dual convention (ProxSuite's): ``H x + g + A^T y + C^T z = 0``,
``z > 0`` at an active upper bound, ``z < 0`` at an active lower bound.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np

from hexapod_pin.qp.active_set import ActiveSetPoints
from hexapod_pin.qp.problem import QPProblem
from hexapod_pin.qp.settings import QPSettings


class SolveResult(NamedTuple):
    """A backend's answer: x, whether it is an optimum, the backend's status name, iterations, wall time [s]."""

    x: np.ndarray
    solved: bool
    status: str
    iterations: int
    solve_time: float


class QPSolver:
    """Base class of a backend for problems of fixed size (n variables, n_eq equalities, n_in rows of C)."""

    name: ClassVar[str] = ""
    label: ClassVar[str] = ""
    #: takes all rows stacked (:meth:`stacked`): the caller binds them (:meth:`bind`) before a solve
    stacked_rows: ClassVar[bool] = True

    def __init__(self, n: int, n_eq: int, n_in: int, settings: QPSettings, *, polish: bool, relaxed: bool) -> None:
        self.n, self.n_eq, self.n_in = n, n_eq, n_in
        self.settings = settings
        self.polish_enabled = polish
        self.relaxed = relaxed
        self._stacked: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._stacked_ready = False
        #: the active set the next solve tries first (+1 upper, -1 lower bound, 0 free per row of C;
        #: :mod:`hexapod_pin.qp.active_set`), None: none (the backend is called; always None here)
        self.active: np.ndarray | None = None

    def bind(self, rows: np.ndarray, lower: np.ndarray, upper: np.ndarray, *, ready: bool = False) -> None:
        """The workspace's ``[A; C]`` (one buffer) and ``[b; l]``, ``[. ; u]`` rows: backends that take all
        rows stacked use these views instead of copying (``upper[:n_eq]`` is theirs to overwrite with b;
        ``ready``: it already holds b, the bound problem's equality right-hand side)."""
        self._stacked = (rows, lower, upper)
        self._stacked_ready = ready

    def stacked(self, p: QPProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``[A; C]``, lower ``[b; l]`` and upper ``[b; u]`` of ``p``."""
        if self._stacked is not None:
            rows, lower, upper = self._stacked
            if not self._stacked_ready:
                upper[: self.n_eq] = p.b
            return rows, lower, upper
        return np.vstack([p.A, p.C]), np.concatenate([p.b, p.l]), np.concatenate([p.b, p.u])

    def solve(self, p: QPProblem) -> SolveResult:
        raise NotImplementedError

    def solve_backend(self, p: QPProblem) -> SolveResult:
        """The backend's own solve, without trying :attr:`active` first (here: :meth:`solve`)."""
        return self.solve(p)

    def accept(self, points: ActiveSetPoints, i: int, solve_time: float) -> SolveResult:
        """Point ``i`` of checked ``points`` on :attr:`active` as this solve's answer (backends that guess)."""
        raise NotImplementedError

    def duals(self) -> tuple[np.ndarray, np.ndarray]:
        """(y, z) of the last solve, for the problem it was given."""
        raise NotImplementedError

    def reset(self) -> None:  # noqa: B027 - stateless backends need nothing
        """Forget any warm start (the next solve starts cold)."""
