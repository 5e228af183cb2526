"""The pad-rim contact's fixed point on the support entries alone (:mod:`hexapod_pin.motion.pad_contact`).

The pad centre G of a leg in support is the fixed point of ``G -> H(w) + R e(a(IK(G)))``: the tibia
axis ``a`` and angular velocity ``w`` of the leg's IK at G, the rim offset ``R e`` and the contact
point H moved by the rolled distance. The map of one entry (sample k, leg i) depends only on that
leg's IK at sample k given the trunk motion, and the rolled distance integrates only within one
support run, so the unknowns are the support entries alone: swing entries never change. They are
gathered once (:class:`SupportEntries`, in run order, every per-entry constant of the trunk and
the legs with them) and the map is evaluated on blocks of :data:`_BLOCK` entries whose ~150
temporaries stay in the cache, every vector held by components (3, m), so no pass builds or reads
a strided (N, n, 3) array. The iteration is the same as over the whole arrays: positions,
velocities and accelerations together, Anderson-accelerated (:class:`~hexapod_pin.motion.anderson.
Anderson`) in units of the tolerances, until they change by less than 1e-12 m, 1e-10 m/s and
1e-8 m/s^2 (``tests/pad_contact_reference.py`` keeps the whole-array iteration; the two agree to
the tolerances). The legs' reach is checked on every iterate's support entries, with
:func:`~hexapod_pin.kinematics.solve_legs`' error; the joint limits and the swing entries are checked
by the plan's IK of the final foot targets.
"""

from __future__ import annotations

import math
from typing import NamedTuple, NoReturn

import numpy as np

from hexapod_pin.errors import KinematicsError
from hexapod_pin.kinematics import LegGeometry, _check_reach, leg_joints, tibia_axis_components
from hexapod_pin.motion.anderson import Anderson
from hexapod_pin.terrain import (
    BankingTerrain,
    FlatTerrain,
    PlaneTerrain,
    SlopeTerrain,
    StaircaseTerrain,
    Terrain,
    UndulatingTerrain,
)
from hexapod_pin.trajectory import TrunkState

TOLERANCE = (1e-12, 1e-10, 1e-8)  # [m, m/s, m/s^2] fixed-point convergence of G, G', G''
MAX_ITERATIONS = 100
ANDERSON_DEPTH = 3  # residuals kept by the fixed point's Anderson acceleration
_HESSIAN_STEP = 1e-5  # [m] central differences of the terrain gradient
_BLOCK = 4096  # support entries per block of the elementwise map (its temporaries stay in the cache)
_COARSE_STEP = 0.02  # [s] the grid of the nested iteration's coarse fixed point (:func:`_coarse_start`)


def dot3(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``x . y`` of vectors held by components, (3, ...) -> (...)."""
    return np.einsum("i...,i...->...", x, y)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of vectors held by components, (3, ...)."""
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a[1] * b[2], a[2] * b[1], out=out[0])
    np.subtract(a[2] * b[0], a[0] * b[2], out=out[1])
    np.subtract(a[0] * b[1], a[1] * b[0], out=out[2])
    return out


