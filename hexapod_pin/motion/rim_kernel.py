"""The pad-rim fixed point (:mod:`hexapod_pin.motion.rim_fixed_point`) as one compiled loop (numba).

The same map as :func:`~hexapod_pin.motion.rim_fixed_point.solve_pad_centres`' numpy passes, entry by
entry in plain loops: per support entry the foot motion relative to the trunk, the closed-form leg IK
(:func:`~hexapod_pin.kinematics.leg_joints`), the tibia axis and angular velocity in G0, the rim offsets and
the rolling velocity; per support run the rolled distance by the Hermite rule; the contact points on the
terrain (plane, staircase or undulating: :data:`PLANE`, :data:`STAIRCASE`, :data:`UNDULATING`, their
parameters in :func:`~hexapod_pin.motion.rim_fixed_point.kernel_terrain`). The iteration (:func:`fixed_point`):
one whole pass, then the forward substitution along the runs (:func:`_sweep`: the rolled distance couples an
entry to the earlier ones of its run only, so each entry is solved alone in run order), then whole passes
until one changes the iterate by no more than the tolerances, Anderson-accelerated (type II, the
differences' Gram matrix pseudo-inverted by its Jacobi eigendecomposition, eigenvalues below 1e-12 of the
largest dropped, as :func:`~hexapod_pin.motion.anderson._pseudo_solve`) if more than one is needed. No
fastmath: IEEE arithmetic. The helpers are inlined (``inline="always"``: a call with array arguments would
pay the arrays' reference counting per entry). The caller validates the inputs and raises the project's
errors from the status this returns.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

CONVERGED, NOT_CONVERGED, OUT_OF_REACH = 0, 1, 2  # statuses of :func:`fixed_point`
PLANE, STAIRCASE, UNDULATING = 0, 1, 2  # terrain kinds
CONSTANT_ROWS = 36
_HESSIAN_STEP = 1e-5  # [m] central differences of the undulating terrain's gradient (as surface_motion)
_RCOND = 1e-12  # the Anderson fit's eigenvalue cut, relative to the largest
_LOCAL_FRACTION = 0.01  # an entry's own iteration in the forward substitution stops at this part of the tolerances


@numba.njit(cache=True, inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@numba.njit(cache=True, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(cache=True, inline="always")
def _vec(c, row):
    return (c[row], c[row + 1], c[row + 2])


@numba.njit(cache=True, inline="always")
def _rotate(c, v):
    """``R v``, R row-major in ``c[0:9]``."""
    return (c[0] * v[0] + c[1] * v[1] + c[2] * v[2], c[3] * v[0] + c[4] * v[1] + c[5] * v[2],
            c[6] * v[0] + c[7] * v[1] + c[8] * v[2])


@numba.njit(cache=True, inline="always")
def _rotate_back(c, v):
    """``R^T v``, R row-major in ``c[0:9]``."""
    return (c[0] * v[0] + c[3] * v[1] + c[6] * v[2], c[1] * v[0] + c[4] * v[1] + c[7] * v[2],
            c[2] * v[0] + c[5] * v[1] + c[8] * v[2])


@numba.njit(cache=True, inline="always")
def _relative_motion(c, g, e):
    """The pad centre's motion relative to the trunk in L0 (:func:`~hexapod_pin.kinematics.relative_foot_motion`):
    the position from the mount, the velocity and the acceleration."""
    w_l, wd_l = _vec(c, 27), _vec(c, 30)
    p_l = _rotate_back(c, (g[0, 0, e] - c[9], g[0, 1, e] - c[10], g[0, 2, e] - c[11]))
    w_p = _cross(w_l, p_l)
    r_v = _rotate_back(c, (g[1, 0, e] - c[12], g[1, 1, e] - c[13], g[1, 2, e] - c[14]))
    v_l = (r_v[0] - w_p[0], r_v[1] - w_p[1], r_v[2] - w_p[2])
    r_a = _rotate_back(c, (g[2, 0, e] - c[15], g[2, 1, e] - c[16], g[2, 2, e] - c[17]))
    t1 = _cross(w_l, (w_p[0] + 2.0 * v_l[0], w_p[1] + 2.0 * v_l[1], w_p[2] + 2.0 * v_l[2]))
    t2 = _cross(wd_l, p_l)
    a_l = (r_a[0] - t1[0] - t2[0], r_a[1] - t1[1] - t2[1], r_a[2] - t1[2] - t2[2])
    d = (p_l[0] - c[33], p_l[1] - c[34], p_l[2] - c[35])
    return d, v_l, a_l


@numba.njit(cache=True, inline="always")
def _leg_joints(legs, d, v, a):
    """:func:`~hexapod_pin.kinematics.leg_joints` of one foot: (cos psi, sin psi, dist, c23, s23, psi', phi',
    psi'', phi'') with ``phi = phi2 + phi3`` the tibia's downward elevation."""
    l1, l2, l3 = legs[0], legs[1], legs[2]
    rho = math.hypot(d[0], d[1])
    safe_rho = 1e-9 if rho < 1e-9 else rho
    cp, sp = d[0] / safe_rho, d[1] / safe_rho
    radial, down = rho - l1, -d[2]
    dist = math.hypot(radial, down)
    c3 = min(max((dist * dist - l2 * l2 - l3 * l3) / (2.0 * l2 * l3), -1.0), 1.0)
    s3 = math.sqrt(1.0 - c3 * c3)
    kx, ky = l2 + l3 * c3, l3 * s3
    k_inv = 1.0 / max(math.hypot(kx, ky), 1e-300)
    f_inv = 1.0 / max(dist, 1e-300)
    cos_a, sin_a, cos_b, sin_b = radial * f_inv, down * f_inv, kx * k_inv, ky * k_inv
    c2, s2 = cos_a * cos_b + sin_a * sin_b, sin_a * cos_b - cos_a * sin_b
    c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
    j11, j12 = -(l2 * s2 + l3 * s23), -l3 * s23
    j21, j22 = -(l2 * c2 + l3 * c23), -l3 * c23
    det = j11 * j22 - j12 * j21
    safe_det = 1e-12 if abs(det) < 1e-12 else det
    rho_dot = v[0] * cp + v[1] * sp
    theta_dot = (v[1] * cp - v[0] * sp) / safe_rho
    phi2_dot = (j22 * rho_dot - j12 * v[2]) / safe_det
    phi3_dot = (-j21 * rho_dot + j11 * v[2]) / safe_det
    w23 = phi2_dot + phi3_dot
    rho_ddot = a[0] * cp + a[1] * sp + rho * (theta_dot * theta_dot)
    theta_ddot = (a[1] * cp - a[0] * sp - 2.0 * rho_dot * theta_dot) / safe_rho
    p22, w22 = phi2_dot * phi2_dot, w23 * w23
    r1 = rho_ddot + (l2 * c2 * p22 + l3 * c23 * w22)
    r2 = a[2] - (l2 * s2 * p22 + l3 * s23 * w22)
    phi2_ddot = (j22 * r1 - j12 * r2) / safe_det
    phi3_ddot = (-j21 * r1 + j11 * r2) / safe_det
    return cp, sp, dist, c23, s23, theta_dot, w23, theta_ddot, phi2_ddot + phi3_ddot


