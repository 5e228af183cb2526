"""The trunk-offset QP: least horizontal deviation from the nominal trunk that keeps every knot's
required centroidal wrench inside the support set's contact wrench cone with a margin.

Unknowns (one dense QP, solved by DAQP, the project's active-set backend): the horizontal trunk
offset in G0 at K knots ``t_j`` as a C2 cubic with piecewise-linear acceleration, condensed to
``u = [D_0, V_0, A_0 .. A_{K-1}]`` per axis (``D, V`` at the knots are the exact integrals, see
:func:`_integration`), and one slack ``s_j >= 0`` per knot on the margin.

Per knot, about the current whole-body motion: the required wrench ``w = [M (a_com + g); dL/dt]``
(about the current centre of mass) is affine in ``u`` -- exactly in the trunk's acceleration
(``S``, the sensitivity of :class:`~hexapod_pin.motion.balance_wholebody.Centroidal`), to first
order in its offset (the centre of mass moves by ``S_lin / M`` per metre, which moves the moment of
``F`` by ``-F x (S_lin dD / M)``). The margin (:func:`~hexapod_pin.motion.balance_cone.margin_model`)
is concave in the wrench about the origin ``w_O = [F; dL/dt + c x F]`` (the value of an LP in its
right-hand side, the cone being fixed in G0); each of its tangents (:class:`Cut`, from the LP's
multipliers) bounds it from above, so every tangent collected over the iterations gives a row
``value + grad . (w_O(u) - w_k) + s_j >= eps`` (Kelley's cutting planes: the model tightens at
each re-linearisation and never lets a step rely on a tangent already found too optimistic). On
a line support the wrench components no force produces must vanish, ``left^T w_O(u) = 0``.

Cost: ``Sum_j w_j (|D_j|^2 / l^2 + (T^2 |A_j| / l)^2)`` (deviation and smoothness, ``w_j`` the
knot's share of the run's duration, ``l`` = :data:`LENGTH_SCALE`, ``T`` the smoothing time) +
``c_s Sum_j (s_j + s_j^2)``. With the nominal already ``eps`` inside the cone, ``u = 0, s = 0`` is
optimal: the trunk deviates only as much as the margin needs.
"""

from __future__ import annotations

from typing import NamedTuple

import daqp
import eigenpy
import numpy as np
import scipy.linalg

from hexapod_pin.errors import SolverError
from hexapod_pin.motion.balance_cone import MarginModel

__all__ = ["KnotLinearisation", "OffsetSolution", "cut_of", "cuts_of", "solve_offsets"]

#: l [m]: a deviation of l costs as much as an offset acceleration of l / T^2.
LENGTH_SCALE = 0.01
_SLACK_COST = 1e4
_UNBOUNDED = 1e30


class Cut(NamedTuple):
    """A tangent of a knot's (concave) margin in the wrench about the world origin,
    ``w_O = [F; dL/dt + c x F]``: ``margin(w') <= value + gradient . (w' - wrench)`` [N]; where torque
    faces bind, plus ``offset_gradient . (D - offset)``: the margin's change [N/m] with the knot's
    horizontal trunk offset D through the legs' changed levers (torque faces at fixed forces),
    about the knot's offset ``offset`` (2,) [m] when the cut was made."""

    value: float
    gradient: np.ndarray
    wrench: np.ndarray
    offset_gradient: np.ndarray = np.zeros(2)
    offset: np.ndarray = np.zeros(2)


def to_origin(vector: np.ndarray, com: np.ndarray) -> np.ndarray:
    """A covector [a_F; a_tau] on wrenches about ``com`` as one on wrenches about the origin:
    ``[a_F + c x a_tau; a_tau]`` (since ``tau_c = tau_O - c x F``); columns of a matrix alike."""
    v = np.asarray(vector, dtype=float)
    out = v.copy()
    out[:3] = v[:3] + _skew(com) @ v[3:]
    return out


