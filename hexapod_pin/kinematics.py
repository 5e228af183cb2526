"""Analytic kinematics of the 3-DOF hexapod leg (theta_i1, beta_i2, beta_i3).

Geometry (``docs/architecture.md``): the coxa joint of leg ``i`` sits at ``mount_i`` in the
trunk frame ``L0``; its axis is the trunk z axis. At zero angles the leg is straight,
horizontal and points outward (``-x`` for left legs, ``+x`` for right legs). The femur and
tibia axes are the trunk y axis rotated by the coxa angle, for every leg, so the *downward*
elevation of a link is ``phi = s * beta`` with the side sign ``s = +1`` (right) / ``-1``
(left). With the coxa direction ``u = Rz(theta) u0`` (``u0 = -x`` left, ``+x`` right)::

    foot_in_trunk = mount + rho u + z ez,
    rho = l1 + l2 cos(phi2) + l3 cos(phi2 + phi3),   z = -(l2 sin(phi2) + l3 sin(phi2 + phi3))

with ``l1, l2`` the coxa and femur lengths and ``l3`` the tibia length to the foot-pad's
bottom face (``tibia_length_to_pad``, the foot frame of the Pinocchio model).

Inverse kinematics branch: the knee above the foot, i.e. ``phi3 > 0`` (the tibia bends down
from the femur), which gives the paper's signs in a standing posture: left legs negative
femur/tibia angles, right legs positive (Case I: leg 1 [5, -16, -69] deg, leg 2 [12, 16, 69]).

Rates come from the leg Jacobian, never from finite differences: in the cylindrical basis
``(u, u_perp = ez x u, ez)`` the foot velocity relative to the trunk is
``(rho_dot, rho theta_dot, z_dot)`` with ``(rho_dot, z_dot) = J2 phi_dot``, and the
acceleration ``(rho_ddot - rho theta_dot^2, rho theta_ddot + 2 rho_dot theta_dot, z_ddot)``
with ``(rho_ddot, z_ddot) = J2 phi_ddot + J2_dot phi_dot``. This is exactly
``q_dot = J^-1 v_rel`` and ``q_ddot = J^-1 (a_rel - J_dot q_dot)`` for the 3x3 leg Jacobian
``J`` in the trunk frame (:func:`leg_jacobian`), written in closed form.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hexapod_pin.errors import KinematicsError
from hexapod_pin.params import RobotParams

_LOG = logging.getLogger(__name__)

#: A leg is flagged near-singular when |sin(phi3)| (knee stretched or folded) is below this ...
SINGULAR_KNEE_SIN = 0.05
#: ... or when the foot is closer than this [m] to the coxa axis (theta undefined).
SINGULAR_COXA_RADIUS = 0.02
#: Samples per block of the elementwise IK and relative motion (arrays of a block stay in the cache).
_CHUNK = 512


@dataclass(frozen=True)
class LegGeometry:
    """The legs' kinematic parameters, arrays over legs (index = leg - 1).

    ``mount_in_trunk`` (n, 3) [m] in L0; ``side_sign`` (n,) +1 right / -1 left;
    ``base_angle`` (n,) [rad] direction of the straight leg in L0's xy plane (0 right, pi left);
    link lengths [m]; joint limits (3,) [rad] for (coxa, femur, tibia).
    """

    mount_in_trunk: np.ndarray
    side_sign: np.ndarray
    base_angle: np.ndarray
    coxa_length: float
    femur_length: float
    tibia_length: float
    lower_limits: np.ndarray
    upper_limits: np.ndarray

    @classmethod
    def from_params(cls, params: RobotParams) -> LegGeometry:
        """Geometry of the Table I hexapod (mounts, link lengths, ``tibia_length_to_pad``)."""
        mounts = np.array([leg.position for leg in params.legs], dtype=float)
        left = np.array([leg.is_left for leg in params.legs])
        limits = (params.coxa_limits, params.femur_limits, params.tibia_limits)
        return cls(
            mount_in_trunk=mounts,
            side_sign=np.where(left, -1.0, 1.0),
            base_angle=np.where(left, math.pi, 0.0),
            coxa_length=params.coxa.length,
            femur_length=params.femur.length,
            tibia_length=params.foot_pad.tibia_length_to_pad,
            lower_limits=np.array([lim.lower for lim in limits]),
            upper_limits=np.array([lim.upper for lim in limits]),
        )

    @property
    def n_legs(self) -> int:
        return int(self.mount_in_trunk.shape[0])

    @property
    def max_reach(self) -> float:
        """Femur-joint-to-foot distance of the stretched leg [m] (l2 + l3)."""
        return self.femur_length + self.tibia_length

    @property
    def min_reach(self) -> float:
        """Femur-joint-to-foot distance of the fully folded leg [m] (|l2 - l3|)."""
        return abs(self.femur_length - self.tibia_length)


class LegSolution(NamedTuple):
    """Joint angles / rates / accelerations (..., n, 3) [rad, rad/s, rad/s^2] + flags."""

    angles: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray
    near_singular: np.ndarray  # (..., n) bool


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def leg_forward_kinematics(geometry: LegGeometry, joint_angles: np.ndarray) -> np.ndarray:
    """Foot positions in the trunk frame L0 [m], (..., n, 3), from joint angles (..., n, 3) [rad]."""
    q = np.asarray(joint_angles, dtype=float)
    s = geometry.side_sign
    phi2, phi3 = s * q[..., 1], s * q[..., 2]
    l1, l2, l3 = geometry.coxa_length, geometry.femur_length, geometry.tibia_length
    rho = l1 + l2 * np.cos(phi2) + l3 * np.cos(phi2 + phi3)
    z = -(l2 * np.sin(phi2) + l3 * np.sin(phi2 + phi3))
    psi = geometry.base_angle + q[..., 0]
    return geometry.mount_in_trunk + np.stack([rho * np.cos(psi), rho * np.sin(psi), z], axis=-1)


def tibia_axes(geometry: LegGeometry, joint_angles: np.ndarray) -> np.ndarray:
    """Unit tibia directions (knee -> foot) in L0, (..., n, 3): the foot frames' z axes."""
    q = np.asarray(joint_angles, dtype=float)
    s = geometry.side_sign
    phi = s * (q[..., 1] + q[..., 2])
    psi = geometry.base_angle + q[..., 0]
    return np.stack([np.cos(phi) * np.cos(psi), np.cos(phi) * np.sin(psi), -np.sin(phi)], axis=-1)