@numba.njit(cache=True, inline="always")
def _tibia_axis(c, j):
    """The tibia axis a and its two time derivatives in G0 (:func:`~hexapod_pin.kinematics.
    tibia_axis_components` relative to the trunk, carried to G0 with the trunk's rotation)."""
    cp, sp, cf, sf, psi_d, phi_d, psi_dd, phi_dd = j[0], j[1], j[3], j[4], j[5], j[6], j[7], j[8]
    a_l = (cf * cp, cf * sp, -sf)
    a_psi = (-cf * sp, cf * cp, 0.0)
    a_phi = (-sf * cp, -sf * sp, -cf)
    q1, q2, q3 = psi_d * psi_d, 2.0 * psi_d * phi_d, phi_d * phi_d
    ad_l = (psi_d * a_psi[0] + phi_d * a_phi[0], psi_d * a_psi[1] + phi_d * a_phi[1], phi_d * a_phi[2])
    # a_psipsi = (-cf cp, -cf sp, 0), a_psiphi = (sf sp, -sf cp, 0), a_phiphi = -a
    add_l = (psi_dd * a_psi[0] + phi_dd * a_phi[0] + q1 * (-cf * cp) + q2 * (sf * sp) - q3 * a_l[0],
             psi_dd * a_psi[1] + phi_dd * a_phi[1] + q1 * (-cf * sp) + q2 * (-sf * cp) - q3 * a_l[1],
             phi_dd * a_phi[2] - q3 * a_l[2])
    w_t, wd_t = _vec(c, 18), _vec(c, 21)
    a = _rotate(c, a_l)
    b = _rotate(c, ad_l)
    wa = _cross(w_t, a)
    ad = (b[0] + wa[0], b[1] + wa[1], b[2] + wa[2])
    r2 = _rotate(c, add_l)
    t1 = _cross(w_t, (b[0] + ad[0], b[1] + ad[1], b[2] + ad[2]))
    t2 = _cross(wd_t, a)
    add = (r2[0] + t1[0] + t2[0], r2[1] + t1[1] + t2[1], r2[2] + t1[2] + t2[2])
    return a, ad, add


