"""Touchdown impacts: the compliant impact forces of the feet landing at one touchdown instant.

Model (README, "Impact"). Feet land with the plan's touchdown velocities. The actuators hold
their joints through the millisecond the impact lasts, so the robot meets the ground as one
rigid body. For the set S of feet landing at the same sample (a whole tripod in Case I), the
normal penetrations ``delta`` (|S|,) of the feet obey

    delta_ddot = W (F_static - F(delta, delta_dot)),   W = G M_bb^-1 G^T,

with ``M_bb`` the 6 x 6 locked-joint (composite) inertia of the floating base from
Pinocchio's CRBA, ``G`` (|S| x 6) the terrain normals times the base columns of the feet's
linear Jacobians (so ``W^-1`` is the robot's effective-mass matrix at those feet, coupling
them), ``F`` the Hunt-Crossley law of the contact layer for each foot and ``F_static`` the
normal loads the QP gives those feet at the touchdown state (the plan's stages at the touchdown instant,
:mod:`hexapod_pin.motion.touchdown_state`). It starts at ``delta = 0``,
``delta_dot`` = the normal touchdown speeds, and is integrated by the contact layer's landing
integrator (:func:`hexapod_pin.contact.landing.integrate_landing`: Radau IIA, order 5, compiled,
with its collocation polynomials read between the steps) until the feet have settled
(:func:`settling_time`). The impact force of each foot is what it carries beyond the static
load the QP already gives it, ``f_imp = max(F - F_static, 0)``. While the law builds up (the
first tens of microseconds) ``F`` is below the static load; the results keep the QP's share
there (its friction rows need that normal force), and the impulse counts it: over the window
``int (F - F_static) dt = W^-1 (v_n - v_end)``, ``v_end`` ~ 0 once settled (``impulses`` and
``final_speeds`` of :class:`ImpactWindow`; exact in the integrator), so each foot absorbs the
locked robot's normal momentum ``W^-1 v_n``.

In the dynamics, ``f_imp n`` is a known force on each landing foot, and the impulsive
acceleration it gives the locked robot, ``da = [M_bb^-1 (J^T E)_b f_imp n; 0]``, is added to
the planned acceleration. The base balance of the QP is then unchanged (the impact is
balanced by the robot's deceleration, not by the other feet), so the QP's distribution at the
touchdown state holds through the sub-millisecond window and the impact adds its linear
response: the landing feet's forces, the sum of the feet forces and the torques of every leg
(through the coupling ``M_jb``) show the spike. The actuator limits constrain the QP's
distribution, not the spike: impact torques are transient joint loads that the gearboxes take.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from hexapod_pin.contact.landing import LandingFigures, LandingSolution, integrate_landings
from hexapod_pin.contact.touchdown import loading_time_constants
from hexapod_pin.errors import ParameterError
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.params import ContactParams

#: Samples of the impact sub-grid (the spike lasts ~0.3 ms; the plan's step is 50 ms).
IMPACT_SAMPLES = 24
#: Longest integrated window [s] (:func:`settling_time`).
MAX_HORIZON = 0.25
#: Relative tolerance of the landing integration (peaks, widths and impulses to ~0.1 %, tests/test_impact.py).
IMPACT_RTOL = 1e-3
#: Points per integration step where the collocation polynomials are read for peaks and widths.
DENSE_POINTS = 8


class ImpactWindow(NamedTuple):
    """The impact of the feet landing at the touchdown instant ``time``, first support sample ``step``.

    Attributes (k landing feet):
        step: the plan's first support sample of the landing feet.
        legs: 0-based leg indices (k,).
        normals_in_world: (k, 3) terrain normals at the footholds.
        touchdown_speeds: (k,) normal speeds into the ground [m/s].
        effective_mass: (k, k) the locked robot's effective-mass matrix W^-1 at the feet [kg].
        static_loads: (k,) normal loads the QP gives the feet at the touchdown state [N].
        offsets: (m,) times [s] after the start of the impact (``time``) of the common impact sub-grid.
        forces: (m, k) impact force f_imp = max(F - F_static, 0) of each foot along its normal [N].
        torque_response: (k, nv - 6) joint torques per newton of each foot's impact force [N m / N].
        peak_forces [N] (of f_imp), durations [s] (its full width at half maximum), impulses [N s]:
        (k,) each; the impulse is ``int (F - F_static) dt`` over the whole integrated window (until settled),
        equal to ``W^-1 (touchdown_speeds - final_speeds)`` (momentum of the locked robot).
        final_speeds: (k,) normal speeds at the end of the integrated window [m/s] (~0: settled;
        None for a landing without an integrated impact).
        time: the touchdown instant [s] where the impact starts (NaN: at the plan sample ``step``).
    """

    step: int
    legs: tuple[int, ...]
    normals_in_world: np.ndarray
    touchdown_speeds: np.ndarray
    effective_mass: np.ndarray
    static_loads: np.ndarray
    offsets: np.ndarray
    forces: np.ndarray
    torque_response: np.ndarray
    peak_forces: np.ndarray
    durations: np.ndarray
    impulses: np.ndarray
    final_speeds: np.ndarray | None = None
    time: float = math.nan


class _LockedRobot(NamedTuple):
    inverse_mass: np.ndarray  # W = G M_bb^-1 G^T, (k, k) [1/kg]
    torque_response: np.ndarray  # (k, nv - 6)


def _locked_robot(
    robot: LeggedRobot, q: np.ndarray, legs: Sequence[int], normals: np.ndarray, patch_maps: np.ndarray
) -> _LockedRobot:
    """One CRBA and one set of Jacobians at q: the landing feet's coupling and torque responses."""
    model, data = robot.model, robot.data
    mass_matrix = pin.crba(model, data, q)
    mass_matrix = np.triu(mass_matrix) + np.triu(mass_matrix, 1).T
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    gen = np.empty((len(legs), robot.nv))  # J^T E n: generalized force of a unit normal force at each foot
    for row, (leg, n) in enumerate(zip(legs, normals)):
        jac = pin.getFrameJacobian(model, data, int(robot.foot_frame_ids[leg]), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        gen[row] = jac[:3].T @ n + jac[3:].T @ (patch_maps[leg] @ n)
    m_bb = mass_matrix[:6, :6]
    da_b = np.linalg.solve(m_bb, gen[:, :6].T)  # (6, k): base accelerations per unit impact force
    inverse_mass = gen[:, :6] @ da_b  # G M_bb^-1 G^T (G's rows: n^T J_lin, base columns; + patch terms)
    response = (mass_matrix[6:, :6] @ da_b).T - gen[:, 6:]  # joints supply M_jb da_b - g_j
    return _LockedRobot(0.5 * (inverse_mass + inverse_mass.T), response)


def settling_time(inverse_mass: np.ndarray, static: np.ndarray, contact: ContactParams) -> float:
    """How long [s] the landing is integrated: ten of the slowest foot's loading time constants.

    Each foot alone (mass ``1 / W_ii``, resting under its static load) relaxes with the time
    constant of the law linearised at its static penetration
    (:func:`hexapod_pin.contact.touchdown.loading_time_constant`); after ten of them the momentum still to
    be absorbed is ~e^-10 of the creep's. Clipped to [1 ms, :data:`MAX_HORIZON`] (a foot
    without static load has no rest to settle to).
    """
    loaded = np.asarray(static, dtype=float) > 0.0
    taus = loading_time_constants(1.0 / np.diag(inverse_mass)[loaded], np.asarray(static, dtype=float)[loaded], contact)
    return float(np.clip(10.0 * max(taus.max(initial=0.0), 0.0), 1e-3, MAX_HORIZON))


def _sub_grid(peak_times: np.ndarray, t_end: float) -> np.ndarray:
    """IMPACT_SAMPLES increasing offsets [s] in [0, t_end]: 0, every foot's peak time, and a geometric
    spread (the spikes rise within tens of microseconds and decay over a millisecond)."""
    n_free = IMPACT_SAMPLES - 1 - len(peak_times)
    grid = np.unique(np.concatenate([[0.0], peak_times, np.geomspace(t_end / 200.0, t_end, max(n_free, 1))]))
    while grid.size < IMPACT_SAMPLES:  # coinciding points: split the widest gaps
        gap = int(np.argmax(np.diff(grid)))
        grid = np.insert(grid, gap + 1, 0.5 * (grid[gap] + grid[gap + 1]))
    return grid[:IMPACT_SAMPLES]


class ResolvedLanding(NamedTuple):
    """The integrated landing, its figures, the sub-grid offsets (m,) [s] and f_imp there (m, k) [N]
    (the force beyond the static load, ``max(F - F_static, 0)``)."""

    landing: LandingSolution
    figures: LandingFigures
    offsets: np.ndarray
    forces: np.ndarray


def resolve_landing(
    inverse_mass: np.ndarray, speeds: np.ndarray, static: np.ndarray, contact: ContactParams,
    sub_grid_end: float = math.inf,
) -> ResolvedLanding:
    """Integrate the coupled landing until settled and read it on the impact sub-grid, whose offsets
    stay below ``sub_grid_end`` [s] (the next plan sample) and reach the end of the spikes otherwise."""
    return resolve_landings([inverse_mass], [speeds], [static], contact, [sub_grid_end])[0]


def resolve_landings(
    inverse_masses: Sequence[np.ndarray], speeds: Sequence[np.ndarray], statics: Sequence[np.ndarray],
    contact: ContactParams, sub_grid_ends: Sequence[float] | None = None,
) -> list[ResolvedLanding]:
    """:func:`resolve_landing` for several landings at once: the events with equal numbers of feet are one
    call of the compiled integrator (:func:`hexapod_pin.contact.landing.integrate_landings`), each on its own
    steps until its own settling time, so each result is the one it has alone."""
    ends = [math.inf] * len(speeds) if sub_grid_ends is None else list(sub_grid_ends)
    out: list[ResolvedLanding | None] = [None] * len(speeds)
    by_size: dict[int, list[int]] = {}
    for i, v in enumerate(speeds):
        by_size.setdefault(len(v), []).append(i)
    for group in by_size.values():
        horizons = np.array([settling_time(inverse_masses[i], statics[i], contact) for i in group])
        landings = integrate_landings(np.array([inverse_masses[i] for i in group]),
                                      np.array([speeds[i] for i in group]), np.array([statics[i] for i in group]),
                                      contact, horizons, rtol=IMPACT_RTOL, figure_points=DENSE_POINTS)
        for i, landing in zip(group, landings):
            figures = landing.figures
            assert figures is not None
            end = min(max(figures.end, 1e-6), 0.999 * ends[i])
            offsets = _sub_grid(np.minimum(figures.peak_times, end), end)
            out[i] = ResolvedLanding(landing, figures, offsets, np.maximum(landing.force_at(offsets) - statics[i], 0.0))
    return [r for r in out if r is not None]


class Landing(NamedTuple):
    """The feet ``legs`` (0-based) landing at the touchdown instant ``time`` [s] (first support sample
    ``step``; NaN: at that sample), robot configuration ``q`` there:
    ``velocities_in_world`` (k, 3) [m/s] just before touchdown, ``normals_in_world`` (k, 3),
    ``static_loads`` (k,) [N] their normal loads from the QP, ``patch_maps`` (n_legs, 3, 3); the
    sub-grid's offsets stay below ``sub_grid_end`` [s] (so the results' rows stay in time order)."""

    step: int
    legs: Sequence[int]
    q: np.ndarray
    velocities_in_world: np.ndarray
    normals_in_world: np.ndarray
    static_loads: np.ndarray
    patch_maps: np.ndarray
    sub_grid_end: float = math.inf  # [s] after the touchdown: an upper bound of the sub-grid's offsets
    time: float = math.nan


class _Prepared(NamedTuple):
    landing: Landing
    legs: tuple[int, ...]
    normals: np.ndarray
    speeds: np.ndarray
    static: np.ndarray
    locked: _LockedRobot


def _prepare(robot: LeggedRobot, landing: Landing) -> _Prepared | None:
    """The feet moving into the ground and the locked robot at them; None if none does."""
    normals = np.asarray(landing.normals_in_world, dtype=float)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    velocities = np.asarray(landing.velocities_in_world, dtype=float)
    speeds = -np.einsum("ki,ki->k", velocities, normals)
    if not np.all(np.isfinite(speeds)):
        raise ParameterError("touchdown velocity", velocities.tolist(), "finite numbers [m/s]")
    moving = speeds > 1e-9
    if not moving.any():
        return None
    legs = tuple(int(leg) for leg, m in zip(landing.legs, moving) if m)
    normals, speeds = normals[moving], speeds[moving]
    static = np.maximum(np.asarray(landing.static_loads, dtype=float)[moving], 0.0)
    locked = _locked_robot(robot, landing.q, legs, normals, landing.patch_maps)
    return _Prepared(landing, legs, normals, speeds, static, locked)


def touchdown_impacts(
    robot: LeggedRobot, landings: Sequence[Landing], contact: ContactParams
) -> list[ImpactWindow | None]:
    """The coupled impacts of several landings (one :class:`ImpactWindow` each, None where no foot moves
    into the ground); the landings are independent and integrated together."""
    prepared = [_prepare(robot, landing) for landing in landings]
    active = [p for p in prepared if p is not None]
    resolved = iter(resolve_landings([p.locked.inverse_mass for p in active], [p.speeds for p in active],
                                     [p.static for p in active], contact,
                                     [p.landing.sub_grid_end for p in active]))
    return [None if p is None else _window(p, next(resolved)) for p in prepared]


def _window(prepared: _Prepared, resolved: ResolvedLanding) -> ImpactWindow:
    return ImpactWindow(
        step=prepared.landing.step,
        legs=prepared.legs,
        normals_in_world=prepared.normals,
        touchdown_speeds=prepared.speeds,
        effective_mass=np.linalg.inv(prepared.locked.inverse_mass),
        static_loads=prepared.static,
        offsets=resolved.offsets,
        forces=resolved.forces,
        torque_response=prepared.locked.torque_response,
        peak_forces=resolved.figures.peak_forces,
        durations=resolved.figures.durations,
        impulses=resolved.landing.excess_impulse,
        final_speeds=resolved.landing.penetration_rate[-1],
        time=prepared.landing.time,
    )


def touchdown_impact(
    robot: LeggedRobot,
    q: np.ndarray,
    step: int,
    legs: Sequence[int],
    velocities_in_world: np.ndarray,
    normals_in_world: np.ndarray,
    static_loads: np.ndarray,
    patch_maps: np.ndarray,
    contact: ContactParams,
) -> ImpactWindow | None:
    """The coupled impact of feet ``legs`` landing at sample ``step``; None if none moves into the ground.

    ``velocities_in_world`` (k, 3) [m/s] of the feet just before touchdown, ``normals_in_world``
    (k, 3), ``static_loads`` (k,) [N] their normal loads from the QP, ``patch_maps`` (n_legs, 3, 3).
    """
    landing = Landing(step, legs, q, velocities_in_world, normals_in_world, static_loads, patch_maps)
    return touchdown_impacts(robot, [landing], contact)[0]
