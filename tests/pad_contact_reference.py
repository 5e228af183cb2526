"""The pad-rim fixed point as first written (hexapod_pin 913acdb..ee08a59): Anderson-accelerated over
whole (N, n, 3) arrays, every sample and leg in each pass. Kept in the tests as the reference the
library's support-entry iteration (:mod:`hexapod_pin.motion.rim_fixed_point`) must reproduce."""

from __future__ import annotations

import numpy as np

from hexapod_pin.errors import KinematicsError
from hexapod_pin.kinematics import LegGeometry, LegSolution, relative_foot_motion, solve_legs, tibia_axis_motion
from hexapod_pin.motion.anderson import Anderson
from hexapod_pin.motion.feet import FootMotion
from hexapod_pin.motion.pad_contact import PadContact
from hexapod_pin.terrain import Terrain
from hexapod_pin.trajectory import TrunkState

_TOLERANCE = (1e-12, 1e-10, 1e-8)  # [m, m/s, m/s^2] fixed-point convergence of G, G', G''
_MAX_ITERATIONS = 100
_ANDERSON_DEPTH = 3  # residuals kept by the fixed point's Anderson acceleration
_HESSIAN_STEP = 1e-5  # [m] central differences of the terrain gradient


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return (x * y).sum(axis=-1, keepdims=True)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (np.cross's broadcasting machinery costs more than the product)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _rotate(rotation: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R_k v_k,i`` (N,n,3) for rotations (N,3,3) and vectors (N,n,3): one batched matmul."""
    return np.matmul(v, rotation.swapaxes(-1, -2))


def rim_offset(axis: np.ndarray, axis_dot: np.ndarray, axis_ddot: np.ndarray, normal: np.ndarray,
               radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``G - H = R e`` and its two time derivatives (..., 3) for pad axes ``a`` (unit, G0) with
    their derivatives, over terrain normals ``n`` (constant): ``e = u / |u|``, ``u = n - (n.a) a``
    (zero where the pad is flat on the terrain, ``|u| < 1e-12``)."""
    a, ad, add, n = axis, axis_dot, axis_ddot, normal
    na, nad, nadd = _dot(n, a), _dot(n, ad), _dot(n, add)
    u = n - na * a
    ud = -nad * a - na * ad
    udd = -nadd * a - 2.0 * nad * ad - na * add
    length = np.linalg.norm(u, axis=-1, keepdims=True)
    flat = length < 1e-12
    inv = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, length))
    e = u * inv
    eu = _dot(e, ud)
    ed = (ud - e * eu) * inv
    p_udd = udd - e * _dot(e, udd)
    pdot_ud = -(ed * eu + e * _dot(ed, ud))
    edd = (pdot_ud + p_udd) * inv - (ud - e * eu) * eu * inv * inv
    return radius * e, radius * ed, radius * edd


def _terrain_hessian(terrain: Terrain, xy: np.ndarray) -> np.ndarray:
    """Height Hessians (..., 2, 2) [1/m] by central differences of the (analytic) gradient."""
    d = _HESSIAN_STEP
    gx = (terrain.gradient(xy + [d, 0.0]) - terrain.gradient(xy - [d, 0.0])) / (2.0 * d)
    gy = (terrain.gradient(xy + [0.0, d]) - terrain.gradient(xy - [0.0, d])) / (2.0 * d)
    return np.stack([gx, gy], axis=-1)


def contact_points(terrain: Terrain, feet: FootMotion, depth: float) -> tuple[np.ndarray, ...]:
    """Contact points H (N,n,3) [m] on the terrain at the nominal feet's xy, at depth p, with their
    velocities and accelerations (the surface followed along the slip), and the normals there."""
    xy, vxy, axy = feet.position[..., :2], feet.velocity[..., :2], feet.acceleration[..., :2]
    grad = terrain.gradient(xy)
    normal = terrain.normal(xy)
    z = terrain.height(xy) - depth / normal[..., 2]
    zd = (grad * vxy).sum(axis=-1)
    hessian_v = np.matmul(_terrain_hessian(terrain, xy), vxy[..., None])[..., 0]
    zdd = (grad * axy).sum(axis=-1) + (vxy * hessian_v).sum(axis=-1)
    return (np.concatenate([xy, z[..., None]], -1), np.concatenate([vxy, zd[..., None]], -1),
            np.concatenate([axy, zdd[..., None]], -1), normal)


def _axes_in_world(geometry: LegGeometry, legs: LegSolution, trunk: TrunkState) -> tuple[np.ndarray, ...]:
    """Tibia axes (N,n,3) in G0 with their time derivatives (the trunk's rotation included)."""
    a_l, ad_l, add_l = tibia_axis_motion(geometry, legs.angles, legs.rates, legs.accelerations)
    rot = trunk.rotation
    w, wd = trunk.angular_velocity[:, None], trunk.angular_acceleration[:, None]
    a = _rotate(rot, a_l)
    b = _rotate(rot, ad_l)
    ad = b + _cross(w, a)
    add = _rotate(rot, add_l) + _cross(w, b) + _cross(wd, a) + _cross(w, ad)
    return a, ad, add


def tibia_angular_motion(geometry: LegGeometry, legs: LegSolution, trunk: TrunkState) -> tuple[np.ndarray, np.ndarray]:
    """The tibias' angular velocities and accelerations (N,n,3) [rad/s, rad/s^2] in G0: the coxa turns
    about the trunk's z axis (``psi' e_z``), femur and tibia about the horizontal ``u_perp = (-sin psi,
    cos psi, 0)`` (``phi' u_perp``, :func:`~hexapod_pin.kinematics.tibia_axis_motion`'s angles), plus
    the trunk's rotation."""
    s = geometry.side_sign
    q, qd, qdd = legs.angles, legs.rates, legs.accelerations
    psi = geometry.base_angle + q[..., 0]
    psi_d, psi_dd = qd[..., 0], qdd[..., 0]
    phi_d, phi_dd = s * (qd[..., 1] + qd[..., 2]), s * (qdd[..., 1] + qdd[..., 2])
    zero, one = np.zeros_like(psi), np.ones_like(psi)
    u_perp = np.stack([-np.sin(psi), np.cos(psi), zero], -1)
    u_perp_d = psi_d[..., None] * np.stack([-np.cos(psi), -np.sin(psi), zero], -1)
    e_z = np.stack([zero, zero, one], -1)
    w_l = psi_d[..., None] * e_z + phi_d[..., None] * u_perp
    wd_l = psi_dd[..., None] * e_z + phi_dd[..., None] * u_perp + phi_d[..., None] * u_perp_d
    rot = trunk.rotation
    w_t, wd_t = trunk.angular_velocity[:, None], trunk.angular_acceleration[:, None]
    w_rel = _rotate(rot, w_l)
    w = w_t + w_rel
    wd = wd_t + _rotate(rot, wd_l) + _cross(w_t, w_rel)
    return w, wd


def rolling_velocity(offsets: tuple[np.ndarray, ...], w: np.ndarray, wd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The contact point's rolling velocity over the ground and its rate (..., 3): with ``o = G - H``
    and the pad's angular velocity ``w``, the material point at H moves at ``G' - w x o = H' + o' - w x o``;
    rolling without sliding beyond the slip s puts ``H' = s + w x o - o'``, so ``r = w x o - o'`` and
    ``r' = w' x o + w x o' - o''``."""
    o, od, odd = offsets
    return _cross(w, o) - od, _cross(wd, o) + _cross(w, od) - odd


def support_runs(support: np.ndarray) -> list[tuple[int, int, int]]:
    """(leg, first, end) of every support run of every leg (samples first..end-1)."""
    runs: list[tuple[int, int, int]] = []
    for leg in range(support.shape[1]):
        edges = np.diff(np.concatenate([[0], support[:, leg].astype(int), [0]]))
        runs.extend((leg, int(a), int(b)) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))
    return runs


def rolled_distance(r: np.ndarray, rd: np.ndarray, support: np.ndarray, time: np.ndarray,
                    touchdown_times: dict[tuple[int, int], float]) -> np.ndarray:
    """``D(t) = int r dt`` (N,n,3) [m] from each support run's touchdown instant (``touchdown_times``
    by (leg, first sample), else the run's first sample), by the Hermite (Euler-Maclaurin) rule
    ``h/2 (r_k + r_k+1) + h^2/12 (r'_k - r'_k+1)`` (error O(h^5)); zero in swing."""
    out = np.zeros_like(r)
    for leg, a, b in support_runs(support):
        lead = time[a] - touchdown_times.get((leg, a), float(time[a]))
        d0 = r[a, leg] * lead - 0.5 * rd[a, leg] * lead * lead
        h = np.diff(time[a:b])[:, None]
        ra, rda = r[a:b, leg], rd[a:b, leg]
        steps = 0.5 * h * (ra[:-1] + ra[1:]) + h * h / 12.0 * (rda[:-1] - rda[1:])
        out[a:b, leg] = d0 + np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])
    return out


def _solve(geometry: LegGeometry, trunk: TrunkState, g: tuple[np.ndarray, ...], time: np.ndarray) -> LegSolution:
    rel = relative_foot_motion(trunk.position, trunk.rotation, trunk.velocity, trunk.angular_velocity,
                               trunk.acceleration, trunk.angular_acceleration, *g)
    return solve_legs(geometry, *rel, times=time)


def support_pad_centres(geometry: LegGeometry, pad: PadContact, terrain: Terrain, trunk: TrunkState,
                        feet: FootMotion, time: np.ndarray) -> tuple[tuple[np.ndarray, ...], ...]:
    """(G, G', G''), (H, H', H'') (N,n,3) on the support samples (swing entries: the nominal feet) and
    the material slip velocity s at H (N,n,3) [m/s]. H starts at the touchdown's foothold and moves
    with the slip plus the pad's rolling (:func:`rolling_velocity`, integrated by :func:`rolled_distance`),
    staying on the terrain at depth p; G = H + R e."""
    nominal = contact_points(terrain, feet, pad.depth)
    sup = feet.support
    touchdowns = {(e.leg - 1, e.step): e.time for e in feet.touchdowns}
    g = [feet.position.copy(), feet.velocity.copy(), feet.acceleration.copy()]
    for x, y in zip(g, nominal[:3]):
        x[sup] = y[sup]
    h = nominal[:3]
    accelerate = Anderson(_ANDERSON_DEPTH)
    for _ in range(_MAX_ITERATIONS):
        legs = _solve(geometry, trunk, tuple(g), time)
        axis, axis_dot, axis_ddot = _axes_in_world(geometry, legs, trunk)
        offsets = rim_offset(axis, axis_dot, axis_ddot, nominal[3], pad.radius)
        r, rd = rolling_velocity(offsets, *tibia_angular_motion(geometry, legs, trunk))
        rolled = rolled_distance(r, rd, sup, time, touchdowns)
        r, rd = (np.where(sup[..., None], x, 0.0) for x in (r, rd))
        moved = feet._replace(position=feet.position + rolled, velocity=feet.velocity + r,
                              acceleration=feet.acceleration + rd)
        h = contact_points(terrain, moved, pad.depth)[:3]
        images = [base[sup] + off[sup] for base, off in zip(h, offsets)]
        change = [float(np.max(np.abs(new - x[sup]), initial=0.0)) for x, new in zip(g, images)]
        if all(c <= tol for c, tol in zip(change, _TOLERANCE)):
            for x, new in zip(g, images):
                x[sup] = new
            return (g[0], g[1], g[2]), h, (nominal[1],)
        # the next iterate: the map's image, extrapolated over the last few (Anderson acceleration),
        # in units of the tolerances so that the three quantities weigh alike
        scale = np.repeat(_TOLERANCE, [x.size for x in images])
        current = np.concatenate([x[sup].ravel() for x in g]) / scale
        image = np.concatenate([x.ravel() for x in images]) / scale
        step = accelerate(current, image) * scale
        for x, part in zip(g, np.split(step, np.cumsum([y.size for y in images])[:-1])):
            x[sup] = part.reshape(x[sup].shape)
    raise KinematicsError(f"pad-rim contact: the pad-centre fixed point did not converge in {_MAX_ITERATIONS} "
                          f"iterations (last changes {change[0]:.3g} m, {change[1]:.3g} m/s, {change[2]:.3g} m/s^2)")