@numba.njit(cache=True, inline="always")
def _rim_offset(n, a, ad, add, radius):
    """:func:`~hexapod_pin.motion.rim_fixed_point.rim_offset_components` of one entry."""
    na, nad, nadd = _dot(n, a), _dot(n, ad), _dot(n, add)
    u = (n[0] - na * a[0], n[1] - na * a[1], n[2] - na * a[2])
    ud = (-nad * a[0] - na * ad[0], -nad * a[1] - na * ad[1], -nad * a[2] - na * ad[2])
    udd = (-nadd * a[0] - 2.0 * nad * ad[0] - na * add[0], -nadd * a[1] - 2.0 * nad * ad[1] - na * add[1],
           -nadd * a[2] - 2.0 * nad * ad[2] - na * add[2])
    length = math.sqrt(_dot(u, u))
    inv = 0.0 if length < 1e-12 else 1.0 / length
    e = (u[0] * inv, u[1] * inv, u[2] * inv)
    eu, eudd = _dot(e, ud), _dot(e, udd)
    tr = (ud[0] - e[0] * eu, ud[1] - e[1] * eu, ud[2] - e[2] * eu)
    ed = (tr[0] * inv, tr[1] * inv, tr[2] * inv)
    edu = _dot(ed, ud)
    k = eu * inv * inv
    edd = ((-(ed[0] * eu + e[0] * edu) + (udd[0] - e[0] * eudd)) * inv - tr[0] * k,
           (-(ed[1] * eu + e[1] * edu) + (udd[1] - e[1] * eudd)) * inv - tr[1] * k,
           (-(ed[2] * eu + e[2] * edu) + (udd[2] - e[2] * eudd)) * inv - tr[2] * k)
    return ((radius * e[0], radius * e[1], radius * e[2]), (radius * ed[0], radius * ed[1], radius * ed[2]),
            (radius * edd[0], radius * edd[1], radius * edd[2]))


@numba.njit(cache=True, inline="always")
def _entry_map(c, g, e, legs, radius, offsets, rolling):
    """The per-entry part of the map at entry ``e``: the rim offsets o, o', o'' and the rolling velocity
    ``r = w x o - o'`` and its rate ``r' = w' x o + w x o' - o''`` written to ``offsets``, ``rolling``;
    returns the femur-joint-to-foot distance [m]."""
    d, v_l, a_l = _relative_motion(c, g, e)
    j = _leg_joints(legs, d, v_l, a_l)
    a, ad, add = _tibia_axis(c, j)
    o, od, odd = _rim_offset(_vec(c, 24), a, ad, add, radius)
    cp, sp, psi_d, phi_d, psi_dd, phi_dd = j[0], j[1], j[5], j[6], j[7], j[8]
    w_t, wd_t = _vec(c, 18), _vec(c, 21)
    w_rel = _rotate(c, (-phi_d * sp, phi_d * cp, psi_d))
    wd_rel = _rotate(c, (-phi_dd * sp - phi_d * psi_d * cp, phi_dd * cp - phi_d * psi_d * sp, psi_dd))
    tw = _cross(w_t, w_rel)
    w = (w_t[0] + w_rel[0], w_t[1] + w_rel[1], w_t[2] + w_rel[2])
    wd = (wd_t[0] + wd_rel[0] + tw[0], wd_t[1] + wd_rel[1] + tw[1], wd_t[2] + wd_rel[2] + tw[2])
    wo, wdo, wod = _cross(w, o), _cross(wd, o), _cross(w, od)
    for i in range(3):
        offsets[0, i, e], offsets[1, i, e], offsets[2, i, e] = o[i], od[i], odd[i]
        rolling[0, i, e] = wo[i] - od[i]
        rolling[1, i, e] = wdo[i] + wod[i] - odd[i]
    return j[2]


