"""Balance-aware trunk motion: the least horizontal change of the nominal trunk path that lets the
support feet balance the whole body (swing legs included) with a margin.

Formulation (docs/trunk_planning.md): the required centroidal wrench of the whole-body motion --
``M (a_com + g)`` and the rate of the angular momentum about the centre of mass, from Pinocchio's
``computeCentroidalMomentumTimeVariation`` on the leg IK of the candidate trunk -- must lie inside
the support set's contact wrench cone (friction pyramids on the terrain normals, unilateral
normal forces; Caron et al. 2015, as in towr, Winkler et al. 2018), with the support chains' joint
torques within their limits, with a margin, at knots over the run. The trunk's horizontal offset
(a C2 cubic through the knots) is the unknown of one dense QP (:mod:`hexapod_pin.motion.balance_qp`,
DAQP) whose rows are cutting planes of each knot's margin, linearised about the current motion; the
QP is re-linearised on the new motion (a trust-region sequential QP) until the offset stops
changing. Knots: every ``knot_spacing`` seconds, both sides of every support change, and every
sample where the support is a line (two point feet: the moment about the line must vanish
exactly, so there each sample is constrained). At those line samples the last step is exact:
the trunk's horizontal acceleration is corrected by the least amount that zeroes the moment about
the support line (the wrench is affine in it at fixed q, v), so the force-distribution QP sees
an exactly balanceable motion; the largest correction is reported.

The balance margin (:func:`~hexapod_pin.motion.balance_cone.balance_margin`, [N]) is returned at
the knots (NaN elsewhere). Where even the best motion leaves it negative,
:class:`~hexapod_pin.errors.InfeasibleError` names the time, the support legs, the binding
constraint and its number: the friction coefficient the wrench would need, or the joint-torque
limit.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexapod_pin.contact.friction import FrictionLaw
from hexapod_pin.errors import InfeasibleError, KinematicsError, ParameterError
from hexapod_pin.motion.balance_cone import (
    MarginModel,
    SupportCone,
    TorqueFaces,
    TorqueModel,
    balance_margin,
    least_feasible,
    margin_models,
    needed_friction,
    support_cone,
    torque_faces,
)
from hexapod_pin.motion.balance_qp import Cut, KnotLinearisation, cuts_of, solve_offsets, to_origin
from hexapod_pin.motion.balance_wholebody import Centroidal, FootMotion, SampleIK, WholeBody, select, shifted
from hexapod_pin.motion.ik import IKStage
from hexapod_pin.motion.trunk import TrunkContext, TrunkMotion, register_trunk_planner
from hexapod_pin.params import GRAVITY
from hexapod_pin.trajectory import TrunkState

__all__ = ["BalanceInputs", "BalanceOptions", "BalancedTrunk", "balance_trunk", "plan_balanced_trunk"]

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class BalanceOptions:
    """Planner settings, the same for every robot.

    ``margin_ratio`` [-]: the target margin as a fraction of a standing foot's own margin,
    ``eps* = margin_ratio * mu_eff / sqrt(1 + mu_eff^2) * W / n_legs`` (``mu_eff = f mu_s / sqrt 2``);
    ``smoothing_time`` T [s] of the cost; ``knot_spacing`` [s] between regular knots;
    ``torque_limits``: whether the support chains' joint-torque limits enter the margin (as faces on the
    feet's forces, :func:`~hexapod_pin.motion.balance_cone.torque_faces`, linearised at each knot's
    q, v, a) or only the friction pyramids;
    ``max_iterations`` of the QP (each re-linearised on the last motion); the iteration stops when the
    offset changes by less than ``tolerance`` [m] or every knot's margin reaches ``accept_fraction * eps*``
    (the linearisation's error is then covered by the rest of the target). ``trust_acceleration``
    [m/s^2]: the first trust region on the knots' accelerations (doubled after a step that raised
    the least margin, quartered, from the best motion so far, after one that did not).
    """

    margin_ratio: float = 0.2
    smoothing_time: float = 0.1
    knot_spacing: float = 0.04
    max_iterations: int = 6
    tolerance: float = 1e-6
    accept_fraction: float = 0.5
    trust_acceleration: float = 0.1 * GRAVITY
    torque_limits: bool = True

    def __post_init__(self) -> None:
        checks = (("margin_ratio", 0.0 <= self.margin_ratio < 1.0, "a fraction in [0, 1)"),
                  ("smoothing_time", self.smoothing_time > 0.0, "a positive time [s]"),
                  ("knot_spacing", self.knot_spacing > 0.0, "a positive time [s]"),
                  ("max_iterations", self.max_iterations >= 1, "at least 1"),
                  ("tolerance", self.tolerance > 0.0, "a positive length [m]"),
                  ("accept_fraction", 0.0 <= self.accept_fraction <= 1.0, "a fraction in [0, 1]"),
                  ("trust_acceleration", self.trust_acceleration > 0.0, "a positive acceleration [m/s^2]"))
        for name, ok, expected in checks:
            if not ok:
                raise ParameterError(f"balance.{name}", getattr(self, name), expected)


class BalanceInputs(NamedTuple):
    """What the planner needs besides the nominal trunk, over N samples of n legs (G0):
    ``time`` (N,) [s], ``support`` (N, n) bool, ``terrain_rotation`` (N, n, 3, 3) A^{G0 G},
    ``slip_velocity`` (N, n, 3) [m/s], ``friction`` the ground's law, ``friction_factor`` (0, 1],
    ``torque_limits`` (nj,) [N m] the joints' |tau| bounds (None: unlimited)."""

    time: np.ndarray
    support: np.ndarray
    terrain_rotation: np.ndarray
    slip_velocity: np.ndarray
    friction: FrictionLaw
    friction_factor: float = 1.0
    torque_limits: np.ndarray | None = None