def _rotate(rotation: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R v`` for rotations (3, 3, m) and vectors (3, m) held by components."""
    return rotation[:, 0] * v[0] + rotation[:, 1] * v[1] + rotation[:, 2] * v[2]


def _rotate_back(rotation: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R^T v`` for rotations (3, 3, m) and vectors (3, m) held by components."""
    return rotation[0] * v[0] + rotation[1] * v[1] + rotation[2] * v[2]


def rim_offset_components(a: np.ndarray, ad: np.ndarray, add: np.ndarray, n: np.ndarray,
                          radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``G - H = R e`` and its two time derivatives (3, ...) for pad axes ``a`` (unit) with their
    derivatives over terrain normals ``n`` (constant), all held by components:
    ``e = u / |u|``, ``u = n - (n.a) a`` (zero where the pad is flat on the terrain, ``|u| < 1e-12``)."""
    na, nad, nadd = dot3(n, a), dot3(n, ad), dot3(n, add)
    u = n - na * a
    ud = -nad * a - na * ad
    udd = -nadd * a - 2.0 * nad * ad - na * add
    length = np.sqrt(dot3(u, u))
    flat = length < 1e-12
    inv = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, length))
    e = u * inv
    eu = dot3(e, ud)
    transverse = ud - e * eu
    ed = transverse * inv
    p_udd = udd - e * dot3(e, udd)
    pdot_ud = -(ed * eu + e * dot3(ed, ud))
    edd = (pdot_ud + p_udd) * inv - transverse * (eu * inv * inv)
    return radius * e, radius * ed, radius * edd


def surface_motion(terrain: Terrain, xy: np.ndarray, vxy: np.ndarray, axy: np.ndarray,
                   depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (..., 3) [m] on the terrain at ``xy`` (..., 2), at depth p along the normal's vertical
    (``z = h - p / n_z``), with the velocities and accelerations of the surface followed at ``vxy``,
    ``axy`` (the height's Hessian by central differences of the analytic gradient)."""
    grad = terrain.gradient(xy)
    z = terrain.height(xy) - depth / terrain.normal(xy)[..., 2]
    zd = (grad * vxy).sum(axis=-1)
    if isinstance(terrain, (PlaneTerrain, StaircaseTerrain)):  # piecewise planar: the Hessian is zero
        return (np.concatenate([xy, z[..., None]], -1), np.concatenate([vxy, zd[..., None]], -1),
                np.concatenate([axy, (grad * axy).sum(axis=-1)[..., None]], -1))
    d = _HESSIAN_STEP
    gx = (terrain.gradient(xy + [d, 0.0]) - terrain.gradient(xy - [d, 0.0])) / (2.0 * d)
    gy = (terrain.gradient(xy + [0.0, d]) - terrain.gradient(xy - [0.0, d])) / (2.0 * d)
    hessian_v = gx * vxy[..., :1] + gy * vxy[..., 1:]
    zdd = (grad * axy).sum(axis=-1) + (vxy * hessian_v).sum(axis=-1)
    return (np.concatenate([xy, z[..., None]], -1), np.concatenate([vxy, zd[..., None]], -1),
            np.concatenate([axy, zdd[..., None]], -1))


class SupportEntries(NamedTuple):
    """The support entries (sample ``k``, leg ``i``) (E,) in run order (leg by leg, each support run
    in time order), with the Hermite rule's data: ``step`` (E,) [s] the time to the run's next
    entry (0 at a run's last), ``first`` (E,) the index of the run's first entry, ``lead`` (E,) [s]
    from the run's touchdown instant to its first sample (at first entries, else 0)."""

    sample: np.ndarray
    leg: np.ndarray
    step: np.ndarray
    first: np.ndarray
    lead: np.ndarray

    @property
    def size(self) -> int:
        return int(self.sample.size)


def support_runs(support: np.ndarray) -> list[tuple[int, int, int]]:
    """(leg, first, end) of every support run of every leg (samples first..end-1)."""
    runs: list[tuple[int, int, int]] = []
    for leg in range(support.shape[1]):
        edges = np.diff(np.concatenate([[0], support[:, leg].astype(int), [0]]))
        runs.extend((leg, int(a), int(b)) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))
    return runs


def support_entries(support: np.ndarray, time: np.ndarray,
                    touchdown_times: dict[tuple[int, int], float]) -> SupportEntries:
    """The :class:`SupportEntries` of the support mask (N, n); ``touchdown_times`` by (leg, first
    sample) (a run without one starts at its first sample)."""
    parts: list[tuple[np.ndarray, ...]] = []
    count = 0
    for i, a, b in support_runs(support):
        samples = np.arange(a, b)
        step = np.zeros(b - a)
        step[:-1] = np.diff(time[a:b])
        lead = np.zeros(b - a)
        lead[0] = time[a] - touchdown_times.get((i, a), float(time[a]))
        parts.append((samples, np.full(b - a, i), step, np.full(b - a, count), lead))
        count += b - a
    if not parts:
        empty = np.zeros(0, dtype=int)
        return SupportEntries(empty, empty, np.zeros(0), empty, np.zeros(0))
    sample, leg, step, first, lead = (np.concatenate(x) for x in zip(*parts))
    return SupportEntries(sample, leg, step, first, lead)


def hermite_rolled(r: np.ndarray, rd: np.ndarray, entries: SupportEntries) -> np.ndarray:
    """``D(t) = int r dt`` (3, E) [m] from each support run's touchdown instant, for the rolling
    velocity ``r`` and its rate ``rd`` (3, E) on the entries, by the Hermite (Euler-Maclaurin) rule
    ``h/2 (r_k + r_k+1) + h^2/12 (r'_k - r'_k+1)`` (error O(h^5)), the run's start a second-order
    Taylor step back to the touchdown."""
    h, lead = entries.step, entries.lead
    steps = 0.5 * h[:-1] * (r[:, :-1] + r[:, 1:]) + (h[:-1] * h[:-1] / 12.0) * (rd[:, :-1] - rd[:, 1:])
    total = np.zeros_like(r)
    np.cumsum(steps, axis=1, out=total[:, 1:])
    start = r * lead - 0.5 * rd * (lead * lead)  # nonzero at the runs' first entries only
    return total - total[:, entries.first] + start[:, entries.first]


class _Constants(NamedTuple):
    """Per-entry constants (components first, (3, E) or (3, 3, E)): the trunk's rotation A^{G0 L0},
    position, velocity, acceleration, angular velocity and acceleration in G0 and the angular rates
    in L0; the leg's mount in L0; the terrain normal at the nominal foot."""

    rotation: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    omega_local: np.ndarray
    omega_dot_local: np.ndarray
    mount: np.ndarray
    normal: np.ndarray

    def block(self, part: slice) -> _Constants:
        return _Constants(*(x[..., part] for x in self))


def _constants(geometry: LegGeometry, trunk: TrunkState, entries: SupportEntries, normal: np.ndarray) -> _Constants:
    k, leg = entries.sample, entries.leg
    rotation = np.ascontiguousarray(np.moveaxis(trunk.rotation[k], 0, -1))

    def vectors(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x.T)

    omega, omega_dot = vectors(trunk.angular_velocity[k]), vectors(trunk.angular_acceleration[k])
    return _Constants(rotation, vectors(trunk.position[k]), vectors(trunk.velocity[k]),
                      vectors(trunk.acceleration[k]), omega, omega_dot, _rotate_back(rotation, omega),
                      _rotate_back(rotation, omega_dot), vectors(geometry.mount_in_trunk[leg]),
                      vectors(normal[k, leg]))


def _block_map(geometry: LegGeometry, radius: float, c: _Constants, g: np.ndarray, offsets: np.ndarray,
               rolling: np.ndarray) -> np.ndarray:
    """The per-entry part of the map at the pad centres ``g`` (3 levels, 3, m) [m, m/s, m/s^2], written
    to ``offsets`` (the rim offsets o, o', o'', (3, 3, m)) and ``rolling`` (the rolling velocity r and
    its rate, (2, 3, m)); returns the femur-joint-to-foot distances (m,) [m]. The foot motion relative
    to the trunk in L0 (:func:`~hexapod_pin.kinematics.relative_foot_motion`), the leg IK
    (:func:`~hexapod_pin.kinematics.leg_joints`), the tibia axis and angular velocity w in G0, the rim
    offsets o and the rolling velocity ``r = w x o - o'``, ``r' = w' x o + w x o' - o''``
    (:mod:`~hexapod_pin.motion.pad_contact`)."""
    rot, w_l, wd_l = c.rotation, c.omega_local, c.omega_dot_local
    p_l = _rotate_back(rot, g[0] - c.position)
    w_p = cross3(w_l, p_l)
    v_l = _rotate_back(rot, g[1] - c.velocity) - w_p
    # - w x (w x p) - 2 w x v - w' x p
    a_l = _rotate_back(rot, g[2] - c.acceleration) - cross3(w_l, w_p + 2.0 * v_l) - cross3(wd_l, p_l)
    j = leg_joints(geometry, p_l - c.mount, v_l, a_l)
    psi_d, psi_dd = j.theta_dot, j.theta_ddot
    phi_d, phi_dd = j.phi2_dot + j.phi3_dot, j.phi2_ddot + j.phi3_ddot
    axis_l, axis_d_l, axis_dd_l = tibia_axis_components(j.c23, j.s23, j.cos_psi, j.sin_psi, psi_d, phi_d,
                                                        psi_dd, phi_dd)
    w_t, wd_t = c.omega, c.omega_dot
    a = _rotate(rot, axis_l)
    b = _rotate(rot, axis_d_l)
    ad = b + cross3(w_t, a)
    add = _rotate(rot, axis_dd_l) + cross3(w_t, b + ad) + cross3(wd_t, a)
    o, od, odd = offsets[0], offsets[1], offsets[2]
    o[...], od[...], odd[...] = rim_offset_components(a, ad, add, c.normal, radius)
    # the tibia's angular velocity: psi' e_z + phi' u_perp (u_perp = (-sin psi, cos psi, 0)) plus the trunk's
    cp, sp = j.cos_psi, j.sin_psi
    w_rel = _rotate(rot, np.stack([-phi_d * sp, phi_d * cp, psi_d]))
    wd_rel_l = np.stack([-phi_dd * sp - phi_d * psi_d * cp, phi_dd * cp - phi_d * psi_d * sp, psi_dd])
    w = w_t + w_rel
    wd = wd_t + _rotate(rot, wd_rel_l) + cross3(w_t, w_rel)
    np.subtract(cross3(w, o), od, out=rolling[0])
    np.subtract(cross3(wd, o) + cross3(w, od), odd, out=rolling[1])
    return j.dist


def _check_reach_of(geometry: LegGeometry, entries: SupportEntries, dist: np.ndarray, shape: tuple[int, int],
                    time: np.ndarray) -> None:
    """:func:`~hexapod_pin.kinematics.solve_legs`' reach error for the support entries (E,)."""
    if np.all((dist <= geometry.max_reach + 1e-12) & (dist >= geometry.min_reach - 1e-12)):
        return
    full = np.full(shape, 0.5 * (geometry.max_reach + geometry.min_reach))
    full[entries.sample, entries.leg] = dist
    _check_reach(geometry, full, time)


class RimProblem(NamedTuple):
    """One pad-rim fixed point: the legs, the pad radius R and the law's depth p [m], the terrain,
    the trunk motion, the nominal feet (position, velocity, acceleration (N, n, 3) in G0), their
    contact points' terrain normals (N, n, 3), the support entries and the time grid (N,) [s]."""

    geometry: LegGeometry
    radius: float
    depth: float
    terrain: Terrain
    trunk: TrunkState
    feet: tuple[np.ndarray, np.ndarray, np.ndarray]
    normal: np.ndarray
    entries: SupportEntries
    time: np.ndarray


def _image(problem: RimProblem, c: _Constants, nominal: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The map's image of the pad centres ``g`` (3, 3, E) and the contact points H (3, 3, E)."""
    entries = problem.entries
    offsets, rolling = np.empty_like(g), np.empty((2, *g.shape[1:]))
    dist = np.empty(entries.size)
    for start in range(0, entries.size, _BLOCK):
        part = slice(start, start + _BLOCK)
        dist[part] = _block_map(problem.geometry, problem.radius, c.block(part), g[..., part], offsets[..., part],
                                rolling[..., part])
    _check_reach_of(problem.geometry, entries, dist, problem.normal.shape[:2], problem.time)
    rolled = hermite_rolled(rolling[0], rolling[1], entries)
    xy, vxy, axy = ((base[:2] + change[:2]).T for base, change in zip(nominal, (rolled, rolling[0], rolling[1])))
    h = np.stack([x.T for x in surface_motion(problem.terrain, xy, vxy, axy, problem.depth)])
    return h + offsets, h


def coarse_entries(entries: SupportEntries, time: np.ndarray, every: int) -> tuple[SupportEntries, np.ndarray]:
    """Every ``every``-th entry of each support run and the run's last (E_c,), with their indices among
    ``entries``: the same runs, touchdowns and Hermite rule on a coarser grid."""
    offset = np.arange(entries.size) - entries.first
    index = np.flatnonzero((offset % every == 0) | (entries.step == 0.0))
    t = time[entries.sample[index]]
    same_run = entries.first[index[1:]] == entries.first[index[:-1]]
    step = np.zeros(index.size)
    step[:-1] = np.where(same_run, np.diff(t), 0.0)
    first = np.searchsorted(index, entries.first[index])
    return SupportEntries(entries.sample[index], entries.leg[index], step, first, entries.lead[index]), index


def interpolated(coarse: np.ndarray, index: np.ndarray, entries: SupportEntries, time: np.ndarray) -> np.ndarray:
    """Pad centres (3, 3, E) on all ``entries`` from their values on the coarse entries ``index``
    (:func:`coarse_entries`): between consecutive coarse entries of a run, the quintic Hermite
    interpolant of (G, G', G'') at both ends and its two derivatives (error O(span^6 G^(6)))."""
    size = entries.size
    left = np.clip(np.searchsorted(index, np.arange(size), side="right") - 1, 0, index.size - 1)
    right = np.minimum(left + 1, index.size - 1)
    t0, t1 = time[entries.sample[index[left]]], time[entries.sample[index[right]]]
    span = np.where(index[left] == np.arange(size), 0.0, t1 - t0)  # 0 on the coarse entries
    u = np.divide(time[entries.sample] - t0, span, out=np.zeros(size), where=span > 0.0)
    p0, v0, a0 = (coarse[i][..., left] for i in range(3))
    p1, v1, a1 = (coarse[i][..., right] for i in range(3))
    h, h2 = span, span * span
    big_p = p1 - p0 - h * v0 - 0.5 * h2 * a0
    big_v = h * (v1 - v0) - h2 * a0
    big_a = h2 * (a1 - a0)
    c3 = 10.0 * big_p - 4.0 * big_v + 0.5 * big_a
    c4 = -15.0 * big_p + 7.0 * big_v - big_a
    c5 = 6.0 * big_p - 3.0 * big_v + 0.5 * big_a
    safe = np.where(span > 0.0, span, 1.0)
    out = np.empty((3, 3, size))
    out[0] = p0 + u * (h * v0 + u * (0.5 * h2 * a0 + u * (c3 + u * (c4 + u * c5))))
    out[1] = v0 + u * (h2 * a0 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5))) / safe
    out[2] = a0 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5)) / (safe * safe)
    return out


