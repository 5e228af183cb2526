"""ProxSuite dense backend (the default): tuned, warm-started per support pattern, polished."""

from __future__ import annotations

import time

import numpy as np
from proxsuite import proxqp

from hexapod_pin.qp.active_set import ActiveSetPoints, active_side, solve_on_active_set
from hexapod_pin.qp.polish import Polished, polish
from hexapod_pin.qp.problem import QPProblem
from hexapod_pin.qp.settings import QPSettings
from hexapod_pin.qp.solvers.base import QPSolver, SolveResult

_SOLVED = proxqp.PROXQP_SOLVED
_MAX_ITER = proxqp.PROXQP_MAX_ITER_REACHED
STATUS_NAMES = {
    proxqp.PROXQP_SOLVED: "solved",
    proxqp.PROXQP_MAX_ITER_REACHED: "max_iter_reached",
    proxqp.PROXQP_PRIMAL_INFEASIBLE: "primal_infeasible",
    proxqp.PROXQP_DUAL_INFEASIBLE: "dual_infeasible",
    proxqp.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: "solved_closest_primal_feasible",
    proxqp.PROXQP_NOT_RUN: "not_run",
}


class ProxSuiteSolver(QPSolver):
    """One ``proxqp.dense.QP``: ``init`` on first use, then ``update`` + ``solve`` warm-started.

    Workspaces with many feet (or any solve that took more than ``polish_after_iterations``) are
    *polished* (:mod:`hexapod_pin.qp.polish`); when no active set checks out ProxSuite iterates on to
    ``eps_fallback`` and the polish is tried again.

    With ``settings.guess_active_set`` (hard problems only) a solve first tries the last answer's active
    set (:attr:`active`, :mod:`hexapod_pin.qp.active_set`): when its KKT point checks out it is the
    optimum and ProxSuite is not called (0 iterations; ProxSuite's warm start stays its own last result).
    """

    name = "proxsuite"
    label = "ProxSuite"
    stacked_rows = False  # takes A, b, C, l, u apart

    def __init__(self, n: int, n_eq: int, n_in: int, settings: QPSettings, *, polish: bool, relaxed: bool) -> None:
        super().__init__(n, n_eq, n_in, settings, polish=polish, relaxed=relaxed)
        self.qp = proxqp.dense.QP(
            n, n_eq, n_in, False, proxqp.dense.HessianType.Dense, getattr(proxqp.dense.DenseBackend, settings.backend)
        )
        s = self.qp.settings
        s.eps_abs = settings.eps_polish if polish else settings.eps_abs
        s.eps_rel = settings.eps_rel
        s.eps_primal_inf = settings.eps_primal_inf
        s.eps_dual_inf = settings.eps_dual_inf
        s.check_duality_gap = settings.eps_duality_gap > 0.0
        s.eps_duality_gap_abs = settings.eps_polish if polish else settings.eps_duality_gap
        s.eps_duality_gap_rel = 0.0
        s.max_iter = settings.max_iter
        s.default_mu_eq = settings.mu_eq
        s.default_mu_in = settings.mu_in
        s.verbose = False
        s.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        self.polish_after = settings.polish_after_iterations if not relaxed else 10**9
        self.initialised = False
        self._exact: Polished | None = None  # the last solve's exact answer, if it was polished
        self.guessing = settings.guess_active_set and not relaxed
        self._warm: Polished | None = None  # a kept guess since ProxSuite's last solve: its next warm start

    def solve(self, p: QPProblem) -> SolveResult:
        if self.active is not None:
            t0 = time.perf_counter()
            points = solve_on_active_set(p.H[None], p.g[None], p.A[None], p.b[None], p.C[None], p.l[None],
                                         p.u[None], self.active)  # fmt: skip
            if points.ok[0]:
                return self.accept(points, 0, time.perf_counter() - t0)
        return self.solve_backend(p)

    def accept(self, points: ActiveSetPoints, i: int, solve_time: float) -> SolveResult:
        """Point ``i`` of ``points`` (checked: ``points.ok[i]``), on the current active set, as this solve's answer."""
        self._exact = self._warm = Polished(points.x[i], points.y[i], points.z[i])
        return SolveResult(points.x[i], True, "solved", 0, solve_time)

    def solve_backend(self, p: QPProblem) -> SolveResult:
        """ProxSuite's solve (warm-started, polished as the settings say), without the active-set guess."""
        qp = self.qp
        t0 = time.perf_counter()
        if not self.initialised:
            qp.init(p.H, p.g, p.A, p.b, p.C, p.l, p.u)
            qp.solve()
            self.initialised = True
            # switch to warm start only now: ProxSuite 0.8 segfaults when asked to warm start
            # from a previous result that does not exist yet
            if self.settings.warm_start:
                qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        else:
            qp.update(p.H, p.g, p.A, p.b, p.C, p.l, p.u)
            if self._warm is None or not self.settings.warm_start:
                qp.solve()
            else:  # after kept guesses: warm-started from the last (exact) answer, not ProxSuite's older one
                qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
                qp.solve(self._warm.x, self._warm.y, self._warm.z)
                qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._warm = None
        res = qp.results
        x, status, iterations = res.x, res.info.status, int(res.info.iter)
        self._exact = None
        if status in (_SOLVED, _MAX_ITER) and (self.polish_enabled or iterations > self.polish_after):
            x, status, iterations = self._polish(p, x, res.z, status, iterations)
        dt = time.perf_counter() - t0
        if self.guessing:  # the next solve's guess: the active set of this answer (None: not solved)
            z = self._exact.z if self._exact is not None else res.z
            self.active = active_side(z, p.u) if status == _SOLVED else None
        return SolveResult(x, status == _SOLVED, STATUS_NAMES.get(status, str(status)), iterations, dt)

    def _polish(
        self, p: QPProblem, x: np.ndarray, z: np.ndarray, status: object, iterations: int
    ) -> tuple[np.ndarray, object, int]:
        qp = self.qp
        polished = polish(p, x, z)
        if polished is None:  # the active set is not settled yet: iterate on, tighter, from here
            x = x.copy()
            s = qp.settings
            loose = (s.eps_abs, s.eps_duality_gap_abs, s.initial_guess, s.max_iter)
            s.eps_abs = s.eps_duality_gap_abs = self.settings.eps_fallback
            s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            s.max_iter = self.settings.fallback_max_iter
            qp.solve()
            s.eps_abs, s.eps_duality_gap_abs, s.initial_guess, s.max_iter = loose
            res = qp.results
            iterations += int(res.info.iter)
            if res.info.status in (_SOLVED, _MAX_ITER):
                polished = polish(p, res.x, res.z)
                if polished is None and res.info.status == _SOLVED:
                    x, status = res.x, _SOLVED
        if polished is not None:
            self._exact = polished
            return polished.x, _SOLVED, iterations
        if status == _SOLVED:
            # no active set checked out (degenerate): keep ProxSuite's answer, with the balance rows
            # made exact by the least-norm correction (a few 1e-10 in scaled units)
            x = x + np.linalg.lstsq(p.A, p.b - p.A @ x, rcond=1e-12)[0]
        return x, status, iterations

    def duals(self) -> tuple[np.ndarray, np.ndarray]:
        """The polished solve's exact multipliers, else ProxSuite's."""
        if self._exact is not None:
            return self._exact.y.copy(), self._exact.z.copy()
        res = self.qp.results
        return np.array(res.y), np.array(res.z)

    def reset(self) -> None:
        self.initialised = False
        self.active = self._warm = None
        self.qp.settings.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