class BalancedTrunk(NamedTuple):
    """The planner's answer: ``trunk`` (the adjusted TrunkState), ``margin`` (N,) [N] (NaN off the
    knots), ``offset`` (N, 2) [m] from the nominal, ``knots`` (sample indices), ``iterations`` of
    the QP, ``acceleration_correction`` [m/s^2] the largest exact line-support correction."""

    trunk: TrunkState
    margin: np.ndarray
    offset: np.ndarray
    knots: np.ndarray
    iterations: int
    acceleration_correction: float


def choose_knots(time: np.ndarray, support: np.ndarray, position: np.ndarray, spacing: float) -> np.ndarray:
    """Sample indices of the knots: regular every ``spacing`` [s], both sides of each support
    change, every line-support sample, the first and the last."""
    n = time.size
    step = max(1, int(round(spacing / max(float(time[1] - time[0]), 1e-12)))) if n > 1 else 1
    keep = np.zeros(n, dtype=bool)
    keep[::step] = True
    keep[[0, -1]] = True
    change = np.flatnonzero(np.any(support[1:] != support[:-1], axis=1))
    keep[change] = True
    keep[change + 1] = True
    keep |= line_support(support, position)
    return np.flatnonzero(keep)


def line_support(support: np.ndarray, position: np.ndarray) -> np.ndarray:
    """(N,) True where the support feet's horizontal positions span at most a line (a moment
    about it needs no force): at most two feet, or collinear ones (the smaller principal
    variance below 1e-12 of the larger)."""
    w = support.astype(float)
    count = w.sum(axis=1)
    mean = (w[..., None] * position[..., :2]).sum(axis=1) / np.maximum(count, 1.0)[:, None]
    d = (position[..., :2] - mean[:, None]) * w[..., None]
    xx, yy, xy = (d[..., 0] ** 2).sum(axis=1), (d[..., 1] ** 2).sum(axis=1), (d[..., 0] * d[..., 1]).sum(axis=1)
    half, radius = 0.5 * (xx + yy), np.hypot(0.5 * (xx - yy), xy)  # the 2 x 2 covariance's eigenvalues half -+ radius
    return (count <= 2) | (half - radius <= 1e-12 * np.maximum(half + radius, 1e-300))