def tibia_axis_motion(geometry: LegGeometry, joint_angles: np.ndarray, joint_rates: np.ndarray,
                      joint_accelerations: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tibia directions (:func:`tibia_axes`) and their first and second time derivatives relative
    to the trunk, in L0, (..., n, 3) each [-, 1/s, 1/s^2], from the joint motion (..., n, 3)
    (:func:`tibia_axis_components`)."""
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (joint_angles, joint_rates, joint_accelerations))
    s = geometry.side_sign
    phi, phi_d, phi_dd = s * (q[..., 1] + q[..., 2]), s * (qd[..., 1] + qd[..., 2]), s * (qdd[..., 1] + qdd[..., 2])
    psi = geometry.base_angle + q[..., 0]
    parts = tibia_axis_components(np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi), qd[..., 0], phi_d,
                                  qdd[..., 0], phi_dd)
    a, a_dot, a_ddot = (np.moveaxis(x, 0, -1) for x in parts)
    return a, a_dot, a_ddot


def tibia_axis_components(cf: np.ndarray, sf: np.ndarray, cp: np.ndarray, sp: np.ndarray, psi_d: np.ndarray,
                          phi_d: np.ndarray, psi_dd: np.ndarray, phi_dd: np.ndarray) -> tuple[np.ndarray, ...]:
    """The tibia axis and its two time derivatives relative to the trunk, in L0, each (3, ...) (components
    first), from ``cos``/``sin`` of ``phi`` (the tibia's downward elevation) and ``psi`` (the coxa
    direction) and the angles' rates and accelerations: ``a = (cos phi cos psi, cos phi sin psi,
    -sin phi)``, its derivatives by the chain rule (``a_phiphi = -a``)."""
    zero = np.zeros_like(cf)
    a = np.stack([cf * cp, cf * sp, -sf])
    a_psi = np.stack([-cf * sp, cf * cp, zero])
    a_phi = np.stack([-sf * cp, -sf * sp, -cf])
    a_psipsi = np.stack([-cf * cp, -cf * sp, zero])
    a_psiphi = np.stack([sf * sp, -sf * cp, zero])
    a_dot = psi_d * a_psi + phi_d * a_phi
    a_ddot = (psi_dd * a_psi + phi_dd * a_phi + (psi_d * psi_d) * a_psipsi
              + (2.0 * psi_d * phi_d) * a_psiphi - (phi_d * phi_d) * a)
    return a, a_dot, a_ddot


def leg_jacobian(geometry: LegGeometry, joint_angles: np.ndarray) -> np.ndarray:
    """d(foot_in_trunk)/d(joint angles), (..., n, 3, 3), columns = coxa, femur, tibia."""
    q = np.asarray(joint_angles, dtype=float)
    s = geometry.side_sign
    phi2, phi3 = s * q[..., 1], s * q[..., 2]
    l1, l2, l3 = geometry.coxa_length, geometry.femur_length, geometry.tibia_length
    rho = l1 + l2 * np.cos(phi2) + l3 * np.cos(phi2 + phi3)
    psi = geometry.base_angle + q[..., 0]
    u = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=-1)
    u_perp = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)
    ez = np.zeros_like(u)
    ez[..., 2] = 1.0
    drho2 = -(l2 * np.sin(phi2) + l3 * np.sin(phi2 + phi3))
    drho3 = -l3 * np.sin(phi2 + phi3)
    dz2 = -(l2 * np.cos(phi2) + l3 * np.cos(phi2 + phi3))
    dz3 = -l3 * np.cos(phi2 + phi3)
    c1 = rho[..., None] * u_perp
    c2 = (drho2[..., None] * u + dz2[..., None] * ez) * s[:, None]
    c3 = (drho3[..., None] * u + dz3[..., None] * ez) * s[:, None]
    return np.stack([c1, c2, c3], axis=-1)


def _check_reach(geometry: LegGeometry, dist: np.ndarray, t: np.ndarray) -> None:
    """KinematicsError for the worst femur-joint-to-foot distance ``dist`` (N, n) [m] out of reach."""
    too_far = dist - geometry.max_reach
    too_near = geometry.min_reach - dist
    out = np.maximum(too_far, too_near)
    bad = out > 1e-12
    if not np.any(bad):
        return
    k, i = (int(x) for x in np.unravel_index(int(np.argmax(np.where(bad, out, -np.inf))), out.shape))
    what = "beyond the stretched leg" if too_far[k, i] > too_near[k, i] else "inside the folded leg"
    raise KinematicsError(
        f"leg {i + 1}: foot target out of reach at t = {t[k]:.6g} s (step {k}): "
        f"{out[k, i] * 1e3:.3f} mm {what} (femur-joint-to-foot distance {dist[k, i]:.6f} m, "
        f"reach [{geometry.min_reach:.3f}, {geometry.max_reach:.3f}] m)"
    )


def _check_limits(geometry: LegGeometry, angles: np.ndarray, t: np.ndarray) -> None:
    """KinematicsError for the first joint angle (N, n, 3) [rad] outside the joint limits."""
    low = angles < geometry.lower_limits - 1e-12
    high = angles > geometry.upper_limits + 1e-12
    if not np.any(low | high):
        return
    k, i, j = (int(x[0]) for x in np.nonzero(low | high))
    name = ("coxa", "femur", "tibia")[j]
    raise KinematicsError(
        f"leg {i + 1}: {name} angle {math.degrees(angles[k, i, j]):.3f} deg at t = {t[k]:.6g} s "
        f"(step {k}) outside its limits [{math.degrees(geometry.lower_limits[j]):.1f}, "
        f"{math.degrees(geometry.upper_limits[j]):.1f}] deg"
    )


def _warn_singular(near_singular: np.ndarray, phi3: np.ndarray, rho: np.ndarray, t: np.ndarray) -> None:
    if np.any(near_singular):
        k, i = (int(x[0]) for x in np.nonzero(near_singular))
        _LOG.warning(
            "leg %d near a singular configuration at t = %.6g s (step %d): |sin(knee)| = %.3g, "
            "foot %.4f m from the coxa axis (%d flagged samples)",
            i + 1, t[k], k, abs(math.sin(phi3[k, i])), rho[k, i], int(near_singular.sum()),
        )


class LegJoints(NamedTuple):
    """The closed-form IK of feet relative to their coxa mounts, by component (arrays of any one
    shape), without an angle: the coxa direction ``(cos psi, sin psi)`` in L0, the distances ``rho``
    (foot to coxa axis) and ``dist`` (femur joint to foot) [m], ``cos``/``sin`` of the planar angles
    ``phi3`` (knee) and ``phi2`` (femur, downward) and of the tibia's elevation ``phi2 + phi3``, and the
    rates [rad/s] and accelerations [rad/s^2] of ``theta``, ``phi2``, ``phi3``. The angles themselves:
    ``psi = atan2(d_y, d_x)``, ``phi3 = arccos(c3)``, ``phi2 = atan2(-d_z, rho - l1) - atan2(l3 s3, l2 + l3 c3)``
    (:func:`solve_legs`)."""

    cos_psi: np.ndarray
    sin_psi: np.ndarray
    rho: np.ndarray
    dist: np.ndarray
    c3: np.ndarray
    s3: np.ndarray
    c2: np.ndarray
    s2: np.ndarray
    c23: np.ndarray
    s23: np.ndarray
    theta_dot: np.ndarray
    phi2_dot: np.ndarray
    phi3_dot: np.ndarray
    theta_ddot: np.ndarray
    phi2_ddot: np.ndarray
    phi3_ddot: np.ndarray


def leg_joints(geometry: LegGeometry, d: tuple[np.ndarray, ...], v_rel: tuple[np.ndarray, ...],
               a_rel: tuple[np.ndarray, ...]) -> LegJoints:
    """:class:`LegJoints` of the feet at ``d = foot - mount`` with the relative velocities and
    accelerations ``v_rel``, ``a_rel``, all in L0, given by their (x, y, z) components. The knee's
    cosine by the law of cosines (clipped to [-1, 1], the knee-above-foot branch ``s3 >= 0``), the
    femur's by the difference of the foot's direction ``(rho - l1, -d_z) / dist`` and the knee
    triangle's ``(l2 + l3 c3, l3 s3) / |.|``; no trigonometric function is evaluated."""
    l1, l2, l3 = geometry.coxa_length, geometry.femur_length, geometry.tibia_length
    rho = np.hypot(d[0], d[1])
    safe_rho = np.where(rho < 1e-9, 1e-9, rho)
    cp, sp = d[0] / safe_rho, d[1] / safe_rho  # u = (cp, sp), u_perp = (-sp, cp) in L0's xy plane
    radial = rho - l1  # femur joint -> foot, along u
    down = -d[2]  # femur joint -> foot, downward
    dist = np.hypot(radial, down)
    c3 = np.clip((dist**2 - l2**2 - l3**2) / (2.0 * l2 * l3), -1.0, 1.0)
    s3 = np.sqrt(1.0 - c3 * c3)
    kx, ky = l2 + l3 * c3, l3 * s3
    k_inv = 1.0 / np.maximum(np.hypot(kx, ky), 1e-300)
    f_inv = 1.0 / np.maximum(dist, 1e-300)
    cos_a, sin_a, cos_b, sin_b = radial * f_inv, down * f_inv, kx * k_inv, ky * k_inv
    c2, s2 = cos_a * cos_b + sin_a * sin_b, sin_a * cos_b - cos_a * sin_b
    c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
    # the planar 2-link Jacobian J2 = d(rho, z)/d(phi2, phi3)
    j11, j12 = -(l2 * s2 + l3 * s23), -l3 * s23
    j21, j22 = -(l2 * c2 + l3 * c23), -l3 * c23
    det = j11 * j22 - j12 * j21  # = -l2 l3 sin(phi3)
    safe_det = np.where(np.abs(det) < 1e-12, 1e-12, det)

    vx, vy, ax, ay = v_rel[0], v_rel[1], a_rel[0], a_rel[1]
    rho_dot = vx * cp + vy * sp
    theta_dot = (vy * cp - vx * sp) / safe_rho
    z_dot = v_rel[2]
    phi2_dot = (j22 * rho_dot - j12 * z_dot) / safe_det
    phi3_dot = (-j21 * rho_dot + j11 * z_dot) / safe_det

    w23 = phi2_dot + phi3_dot
    rho_ddot = ax * cp + ay * sp + rho * (theta_dot * theta_dot)
    theta_ddot = (ay * cp - ax * sp - 2.0 * rho_dot * theta_dot) / safe_rho
    z_ddot = a_rel[2]
    # J2_dot phi_dot
    p22, w22 = phi2_dot * phi2_dot, w23 * w23
    b_rho = -(l2 * c2 * p22 + l3 * c23 * w22)
    b_z = l2 * s2 * p22 + l3 * s23 * w22
    r1, r2 = rho_ddot - b_rho, z_ddot - b_z
    phi2_ddot = (j22 * r1 - j12 * r2) / safe_det
    phi3_ddot = (-j21 * r1 + j11 * r2) / safe_det
    return LegJoints(cp, sp, rho, dist, c3, s3, c2, s2, c23, s23, theta_dot, phi2_dot, phi3_dot,
                     theta_ddot, phi2_ddot, phi3_ddot)


