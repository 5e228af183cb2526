"""Whole-body centroidal dynamics of a candidate trunk motion, at chosen samples.

The balance planner needs, for a trunk motion and the planned feet, the centre of mass and the
rate of the whole body's centroidal momentum *including the swing legs*: the leg IK the plan
uses (analytic for the parametric hexapod, :func:`hexapod_pin.kinematics.solve_legs`; numerical
for any other robot, :class:`hexapod_pin.leg_ik.LegIK`) gives ``q, v, a`` and Pinocchio's
``computeCentroidalMomentumTimeVariation`` gives ``dh_G/dt`` about the centre of mass in G0
axes (``dh_G/dt = [M a_com, dL_G/dt]``).

The free-flyer part of ``q, v, a`` follows the plan's conventions (docs/architecture.md): the
base frame B is L0 rotated by ``robot.base_rotation_in_trunk``, velocities LOCAL.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from hexapod_pin.contact.patch import arm_vectors_in_terrain, pad_tilt_from_foot_axis, patch_geometry
from hexapod_pin.kinematics import LegGeometry, relative_foot_motion, solve_legs
from hexapod_pin.leg_ik import LegIK
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.params import GRAVITY
from hexapod_pin.trajectory import TrunkState

__all__ = ["Centroidal", "FootMotion", "SampleIK", "WholeBody", "select", "shifted"]


class FootMotion(NamedTuple):
    """Planned feet in G0: position (N, n, 3) [m], velocity [m/s], acceleration [m/s^2]."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Centroidal(NamedTuple):
    """At m samples, in G0: ``com`` (m, 3) [m]; ``force`` (m, 3) [N] = M (a_com + g), the total
    ground force the motion needs; ``moment_rate`` (m, 3) [N m] = dL/dt about the centre of mass;
    ``sensitivity`` (m, 6, 2): d[M a_com; dL/dt] / d(horizontal trunk acceleration in G0) [kg, kg m]
    with the feet's motion and the sample's q, v fixed (exact: the IK's accelerations are affine in
    the trunk's). Its first three rows over M are also d(com)/d(horizontal trunk offset).
    ``pad_arm`` (m, n, 3) [m]: from each support foot frame to the point its force acts at, the
    centre of its pad's contact patch (zero for point feet and swing legs; the force-distribution
    QP's patch moment ``T = skew(arm) F``, :func:`hexapod_pin.pipeline.patch_moment_maps`).
    The joint rows of the equations of motion, ``tau = joint_bias - Sum_i J_i^T F_i``:
    ``joint_bias`` (m, nj) [N m] = ``rnea(q, v, a)[6:]``, ``foot_jacobian`` (m, n, 3, nj) [m] the
    Jacobians on the joints of those force points (``J_lin - skew(arm) J_ang`` of the foot frames,
    LOCAL_WORLD_ALIGNED), ``torque_sensitivity`` (m, nj, 2) [N m per m/s^2] = d joint_bias /
    d(horizontal trunk acceleration), q, v fixed."""

    com: np.ndarray
    force: np.ndarray
    moment_rate: np.ndarray
    sensitivity: np.ndarray
    joint_bias: np.ndarray
    foot_jacobian: np.ndarray
    torque_sensitivity: np.ndarray
    pad_arm: np.ndarray


def select(trunk: TrunkState, index: np.ndarray) -> TrunkState:
    """The trunk state at the samples ``index``."""
    return TrunkState(*(np.asarray(x)[index] for x in trunk))