@numba.njit(cache=True, inline="always")
def _terrain_gradient(kind, terrain, x, y):
    if kind == PLANE:
        return terrain[1], terrain[2]
    if kind == STAIRCASE:
        return 0.0, 0.0
    s = terrain[1] * terrain[2] * math.cos(terrain[2] * (x * terrain[3] + y * terrain[4]))
    return s * terrain[3], s * terrain[4]


@numba.njit(cache=True, inline="always")
def _terrain_height(kind, terrain, x, y):
    """``h(x, y)`` [m]: plane (height, g_x, g_y), staircase (height, step height, start, breadth, steps),
    undulating (height, amplitude, wavenumber, u_x, u_y) (:class:`~hexapod_pin.terrain.Terrain`'s)."""
    if kind == PLANE:
        return terrain[0] + (x * terrain[1] + y * terrain[2])
    if kind == STAIRCASE:
        index = min(max(math.floor((y - terrain[2]) / terrain[3]) + 1.0, 0.0), terrain[4])
        return terrain[0] + terrain[1] * index
    return terrain[0] + terrain[1] * math.sin(terrain[2] * (x * terrain[3] + y * terrain[4]))


@numba.njit(cache=True, inline="always")
def _surface(kind, terrain, depth, xy, vxy, axy):
    """:func:`~hexapod_pin.motion.rim_fixed_point.surface_motion` of one point: z, z', z''."""
    gx, gy = _terrain_gradient(kind, terrain, xy[0], xy[1])
    nz = 1.0 / math.sqrt(gx * gx + gy * gy + 1.0)
    z = _terrain_height(kind, terrain, xy[0], xy[1]) - depth / nz
    zd = gx * vxy[0] + gy * vxy[1]
    zdd = gx * axy[0] + gy * axy[1]
    if kind == UNDULATING:  # the Hessian by central differences of the gradient (zero on the others)
        h = _HESSIAN_STEP
        px, py = _terrain_gradient(kind, terrain, xy[0] + h, xy[1])
        mx, my = _terrain_gradient(kind, terrain, xy[0] - h, xy[1])
        qx, qy = _terrain_gradient(kind, terrain, xy[0], xy[1] + h)
        rx, ry = _terrain_gradient(kind, terrain, xy[0], xy[1] - h)
        hx = (px - mx) / (2.0 * h) * vxy[0] + (qx - rx) / (2.0 * h) * vxy[1]
        hy = (py - my) / (2.0 * h) * vxy[0] + (qy - ry) / (2.0 * h) * vxy[1]
        zdd += vxy[0] * hx + vxy[1] * hy
    return z, zd, zdd


@numba.njit(cache=True, inline="always")
def _contact_at(e, nominal, rolling, offsets, step, first, lead, kind, terrain, depth, rolled, contact, image):
    """The contact point H (3 levels, 3) of entry ``e``: the nominal contact point moved by the rolled
    distance (Hermite rule along its run from the touchdown instant, ``rolled`` (2, E) holding the
    earlier entries' and written at ``e``) and the rolling velocity, on the surface; the map's image
    ``H + o`` written to ``image``."""
    for i in range(2):
        r, rd = rolling[0, i, e], rolling[1, i, e]
        if first[e] == e:
            rolled[i, e] = r * lead[e] - 0.5 * rd * (lead[e] * lead[e])
        else:
            h = step[e - 1]
            rolled[i, e] = rolled[i, e - 1] + (0.5 * h * (rolling[0, i, e - 1] + r)
                                               + (h * h / 12.0) * (rolling[1, i, e - 1] - rd))
    xy = (nominal[0, 0, e] + rolled[0, e], nominal[0, 1, e] + rolled[1, e])
    vxy = (nominal[1, 0, e] + rolling[0, 0, e], nominal[1, 1, e] + rolling[0, 1, e])
    axy = (nominal[2, 0, e] + rolling[1, 0, e], nominal[2, 1, e] + rolling[1, 1, e])
    z = _surface(kind, terrain, depth, xy, vxy, axy)
    for level, (px, py) in enumerate((xy, vxy, axy)):
        contact[level, 0, e], contact[level, 1, e], contact[level, 2, e] = px, py, z[level]
        for i in range(3):
            image[level, i, e] = contact[level, i, e] + offsets[level, i, e]


