"""Solver settings of the force QP (tolerances apply to the scaled problem, see docs/qp.md)."""

from __future__ import annotations

from dataclasses import dataclass

from proxsuite import proxqp

from hexapod_pin.errors import ParameterError


@dataclass(frozen=True)
class QPSettings:
    """Solver settings (tolerances apply to the scaled problem, see ``docs/qp.md``).

    ``eps_abs`` is in scaled units (variables in units of the robot's weight, unit-norm rows);
    ``backend`` is ProxSuite's dense backend, one of "PrimalDualLDLT", "PrimalLDLT", "Automatic" (the
    QP backend itself is ``ForceDistributionQP(backend=...)``); ``relax_penalty`` the linear (and
    quadratic) weight of the slacks of a relaxed solve, in scaled units.
    """

    eps_abs: float = 1e-10
    eps_rel: float = 0.0
    eps_primal_inf: float = 1e-12
    eps_dual_inf: float = 1e-12
    eps_duality_gap: float = 1e-10  # also stop on the duality gap: enforces complementarity
    max_iter: int = 2000
    mu_eq: float = 1e-4  # ProxSuite's initial proximal parameters (its defaults 1e-3 / 1e-1 need ~1
    mu_in: float = 1e-4  # more iteration per warm-started step here, see docs/performance.md)
    backend: str = "PrimalDualLDLT"
    warm_start: bool = True
    relax_penalty: float = 1e3
    feasibility_tolerance: float = 1e-6  # [N, N m] accepted violation of a solved hard problem
    #: Workspaces with this many support feet or more (a large, flat null space of the balance: warm
    #: starts drifted 2.3e-6 N from quadprog's optimum at eps_abs = 1e-10) are solved to ``eps_polish``
    #: and then *polished*: the active set is solved exactly from its KKT system. Tripods do not need
    #: it (2.6e-8 N from quadprog over 1000 Case I steps) and skip its ~25 us.
    polish_from_feet: int = 4
    eps_polish: float = 1e-9
    #: Any solve that took more iterations than this is polished too (a cold start after a change of
    #: support pattern once ended 4.3e-6 N off in 7 iterations); warm-started steps take 1-2.
    polish_after_iterations: int = 2
    #: When the active set does not check out in the polish, ProxSuite iterates on from there with
    #: this tolerance (scaled), then polishes again.
    eps_fallback: float = 1e-12
    fallback_max_iter: int = 100  # a degenerate active set may never reach eps_fallback: keep the first answer
    #: ProxSuite: try the last answer's active set first (its KKT point, checked; docs/qp.md "Active-set
    #: guess"): at h = 1 ms it is the optimum at 99.8 % of Case I's samples and ProxSuite is not called
    guess_active_set: bool = True
    #: DAQP's primal feasibility tolerance (scaled: unit-norm rows, forces in units of the weight);
    #: its default 1e-6 would accept 7e-5 N of violation on the hexapod.
    daqp_primal_tol: float = 1e-11

    def __post_init__(self) -> None:
        if self.eps_abs <= 0.0:
            raise ParameterError("eps_abs", self.eps_abs, "a positive tolerance")
        if self.backend not in proxqp.dense.DenseBackend.__members__:
            raise ParameterError("backend", self.backend, "one of " + ", ".join(proxqp.dense.DenseBackend.__members__))
        if not (self.mu_eq > 0.0 and self.mu_in > 0.0):
            raise ParameterError("mu_eq/mu_in", (self.mu_eq, self.mu_in), "positive proximal parameters")
        if self.relax_penalty <= 0.0:
            raise ParameterError("relax_penalty", self.relax_penalty, "a positive penalty")
        if not self.daqp_primal_tol > 0.0:
            raise ParameterError("daqp_primal_tol", self.daqp_primal_tol, "a positive tolerance")