def shifted(trunk: TrunkState, offset: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> TrunkState:
    """``trunk`` moved horizontally in G0 by ``offset`` (N, 2) [m] with its rates [m/s, m/s^2]."""

    def add(x: np.ndarray, d: np.ndarray) -> np.ndarray:
        out = np.array(x, dtype=float, copy=True)
        out[:, :2] += d
        return out

    return trunk._replace(position=add(trunk.position, offset), velocity=add(trunk.velocity, velocity),
                          acceleration=add(trunk.acceleration, acceleration))


#: ``ik(trunk, index) -> (q, v, a)``: the plan's IK of ``trunk`` (all N samples) at the samples ``index``.
SampleIK = Callable[[TrunkState, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


class WholeBody:
    """IK + centroidal dynamics of ``robot`` for trunk motions with the feet ``feet`` fixed.

    ``q_start`` (nq,): the numerical IK's first guess (the robot's reference stance; unused for the
    analytic hexapod IK); ``ik``: the plan's own IK stage at chosen samples (default: the analytic or
    numerical leg IK on the foot targets, :meth:`configurations`); ``pads``: for a robot with foot
    pads, the support mask (N, n) and the terrain rotations A^{G0 G} (N, n, 3, 3) under the feet
    (None: the forces act at the foot frames).
    """

    def __init__(self, robot: LeggedRobot, feet: FootMotion, q_start: np.ndarray | None = None,
                 ik: SampleIK | None = None, pads: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.robot = robot
        self.feet = feet
        self._sample_ik = ik
        self.mass = float(robot.total_mass)
        self._data = robot.model.createData()
        params = robot.params
        self._geometry = LegGeometry.from_params(params) if robot.ik_kind == "analytic" and params is not None else None
        self._ik = None if self._geometry is not None else LegIK(robot)
        self._q_start = q_start
        self._legs = [(int(fid), list(v_idx)) for fid, v_idx in zip(robot.foot_frame_ids, robot.leg_v_indices)]
        self._square_legs = all(len(v_idx) == 3 for _, v_idx in self._legs)
        self._pads = pads if robot.foot_model == "pad" and robot.params is not None else None

    def configurations(self, trunk: TrunkState, index: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pinocchio ``q, v, a`` (m, nq|nv) at the samples ``index`` (trunk: all N samples)."""
        tr = select(trunk, index)
        fp, fv, fa = (x[index] for x in self.feet)
        robot = self.robot
        base = tr.rotation @ robot.base_rotation_in_trunk
        rt = np.swapaxes(base, -1, -2)
        m = len(index)
        q = np.zeros((m, robot.nq))
        v = np.zeros((m, robot.nv))
        a = np.zeros((m, robot.nv))
        q[:, :3] = tr.position
        q[:, 3:7] = Rotation.from_matrix(base).as_quat()
        v_lin = np.einsum("nij,nj->ni", rt, tr.velocity)
        v_ang = np.einsum("nij,nj->ni", rt, tr.angular_velocity)
        v[:, :3], v[:, 3:6] = v_lin, v_ang
        a[:, :3] = np.einsum("nij,nj->ni", rt, tr.acceleration) - np.cross(v_ang, v_lin)
        a[:, 3:6] = np.einsum("nij,nj->ni", rt, tr.angular_acceleration)
        if self._geometry is not None:
            rel = relative_foot_motion(tr.position, tr.rotation, tr.velocity, tr.angular_velocity,
                                       tr.acceleration, tr.angular_acceleration, fp, fv, fa)
            legs = solve_legs(self._geometry, *rel)
            for i in range(robot.n_legs):
                q[:, robot.leg_q_indices[i]] = legs.angles[:, i]
                v[:, robot.leg_v_indices[i]] = legs.rates[:, i]
                a[:, robot.leg_v_indices[i]] = legs.accelerations[:, i]
            return q, v, a
        assert self._ik is not None
        q_start = self._q_start if self._q_start is not None else robot.neutral()
        sol = self._ik.solve(q[:, :7], v[:, :6], a[:, :6], fp, fv, fa, q_start)
        return sol.q, sol.v, sol.a

    def centroidal(self, trunk: TrunkState, index: np.ndarray, torque_rate: np.ndarray | None = None) -> Centroidal:
        """Centre of mass and required ground wrench (:class:`Centroidal`) at the samples ``index``;
        ``torque_sensitivity`` only where ``torque_rate`` (len(index),) bool is True (None: nowhere,
        zero elsewhere: it needs the mass matrix)."""
        ik = self.configurations if self._sample_ik is None else self._sample_ik
        q, v, a = ik(trunk, index)
        pinned = self._pinocchio(q, v, a, torque_rate)
        m = len(index)
        rate = pinned.momentum_rate
        sens, joint_rates = self._sensitivity(q, pinned)
        torque_sensitivity = np.zeros((m, self.robot.model.nv - 6, 2))
        rows = np.flatnonzero(pinned.has_mass_matrix)
        if rows.size:
            torque_sensitivity[rows] = (pinned.mass_matrix[rows] @ joint_rates[rows])[:, 6:]
        force = rate[:, :3] + self.mass * np.array([0.0, 0.0, GRAVITY])
        arm = np.zeros((m, self.robot.n_legs, 3)) if self._pads is None else self._pad_arms(pinned.foot_axis, index)
        jac = pinned.foot_jacobian[..., 6:]
        # the force point's Jacobian J_lin - skew(arm) J_ang = J_lin + J_ang x arm (column-wise)
        point_jac = jac[:, :, :3] + np.cross(jac[:, :, 3:], arm[:, :, :, None], axis=2)
        return Centroidal(pinned.com, force, rate[:, 3:], sens, pinned.joint_bias, point_jac, torque_sensitivity, arm)

    def _pinocchio(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, torque_rate: np.ndarray | None) -> _Pinned:
        """Pinocchio's quantities at m configurations (one loop of Pinocchio calls, no algebra)."""
        model, data = self.robot.model, self._data
        m, nv, n = q.shape[0], model.nv, self.robot.n_legs
        out = _Pinned(np.zeros((m, 3)), np.zeros((m, 6)), np.zeros((m, nv - 6)), np.zeros((m, 6, nv)),
                      np.zeros((m, n, 6, nv)), np.zeros((m, 3, 3)), np.zeros((m, n, 3)), np.zeros((m, nv, nv)),
                      np.zeros(m, dtype=bool) if torque_rate is None else np.asarray(torque_rate, dtype=bool))
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k in range(m):
            out.joint_bias[k] = pin.rnea(model, data, q[k], v[k], a[k])[6:]
            out.momentum_rate[k] = pin.computeCentroidalMomentumTimeVariation(model, data, q[k], v[k], a[k]).vector
            out.com[k] = data.com[0]
            out.centroidal_map[k] = pin.computeCentroidalMap(model, data, q[k])
            pin.computeJointJacobians(model, data, q[k])
            out.base_rotation[k] = pin.Quaternion(q[k][3:7]).toRotationMatrix()
            for leg, (fid, _) in enumerate(self._legs):
                out.foot_jacobian[k, leg] = pin.getFrameJacobian(model, data, fid, world)
                if self._pads is not None:
                    out.foot_axis[k, leg] = pin.updateFramePlacement(model, data, fid).rotation[:, 2]
            if out.has_mass_matrix[k]:
                upper = pin.crba(model, data, q[k])  # the upper triangle
                out.mass_matrix[k] = np.triu(upper) + np.triu(upper, 1).T
        return out

    def _pad_arms(self, axes: np.ndarray, index: np.ndarray) -> np.ndarray:
        """(m, n, 3) [m] in G0 from each support foot frame to its contact patch's centre (the
        pipeline's patch-moment arm: pad tilt from the foot frame's z axis ``axes`` (m, n, 3) against
        the terrain, penetration = the contact law's boundary depth)."""
        assert self._pads is not None and self.robot.params is not None
        support, rotation = self._pads[0][index], self._pads[1][index]
        params = self.robot.params
        delta, tilt = pad_tilt_from_foot_axis(axes[support], rotation[support])
        geometry = patch_geometry(np.full(delta.shape, params.contact.penetration_depth), delta, params.foot_pad)
        centre, _ = arm_vectors_in_terrain(geometry, tilt)
        arm = np.zeros((len(index), self.robot.n_legs, 3))
        arm[support] = np.einsum("mij,mj->mi", rotation[support], centre)
        return arm

    def _sensitivity(self, q: np.ndarray, pinned: _Pinned) -> tuple[np.ndarray, np.ndarray]:
        """At m configurations: d h_G_dot / d(horizontal trunk acceleration) (m, 6, 2) = Ag R with
        R = [E; -J_leg^-1 J_base E] the generalised acceleration per unit of it (E the LOCAL base rows
        of a world-horizontal acceleration; the feet do not move), and R (m, nv, 2)."""
        m, nv = q.shape[0], self.robot.model.nv
        base = np.zeros((m, 6, 2))
        base[:, :3] = np.swapaxes(pinned.base_rotation, 1, 2)[:, :, :2]
        joint_rates = np.zeros((m, nv, 2))
        joint_rates[:, :6] = base
        linear = pinned.foot_jacobian[:, :, :3]  # (m, n, 3, nv)
        own = [linear[:, leg][:, :, v_idx] for leg, (_, v_idx) in enumerate(self._legs)]
        rhs = linear[..., :6] @ base[:, None]  # (m, n, 3, 2)
        if self._square_legs:  # one batched solve (3-DOF legs)
            try:
                rates = np.linalg.solve(np.stack(own, axis=1), rhs)
                for leg, (_, v_idx) in enumerate(self._legs):
                    joint_rates[:, v_idx] = -rates[:, leg]
                return pinned.centroidal_map @ joint_rates, joint_rates
            except np.linalg.LinAlgError:
                pass  # a singular leg somewhere: least squares below
        for leg, (_, v_idx) in enumerate(self._legs):
            for k in range(m):
                joint_rates[k, v_idx] = -np.linalg.lstsq(own[leg][k], rhs[k, leg], rcond=None)[0]
        return pinned.centroidal_map @ joint_rates, joint_rates


class _Pinned(NamedTuple):
    """Pinocchio's quantities at m configurations: ``com`` (m, 3) [m], ``momentum_rate`` (m, 6) d h_G/dt,
    ``joint_bias`` (m, nj) rnea's joint rows, ``centroidal_map`` (m, 6, nv) A_g, ``foot_jacobian``
    (m, n, 6, nv) the foot frames' LOCAL_WORLD_ALIGNED Jacobians, ``base_rotation`` (m, 3, 3) A^{G0 B},
    ``foot_axis`` (m, n, 3) the foot frames' z axes in G0 (robots with pads only), ``mass_matrix``
    (m, nv, nv) where ``has_mass_matrix`` (m,)."""

    com: np.ndarray
    momentum_rate: np.ndarray
    joint_bias: np.ndarray
    centroidal_map: np.ndarray
    foot_jacobian: np.ndarray
    base_rotation: np.ndarray
    foot_axis: np.ndarray
    mass_matrix: np.ndarray
    has_mass_matrix: np.ndarray