def cut_of(model: MarginModel, com: np.ndarray, force: np.ndarray, moment_rate: np.ndarray,
           offset_gradient: np.ndarray | None = None, offset: np.ndarray | None = None) -> Cut:
    """The tangent of ``model`` (at the wrench with its unproducible part removed) about the origin,
    with the optional offset term (:class:`Cut`)."""
    wrench_c = np.concatenate([force, moment_rate])
    wrench_c = wrench_c - model.left @ (model.left.T @ wrench_c)
    grad = model.gradient - model.left @ (model.left.T @ model.gradient)
    wrench_o = np.concatenate([wrench_c[:3], wrench_c[3:] + _skew(com) @ wrench_c[:3]])
    return Cut(model.projected, to_origin(grad, com), wrench_o,
               np.zeros(2) if offset_gradient is None else offset_gradient, np.zeros(2) if offset is None else offset)


def cuts_of(models: list[MarginModel], com: np.ndarray, force: np.ndarray, moment_rate: np.ndarray,
            offset_gradient: np.ndarray, offset: np.ndarray) -> list[Cut]:
    """:func:`cut_of` of K knots at once (knot j: ``models[j]``, ``com[j]``, ``force[j]``,
    ``moment_rate[j]``, ``offset_gradient[j]``, ``offset[j]``)."""
    out = []
    plain = [j for j, m in enumerate(models) if m.left.shape[1] == 0]  # no unproducible part to remove
    if plain:
        idx = np.array(plain)
        grad = np.array([models[j].gradient for j in plain])
        wrench_o = np.concatenate([force[idx], moment_rate[idx] + np.cross(com[idx], force[idx])], axis=1)
        grad_o = np.concatenate([grad[:, :3] + np.cross(com[idx], grad[:, 3:]), grad[:, 3:]], axis=1)
    by_knot = {j: i for i, j in enumerate(plain)}
    for j, model in enumerate(models):
        if j in by_knot:
            i = by_knot[j]
            out.append(Cut(model.projected, grad_o[i], wrench_o[i], offset_gradient[j], offset[j]))
        else:
            out.append(cut_of(model, com[j], force[j], moment_rate[j], offset_gradient[j], offset[j]))
    return out


class KnotLinearisation(NamedTuple):
    """The whole-body motion at K knots (G0): ``com`` (K,3) [m], ``force`` (K,3) [N] = M (a_com + g),
    ``moment_rate`` (K,3) [N m] about the centre of mass, ``sensitivity`` (K,6,2): d[M a_com; dL/dt]
    per m/s^2 of horizontal trunk acceleration, ``left`` per knot (6, r) the wrench directions (about
    the origin) no support force produces, ``cuts`` per knot the margin's tangents collected so far,
    and ``u`` (2, K+2) the offset's current unknowns (zero for the nominal trunk)."""

    com: np.ndarray
    force: np.ndarray
    moment_rate: np.ndarray
    sensitivity: np.ndarray
    left: list[np.ndarray]
    cuts: list[list[Cut]]
    u: np.ndarray


class OffsetSolution(NamedTuple):
    """Knot values of the offset (K,2 each: D [m], V [m/s], A [m/s^2]), the margin slack (K,) [N]
    and the unknowns ``u`` (2, K+2)."""

    offset: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    slack: np.ndarray
    u: np.ndarray