@numba.njit(cache=True)
def symmetric_eigen(gram):
    """Eigenvalues (m,) and eigenvectors (columns, (m, m)) of a small symmetric matrix, cyclic Jacobi."""
    m = gram.shape[0]
    a, v = gram.copy(), np.eye(m)
    scale = math.sqrt(np.sum(gram * gram))
    for _ in range(60):
        rotated = False
        for p in range(m):
            for q in range(p + 1, m):
                apq = a[p, q]
                if abs(apq) <= 1e-300 or abs(apq) <= 1e-18 * scale:
                    continue
                rotated = True
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                cs = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * cs
                for k in range(m):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p], a[k, q] = cs * akp - sn * akq, sn * akp + cs * akq
                for k in range(m):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k], a[q, k] = cs * apk - sn * aqk, sn * apk + cs * aqk
                for k in range(m):
                    vkp, vkq = v[k, p], v[k, q]
                    v[k, p], v[k, q] = cs * vkp - sn * vkq, sn * vkp + cs * vkq
        if not rotated:
            break
    return np.diag(a).copy(), v


@numba.njit(cache=True)
def pseudo_solve(gram, rhs):
    """``pinv(gram) rhs`` for a small symmetric ``gram``: eigenvalues below :data:`_RCOND` times the largest
    (in magnitude) dropped (:func:`~hexapod_pin.motion.anderson._pseudo_solve`)."""
    w, v = symmetric_eigen(gram)
    largest = np.max(np.abs(w)) if w.size else 0.0
    out = np.zeros(rhs.size)
    for k in range(w.size):
        if abs(w[k]) > _RCOND * largest:
            coefficient = 0.0
            for i in range(rhs.size):
                coefficient += v[i, k] * rhs[i]
            coefficient /= w[k]
            for i in range(rhs.size):
                out[i] += coefficient * v[i, k]
    return out


@numba.njit(cache=True, inline="always")
def _sum_products(x, y):
    """``sum(x * y)`` over two (3, 3, E) arrays."""
    total = 0.0
    for level in range(3):
        for i in range(3):
            for e in range(x.shape[2]):
                total += x[level, i, e] * y[level, i, e]
    return total


@numba.njit(cache=True)
def _anderson(g, image, scale, d_f, d_g, last, count):
    """The next iterate into ``g`` (:class:`~hexapod_pin.motion.anderson.Anderson` in units of the
    tolerances ``scale`` (3,)): ``last`` (2, 3, 3, E) the previous residual and image (scaled), ``count``
    the differences stored so far (-1 before the first call); returns the new count."""
    depth, size = d_f.shape[0], g.shape[2]
    row = count % depth if depth > 0 else 0
    store = count >= 0 and depth > 0
    for level in range(3):
        inv = 1.0 / scale[level]
        for i in range(3):
            for e in range(size):
                y = image[level, i, e] * inv
                res = y - g[level, i, e] * inv
                if store:
                    d_f[row, level, i, e] = res - last[0, level, i, e]
                    d_g[row, level, i, e] = y - last[1, level, i, e]
                last[0, level, i, e], last[1, level, i, e] = res, y
    if not store:
        g[...] = image
        return 0
    count += 1
    m = min(count, depth)
    gram, rhs = np.empty((m, m)), np.empty(m)
    for a in range(m):
        for b in range(a, m):
            gram[a, b] = _sum_products(d_f[a], d_f[b])
            gram[b, a] = gram[a, b]
        rhs[a] = _sum_products(d_f[a], last[0])
    gamma = pseudo_solve(gram, rhs)
    for level in range(3):
        for i in range(3):
            for e in range(size):
                out = last[1, level, i, e]
                for a in range(m):
                    out -= gamma[a] * d_g[a, level, i, e]
                g[level, i, e] = out * scale[level]
    return count