def _coarse_start(problem: RimProblem, start: np.ndarray, compiled: bool = True) -> np.ndarray:
    """The start interpolated from the fixed point on every ``_COARSE_STEP`` of the runs (nested
    iteration: the coarse grid's fixed point differs from the fine one by the Hermite rule's error,
    O(h^4) over a run, and the quintic interpolation's, so the fine iteration starts that close), or
    ``start`` on coarse grids."""
    entries = problem.entries
    steps = entries.step[entries.step > 0.0]
    every = int(_COARSE_STEP / float(np.median(steps))) if steps.size else 1
    if every < 2 or entries.size <= _BLOCK:
        return start
    coarse, index = coarse_entries(entries, problem.time, every)
    centres, _ = solve_pad_centres(problem._replace(entries=coarse), start[..., index], compiled=compiled)
    return interpolated(centres, index, entries, problem.time)


def kernel_terrain(terrain: Terrain) -> tuple[int, np.ndarray] | None:
    """The compiled kernel's terrain (:mod:`~hexapod_pin.motion.rim_kernel`): its kind and parameters for
    the analytic terrains (planes, the staircase, the undulating waves), None for the others (height
    maps: the numpy passes of :func:`solve_pad_centres`)."""
    kind = type(terrain)
    config = terrain.config
    if kind in (PlaneTerrain, FlatTerrain, SlopeTerrain, BankingTerrain):
        grad = terrain.gradient(np.zeros(2))
        return 0, np.array([config.height, grad[0], grad[1]])
    if kind is StaircaseTerrain:
        return 1, np.array([config.height, config.step_height, config.start, config.step_breadth,
                            float(config.n_steps)])
    if isinstance(terrain, UndulatingTerrain) and kind is UndulatingTerrain:
        u = terrain._u
        return 2, np.array([config.height, config.amplitude, terrain._k, u[0], u[1]])
    return None