def _integration(time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per axis, D and V at the knots as linear maps (K, K + 2) of ``u = [D_0, V_0, A_0 .. A_{K-1}]``
    (exact integration of the piecewise-linear acceleration: ``V_{j+1} = V_j + dt (A_j + A_{j+1}) / 2``,
    ``D_{j+1} = D_j + dt V_j + dt^2 (A_j / 3 + A_{j+1} / 6)``)."""
    k = time.size
    dt = np.diff(np.asarray(time, dtype=float))
    j = np.arange(k - 1)
    v_step = np.zeros((k, k + 2))
    v_step[0, 1] = 1.0
    v_step[j + 1, 2 + j] = v_step[j + 1, 3 + j] = dt / 2.0
    v_map = np.cumsum(v_step, axis=0)
    d_step = np.zeros((k, k + 2))
    d_step[0, 0] = 1.0
    d_step[1:] = dt[:, None] * v_map[:-1]
    d_step[j + 1, 2 + j] += dt * dt / 3.0
    d_step[j + 1, 3 + j] += dt * dt / 6.0
    return np.cumsum(d_step, axis=0), v_map


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class _Layout(NamedTuple):
    """Column layout: u_x, u_y (K + 2 each), then the K slacks (if ``slacks``)."""

    k: int
    slacks: bool = True

    @property
    def n(self) -> int:
        return 2 * (self.k + 2) + (self.k if self.slacks else 0)

    def axis(self, x: int) -> slice:
        return slice(x * (self.k + 2), (x + 1) * (self.k + 2))

    def slack(self, j: int) -> int:
        return 2 * (self.k + 2) + j


def _wrench_rows(covector: np.ndarray, knot: np.ndarray, offset_gradient: np.ndarray, lin: KnotLinearisation,
                 lay: _Layout, d_map: np.ndarray, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows on ``u`` (c, n) and constants (c,) of ``covector_i . w_O(u) + g_i . D_{knot_i}(u)`` for c
    covectors (c, 6) on the wrench about the origin at knots ``knot`` (c,), with the offset gradients
    ``g`` (c, 2) [N/m]. ``w_O(u) = w_bar + W_u (u - u_bar)``: exactly affine in the knot's trunk
    acceleration (``S``), to first order in its offset (the moment of F about the moved centre of mass,
    ``-F x (S_lin / M) D``). The constants are ``covector . (w_bar - W_u u_bar)`` (the offset term
    excluded)."""
    sens, c, f = lin.sensitivity[knot], lin.com[knot], lin.force[knot]
    lin_part, ang_part = covector[:, :3], covector[:, 3:]
    # covector . [S_lin; S_ang + c x S_lin] per axis, and the offset's coefficient -tau . (F x S_lin / M) + g
    at_knot = (np.einsum("ci,cix->cx", lin_part + np.cross(ang_part, c), sens[:, :3])
               + np.einsum("ci,cix->cx", ang_part, sens[:, 3:]))
    per_offset = offset_gradient - np.einsum("ci,cix->cx", np.cross(ang_part, f), sens[:, :3]) / mass
    rows = np.zeros((covector.shape[0], lay.n))
    for x in range(2):
        block = rows[:, lay.axis(x)]
        block += per_offset[:, x, None] * d_map[knot]
        block[np.arange(knot.size), 2 + knot] += at_knot[:, x]
    w_bar = np.concatenate([f, lin.moment_rate[knot] + np.cross(c, f)], axis=1)
    u_bar = np.concatenate([lin.u[0], lin.u[1], np.zeros(lay.n - 2 * (lay.k + 2))])
    offset_bar = np.stack([d_map[knot] @ lin.u[0], d_map[knot] @ lin.u[1]], axis=1)
    return rows, (np.einsum("ci,ci->c", covector, w_bar) - rows @ u_bar
                  + np.einsum("cx,cx->c", offset_gradient, offset_bar))


def _constraint_rows(lin: KnotLinearisation, lay: _Layout, d_map: np.ndarray,
                     mass: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All knots' line-support equalities (rows, rhs) and one margin row per cut (rows, lower bounds
    before the target), on the wrench about the origin ``w_O(u)``, affine in ``u``."""
    k = lay.k
    eq_knot = np.concatenate([np.full(lin.left[j].shape[1], j, dtype=int) for j in range(k)] + [np.zeros(0, int)])
    eq_cov = np.concatenate([lin.left[j].T for j in range(k)] + [np.zeros((0, 6))])
    eq_rows, eq_const = _wrench_rows(eq_cov, eq_knot, np.zeros((eq_knot.size, 2)), lin, lay, d_map, mass)
    cuts = [(j, cut) for j in range(k) for cut in lin.cuts[j]]
    knot = np.array([j for j, _ in cuts], dtype=int)
    gradient = np.array([cut.gradient for _, cut in cuts]).reshape(-1, 6)
    offset_gradient = np.array([cut.offset_gradient for _, cut in cuts]).reshape(-1, 2)
    rows, const = _wrench_rows(gradient, knot, offset_gradient, lin, lay, d_map, mass)
    if lay.slacks:
        rows[np.arange(knot.size), lay.slack(0) + knot] = 1.0
    value = np.array([cut.value for _, cut in cuts])
    at_cut = np.array([float(cut.gradient @ cut.wrench) + float(cut.offset_gradient @ cut.offset) for _, cut in cuts])
    return eq_rows, -eq_const, rows, -value + at_cut.reshape(-1) - const


class _Cost(NamedTuple):
    """The objective ``x'Hx/2 + g'x`` with its block-diagonal Hessian: ``axis`` (K+2, K+2) per axis
    (the same for x and y), ``slack`` (K,) the slacks' diagonal (empty without slacks), ``linear`` g (n,)."""

    axis: np.ndarray
    slack: np.ndarray
    linear: np.ndarray


def _cost(time: np.ndarray, lay: _Layout, d_map: np.ndarray, v_map: np.ndarray, smoothing_time: float) -> _Cost:
    """Hessian and linear cost of the module docstring's objective."""
    k = lay.k
    share = np.gradient(time) if k > 1 else np.ones(1)
    share = share / share.sum()
    axis_h = 2.0 * (d_map.T @ (share[:, None] * d_map) / LENGTH_SCALE**2
                    + 1e-3 * v_map.T @ (share[:, None] * v_map) / LENGTH_SCALE**2)
    diagonal = np.arange(2, k + 2)  # the accelerations' own term, a_map^T diag(share) a_map
    axis_h[diagonal, diagonal] += 2.0 * share * (smoothing_time**2 / LENGTH_SCALE) ** 2
    g = np.zeros(lay.n)
    if lay.slacks:
        g[lay.slack(0):] = _SLACK_COST
    return _Cost(axis_h, np.full(k if lay.slacks else 0, 2.0 * _SLACK_COST), g)


def solve_offsets(time: np.ndarray, lin: KnotLinearisation, mass: float, margin: float,
                  smoothing_time: float, trust: float = np.inf) -> OffsetSolution:
    """Solve the trunk-offset QP (module docstring) at knots ``time`` (K,) [s] with DAQP.

    ``margin`` [N] the target margin, ``mass`` [kg] of the robot, ``smoothing_time`` T [s],
    ``trust`` [m/s^2] the largest change of a knot's acceleration from ``lin.u`` (trust region; the
    initial offset and velocity may change by ``trust T^2`` and ``trust T``).
    First without the slacks (every knot's target a hard row; it has the slacked QP's solution
    whenever that one's margin multipliers stay below the slack cost -- the exact-penalty property --
    and DAQP need not activate the K slack bounds one by one); only if that QP is infeasible, with
    the slacks. Raises :class:`SolverError` if DAQP does not solve it.
    """
    d_map, v_map = _integration(time)
    flag, x, lay = 0, np.zeros(0), _Layout(time.size)
    for slacks in (False, True):
        lay = _Layout(time.size, slacks)
        x, flag = _solve(time, lin, lay, d_map, v_map, mass, margin, smoothing_time, trust)
        if flag in (1, 2):
            break
    if flag not in (1, 2):
        raise SolverError(f"the trunk-offset QP ({lay.n} unknowns) was not solved: DAQP exit flag {flag}")
    u = np.stack([x[lay.axis(0)], x[lay.axis(1)]])
    slack = x[lay.slack(0):] * mass * 9.81 if lay.slacks else np.zeros(time.size)
    return OffsetSolution(d_map @ u.T, v_map @ u.T, u[:, 2:].T, slack, u)


def _solve(time: np.ndarray, lin: KnotLinearisation, lay: _Layout, d_map: np.ndarray, v_map: np.ndarray,
           mass: float, margin: float, smoothing_time: float, trust: float) -> tuple[np.ndarray, int]:
    """One DAQP solve of the QP in the layout ``lay``: (x, DAQP exit flag)."""
    k = lay.k
    weight = mass * 9.81
    eq_rows, eq_rhs, in_rows, in_low = _constraint_rows(lin, lay, d_map, mass)
    eq_rows, eq_rhs, in_rows, in_low = eq_rows / weight, eq_rhs / weight, in_rows / weight, (in_low + margin) / weight
    # bounds on every unknown: per axis |A_j - A_bar_j| <= trust, |D_0 - D_bar_0| <= trust T^2,
    # |V_0 - V_bar_0| <= trust T; s_j >= 0
    box_low, box_up = np.full(lay.n, -_UNBOUNDED), np.full(lay.n, _UNBOUNDED)
    radius = np.concatenate([[trust * smoothing_time**2, trust * smoothing_time], np.full(k, trust)])
    for x in range(2):
        box_low[lay.axis(x)] = lin.u[x] - radius
        box_up[lay.axis(x)] = lin.u[x] + radius
    if lay.slacks:
        box_low[lay.slack(0):] = 0.0
    in_up = np.full(in_rows.shape[0], _UNBOUNDED)
    if any(np.any(cut.offset_gradient) for cuts in lin.cuts for cut in cuts):
        # torque faces bind somewhere: their levers change with the offset itself, so bound the knots'
        # offset change too, |D_j - D_bar_j| <= trust T^2 (the acceleration box alone lets it grow as t^2)
        for x in range(2):
            rows = np.zeros((k, lay.n))
            rows[:, lay.axis(x)] = d_map
            centre = d_map @ lin.u[x]
            in_rows = np.vstack([in_rows, rows])
            in_low = np.concatenate([in_low, centre - trust * smoothing_time**2])
            in_up = np.concatenate([in_up, centre + trust * smoothing_time**2])
    cost = _cost(time, lay, d_map, v_map, smoothing_time)
    general = _Rows(np.vstack([eq_rows, in_rows]), np.concatenate([eq_rhs, in_low]), np.concatenate([eq_rhs, in_up]),
                 np.concatenate([np.full(eq_rows.shape[0], 5), np.zeros(in_rows.shape[0])]).astype(np.int32))
    return _solve_whitened(cost, lay, general, np.maximum(box_low, -_UNBOUNDED), np.minimum(box_up, _UNBOUNDED))


class _Rows(NamedTuple):
    """General rows ``lower <= a x <= upper`` with DAQP's ``sense`` (5: equality, 0: inequality)."""

    a: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    sense: np.ndarray


def _solve_whitened(cost: _Cost, lay: _Layout, rows: _Rows, box_low: np.ndarray,
                    box_up: np.ndarray) -> tuple[np.ndarray, int]:
    """``min x'Hx/2 + g'x`` s.t. ``rows`` and ``box_low <= x <= box_up`` (DAQP), posed to DAQP in the
    variables ``z = R x`` (``H = R'R``, Cholesky by Eigen, block by block): the same QP with the
    identity Hessian, so DAQP's own dense factorisation and ``A R^-1`` products (its setup, O(n^3))
    are skipped; the bounds become the rows of ``R^-1`` of the unknowns they bound. Returns (x, DAQP
    exit flag)."""
    n, width = lay.n, lay.k + 2
    factor = eigenpy.LLT(cost.axis)  # Eigen's LLT: LAPACK's threaded potrf stalls on a loaded machine
    if factor.info() != eigenpy.ComputationInfo.Success:
        raise SolverError(f"the trunk-offset QP's Hessian ({width} x {width} per axis) is not positive definite")
    upper_factor = factor.matrixU()
    axis_inv = scipy.linalg.solve_triangular(upper_factor, np.eye(width))
    slack_inv = 1.0 / np.sqrt(cost.slack)
    r_inv = np.zeros((n, n))
    a = np.zeros_like(rows.a)
    for x in range(2):
        cols = lay.axis(x)
        r_inv[cols, cols] = axis_inv
        a[:, cols] = scipy.linalg.solve_triangular(upper_factor, rows.a[:, cols].T, trans="T").T  # A R^-1
    if lay.slacks:
        slacks = np.arange(lay.slack(0), n)
        r_inv[slacks, slacks] = slack_inv
        a[:, slacks] = rows.a[:, slacks] * slack_inv
    boxed = (box_low > -_UNBOUNDED) | (box_up < _UNBOUNDED)
    upper = np.concatenate([box_up[boxed], rows.upper])
    lower = np.concatenate([box_low[boxed], rows.lower])
    sense = np.concatenate([np.zeros(int(boxed.sum()), dtype=np.int32), rows.sense])
    f = r_inv.T @ cost.linear  # R^-T g
    z, _, flag, _ = daqp.solve(np.eye(n), f, np.vstack([r_inv[boxed], a]), upper, lower, sense)
    return r_inv @ np.asarray(z), int(flag)