class _Problem(NamedTuple):
    """The fixed point's data (:func:`fixed_point`'s arguments) and its work arrays."""

    constants: np.ndarray
    nominal: np.ndarray
    step: np.ndarray
    first: np.ndarray
    lead: np.ndarray
    legs: np.ndarray
    radius: float
    depth: float
    kind: int
    terrain: np.ndarray
    tolerance: np.ndarray
    offsets: np.ndarray
    rolling: np.ndarray
    rolled: np.ndarray
    image: np.ndarray
    contact: np.ndarray
    dist: np.ndarray


@numba.njit(cache=True, inline="always")
def _out_of_reach(p, e):
    return (p.dist[e] - p.legs[4] > 1e-12) or (p.legs[3] - p.dist[e] > 1e-12)


@numba.njit(cache=True, inline="always")
def _map_at(p, g, e):
    """The map's image of entry ``e`` (the earlier entries of its run already mapped); False if out of reach."""
    p.dist[e] = _entry_map(p.constants[e], g, e, p.legs, p.radius, p.offsets, p.rolling)
    if _out_of_reach(p, e):
        return False
    _contact_at(e, p.nominal, p.rolling, p.offsets, p.step, p.first, p.lead, p.kind, p.terrain, p.depth, p.rolled,
                p.contact, p.image)
    return True


@numba.njit(cache=True)
def _whole_pass(p, g, change):
    """The map's image of every entry (Jacobi: all at the iterate ``g``) and the largest change per level;
    False if an entry is out of reach (all entries' distances computed first, as the numpy passes do)."""
    size = g.shape[2]
    out = False
    for e in range(size):
        p.dist[e] = _entry_map(p.constants[e], g, e, p.legs, p.radius, p.offsets, p.rolling)
        out |= _out_of_reach(p, e)
    if out:
        return False
    for e in range(size):
        _contact_at(e, p.nominal, p.rolling, p.offsets, p.step, p.first, p.lead, p.kind, p.terrain, p.depth,
                    p.rolled, p.contact, p.image)
    for level in range(3):
        change[level] = 0.0
        for i in range(3):
            for e in range(size):
                change[level] = max(change[level], abs(p.image[level, i, e] - g[level, i, e]))
    return True


@numba.njit(cache=True, inline="always")
def _extrapolate(p, g, e):
    """The start of entry ``e`` from the previous entries of its run: the Taylor step from the previous one,
    with the jerk of the last two's accelerations where there are two (else the acceleration held)."""
    h = p.step[e - 1]
    two = p.first[e] < e - 1 and p.step[e - 2] > 0.0
    for i in range(3):
        a = g[2, i, e - 1]
        j = (a - g[2, i, e - 2]) / p.step[e - 2] if two else 0.0
        g[0, i, e] = g[0, i, e - 1] + h * (g[1, i, e - 1] + h * (0.5 * a + h * j / 6.0))
        g[1, i, e] = g[1, i, e - 1] + h * (a + 0.5 * h * j)
        g[2, i, e] = a + h * j


@numba.njit(cache=True)
def _solve_entry(p, g, e, max_iterations, work):
    """Iterate entry ``e`` alone (the earlier entries of its run final) from ``g[..., e]`` until it changes
    by less than :data:`_LOCAL_FRACTION` of the tolerances, in their units, each step extrapolated along
    the last residual difference (Anderson with one difference: the secant step, which removes the local
    map's one slow mode); ``work`` (5, 9) scratch; returns the entry maps evaluated, -1 if out of reach."""
    x, y, d_f, last = work[0], work[1], work[2], work[3]
    for evaluations in range(1, max_iterations + 1):
        if not _map_at(p, g, e):
            return -1
        done = True
        ff, fr = 0.0, 0.0
        for level in range(3):
            inv = 1.0 / p.tolerance[level]
            for i in range(3):
                k = 3 * level + i
                x[k], y[k] = g[level, i, e] * inv, p.image[level, i, e] * inv
                res = y[k] - x[k]
                done &= abs(res) <= _LOCAL_FRACTION
                d_f[k] = res - last[k]
                last[k] = res
                ff += d_f[k] * d_f[k]
                fr += d_f[k] * res
        if done:
            g[:, :, e] = p.image[:, :, e]
            return evaluations
        # x_next = y - gamma (y - y_prev), gamma = (dF . f) / (dF . dF); y - y_prev = dF + (x - x_prev)
        gamma = fr / ff if evaluations > 1 and ff > 0.0 else 0.0
        for level in range(3):
            for i in range(3):
                k = 3 * level + i
                step = y[k] - gamma * (d_f[k] + x[k] - work[4, k]) if evaluations > 1 else y[k]
                work[4, k] = x[k]
                g[level, i, e] = step * p.tolerance[level]
    return max_iterations