def _solve_block(geometry: LegGeometry, p: np.ndarray, v_rel: np.ndarray, a_rel: np.ndarray) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`solve_legs` on a block of samples without its checks: angles, rates, accelerations (m, n, 3),
    near-singular flags, femur-joint-to-foot distances, coxa-axis distances rho and knee angles phi3 (m, n)
    (the rates and accelerations from the leg Jacobian in closed form, see the module docstring)."""
    l2, l3, s = geometry.femur_length, geometry.tibia_length, geometry.side_sign
    d = p - geometry.mount_in_trunk
    j = leg_joints(geometry, (d[..., 0], d[..., 1], d[..., 2]), (v_rel[..., 0], v_rel[..., 1], v_rel[..., 2]),
                   (a_rel[..., 0], a_rel[..., 1], a_rel[..., 2]))
    phi3 = np.arccos(j.c3)  # knee-above-foot branch: phi3 in [0, pi]
    phi2 = np.arctan2(-d[..., 2], j.rho - geometry.coxa_length) - np.arctan2(l3 * j.s3, l2 + l3 * j.c3)
    theta = _wrap(np.arctan2(d[..., 1], d[..., 0]) - geometry.base_angle)
    angles = np.stack([theta, s * phi2, s * phi3], axis=-1)
    near_singular = (j.s3 < SINGULAR_KNEE_SIN) | (j.rho < SINGULAR_COXA_RADIUS)
    rates = np.stack([j.theta_dot, s * j.phi2_dot, s * j.phi3_dot], axis=-1)
    accelerations = np.stack([j.theta_ddot, s * j.phi2_ddot, s * j.phi3_ddot], axis=-1)
    return angles, rates, accelerations, near_singular, j.dist, j.rho, phi3


def solve_legs(
    geometry: LegGeometry,
    foot_in_trunk: np.ndarray,
    foot_velocity_in_trunk: np.ndarray | None = None,
    foot_acceleration_in_trunk: np.ndarray | None = None,
    *,
    times: np.ndarray | None = None,
) -> LegSolution:
    """Analytic IK of every leg at every sample: (N, n, 3) trunk-frame foot motion -> joints.

    ``foot_in_trunk`` [m], ``foot_velocity_in_trunk`` [m/s] and ``foot_acceleration_in_trunk``
    [m/s^2] are the foot's position and its time derivatives *relative to the trunk, expressed
    in L0* (see :func:`relative_foot_motion`). ``times`` (N,) [s] only serve the error message.

    Raises :class:`KinematicsError` naming the leg, the time and the distance out of reach for a
    foot target the leg cannot reach; joint angles outside the robot's limits also raise.
    Near-singular samples (|sin phi3| < ``SINGULAR_KNEE_SIN`` or the foot within
    ``SINGULAR_COXA_RADIUS`` of the coxa axis) are flagged and logged.
    """
    p = np.asarray(foot_in_trunk, dtype=float)
    squeeze = p.ndim == 2
    if squeeze:
        p = p[None]
    n_steps = p.shape[0]
    v_rel = np.zeros_like(p) if foot_velocity_in_trunk is None else np.asarray(foot_velocity_in_trunk, float)
    a_rel = np.zeros_like(p) if foot_acceleration_in_trunk is None else np.asarray(
        foot_acceleration_in_trunk, float
    )
    v_rel = v_rel.reshape(p.shape)
    a_rel = a_rel.reshape(p.shape)
    t = np.arange(n_steps, dtype=float) if times is None else np.asarray(times, dtype=float)
    # elementwise per sample, in blocks of samples (the ~80 temporaries stay in the cache); checked whole
    angles, rates, accelerations = np.empty_like(p), np.empty_like(p), np.empty_like(p)
    near_singular = np.empty(p.shape[:-1], dtype=bool)
    dist, rho, phi3 = (np.empty(p.shape[:-1]) for _ in range(3))
    for k in range(0, n_steps, _CHUNK):
        block = slice(k, k + _CHUNK)
        (angles[block], rates[block], accelerations[block], near_singular[block], dist[block], rho[block],
         phi3[block]) = _solve_block(geometry, p[block], v_rel[block], a_rel[block])
    _check_reach(geometry, dist, t)
    _check_limits(geometry, angles, t)
    _warn_singular(near_singular, phi3, rho, t)
    if squeeze:
        return LegSolution(angles[0], rates[0], accelerations[0], near_singular[0])
    return LegSolution(angles, rates, accelerations, near_singular)


def _skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrices (N, 3, 3) of vectors ``w`` (N, 3): ``_skew(w) @ x = w x x``."""
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def relative_foot_motion(
    trunk_position_in_world: np.ndarray,
    trunk_rotation_to_world: np.ndarray,
    trunk_velocity_in_world: np.ndarray,
    trunk_angular_velocity_in_world: np.ndarray,
    trunk_acceleration_in_world: np.ndarray,
    trunk_angular_acceleration_in_world: np.ndarray,
    foot_position_in_world: np.ndarray,
    foot_velocity_in_world: np.ndarray,
    foot_acceleration_in_world: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Foot position/velocity/acceleration relative to the trunk, in L0: (N, n, 3) each.

    Trunk arrays are (N, 3) (rotation (N, 3, 3) = A^{G0 L0}), feet (N, n, 3), all in G0.
    With ``p_L = R^T (p - P0)`` and ``w = R^T omega``::

        v_L = R^T (p_dot - P0_dot) - w x p_L
        a_L = R^T (p_ddot - P0_ddot) - w x (w x p_L) - 2 w x v_L - (R^T omega_dot) x p_L
    """
    args = [np.asarray(x, dtype=float) for x in (
        trunk_position_in_world, trunk_rotation_to_world, trunk_velocity_in_world, trunk_angular_velocity_in_world,
        trunk_acceleration_in_world, trunk_angular_acceleration_in_world, foot_position_in_world,
        foot_velocity_in_world, foot_acceleration_in_world)]
    out = [np.empty(np.broadcast_shapes(args[6].shape, args[7].shape, args[8].shape)) for _ in range(3)]
    for k in range(0, args[6].shape[0], _CHUNK):  # per sample: in blocks that stay in the cache
        block = slice(k, k + _CHUNK)
        out[0][block], out[1][block], out[2][block] = _relative_block([x[block] for x in args])
    return out[0], out[1], out[2]


def _relative_block(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`relative_foot_motion` of a block of samples (its nine arguments in order)."""
    p0, rotation, p0_dot, omega_in_world, p0_ddot, omega_dot_in_world, p, p_dot, p_ddot = arrays
    # Row vectors times R: x @ R = (R^T x)^T for every foot at once (one batched product per term);
    # the cross products with the trunk-frame rates are products with their skew matrices.
    w = np.einsum("nji,nj->ni", rotation, omega_in_world)  # (N, 3) in L0
    wd = np.einsum("nji,nj->ni", rotation, omega_dot_in_world)
    omega, omega_dot = _skew(w), _skew(wd)  # transposed (row-vector form): skew(w)^T = -skew(w)
    p_l = np.matmul(p - p0[:, None], rotation)
    v_l = np.matmul(p_dot - p0_dot[:, None], rotation)
    v_l += np.matmul(p_l, omega)  # - w x p_L
    # - w x (w x p_L) - (R^T omega_dot) x p_L = -(Omega Omega + Omega_dot) p_L;  - 2 w x v_L
    a_l = np.matmul(p_ddot - p0_ddot[:, None], rotation)
    a_l -= np.matmul(p_l, np.matmul(omega, omega) - omega_dot)
    a_l += np.matmul(v_l, 2.0 * omega)
    return p_l, v_l, a_l


__all__ = [
    "SINGULAR_COXA_RADIUS",
    "SINGULAR_KNEE_SIN",
    "LegGeometry",
    "LegSolution",
    "leg_forward_kinematics",
    "LegJoints",
    "leg_jacobian",
    "leg_joints",
    "relative_foot_motion",
    "solve_legs",
    "tibia_axes",
    "tibia_axis_components",
    "tibia_axis_motion",
]