def _packed_constants(geometry: LegGeometry, trunk: TrunkState, entries: SupportEntries,
                      normal: np.ndarray) -> np.ndarray:
    """The kernel's per-entry constants (E, 36) (:data:`~hexapod_pin.motion.rim_kernel.CONSTANT_ROWS`): what
    :class:`_Constants` holds, one row per entry, the rotation row-major."""
    k, leg = entries.sample, entries.leg
    rotation = trunk.rotation[k]
    omega, omega_dot = trunk.angular_velocity[k], trunk.angular_acceleration[k]
    local = np.matmul(np.stack([omega, omega_dot], axis=1), rotation)  # rows R^T w: (E, 2, 3)
    return np.concatenate([rotation.reshape(-1, 9), trunk.position[k], trunk.velocity[k], trunk.acceleration[k],
                           omega, omega_dot, normal[k, leg], local[:, 0], local[:, 1],
                           geometry.mount_in_trunk[leg]], axis=1)


def _require_finite(name: str, x: np.ndarray) -> None:
    if not np.all(np.isfinite(x)):
        raise KinematicsError(f"pad-rim contact: non-finite {name} on the support entries")


def _solve_compiled(problem: RimProblem, terrain: tuple[int, np.ndarray], nominal: np.ndarray,
                    g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`solve_pad_centres`' iteration in the compiled kernel (inputs checked here, errors raised
    here from its status)."""
    from hexapod_pin.motion import rim_kernel

    entries, geometry = problem.entries, problem.geometry
    constants = _packed_constants(geometry, problem.trunk, entries, problem.normal)
    size = entries.size
    for name, x in (("trunk motion or terrain normal", constants), ("nominal feet", nominal),
                    ("pad-centre start", g)):
        _require_finite(name, x)
    if g.shape != (3, 3, size) or nominal.shape != (3, 3, size) or constants.shape != (size, 36):
        raise KinematicsError(f"pad-rim contact: inconsistent support-entry arrays {g.shape}, {nominal.shape}")
    legs = np.array([geometry.coxa_length, geometry.femur_length, geometry.tibia_length, geometry.min_reach,
                     geometry.max_reach])
    iterate = np.array(g, dtype=float, order="C")
    image, h, dist, change = np.empty_like(iterate), np.empty_like(iterate), np.empty(size), np.zeros(3)
    status, _ = rim_kernel.fixed_point(
        iterate, constants, np.ascontiguousarray(nominal), np.ascontiguousarray(entries.step, dtype=float),
        np.ascontiguousarray(entries.first, dtype=np.int64), np.ascontiguousarray(entries.lead, dtype=float),
        legs, float(problem.radius), float(problem.depth), terrain[0], terrain[1], np.array(TOLERANCE),
        MAX_ITERATIONS, ANDERSON_DEPTH, image, h, dist, change)
    if status == rim_kernel.OUT_OF_REACH:
        _check_reach_of(geometry, entries, dist, problem.normal.shape[:2], problem.time)
        raise KinematicsError("pad-rim contact: an iterate of the pad centres left the legs' reach")
    if status != rim_kernel.CONVERGED:
        _raise_not_converged([float(x) for x in change])
    return image, h


def _raise_not_converged(change: list[float]) -> NoReturn:
    raise KinematicsError(f"pad-rim contact: the pad-centre fixed point did not converge in {MAX_ITERATIONS} "
                          f"iterations (last changes {change[0]:.3g} m, {change[1]:.3g} m/s, {change[2]:.3g} m/s^2)")


def solve_pad_centres(problem: RimProblem, start: np.ndarray, *,
                      compiled: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The pad centres G, G', G'' (3 levels, 3, E) on the support entries, iterated from ``start``
    (3, 3, E), and the contact points H, H', H'' there; KinematicsError if the iteration does not converge
    in :data:`MAX_ITERATIONS` (or an iterate leaves the legs' reach). On the analytic terrains
    (:func:`kernel_terrain`) and with ``compiled`` the compiled kernel solves it
    (:mod:`~hexapod_pin.motion.rim_kernel`: a whole pass, the forward substitution along the runs, whole
    passes until converged), else numpy passes over blocks of entries, Anderson-accelerated (on fine grids
    from the coarse grid's fixed point, :func:`_coarse_start`); the two agree to the tolerances
    (tests/test_pad_contact.py)."""
    entries = problem.entries
    terrain = kernel_terrain(problem.terrain) if compiled else None
    nominal = np.stack([np.ascontiguousarray(x[entries.sample, entries.leg].T) for x in problem.feet])
    if terrain is not None:  # its forward substitution starts each entry from the previous one: no coarse start
        return _solve_compiled(problem, terrain, nominal, start)
    c = _constants(problem.geometry, problem.trunk, entries, problem.normal)
    g = _coarse_start(problem, start, compiled)
    scale = np.array(TOLERANCE)[:, None, None]
    accelerate = Anderson(ANDERSON_DEPTH)
    change = [math.inf] * 3
    for _ in range(MAX_ITERATIONS):
        image, h = _image(problem, c, nominal, g)
        change = [float(np.max(np.abs(image[i] - g[i]), initial=0.0)) for i in range(3)]
        if all(x <= tol for x, tol in zip(change, TOLERANCE)):
            return image, h
        # the next iterate: the map's image, extrapolated over the last few (Anderson acceleration),
        # in units of the tolerances so that the three quantities weigh alike
        g = (accelerate((g / scale).ravel(), (image / scale).ravel()).reshape(g.shape)) * scale
    _raise_not_converged(change)


__all__ = ["ANDERSON_DEPTH", "MAX_ITERATIONS", "TOLERANCE", "RimProblem", "SupportEntries", "cross3", "dot3",
           "hermite_rolled", "kernel_terrain", "rim_offset_components", "solve_pad_centres", "support_entries",
           "support_runs", "surface_motion"]