@numba.njit(cache=True)
def _sweep(p, g, max_iterations):
    """Forward substitution along the runs: the map of an entry depends on its own pad centre and, through
    the rolled distance, on the earlier entries of its run only, so iterating each entry alone to its
    fixed point in run order (the earlier ones final) solves the whole, with no run coupling left in the
    local map (:func:`_solve_entry`, to a small part of the tolerances, so that what a run carries on,
    the rolled distance, stays well inside them). ``g`` holds the first whole pass's image: an entry starts
    from the Taylor step of the previous one (:func:`_extrapolate`), or from that image where this lands on
    the other side of a nearly flat pad (the rim offset reversed against the first pass's: the whole-array
    iteration's branch). Returns the entry maps evaluated, -1 if out of reach."""
    evaluations = 0
    work = np.zeros((5, 9))
    first_image, first_offset = g.copy(), p.offsets[0].copy()
    for e in range(g.shape[2]):
        if p.first[e] != e:
            _extrapolate(p, g, e)
        done = _solve_entry(p, g, e, max_iterations, work)
        if done < 0:
            return -1
        evaluations += done
        o = p.offsets[0]
        if p.first[e] != e and o[0, e] * first_offset[0, e] + o[1, e] * first_offset[1, e] \
                + o[2, e] * first_offset[2, e] < 0.0:
            g[:, :, e] = first_image[:, :, e]
            done = _solve_entry(p, g, e, max_iterations, work)
            if done < 0:
                return -1
            evaluations += done
    return evaluations


@numba.njit(cache=True)
def fixed_point(g, constants, nominal, step, first, lead, legs, radius, depth, kind, terrain, tolerance,
                max_iterations, anderson_depth, image, contact, dist, change):
    """Iterate the pad centres ``g`` (3 levels, 3, E; overwritten) to the map's fixed point: returns
    (status, entry maps evaluated); ``image`` and ``contact`` (3, 3, E) the last image and contact points H,
    ``dist`` (E,) the last iterate's femur-joint-to-foot distances, ``change`` (3,) the last changes. ``legs`` holds
    (l1, l2, l3, min reach, max reach) [m]; status :data:`OUT_OF_REACH` when an iterate leaves the reach by
    more than 1e-12 m (:func:`~hexapod_pin.kinematics._check_reach`'s margin). A whole pass at the start,
    then the forward substitution along the runs (:func:`_sweep`), then whole passes, Anderson-accelerated,
    until one changes the iterate by no more than the tolerances (the numpy passes' test)."""
    size = g.shape[2]
    p = _Problem(constants, nominal, step, first, lead, legs, radius, depth, kind, terrain, tolerance,
                 np.empty((3, 3, size)), np.empty((2, 3, size)), np.empty((2, size)), image, contact, dist)
    d_f, d_g = np.empty((anderson_depth, 3, 3, size)), np.empty((anderson_depth, 3, 3, size))
    last = np.empty((2, 3, 3, size))
    count, evaluations = -1, 0
    for iteration in range(max_iterations):
        evaluations += size
        if not _whole_pass(p, g, change):
            return OUT_OF_REACH, evaluations
        done = True
        for level in range(3):
            done &= change[level] <= tolerance[level]
        if done:
            return CONVERGED, evaluations
        if iteration == 0:
            g[...] = image
            swept = _sweep(p, g, max_iterations)
            if swept < 0:
                return OUT_OF_REACH, evaluations
            evaluations += swept
        else:
            count = _anderson(g, image, tolerance, d_f, d_g, last, count)
    return NOT_CONVERGED, evaluations