def interpolate(time: np.ndarray, knot_time: np.ndarray, d: np.ndarray, v: np.ndarray,
                a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The C2 cubic with piecewise-linear acceleration through the knots, at ``time``: (D, V, A)."""
    j = np.clip(np.searchsorted(knot_time, time, side="right") - 1, 0, max(knot_time.size - 2, 0))
    if knot_time.size == 1:
        return np.repeat(d, time.size, 0), np.repeat(v, time.size, 0), np.repeat(a, time.size, 0)
    dt = (knot_time[j + 1] - knot_time[j])[:, None]
    tau = (time - knot_time[j])[:, None]
    jerk = (a[j + 1] - a[j]) / dt
    pos = d[j] + v[j] * tau + a[j] * tau**2 / 2.0 + jerk * tau**3 / 6.0
    vel = v[j] + a[j] * tau + jerk * tau**2 / 2.0
    return pos, vel, a[j] + jerk * tau


def target_margin(inputs: BalanceInputs, weight: float, options: BalanceOptions) -> float:
    """eps* [N] (see :class:`BalanceOptions`)."""
    mu_eff = float(inputs.friction.mu_static) * inputs.friction_factor / math.sqrt(2.0)
    return options.margin_ratio * mu_eff / math.sqrt(1.0 + mu_eff**2) * weight / inputs.support.shape[1]


def _cones(inputs: BalanceInputs, foot_position: np.ndarray, knots: np.ndarray) -> list[SupportCone]:
    """The support cones at the knots (one friction-row build for all of them)."""
    sup = inputs.support[knots]
    n_legs = sup.shape[1]
    every = support_cone(np.ones(sup.size, dtype=bool), foot_position[knots].reshape(-1, 3),
                         inputs.terrain_rotation[knots].reshape(-1, 3, 3), inputs.slip_velocity[knots].reshape(-1, 3),
                         inputs.friction, inputs.friction_factor)
    out = []
    for j in range(knots.size):
        legs = np.flatnonzero(sup[j])
        rows = j * n_legs + legs
        out.append(SupportCone(legs, every.position[rows], every.faces[rows], every.faces_active[rows],
                               every.equality[rows], every.equality_active[rows]))
    return out


def _torque(cone: SupportCone, c: Centroidal, j: int, limits: np.ndarray | None,
            scale: float = 1.0) -> TorqueFaces | None:
    """Knot ``j``'s torque faces (limits times ``scale``), None without limits."""
    return None if limits is None else torque_faces(cone, c.joint_bias[j], c.foot_jacobian[j], scale * limits)


def _at_pads(cone: SupportCone, c: Centroidal, j: int) -> SupportCone:
    """Knot ``j``'s cone with the forces at the pads' patch centres (the foot frames for point feet)."""
    return cone._replace(position=cone.position + c.pad_arm[j][cone.legs])


def _models(cones: list[SupportCone], c: Centroidal, weight: float, limits: np.ndarray | None) -> list[MarginModel]:
    """Every knot's :class:`MarginModel` (forces at the pads, torque faces with ``limits``), in one batch."""
    here = [_at_pads(cone, c, j) for j, cone in enumerate(cones)]
    torque = None if limits is None else TorqueModel(c.joint_bias, c.foot_jacobian, limits)
    return margin_models(here, c.com, c.force, c.moment_rate, weight, torque)


def plan_balanced_trunk(inputs: BalanceInputs, nominal: TrunkState, body: WholeBody,
                        options: BalanceOptions | None = None, knots: np.ndarray | None = None) -> BalancedTrunk:
    """The balance-aware trunk (module docstring) for the nominal ``nominal`` and the feet of ``body``;
    ``knots``: :func:`choose_knots` of the inputs with ``options.knot_spacing`` if already known (only
    the knots' samples of ``inputs.terrain_rotation`` are read)."""
    options = BalanceOptions() if options is None else options
    time, n = inputs.time, int(inputs.time.size)
    weight = body.mass * GRAVITY
    if knots is None:
        knots = choose_knots(time, inputs.support, body.feet.position, options.knot_spacing)
    cones = _cones(inputs, body.feet.position, knots)
    eps = target_margin(inputs, weight, options)
    limits = inputs.torque_limits if options.torque_limits else None
    lines = np.array([cone.position.shape[0] == 2 for cone in cones])  # where _line_correction acts
    trunk, current = nominal, body.centroidal(nominal, knots, lines)
    models = _models(cones, current, weight, limits)
    margin = np.array([m.margin for m in models])
    cuts: list[list[Cut]] = [[] for _ in knots]
    offset = np.zeros((n, 2))
    u = np.zeros((2, knots.size + 2))
    iterations, correction = 0, 0.0
    best = (float(np.min(margin)), trunk, current, margin, offset, correction, models, u)
    trust = options.trust_acceleration
    while np.min(margin) < eps and iterations < options.max_iterations:
        iterations += 1
        lever = _offset_gradients(body, trunk, knots, cones, current, models, weight, limits)
        for j, cut in enumerate(cuts_of(models, current.com, current.force, current.moment_rate, lever,
                                        offset[knots])):
            cuts[j].append(cut)
        left = [to_origin(m.left, current.com[j]) for j, m in enumerate(models)]
        lin = KnotLinearisation(current.com, current.force, current.moment_rate, current.sensitivity, left, cuts,
                                u)
        sol = solve_offsets(time[knots], lin, body.mass, eps, options.smoothing_time, trust)
        offset, vel, acc = interpolate(time, time[knots], sol.offset, sol.velocity, sol.acceleration)
        candidate = shifted(nominal, offset, vel, acc)
        try:
            evaluated = body.centroidal(candidate, knots, lines)
        except KinematicsError as exc:  # the step left the legs' reach: reject it
            _LOG.debug("balance iteration %d rejected: %s", iterations, exc)
            _, trunk, current, margin, offset, correction, models, u = best
            trust *= 0.25
            continue
        trunk, current, delta = _line_correction(candidate, evaluated, cones, knots)
        change = float(np.max(np.abs(sol.u - u)))
        u = sol.u
        u[:, 2:] += delta.T
        correction = float(np.max(np.linalg.norm(delta, axis=1)))
        models = _models(cones, current, weight, limits)
        margin = np.array([m.margin for m in models])
        _LOG.debug("balance iteration %d: change %.3g, min margin %.4g N (target %.4g N)", iterations,
                   change, float(np.min(margin)), eps)
        if float(np.min(margin)) > best[0]:  # accept the step, widen the trust region
            best = (float(np.min(margin)), trunk, current, margin, offset, correction, models, u)
            trust *= 2.0
        else:  # back to the best motion (its new cuts stay), narrower trust region
            _, trunk, current, margin, offset, correction, models, u = best
            trust *= 0.25
        if change <= options.tolerance or np.min(margin) >= options.accept_fraction * eps:
            break
    _, trunk, current, margin, offset, correction, _, _ = best
    _check(inputs, body, knots, cones, current, margin, eps, weight, limits)
    out = np.full(n, np.nan)
    out[knots] = margin
    return BalancedTrunk(trunk, out, offset, knots, iterations, correction)


def _offset_gradients(body: WholeBody, trunk: TrunkState, knots: np.ndarray, cones: list[SupportCone],
                      c: Centroidal, models: list[MarginModel], weight: float, limits: np.ndarray | None,
                      step: float = 1e-3) -> np.ndarray:
    """(K, 2) [N/m]: at the knots where a torque face binds, the margin's change per metre of
    horizontal trunk offset through the legs' changed configuration alone (the torque faces and pad
    arms of the trunk moved by ``step`` [m], the wrench kept): forward differences; zero elsewhere."""
    out = np.zeros((knots.size, 2))
    bound = np.flatnonzero([m.torque_bound for m in models])
    if limits is None or bound.size == 0:
        return out
    zero = np.zeros((trunk.position.shape[0], 2))
    for x in range(2):
        d = zero.copy()
        d[:, x] = step
        try:
            moved = body.centroidal(shifted(trunk, d, zero, zero), knots[bound])
        except KinematicsError:
            continue
        for i, j in enumerate(bound):
            here = cones[j]._replace(position=cones[j].position + moved.pad_arm[i][cones[j].legs])
            faces = torque_faces(here, moved.joint_bias[i], moved.foot_jacobian[i], limits)
            value = balance_margin(here, c.com[j], c.force[j], c.moment_rate[j], weight, faces)
            if math.isfinite(value) and math.isfinite(models[j].margin):
                out[j, x] = (value - models[j].margin) / step
    return out


def _line_correction(trunk: TrunkState, c: Centroidal, cones: list[SupportCone],
                     knots: np.ndarray) -> tuple[TrunkState, Centroidal, np.ndarray]:
    """Least horizontal trunk-acceleration change zeroing the moment about each line support
    (exact: at fixed q, v the wrench is affine in it, with the sensitivity of ``c``); returns the
    corrected trunk and wrench and the corrections (K, 2) [m/s^2] per knot."""
    acc = np.array(trunk.acceleration, dtype=float, copy=True)
    force, moment, bias = c.force.copy(), c.moment_rate.copy(), c.joint_bias.copy()
    deltas = np.zeros((len(cones), 2))
    for j, cone in enumerate(cones):
        p = cone.position
        if p.shape[0] != 2:
            continue
        u = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
        arm = c.com[j] - p[0]
        residual = float(u @ (moment[j] + np.cross(arm, force[j])))
        s = c.sensitivity[j]
        b = u @ (s[3:] + np.cross(arm, s[:3].T).T)
        if float(b @ b) <= 0.0:
            continue
        delta = -residual * b / float(b @ b)
        acc[knots[j], :2] += delta
        force[j] += s[:3] @ delta
        moment[j] += s[3:] @ delta
        bias[j] += c.torque_sensitivity[j] @ delta
        deltas[j] = delta
    return trunk._replace(acceleration=acc), c._replace(force=force, moment_rate=moment, joint_bias=bias), deltas


def _check(inputs: BalanceInputs, body: WholeBody, knots: np.ndarray, cones: list[SupportCone], c: Centroidal,
           margin: np.ndarray, eps: float, weight: float, limits: np.ndarray | None) -> None:
    """Raise :class:`InfeasibleError` at the worst knot if its margin is negative; log a thin margin."""
    j = int(np.argmin(margin))
    k = int(knots[j])
    t = float(inputs.time[k])
    legs = tuple(int(i) + 1 for i in cones[j].legs)
    if margin[j] >= 0.0:
        if margin[j] < eps:
            _LOG.warning("balance margin %.3g N at t = %.4g s (legs %s) below the target %.3g N", margin[j], t,
                         legs, eps)
        return
    constraint, detail = _binding(inputs, body, _at_pads(cones[j], c, j), k, c, j, weight, limits)
    raise InfeasibleError(
        f"no balanced trunk motion at t = {t:.4f} s (step {k}, support legs {list(legs)}): {detail}; "
        f"best balance margin {margin[j]:.3g} N", time=t, step=k, support_legs=legs, constraint=constraint)


def _binding(inputs: BalanceInputs, body: WholeBody, cone: SupportCone, k: int, c: Centroidal, j: int,
             weight: float, limits: np.ndarray | None) -> tuple[str, str]:
    """The constraint that makes knot ``j`` (sample ``k``) infeasible and its number: ``torque_limits``
    when the friction pyramids alone balance the wrench (with the factor the limits would need),
    ``friction`` with the least mu_s the wrench needs, else ``balance``."""
    args = (c.com[j], c.force[j], c.moment_rate[j], weight)
    if limits is not None and balance_margin(cone, *args) >= 0.0:
        scale = needed_torque_scale(cone, c, j, weight, limits)
        need = "no limit scale up to 100 does" if not math.isfinite(scale) else (
            f"it needs {scale:.3f} x the limits (max |tau| <= {scale * float(np.max(limits)):.4g} N m, "
            f"the limit is {float(np.max(limits)):.4g} N m)")
        return "torque_limits", f"the support legs' joint torque limits: {need}"
    mu_needed = needed_friction(inputs.support[k], body.feet.position[k] + c.pad_arm[j],
                                inputs.terrain_rotation[k], *args, inputs.friction)
    mu_have = float(inputs.friction.mu_static) * inputs.friction_factor
    if math.isfinite(mu_needed) and mu_needed > mu_have:
        return "friction", f"the support feet's friction cones: it needs mu_s >= {mu_needed:.3f} (mu_s = {mu_have:.3f})"
    return "balance", ("the support set: the centroidal wrench needs a pulling foot or a moment the feet cannot "
                       "exert (centre of pressure outside the support polygon / off the support line)")


def needed_torque_scale(cone: SupportCone, c: Centroidal, j: int, weight: float, limits: np.ndarray) -> float:
    """The least factor s [-] such that with joint-torque limits ``s * limits`` knot ``j``'s wrench has a
    non-negative margin (bisection to 1e-4 over (0, 100]); ``inf`` if s = 100 does not suffice."""

    def feasible(scale: float) -> bool:
        return balance_margin(cone, c.com[j], c.force[j], c.moment_rate[j], weight,
                              _torque(cone, c, j, limits, scale)) >= 0.0

    return least_feasible(feasible)


__all__ += ["FootMotion", "choose_knots", "interpolate", "needed_torque_scale", "target_margin"]



# --------------------------------------------------------------------------- the plan's seam
def _context_ik(context: TrunkContext) -> SampleIK:
    """The plan's IK stage restricted to chosen samples (same robot, stances, feet and contact model)."""
    feet = context.feet
    per_sample = ("position", "velocity", "acceleration", "support", "slip_velocity", "foothold")

    def solve(trunk: TrunkState, index: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        sub = feet._replace(**{name: np.asarray(getattr(feet, name))[index] for name in per_sample},
                            ground_xy=None if feet.ground_xy is None else feet.ground_xy[index])
        joints = IKStage(context.robot, context.pose, sub, context.time[index]).solve(select(trunk, index))
        return joints.q, joints.v, joints.a

    return solve


def balance_trunk(context: TrunkContext, options: BalanceOptions | None = None) -> TrunkMotion:
    """The ``"balance"`` trunk planner (module docstring) for the plan's trunk stage; the margin
    [N] is returned at the knots, NaN elsewhere."""
    feet = context.feet
    robot = context.robot
    spacing = (BalanceOptions() if options is None else options).knot_spacing
    knots = choose_knots(context.time, feet.support, feet.position, spacing)
    ground = feet.position[..., :2] if feet.ground_xy is None else feet.ground_xy
    rotation = np.full(feet.position.shape + (3,), np.nan)  # A^{G0 G}, at the knots (all the planner reads)
    rotation[knots] = context.terrain.rotation(ground[knots])
    body = WholeBody(robot, FootMotion(feet.position, feet.velocity, feet.acceleration), context.pose.q_start,
                     ik=_context_ik(context), pads=(feet.support, rotation))
    inputs = BalanceInputs(context.time, feet.support, rotation, feet.slip_velocity,
                           robot.friction, context.scenario.qp.friction_factor,
                           np.asarray(robot.torque_limits, dtype=float))
    result = plan_balanced_trunk(inputs, context.nominal, body, options, knots)
    _LOG.info("balance planner: %d knots, %d QP iterations, largest offset %.4g m, min margin %.4g N, "
              "line-support acceleration correction %.3g m/s^2", result.knots.size, result.iterations,
              float(np.max(np.abs(result.offset))), float(np.nanmin(result.margin)), result.acceleration_correction)
    return TrunkMotion(result.trunk, result.margin)


register_trunk_planner("balance", balance_trunk)
