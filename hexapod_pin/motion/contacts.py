"""Plan stage 2, the contact schedule and the footholds.

The gait runs on the trunk's clock (:class:`~hexapod_pin.trajectory.TimeWarp`): each leg's support
and swing phases are cut from the gait schedule in gait time from the start offset ``g0`` and
mapped to real time. A support phase touching down at gait time ``g`` puts its foot at the stance
position relative to the trunk *at mid-support* ``g + T_s / 2``, propagated along the trunk path
and projected vertically on the terrain; on stairs it is moved along the direction of motion, as
little as possible, to keep ``edge_margin`` + the slip allowance away from every riser. The legs
standing at the start keep their initial footholds (the initial stance projected on the terrain,
moved off the edges the same way). Each support phase ends where its slip leaves the foot; each
swing gets its apex and its touchdown velocity (along the terrain normal, into the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexapod_pin.errors import ParameterError
from hexapod_pin.gait import GaitSchedule
from hexapod_pin.motion.pose import InitialPose
from hexapod_pin.scenario import Scenario
from hexapod_pin.terrain import Terrain
from hexapod_pin.trajectory import GaitClock, TimeWarp, slip_motion, slip_peak_speed, swing_apexes

EPS = 1e-9  # [s] gait / real time tolerance of phase boundaries


@dataclass
class Phase:
    """One support or swing phase of a leg, gait times [s] and real times [s]; points in G0 [m]."""

    support: bool
    g_start: float
    g_end: float  # inf: lasts to the end of the plan
    t_start: float = 0.0
    t_end: float = math.inf
    initial: bool = False  # the stance phase the leg starts in
    start_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    apex_z: float = 0.0
    touchdown_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    slip_peak: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class ContactSchedule:
    """Stage 2's result: the trunk clock ``warp``, the gait ``schedule``, the gait times ``g0`` (at
    t = 0) and ``g_end`` (last cycle's end) [s], each leg's ``phases`` (real times, footholds,
    swing apexes), the plan's end time ``t_last`` [s] and the swings' landing heights [m]."""

    warp: TimeWarp
    schedule: GaitSchedule
    g0: float
    g_end: float
    phases: list[list[Phase]]
    t_last: float
    landing_heights: np.ndarray
    #: what later stages derive from the (complete, never changed) phases, by name (feet.phase_table's table)
    derived: dict[str, object] = field(default_factory=dict, compare=False, repr=False)

    def real_time(self, g: np.ndarray) -> np.ndarray:
        """Real time [s] at gait times ``g`` [s]."""
        return self.warp.real_time(np.asarray(g, dtype=float) - self.g0)


def leg_phases(schedule: GaitSchedule, g0: float, g_end: float) -> list[list[Phase]]:
    """Per leg, its phases from gait time ``g0``; no lift-off at or after ``g_end`` (the legs
    then stand), swings in progress at ``g_end`` finish."""
    events = schedule.events(g_end + 2.0 * schedule.cycle_time)
    out: list[list[Phase]] = []
    for leg in schedule.legs:
        mine = [e for e in events if e.leg == leg and e.time > g0 + EPS]
        first_support = not mine or mine[0].kind == "liftoff"
        phases = [Phase(first_support, g0, math.inf, initial=first_support)]
        for e in mine:
            current = phases[-1]
            if current.support != (e.kind == "liftoff"):
                continue
            if e.kind == "liftoff" and e.time >= g_end - EPS:
                break
            current.g_end = e.time
            phases.append(Phase(e.kind != "liftoff", e.time, math.inf))
            if e.kind != "liftoff" and e.time >= g_end - EPS:
                break
        out.append(phases)
    return out


def keep_off_edges(terrain: Terrain, xy: np.ndarray, direction: np.ndarray, margin: float) -> np.ndarray:
    """Move points ``xy`` (m,2) along ``direction`` (m,2) by the least shift (0.5 mm steps, up to
    +-0.3 m) that puts them at least ``margin`` [m] from every terrain edge."""
    xy = np.asarray(xy, dtype=float).copy()
    dist = np.asarray(terrain.distance_to_edge(xy))
    bad = dist < margin
    if not np.any(bad) or margin <= 0.0:
        return xy
    k = np.arange(1, 601) * 0.0005
    shifts = np.stack([k, -k], axis=-1).reshape(-1)  # +0.5, -0.5, +1.0, -1.0 ... mm
    index = np.flatnonzero(bad)
    cand = xy[index][:, None, :] + shifts[None, :, None] * direction[index][:, None, :]  # (m, shifts, 2)
    ok = np.asarray(terrain.distance_to_edge(cand)) >= margin
    room = np.any(ok, axis=1)
    if not np.all(room):
        i = int(index[np.argmin(room)])
        raise ParameterError("footholds.edge_margin", margin,
                             f"a margin leaving room on the treads (no foothold near {xy[i].tolist()})")
    xy[index] = cand[np.arange(index.size), np.argmax(ok, axis=1)]
    return xy


def _set_real_times(phases: list[list[Phase]], warp: TimeWarp, g0: float) -> float:
    """Fill every phase's real start and end times (one vectorised inverse warp); the last finite end."""
    flat = [ph for leg in phases for ph in leg]
    g = np.array([[ph.g_start, ph.g_end if math.isfinite(ph.g_end) else g0] for ph in flat])
    t = warp.real_time(g - g0) if flat else np.zeros((0, 2))
    t_last = warp.t_stop
    for ph, (t_start, t_end) in zip(flat, t):
        ph.t_start = 0.0 if ph.g_start <= g0 + EPS else float(t_start)
        ph.t_end = math.inf if math.isinf(ph.g_end) else float(t_end)
        if math.isfinite(ph.t_end):
            t_last = max(t_last, ph.t_end)
    return t_last


def initial_footholds(scenario: Scenario, pose: InitialPose, schedule: GaitSchedule, terrain: Terrain,
                      g0: float) -> np.ndarray:
    """Footholds (n,3) [m] in G0 of the legs standing at the start (``footholds.initial``)."""
    path, stance, n_legs = pose.path, pose.initial_stance, pose.n_legs
    mode = scenario.footholds.initial or ("stance" if pose.analytic else "phase")
    if mode == "phase":  # each standing foot where the periodic gait has it at g0
        phase = schedule.phase(np.array(g0))
        standing = schedule.support(np.array(g0)) & ~(phase > schedule.duty_factor)
        elapsed = phase * schedule.cycle_time  # gait time since its touchdown [s]
        s_mid = np.where(standing, pose.speed * (0.5 * scenario.support_time - elapsed), 0.0)
        if schedule.config.is_standing:
            s_mid = np.zeros(n_legs)
        pos_i, rot_i = path.pose(s_mid)
        xy = (pos_i + np.einsum("mij,mj->mi", rot_i, stance))[:, :2]
    else:
        trunk_p0, trunk_r0 = path.pose(np.zeros(1))
        xy = (trunk_p0[0] + stance @ trunk_r0[0].T)[:, :2]
    margin = scenario.footholds.edge_margin + scenario.slip.max_displacement
    xy = keep_off_edges(terrain, xy, np.repeat(pose.direction0[None], n_legs, 0), margin)
    return terrain.surface_point(xy)


def later_footholds(scenario: Scenario, pose: InitialPose, phases: list[list[Phase]], terrain: Terrain,
                    g0: float, g_end: float) -> dict[tuple[int, int], np.ndarray]:
    """Footholds [m] in G0 of the non-initial support phases, keyed by (leg index, phase index)."""
    requests = [(i, k) for i, leg in enumerate(phases) for k, ph in enumerate(leg) if ph.support and not ph.initial]
    if not requests:
        return {}
    g_mid = np.array([phases[i][k].g_start + 0.5 * scenario.support_time for i, k in requests])
    s_mid = pose.speed * np.clip(g_mid - g0, 0.0, g_end - g0)
    pos_mid, rot_mid = pose.path.pose(s_mid)
    legs_idx = np.array([i for i, _ in requests])
    target = pos_mid + np.einsum("mij,mj->mi", rot_mid, pose.stance[legs_idx])
    margin = scenario.footholds.edge_margin + scenario.slip.max_displacement
    xy = keep_off_edges(terrain, target[:, :2], pose.path.direction(s_mid), margin)
    holds = terrain.surface_point(xy)
    return {req: holds[m] for m, req in enumerate(requests)}


def _set_endpoints(scenario: Scenario, phases: list[list[Phase]], init_feet: np.ndarray,
                   holds: dict[tuple[int, int], np.ndarray], terrain: Terrain, t_last: float) -> np.ndarray:
    """Support phases: foothold, slip peak and end point; swings: end point, apex, touchdown
    velocity. Returns the swings' landing heights [m] (foothold above the lift-off point)."""
    supports = [(i, k, ph) for i, leg in enumerate(phases) for k, ph in enumerate(leg) if ph.support]
    hold = np.array([init_feet[i] if ph.initial else holds[(i, k)] for i, k, ph in supports]).reshape(-1, 3)
    duration = np.maximum(np.array([min(ph.t_end, t_last) - ph.t_start for _, _, ph in supports]), 0.0)
    slip = scenario.slip
    eps_s = math.radians(slip.angle_deg)
    frame = terrain.rotation(hold[:, :2])
    direction = math.cos(eps_s) * frame[:, :, 0] + math.sin(eps_s) * frame[:, :, 1]
    peak = slip_peak_speed(slip, duration)[:, None] * direction
    end = hold + slip_motion(np.ones(len(supports)), duration, peak, slip.ramp_fraction).position
    for m, (_, _, ph) in enumerate(supports):
        ph.start_point, ph.slip_peak, ph.end_point = hold[m], peak[m], end[m]
    swings = [(i, k, ph) for i, leg in enumerate(phases) for k, ph in enumerate(leg) if not ph.support]
    for i, k, ph in swings:
        if k + 1 >= len(phases[i]):  # cannot happen: swings always end in a touchdown
            raise AssertionError("swing without touchdown")
        ph.start_point = phases[i][k - 1].end_point if k > 0 else init_feet[i]
        ph.end_point = phases[i][k + 1].start_point
    if not swings:
        return np.zeros(0)
    start = np.array([ph.start_point for _, _, ph in swings])
    stop = np.array([ph.end_point for _, _, ph in swings])
    apex = swing_apexes(terrain, start, stop, scenario.swing)
    touchdown_velocity = -scenario.swing.touchdown_speed * terrain.normal(stop[:, :2])
    for m, (_, _, ph) in enumerate(swings):
        ph.apex_z, ph.touchdown_velocity = float(apex[m]), touchdown_velocity[m]
    return stop[:, 2] - start[:, 2]


def contact_schedule(scenario: Scenario, pose: InitialPose, terrain: Terrain) -> ContactSchedule:
    """Stage 2: phases in gait and real time, footholds, slip and swing parameters."""
    g0 = scenario.start_offset
    g_end = scenario.n_cycles * scenario.cycle_time
    warp = TimeWarp(scenario.startup_time, scenario.stop_time, g_end - g0)
    schedule = GaitSchedule(scenario.gait, scenario.cycle_time)
    phases = leg_phases(schedule, g0, g_end)
    init_feet = initial_footholds(scenario, pose, schedule, terrain, g0)
    t_last = _set_real_times(phases, warp, g0)
    holds = later_footholds(scenario, pose, phases, terrain, g0, g_end)
    landing = _set_endpoints(scenario, phases, init_feet, holds, terrain, t_last)
    return ContactSchedule(warp, schedule, g0, g_end, phases, t_last, landing)


def sample_times(scenario: Scenario, contacts: ContactSchedule) -> np.ndarray:
    """The plan's time grid (N,) [s]: ``0, h, 2h, ...`` up to the end of the last swing."""
    h = scenario.time_step
    n_samples = int(math.ceil(contacts.t_last / h - 1e-9)) + 1
    return np.arange(n_samples) * h



def gait_time(contacts: ContactSchedule, clock: GaitClock, time: np.ndarray) -> np.ndarray:
    """The gait clock (N,) [s] at ``time`` (``clock = contacts.warp.clock(time)``): ``g0 + tau`` until the
    trunk stops, then real time."""
    t_stop = contacts.warp.t_stop
    return np.where(time <= t_stop, contacts.g0 + clock.tau, contacts.g_end + (time - t_stop))


__all__ = [
    "ContactSchedule",
    "Phase",
    "contact_schedule",
    "gait_time",
    "initial_footholds",
    "keep_off_edges",
    "later_footholds",
    "leg_phases",
    "sample_times",
]
