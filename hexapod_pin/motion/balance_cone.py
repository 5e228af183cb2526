"""The support set's contact wrench cone, per sample: friction faces and the balance margin.

Each support foot's force F^{G0} must lie in its friction pyramid on the terrain normal (the
project's rows, :func:`hexapod_pin.contact.friction.friction_rows`: the four faces of the
pyramid inscribed in the Coulomb cone while the foot sticks; ``F_t = -mu(v) F_n s_hat`` and
``F_n >= 0`` while it slips). Here every inequality row is scaled to unit length, so
``row @ F`` is the Euclidean distance [N] of the force to that face's plane.

**Balance margin** of a required centroidal wrench (``F`` = M (a_com + g), ``L_dot`` = the
rate of the angular momentum about the centre of mass, both from Pinocchio) at a sample: the
largest ``eps`` [N] such that support-foot forces exist with ``Sum F_i = F``,
``Sum (p_i - c) x F_i = L_dot`` and every foot force at least ``eps`` inside every face of its
pyramid (slipping feet: ``F_n >= eps``). ``eps > 0`` iff the wrench lies in the interior of the
contact wrench cone (the interior of a sum of cones is the sum of their interiors), ``eps < 0``
measures by how much the best distribution leaves a pyramid, and ``-inf`` means no forces at all
produce the wrench (two point feet and a moment about the line through them). One small LP per
sample, solved with DAQP.

References: Caron, Pham, Nakamura, "Leveraging cone double description for multi-contact
stability of humanoids with applications to statics and dynamics", RSS 2015 (the contact wrench
cone); Winkler et al., "Gait and trajectory optimization for legged systems through phase-based
end-effector parameterization", RA-L 2018 (towr).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import daqp
import numpy as np

from hexapod_pin.contact.friction import FrictionLaw, friction_rows

__all__ = [
    "MarginModel",
    "SupportCone",
    "TorqueFaces",
    "TorqueModel",
    "balance_margin",
    "least_feasible",
    "margin_model",
    "margin_models",
    "wrench_map",
    "needed_friction",
    "support_cone",
    "torque_faces",
]

_BIG = 1e9
_DAQP_OPTIMAL = (1, 2)  # optimal, soft-optimal


class SupportCone(NamedTuple):
    """Friction constraints of the support feet at one sample (m support feet).

    ``legs`` (m,) 0-based leg indices; ``position`` (m, 3) [m] of the feet in G0;
    ``faces`` (m, 4, 3): unit rows, ``faces @ F_i >= eps`` where ``faces_active``;
    ``equality`` (m, 2, 3): ``equality @ F_i = 0`` where ``equality_active`` (slipping feet).
    """

    legs: np.ndarray
    position: np.ndarray
    faces: np.ndarray
    faces_active: np.ndarray
    equality: np.ndarray
    equality_active: np.ndarray


def support_cone(
    support: np.ndarray,
    foot_position_in_world: np.ndarray,
    terrain_rotation: np.ndarray,
    slip_velocity_in_world: np.ndarray,
    friction: FrictionLaw,
    friction_factor: float = 1.0,
) -> SupportCone:
    """The support feet's friction rows at one sample, from the project's friction-row builder.

    ``support`` (n,) bool; ``foot_position_in_world`` (n, 3) [m]; ``terrain_rotation`` (n, 3, 3)
    A^{G0 G}; ``slip_velocity_in_world`` (n, 3) [m/s]; ``friction_factor`` scales mu (the QP's
    ``qp.friction_factor``).
    """
    legs = np.flatnonzero(support)
    rot = terrain_rotation[legs]
    slip_in_terrain = np.einsum("mji,mj->mi", rot, slip_velocity_in_world[legs])
    law = _Scaled(friction, friction_factor)
    rows = friction_rows(slip_in_terrain, rot, law)
    norms = np.linalg.norm(rows.inequality, axis=-1)
    faces = rows.inequality / np.where(norms > 0.0, norms, 1.0)[..., None]
    return SupportCone(legs, foot_position_in_world[legs], faces, rows.inequality_active, rows.equality,
                       rows.equality_active)


class _Scaled(NamedTuple):
    """A friction law with both coefficients multiplied by ``factor``."""

    base: FrictionLaw
    factor: float

    @property
    def mu_static(self) -> float:
        return float(self.base.mu_static) * self.factor

    @property
    def mu_dynamic(self) -> float:
        return float(self.base.mu_dynamic) * self.factor

    @property
    def v_static(self) -> float:
        return float(self.base.v_static)

    @property
    def v_dynamic(self) -> float:
        return float(self.base.v_dynamic)


class MarginModel(NamedTuple):
    """The margin of a wrench and its first-order model (G0, about the centre of mass).

    ``margin`` [N] of the wrench itself (``-inf`` when no forces produce it); ``left`` (6, r): the
    wrench directions no foot force produces (r = 1 for two point feet, else usually 0), and
    ``projected`` [N], ``gradient`` (6,) [N per N, N per N m]: the margin of the wrench with those
    components removed and its derivative (the LP's equality multipliers), so that near it
    ``margin(w') ~ projected + gradient . (w' - w)`` for ``left^T w' = 0``; ``torque_bound``: whether
    a torque face binds the margin (a non-zero LP multiplier on a torque row)."""

    margin: float
    projected: float
    gradient: np.ndarray
    left: np.ndarray
    torque_bound: bool = False


def wrench_map(cone: SupportCone, com: np.ndarray) -> np.ndarray:
    """G (6, 3m): the support forces' resultant and moment about ``com``, ``[Sum F_i; Sum (p_i - c) x F_i]``."""
    return _wrench_maps(cone.position[None], np.asarray(com, dtype=float)[None])[0]


def _wrench_maps(position: np.ndarray, com: np.ndarray) -> np.ndarray:
    """:func:`wrench_map` of g knots at once: feet ``position`` (g, m, 3), ``com`` (g, 3) -> (g, 6, 3m)."""
    g, m = position.shape[:2]
    arms = position - com[:, None]
    out = np.zeros((g, 6, m, 3))
    out[:, 0, :, 0] = out[:, 1, :, 1] = out[:, 2, :, 2] = 1.0
    out[:, 3, :, 1], out[:, 3, :, 2] = -arms[..., 2], arms[..., 1]
    out[:, 4, :, 0], out[:, 4, :, 2] = arms[..., 2], -arms[..., 0]
    out[:, 5, :, 0], out[:, 5, :, 1] = -arms[..., 1], arms[..., 0]
    return out.reshape(g, 6, 3 * m)


class TorqueFaces(NamedTuple):
    """The support chains' joint-torque limits as faces on the support feet's stacked forces F (3m,)
    [N] in G0: ``rows @ F >= offset`` with unit ``rows`` (r, 3m), so ``rows @ F - offset`` is the
    Euclidean distance [N] of F to the plane where a joint reaches its limit; ``offset`` (r,) [N]."""

    rows: np.ndarray
    offset: np.ndarray


class TorqueModel(NamedTuple):
    """The joint rows of the equations of motion at K knots, ``tau = joint_bias - Sum_i J_i^T F_i``:
    ``joint_bias`` (K, nj) [N m] = ``rnea(q, v, a)[6:]``, ``foot_jacobian`` (K, n_legs, 3, nj) [m] the
    force points' linear LOCAL_WORLD_ALIGNED Jacobians on the joints, ``limits`` (nj,) [N m] |tau| bounds."""

    joint_bias: np.ndarray
    foot_jacobian: np.ndarray
    limits: np.ndarray


def torque_faces(cone: SupportCone, joint_bias: np.ndarray, foot_jacobian: np.ndarray,
                 limits: np.ndarray) -> TorqueFaces:
    """|tau| <= ``limits`` (nj,) [N m] with ``tau = joint_bias - Sum_i J_i^T F_i`` (the joint rows of the
    equations of motion at the sample's q, v, a: ``joint_bias`` (nj,) [N m] = ``rnea(q, v, a)[6:]``,
    ``foot_jacobian`` (n_legs, 3, nj) [m] the foot points' linear LOCAL_WORLD_ALIGNED Jacobians on the
    joints), for the joints some support force moves (the others' torques do not depend on F)."""
    per_joint = _per_joint(foot_jacobian[cone.legs][None])[0]
    keep = _moved(per_joint[None])[0]
    rows, offset = _torque_rows(per_joint[None], np.asarray(joint_bias, dtype=float)[None],
                                np.asarray(limits, dtype=float), keep)
    return TorqueFaces(rows[0], offset[0])


def _per_joint(jacobian: np.ndarray) -> np.ndarray:
    """The support feet's Jacobians (g, m, 3, nj) as the map (g, nj, 3m) with ``tau = b - map @ F``."""
    g, m, _, nj = jacobian.shape
    return jacobian.transpose(0, 3, 1, 2).reshape(g, nj, 3 * m)


def _moved(per_joint: np.ndarray) -> np.ndarray:
    """(g, nj) bool: the joints some support force moves (row norm above 1e-12 of the knot's largest)."""
    norm = np.linalg.norm(per_joint, axis=2)
    return norm > 1e-12 * np.maximum(norm.max(axis=1, initial=0.0), 1e-300)[:, None]


def _torque_rows(per_joint: np.ndarray, joint_bias: np.ndarray, limits: np.ndarray,
                 keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit torque-face rows (g, 2r, 3m) and offsets (g, 2r) [N] of g knots moving the same joints ``keep`` (nj,)."""
    rows = per_joint[:, keep]
    norm = np.linalg.norm(rows, axis=2)
    unit = rows / norm[..., None]
    bias, limit = joint_bias[:, keep] / norm, limits[keep] / norm
    # tau <= limit  <=>  unit @ F >= (b - limit) / |row|;  tau >= -limit  <=>  -unit @ F >= -(b + limit) / |row|
    return np.concatenate([unit, -unit], axis=1), np.concatenate([bias - limit, -(bias + limit)], axis=1)


def margin_model(cone: SupportCone, com: np.ndarray, force: np.ndarray, moment_rate: np.ndarray,
                 weight: float, torque: TorqueFaces | None = None) -> MarginModel:
    """:class:`MarginModel` of the wrench ``force`` (3,) [N] = M (a_com + g), ``moment_rate`` (3,) [N m]
    = dL/dt about ``com`` (3,) [m]; ``weight`` [N] scales the LP; ``torque``: the torque-limit faces
    (their distances count in the margin like the friction faces'), None = no torque limits."""
    if cone.legs.size == 0:
        return MarginModel(-math.inf, -math.inf, np.zeros(6), np.eye(6))
    rows = None if torque is None else (torque.rows[None], torque.offset[None])
    return _group_models([cone], np.asarray(com, dtype=float)[None], np.concatenate([force, moment_rate])[None],
                         weight, rows)[0]


def margin_models(cones: Sequence[SupportCone], com: np.ndarray, force: np.ndarray, moment_rate: np.ndarray,
                  weight: float, torque: TorqueModel | None = None) -> list[MarginModel]:
    """:func:`margin_model` of K knots at once (knot j: ``cones[j]``, ``com[j]``, ``force[j]``,
    ``moment_rate[j]``, and with ``torque`` the torque faces of :func:`torque_faces` from its rows
    ``j``): the knots with the same number of support feet, friction rows and moved joints share one
    array build; each knot's LP is then solved (DAQP) as :func:`margin_model` solves it."""
    wrench = np.concatenate([np.asarray(force, dtype=float), np.asarray(moment_rate, dtype=float)], axis=1)
    out: list[MarginModel | None] = [None] * len(cones)
    groups: dict[tuple[int, bytes, bytes], list[int]] = {}
    for j, cone in enumerate(cones):
        if cone.legs.size == 0:
            out[j] = MarginModel(-math.inf, -math.inf, np.zeros(6), np.eye(6))
            continue
        key = (cone.legs.size, cone.faces_active.tobytes(), cone.equality_active.tobytes())
        groups.setdefault(key, []).append(j)
    for members in groups.values():
        for idx, rows in _torque_groups([cones[j] for j in members], np.array(members), torque):
            models = _group_models([cones[j] for j in idx], com[idx], wrench[idx], weight, rows)
            for j, model in zip(idx, models):
                out[j] = model
    return [m for m in out if m is not None]


def _torque_groups(cones: list[SupportCone], idx: np.ndarray, torque: TorqueModel | None
                   ) -> list[tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]]:
    """Knots ``idx`` (their ``cones``, same support size) split by the joints their support forces move,
    each with its torque-face rows and offsets (None without ``torque``)."""
    if torque is None:
        return [(idx, None)]
    legs = np.array([cone.legs for cone in cones])
    per_joint = _per_joint(torque.foot_jacobian[idx[:, None], legs])
    keep = _moved(per_joint)
    split: dict[bytes, list[int]] = {}
    for i, row in enumerate(keep):
        split.setdefault(row.tobytes(), []).append(i)
    out: list[tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]] = []
    for members in split.values():
        sel = np.array(members)
        out.append((idx[sel], _torque_rows(per_joint[sel], torque.joint_bias[idx[sel]],
                                           np.asarray(torque.limits, dtype=float), keep[sel[0]])))
    return out


def _group_models(cones: list[SupportCone], com: np.ndarray, wrench: np.ndarray, weight: float,
                  torque: tuple[np.ndarray, np.ndarray] | None) -> list[MarginModel]:
    """:func:`margin_model` of g knots with the same support size, friction rows and torque rows."""
    position = np.array([cone.position for cone in cones])
    g_map = _wrench_maps(position, com)
    plane = _spans_planes(position)
    left = [np.zeros((6, 0)) if plane[i] else _unproduced(g_map[i]) for i in range(len(cones))]
    off = [lft.T @ w for lft, w in zip(left, wrench)]
    projected = np.array([w - lft @ o for lft, w, o in zip(left, wrench, off)])
    values, gradients, prices = _margin_lps(cones, g_map, projected, weight, torque)
    out = []
    for i in range(len(cones)):
        exact = values[i] if float(np.max(np.abs(off[i]), initial=0.0)) <= 1e-12 * weight else -math.inf
        out.append(MarginModel(float(exact), float(values[i]), gradients[i], left[i], bool(prices[i] > 1e-9)))
    return out


def _unproduced(g_map: np.ndarray) -> np.ndarray:
    """(6, r): an orthonormal basis of the wrenches no foot force produces (G's left null space)."""
    u, sv, _ = np.linalg.svd(g_map)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    return u[:, rank:]


def _spans_a_plane(position: np.ndarray) -> bool:
    """Whether some three of the points (m, 3) [m] are clearly not collinear (a triangle's doubled
    area above 1e-6 of the squared spread)."""
    return bool(_spans_planes(position[None])[0])


def _spans_planes(position: np.ndarray) -> np.ndarray:
    """:func:`_spans_a_plane` of g point sets (g, m, 3) at once: (g,) bool."""
    g, m = position.shape[:2]
    if m < 3:
        return np.zeros(g, dtype=bool)
    d = position[:, 1:] - position[:, :1]
    square = np.einsum("gij,gij->gi", d, d)
    spread = square.max(axis=1)
    far = d[np.arange(g), np.argmax(square, axis=1)][:, None]
    area = np.stack([far[..., 1] * d[..., 2] - far[..., 2] * d[..., 1],
                     far[..., 2] * d[..., 0] - far[..., 0] * d[..., 2],
                     far[..., 0] * d[..., 1] - far[..., 1] * d[..., 0]], axis=-1)
    return np.einsum("gij,gij->gi", area, area).max(axis=1) > 1e-12 * spread**2


def balance_margin(cone: SupportCone, com: np.ndarray, force: np.ndarray, moment_rate: np.ndarray,
                   weight: float, torque: TorqueFaces | None = None) -> float:
    """The balance margin [N] (module docstring) of the wrench ``force`` (3,) [N] = M (a_com + g)
    and ``moment_rate`` (3,) [N m] = dL/dt about ``com`` (3,) [m], in G0; ``weight`` [N] scales
    the LP; ``torque`` the torque-limit faces (None: none). ``-inf`` when no foot forces produce the
    wrench; ``+weight`` caps an unbounded LP."""
    if cone.legs.size == 0:
        return -math.inf
    rows = None if torque is None else (torque.rows[None], torque.offset[None])
    g_map = _wrench_maps(cone.position[None], np.asarray(com, dtype=float)[None])
    return float(_margin_lps([cone], g_map, np.concatenate([force, moment_rate])[None], weight, rows)[0][0])


def _block_rows(rows: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Per-foot rows (g, m, r, 3) of g knots as rows on the stacked forces (g, ·, 3m), the active
    ones (``active`` (m, r), the same for all g) only."""
    g, m, r = rows.shape[:3]
    full = rows[:, :, :, None, :] * np.eye(m)[None, :, None, :, None]  # (g, m, r, m, 3), foot i's rows on F_i
    return full.reshape(g, m * r, 3 * m)[:, active.reshape(-1)]


def _margin_lps(cones: list[SupportCone], g_map: np.ndarray, wrench: np.ndarray, weight: float,
                torque: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per knot of g with the same support size, friction rows and torque rows: (margin [N], d margin /
    d wrench (6,), the torque rows' total multiplier [-]: their share of the margin's price, the face
    multipliers summing to 1) of one LP in x = [F / W; eps / W] (``g_map`` (g, 6, 3m) the wrench maps
    about the wrenches' points, ``wrench`` (g, 6)); (-inf, 0, 0) where no forces produce the wrench
    within the limits. ``torque``: the torque faces' rows (g, r, 3m) and offsets (g, r) [N]."""
    g, n_f = len(cones), g_map.shape[2]
    first = cones[0]
    eq_f = np.concatenate([g_map, _block_rows(np.array([c.equality for c in cones]), first.equality_active)], axis=1)
    faces = _block_rows(np.array([c.faces for c in cones]), first.faces_active)
    lows = np.zeros((g, faces.shape[1]))
    n_torque = 0
    if torque is not None:
        faces = np.concatenate([faces, torque[0]], axis=1)
        lows = np.concatenate([lows, torque[1] / weight], axis=1)
        n_torque = torque[0].shape[1]
    n_eq, n_in = eq_f.shape[1], faces.shape[1]
    a = np.zeros((g, n_eq + n_in + 1, n_f + 1))
    a[:, :n_eq, :n_f] = eq_f
    a[:, n_eq:n_eq + n_in, :n_f] = faces
    a[:, n_eq:n_eq + n_in, -1] = -1.0  # faces @ F - eps >= low
    a[:, -1, -1] = 1.0  # eps <= W caps an unbounded LP
    b_eq = np.zeros((g, n_eq))
    b_eq[:, :6] = wrench / weight
    upper = np.concatenate([b_eq, np.full((g, n_in), _BIG), np.ones((g, 1))], axis=1)
    lower = np.concatenate([b_eq, lows, np.full((g, 1), -_BIG)], axis=1)
    sense = np.zeros(n_eq + n_in + 1, dtype=np.int32)
    sense[:n_eq] = 5
    cost = np.zeros(n_f + 1)
    cost[-1] = -1.0
    values, gradients, prices = np.full(g, -math.inf), np.zeros((g, 6)), np.zeros(g)
    for i in range(g):
        x, _, flag, info = daqp.solve(None, cost, a[i], upper[i], lower[i], sense)
        if flag not in _DAQP_OPTIMAL:
            continue
        lam = np.asarray(info["lam"], dtype=float)
        prices[i] = float(np.sum(np.abs(lam[n_eq + n_in - n_torque:n_eq + n_in])))
        values[i], gradients[i] = float(x[-1]) * weight, lam[:6]
    return values, gradients, prices


def needed_friction(support: np.ndarray, foot_position_in_world: np.ndarray, terrain_rotation: np.ndarray,
                    com: np.ndarray, force: np.ndarray, moment_rate: np.ndarray, weight: float,
                    friction: FrictionLaw) -> float:
    """The least static friction coefficient mu_s [-] (sticking feet, cone inscribed pyramid as the QP
    uses) for which the wrench has a non-negative margin; ``inf`` if none up to mu_s = 100 does
    (the wrench needs pulling feet or a moment two point feet cannot make). Bisection to 1e-4."""
    zero_slip = np.zeros_like(foot_position_in_world)

    def feasible(mu: float) -> bool:
        law = _Scaled(friction, mu / float(friction.mu_static))
        cone = support_cone(support, foot_position_in_world, terrain_rotation, zero_slip, law)
        return balance_margin(cone, com, force, moment_rate, weight) >= 0.0

    return least_feasible(feasible)


def least_feasible(feasible: Callable[[float], bool], high: float = 100.0, tolerance: float = 1e-4) -> float:
    """The least x in (0, ``high``] with ``feasible(x)`` (monotone: feasible above it), by bisection to
    ``tolerance``; ``inf`` if ``feasible(high)`` is False."""
    low = 0.0
    if not feasible(high):
        return math.inf
    while high - low > tolerance:
        mid = 0.5 * (low + high)
        low, high = (low, mid) if feasible(mid) else (mid, high)
    return high


def _skew(v: np.ndarray) -> np.ndarray:
    """The matrix [v]_x with [v]_x u = v x u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
