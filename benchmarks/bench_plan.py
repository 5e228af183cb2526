#!/usr/bin/env python3
"""build_plan before / after the plan-stage redesign, in the same process: Case I (staircase) at
h = 0.05 s and h = 1 ms, Case II (flat floor) and a numeric-IK robot (solo12), medians of repeated
builds after a warm-up, per plan and per sample; and the pad-rim fixed point (issue 17) before / after.

    python benchmarks/bench_plan.py [--quick] [--save out.json] [--compare old.json] [--repeat N]

"before" is the implementation of main at 913acdb kept verbatim below (one 286-line function, the
time warp's inverse by 60-step bisection, per-phase Python loops; the scenario's reach check ran
in the Scenario constructor then, so it is timed separately here); "after" is
:func:`hexapod_pin.motion.build.build_plan` (stages, closed-form inverse time warp, vectorised
feet and footholds, the reach check included). Both plans are compared (max |difference|) so the
speed-up is measured on the same output. Also times ``TimeWarp.real_time`` on 1000 clock values.
"""

# The baseline below is the old code as it was (long function, its own helper copies): the
# benchmark's reference, not library code.
# ruff: noqa: E501, PLR0912, PLR0915, C901

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np
from _common import ROOT, finish, machine_info, parser, print_machine, print_table, stats
from scipy.spatial.transform import Rotation

from hexapod_pin.errors import ParameterError
from hexapod_pin.gait import GaitSchedule
from hexapod_pin.kinematics import LegGeometry, leg_forward_kinematics, relative_foot_motion, solve_legs
from hexapod_pin.leg_ik import LegIK
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.plan import MotionPlan, TouchdownEvent, build_plan, reference_stance
from hexapod_pin.scenario import Scenario, check_scenario, load_scenario
from hexapod_pin.terrain import Terrain, make_terrain
from hexapod_pin.trajectory import (
    GaitClock,
    TimeWarp,
    TrunkPath,
    TrunkState,
    cubic_step_integral,
    slip_motion,
    slip_peak_speed,
    sway_harmonic,
    sway_motion,
    swing_apex,
    swing_motion,
    trend_attitude,
)

_LOG = logging.getLogger("bench_plan.baseline")
_EPS = 1e-9


# --------------------------------------------------------------------------- baseline (main at 913acdb)


def _old_inverse_step_integral(goal: np.ndarray) -> np.ndarray:
    """``w`` in [0, 1] with ``w^3 - w^4 / 2 = goal`` (bisection; goal clipped to [0, 1/2])."""
    goal = np.clip(np.asarray(goal, dtype=float), 0.0, 0.5)
    lo, hi = np.zeros_like(goal), np.ones_like(goal)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = cubic_step_integral(mid) < goal
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class OldTimeWarp(TimeWarp):
    """TimeWarp with the old bisection inverse."""

    def real_time(self, tau: np.ndarray) -> np.ndarray:
        tau = np.asarray(tau, dtype=float)
        tu, td = self.startup_time, self.stop_time
        out = np.where(tau > self.tau_end, self.t_stop + (tau - self.tau_end), tau + 0.5 * tu)
        if tu > 0.0:
            head = tau < 0.5 * tu
            out = np.where(head, tu * _old_inverse_step_integral(np.clip(tau, 0.0, None) / tu), out)
        if td > 0.0:
            tail = (tau > self.tau_end - 0.5 * td) & (tau <= self.tau_end)
            w = _old_inverse_step_integral(np.clip(self.tau_end - tau, 0.0, None) / td)
            out = np.where(tail, self.t_stop - td * w, out)
        return np.maximum(out, 0.0)


@dataclass
class _Phase:
    """One support or swing phase of a leg, gait times [s] and real times [s]."""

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


def _leg_phases(schedule: GaitSchedule, g0: float, g_end: float) -> list[list[_Phase]]:
    """Per leg, its phases from gait time ``g0``; no lift-off at or after ``g_end`` (the legs
    then stand), swings in progress at ``g_end`` finish."""
    events = schedule.events(g_end + 2.0 * schedule.cycle_time)
    out: list[list[_Phase]] = []
    for leg in schedule.legs:
        mine = [e for e in events if e.leg == leg and e.time > g0 + _EPS]
        first_support = not mine or mine[0].kind == "liftoff"
        phases = [_Phase(first_support, g0, math.inf, initial=first_support)]
        for e in mine:
            current = phases[-1]
            if e.kind == "liftoff":
                if not current.support:
                    continue
                if e.time >= g_end - _EPS:
                    break
                current.g_end = e.time
                phases.append(_Phase(False, e.time, math.inf))
            else:
                if current.support:
                    continue
                current.g_end = e.time
                phases.append(_Phase(True, e.time, math.inf))
                if e.time >= g_end - _EPS:
                    break
        out.append(phases)
    return out


def _keep_off_edges(terrain: Terrain, xy: np.ndarray, direction: np.ndarray, margin: float) -> np.ndarray:
    """Move points ``xy`` (m,2) along ``direction`` (m,2) by the least shift (0.5 mm steps, up to
    +-0.3 m) that puts them at least ``margin`` [m] from every terrain edge."""
    xy = np.asarray(xy, dtype=float).copy()
    dist = np.asarray(terrain.distance_to_edge(xy))
    bad = dist < margin
    if not np.any(bad) or margin <= 0.0:
        return xy
    k = np.arange(1, 601) * 0.0005
    shifts = np.stack([k, -k], axis=-1).reshape(-1)  # +0.5, -0.5, +1.0, -1.0 ... mm
    for i in np.flatnonzero(bad):
        cand = xy[i] + shifts[:, None] * direction[i]
        ok = np.asarray(terrain.distance_to_edge(cand)) >= margin
        if not np.any(ok):
            raise ParameterError("footholds.edge_margin", margin,
                                 f"a margin leaving room on the treads (no foothold near {xy[i].tolist()})")
        xy[i] = cand[int(np.argmax(ok))]
    return xy


def _quaternions_xyzw(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions (N,4) xyzw of rotations (N,3,3), sign-continuous along N."""
    quat = Rotation.from_matrix(rotation).as_quat()
    flips = np.sign(np.einsum("ij,ij->i", quat[1:], quat[:-1]))
    flips[flips == 0] = 1.0
    sign = np.concatenate([[1.0 if quat[0, 3] >= 0 else -1.0], flips])
    return quat * np.cumprod(sign)[:, None]


# --------------------------------------------------------------------------- build


def old_build_plan(scenario: Scenario, robot: LeggedRobot) -> MotionPlan:
    """Plan the whole run of ``scenario`` (robot: default the scenario's hexapod).

    Raises :class:`~hexapod_pin.errors.KinematicsError` (leg, time, distance) when a planned foot
    is out of reach, :class:`~hexapod_pin.errors.ParameterError` for inconsistent scenario
    values found while planning (initial attitude off the terrain trend, no room on a tread).
    """
    params = scenario.robot_params()
    analytic = scenario.robot.is_hexapod
    geometry: LegGeometry | None = None
    if analytic:
        geometry = LegGeometry.from_params(robot.params if robot.params is not None else params)
        n_legs = geometry.n_legs
        stance = leg_forward_kinematics(geometry, scenario.stance_joint_angles(params))  # (n,3) in L0
        initial_stance = leg_forward_kinematics(geometry, scenario.initial_joint_angles(params))
        q_start = None
    else:
        n_legs = robot.n_legs
        q_start, initial_stance, stance = reference_stance(scenario, robot)
    if robot.n_legs != n_legs or scenario.gait.n_legs != n_legs:
        raise ParameterError("gait.n_legs", scenario.gait.n_legs, f"{robot.n_legs} legs (the robot's)")
    terrain = make_terrain(scenario.terrain)
    h = scenario.time_step
    t_support, t_cycle = scenario.support_time, scenario.cycle_time
    g0 = scenario.start_offset
    g_end = scenario.n_cycles * t_cycle
    warp = OldTimeWarp(scenario.startup_time, scenario.stop_time, g_end - g0)
    schedule = GaitSchedule(scenario.gait, t_cycle)

    # ---- initial trunk pose and the trunk path
    init = scenario.initial
    if init.trunk_position is not None:
        xy0 = np.array(init.trunk_position[:2], dtype=float)
    else:
        xy0 = np.zeros(2)
    h0, grad0 = terrain.trend(xy0)
    grad0 = np.asarray(grad0, dtype=float)
    alpha0, beta0 = (float(x) for x in trend_attitude(grad0))
    yaw0 = 0.0
    if init.trunk_bryant_deg is not None:
        a_deg, b_deg, yaw_deg = init.trunk_bryant_deg
        off = max(abs(a_deg - math.degrees(alpha0)), abs(b_deg - math.degrees(beta0)))
        if off > 1e-3:
            raise ParameterError(
                "initial.trunk_bryant_deg", init.trunk_bryant_deg,
                f"alpha, beta equal to the terrain trend's attitude at the start "
                f"({math.degrees(alpha0):.6f}, {math.degrees(beta0):.6f}) deg: the trunk follows the terrain",
            )
        yaw0 = math.radians(yaw_deg)
    if init.trunk_position is not None:
        body_height = float(init.trunk_position[2]) - float(h0)
    elif init.body_height is not None:
        body_height = init.body_height
    else:
        depth = float(-np.mean(initial_stance[:, 2]))
        body_height = depth * math.sqrt(1.0 + float(grad0 @ grad0))
    spin_radius = float(np.max(np.hypot(stance[:, 0], stance[:, 1])))
    path = TrunkPath(scenario.path, terrain, xy0, yaw0, body_height, spin_radius)
    if scenario.path.kind == "spinning":
        k_horizontal = 1.0
    else:
        d0 = path.direction(np.zeros(1))[0]
        k_horizontal = 1.0 / math.sqrt(1.0 + float(grad0 @ d0) ** 2)
    speed_h = scenario.motion.speed * k_horizontal  # [m/s] of progress

    def progress_at_gait(g: np.ndarray) -> np.ndarray:
        return speed_h * np.clip(np.asarray(g, dtype=float) - g0, 0.0, g_end - g0)

    def real_time(g: float) -> float:
        return float(warp.real_time(np.array(g - g0)))

    # ---- phases, footholds, swing and slip parameters
    legs_phases = _leg_phases(schedule, g0, g_end)
    margin = scenario.footholds.edge_margin + scenario.slip.max_displacement
    trunk_p0, trunk_r0 = path.pose(np.zeros(1))
    init_xy = (trunk_p0[0] + initial_stance @ trunk_r0[0].T)[:, :2]
    initial_mode = scenario.footholds.initial or ("stance" if analytic else "phase")
    if initial_mode == "phase":  # each standing foot where the periodic gait has it at g0
        standing = schedule.support(np.array(g0)) & ~(schedule.phase(np.array(g0)) > schedule.duty_factor)
        elapsed = schedule.phase(np.array(g0)) * t_cycle  # gait time since its touchdown [s]
        s_mid = np.where(standing, speed_h * (0.5 * t_support - elapsed), 0.0)
        if schedule.config.is_standing:
            s_mid = np.zeros(n_legs)
        pos_i, rot_i = path.pose(s_mid)
        init_xy = (pos_i + np.einsum("mij,mj->mi", rot_i, initial_stance))[:, :2]
    init_xy = _keep_off_edges(terrain, init_xy, np.repeat(path.direction(np.zeros(1)), n_legs, 0), margin)
    init_feet = terrain.surface_point(init_xy)

    t_last = warp.t_stop
    for phases in legs_phases:
        for ph in phases:
            ph.t_start = 0.0 if ph.g_start <= g0 + _EPS else real_time(ph.g_start)
            ph.t_end = math.inf if math.isinf(ph.g_end) else real_time(ph.g_end)
            if math.isfinite(ph.t_end):
                t_last = max(t_last, ph.t_end)
    # footholds of the non-initial support phases, all at once
    requests = [(i, k) for i, phases in enumerate(legs_phases) for k, ph in enumerate(phases)
                if ph.support and not ph.initial]
    if requests:
        g_mid = np.array([legs_phases[i][k].g_start + 0.5 * t_support for i, k in requests])
        s_mid = progress_at_gait(g_mid)
        pos_mid, rot_mid = path.pose(s_mid)
        legs_idx = np.array([i for i, _ in requests])
        target = pos_mid + np.einsum("mij,mj->mi", rot_mid, stance[legs_idx])
        xy = _keep_off_edges(terrain, target[:, :2], path.direction(s_mid), margin)
        holds = terrain.surface_point(xy)
    else:
        holds = np.zeros((0, 3))
    hold_of = {req: holds[m] for m, req in enumerate(requests)}
    slip = scenario.slip
    eps_s = math.radians(slip.angle_deg)
    landing_heights = []
    for i, phases in enumerate(legs_phases):
        point = init_feet[i]
        for k, ph in enumerate(phases):
            if ph.support:
                hold = init_feet[i] if ph.initial else hold_of[(i, k)]
                ph.start_point = hold
                end_t = min(ph.t_end, t_last)
                duration = max(end_t - ph.t_start, 0.0)
                frame = terrain.rotation(hold[:2])
                direction = math.cos(eps_s) * frame[:, 0] + math.sin(eps_s) * frame[:, 1]
                ph.slip_peak = float(slip_peak_speed(slip, np.array(duration))) * direction
                disp = slip_motion(np.ones(1), np.array([duration]), ph.slip_peak[None], slip.ramp_fraction)
                ph.end_point = hold + disp.position[0]
                point = ph.end_point
            else:
                ph.start_point = point
        for k, ph in enumerate(phases):
            if not ph.support:
                nxt = phases[k + 1] if k + 1 < len(phases) else None
                if nxt is None:  # cannot happen: swings always end in a touchdown
                    raise AssertionError("swing without touchdown")
                ph.end_point = nxt.start_point
                ph.apex_z = swing_apex(terrain, ph.start_point, ph.end_point, scenario.swing)
                normal = terrain.normal(ph.end_point[:2])
                ph.touchdown_velocity = -scenario.swing.touchdown_speed * normal
                landing_heights.append(ph.end_point[2] - ph.start_point[2])

    # ---- samples
    n_samples = int(math.ceil(t_last / h - 1e-9)) + 1
    time = np.arange(n_samples) * h
    clock = warp.clock(time)
    s, s_dot, s_ddot = speed_h * clock.tau, speed_h * clock.sigma, speed_h * clock.sigma_dot
    trunk = path.state(s, s_dot, s_ddot)
    if scenario.motion.sway > 0.0 and not schedule.config.is_standing:
        trunk = _add_sway(trunk, schedule, stance, scenario.motion.sway, g0, clock)

    foot_pos = np.zeros((n_samples, n_legs, 3))
    foot_vel = np.zeros_like(foot_pos)
    foot_acc = np.zeros_like(foot_pos)
    slip_vel = np.zeros_like(foot_pos)
    foothold = np.zeros_like(foot_pos)
    support = np.zeros((n_samples, n_legs), dtype=bool)
    touchdowns: list[TouchdownEvent] = []
    for i, phases in enumerate(legs_phases):
        starts = np.array([ph.t_start for ph in phases])
        index = np.clip(np.searchsorted(starts, time + _EPS, side="right") - 1, 0, len(phases) - 1)
        for k, ph in enumerate(phases):
            sel = np.flatnonzero(index == k)
            if ph.support and not ph.initial:
                step = int(np.searchsorted(time, ph.t_start - _EPS))
                if step < n_samples:
                    touchdowns.append(
                        TouchdownEvent(i + 1, step, ph.t_start, phases[k - 1].touchdown_velocity.copy())
                    )
            if sel.size == 0:
                continue
            t = time[sel]
            m = sel.size
            if ph.support:
                end_t = min(ph.t_end, t_last)
                duration = max(end_t - ph.t_start, 0.0)
                u = (t - ph.t_start) / duration if duration > 0 else np.ones(m)
                motion = slip_motion(u, np.full(m, duration), np.repeat(ph.slip_peak[None], m, 0),
                                     slip.ramp_fraction)
                foot_pos[sel, i] = ph.start_point + motion.position
                foot_vel[sel, i] = motion.velocity
                foot_acc[sel, i] = motion.acceleration
                slip_vel[sel, i] = motion.velocity
                foothold[sel, i] = ph.start_point
                support[sel, i] = True
            else:
                duration = ph.t_end - ph.t_start
                u = (t - ph.t_start) / duration
                motion = swing_motion(
                    u, np.full(m, duration), np.repeat(ph.start_point[None], m, 0),
                    np.repeat(ph.end_point[None], m, 0), np.full(m, ph.apex_z),
                    np.repeat(ph.touchdown_velocity[None], m, 0), scenario.swing,
                )
                foot_pos[sel, i] = motion.position
                foot_vel[sel, i] = motion.velocity
                foot_acc[sel, i] = motion.acceleration
                foothold[sel, i] = ph.end_point
                standing = np.abs(t - ph.t_start) <= _EPS  # the lift-off instant counts as support
                support[sel, i] = standing
                if np.any(standing):
                    foothold[sel[standing], i] = phases[k - 1].start_point if k > 0 else ph.start_point
    touchdowns.sort(key=lambda e: (e.time, e.leg))

    if scenario.swing.landing_height is not None and landing_heights:
        lh = np.array(landing_heights)
        off = np.abs(lh - scenario.swing.landing_height) > scenario.swing.clearance
        if np.any(off):  # informative: footholds sit on the terrain, landing_height only describes them
            _LOG.info(
                "%d of %d swings land %.4g..%.4g m above their lift-off point, not %.4g m (swing.landing_height)",
                int(off.sum()), lh.size, lh.min(), lh.max(), scenario.swing.landing_height,
            )

    # ---- Pinocchio trunk part of q, v, a (base frame B = L0 rotated by A^{L0 B})
    nq, nv = robot.nq, robot.nv
    q = np.zeros((n_samples, nq))
    v = np.zeros((n_samples, nv))
    a = np.zeros((n_samples, nv))
    base_rotation = trunk.rotation
    if not np.array_equal(robot.base_rotation_in_trunk, np.eye(3)):
        base_rotation = trunk.rotation @ robot.base_rotation_in_trunk
    rt = np.swapaxes(base_rotation, -1, -2)
    q[:, :3] = trunk.position
    q[:, 3:7] = _quaternions_xyzw(base_rotation)
    v_lin = np.einsum("nij,nj->ni", rt, trunk.velocity)
    v_ang = np.einsum("nij,nj->ni", rt, trunk.angular_velocity)
    v[:, :3], v[:, 3:6] = v_lin, v_ang
    a[:, :3] = np.einsum("nij,nj->ni", rt, trunk.acceleration) - np.cross(v_ang, v_lin)
    a[:, 3:6] = np.einsum("nij,nj->ni", rt, trunk.angular_acceleration)

    # ---- inverse kinematics
    if geometry is not None:
        p_rel, v_rel, a_rel = relative_foot_motion(
            trunk.position, trunk.rotation, trunk.velocity, trunk.angular_velocity, trunk.acceleration,
            trunk.angular_acceleration, foot_pos, foot_vel, foot_acc,
        )
        legs = solve_legs(geometry, p_rel, v_rel, a_rel, times=time)
        for i in range(n_legs):
            q[:, robot.leg_q_indices[i]] = legs.angles[:, i]
            v[:, robot.leg_v_indices[i]] = legs.rates[:, i]
            a[:, robot.leg_v_indices[i]] = legs.accelerations[:, i]
        near_singular = legs.near_singular
    else:
        assert q_start is not None
        sol = LegIK(robot).solve(q[:, :7], v[:, :6], a[:, :6], foot_pos, foot_vel, foot_acc, q_start, times=time)
        q, v, a = sol.q, sol.v, sol.a
        near_singular = sol.near_singular

    # ---- cycle times (real time between gait-cycle boundaries)
    bounds = [0.0] + [real_time(j * t_cycle) for j in range(1, scenario.n_cycles)] + [t_last]
    cycle_times = np.diff(np.array(bounds))

    terrain_rotation = terrain.rotation(foot_pos[..., :2])
    notes = {
        "gait_start_offset": g0,
        "trunk_stop_time": warp.t_stop,
        "end_time": t_last,
        "horizontal_speed": speed_h,
        "body_height": body_height,
    }
    gait_time = np.where(time <= warp.t_stop, g0 + clock.tau, g_end + (time - warp.t_stop))
    return MotionPlan(
        time=time,
        gait_time=gait_time,
        q=q,
        v=v,
        a=a,
        trunk_position=trunk.position,
        trunk_rotation=trunk.rotation,
        trunk_velocity=trunk.velocity,
        trunk_angular_velocity=trunk.angular_velocity,
        trunk_acceleration=trunk.acceleration,
        trunk_angular_acceleration=trunk.angular_acceleration,
        foot_position=foot_pos,
        foot_velocity=foot_vel,
        foot_acceleration=foot_acc,
        support=support,
        terrain_rotation=terrain_rotation,
        slip_velocity=slip_vel,
        foothold=foothold,
        near_singular=near_singular,
        touchdowns=touchdowns,
        cycle_times=cycle_times,
        scenario=scenario,
        notes=notes,
    )


def _add_sway(trunk: TrunkState, schedule: GaitSchedule, stance: np.ndarray, amplitude: float, g0: float,
              clock: GaitClock) -> TrunkState:
    """The trunk state plus the body sway d (in L0, :func:`~hexapod_pin.trajectory.sway_motion`) on
    the gait clock: p + R d, v + w x (R d) + R d', a + w' x (R d) + w x (w x R d) + 2 w x (R d') + R d''."""
    t_cycle = schedule.cycle_time
    grid = (1.0 + np.arange(360) / 360.0) * t_cycle  # one cycle (t > 0: the periodic pattern)
    coefficient = sway_harmonic(schedule.support(grid), stance[:, :2])
    u = (g0 + clock.tau) / t_cycle
    sway = sway_motion(coefficient, amplitude, u, clock.sigma / t_cycle, clock.sigma_dot / t_cycle)
    rot, w, wd = trunk.rotation, trunk.angular_velocity, trunk.angular_acceleration
    d = np.einsum("nij,nj->ni", rot, sway.position)
    dv = np.einsum("nij,nj->ni", rot, sway.velocity)
    da = np.einsum("nij,nj->ni", rot, sway.acceleration)
    return trunk._replace(
        position=trunk.position + d,
        velocity=trunk.velocity + np.cross(w, d) + dv,
        acceleration=trunk.acceleration + np.cross(wd, d) + np.cross(w, np.cross(w, d)) + 2.0 * np.cross(w, dv) + da,
    )


# --------------------------------------------------------------------------- benchmark


def _time(fn, repeat: int) -> tuple[dict[str, float], object]:
    out = fn()  # warm-up
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        runs.append(time.perf_counter() - t0)
    return stats(runs), out


def _difference(a: MotionPlan, b: MotionPlan) -> float:
    keys = ("q", "v", "a", "foot_position", "foot_velocity", "foot_acceleration", "trunk_position", "time")
    if a.q.shape != b.q.shape:
        return float("inf")
    return max(float(np.max(np.abs(getattr(a, k) - getattr(b, k)))) for k in keys)


def _robot(scenario: Scenario) -> LeggedRobot:
    from hexapod_pin.pipeline import robot_for

    return robot_for(scenario)


STAGES = ("initial_pose", "contact_schedule", "foot_motion", "nominal_trunk", "plan_trunk", "solve_on_terrain",
          "assemble_plan")  # names in hexapod_pin.motion.build; "other" includes the terrain frames below the feet


def stage_times(scenario: Scenario, robot: LeggedRobot, repeat: int) -> dict[str, float]:
    """Median wall time [s] per plan stage of ``build_plan`` (the stage functions of
    :mod:`hexapod_pin.motion.build` wrapped for the measurement; the rest is "other")."""
    from hexapod_pin.motion import build as stages

    totals = dict.fromkeys([*STAGES, "other"], 0.0)
    runs: list[dict[str, float]] = []
    saved = {}

    def wrapped(name: str, fn):
        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                totals[name] += time.perf_counter() - t0
        return timed

    try:
        for name in STAGES:
            saved[name] = getattr(stages, name)
            setattr(stages, name, wrapped(name, saved[name]))
        stages.build_plan(scenario, robot)
        for _ in range(repeat):
            for key in totals:
                totals[key] = 0.0
            t0 = time.perf_counter()
            stages.build_plan(scenario, robot)
            totals["other"] = time.perf_counter() - t0 - sum(totals[n] for n in STAGES)
            runs.append(dict(totals))
    finally:
        for name, fn in saved.items():
            setattr(stages, name, fn)
    return {key: float(np.median([r[key] for r in runs])) for key in totals}


def _rim_arguments(scenario: Scenario, robot: LeggedRobot) -> tuple:
    """The arguments of the plan's one ``support_pad_centres`` call (the pad-rim fixed point)."""
    import hexapod_pin.motion.pad_contact as pad_contact

    captured: list[tuple] = []
    original = pad_contact.support_pad_centres

    def spy(*args):
        captured.append(args)
        return original(*args)

    pad_contact.support_pad_centres = spy
    try:
        build_plan(scenario, robot)
    finally:
        pad_contact.support_pad_centres = original
    return captured[0]


def rim_fixed_point_rows(repeat: int) -> tuple[list[dict], dict]:
    """The pad-rim fixed point, Case I at h = 0.05 s and 1 ms: the whole-array iteration it replaced
    (tests/pad_contact_reference.py) against the library's support-entry one, CPU time in one process
    (alternating, medians), and their max |G difference| per level in units of the tolerances."""
    import sys

    sys.path.insert(0, str(ROOT / "tests"))
    from pad_contact_reference import support_pad_centres as reference

    from hexapod_pin.motion.pad_contact import support_pad_centres
    from hexapod_pin.motion.rim_fixed_point import TOLERANCE

    rows, results = [], {}
    for label, h in (("Case I, h = 0.05 s", 0.05), ("Case I, h = 1 ms", 1e-3)):
        scenario = dataclasses.replace(load_scenario("staircase"), time_step=h)
        args = _rim_arguments(scenario, _robot(scenario))
        n_rep = max(2, repeat // 5) if h < 0.01 else repeat
        old_times, new_times = [], []
        for _ in range(n_rep):
            t0 = time.process_time()
            old = reference(*args)
            t1 = time.process_time()
            new = support_pad_centres(*args)
            new_times.append(time.process_time() - t1)
            old_times.append(t1 - t0)
        diff = max(float(np.max(np.abs(a - b))) / tol for a, b, tol in zip(new[0], old[0], TOLERANCE))
        before, after = float(np.median(old_times)), float(np.median(new_times))
        rows.append({"case": label, "before": before * 1e3, "after": after * 1e3, "ratio": before / after,
                     "diff": diff})
        results[f"rim fixed point, {label}"] = {"before_cpu_s": before, "after_cpu_s": after, "diff_in_tol": diff}
    return rows, results


def main() -> int:
    args = parser(__doc__.splitlines()[0]).parse_args()
    repeat = args.repeat or (3 if args.quick else 15)
    info = machine_info()
    print_machine(info)
    cases = [("Case I, h = 0.05 s", "staircase", 0.05), ("Case I, h = 1 ms", "staircase", 1e-3),
             ("Case II, h = 0.08 s", "flat_floor", None)]
    if not args.quick:
        cases.append(("solo12 walk (numeric IK), h = 0.02 s", "solo12_walk", 0.02))
    rows, results = [], {}
    for label, name, h in cases:
        scenario = load_scenario(name)
        if h is not None:
            scenario = dataclasses.replace(scenario, time_step=h)
        robot = _robot(scenario)
        n_rep = max(2, repeat // 5) if (h is not None and h < 0.01) or "solo" in name else repeat
        before, old_plan = _time(partial(old_build_plan, scenario, robot), n_rep)
        check, _ = _time(partial(check_scenario, scenario), n_rep)
        after, new_plan = _time(partial(build_plan, scenario, robot), n_rep)
        n = new_plan.n_steps
        rows.append({"case": label, "samples": n, "before": before["median"] / 1e3, "check": check["median"] / 1e3,
                     "after": after["median"] / 1e3, "ratio": before["median"] / after["median"],
                     "per_sample": after["median"] / n, "diff": _difference(old_plan, new_plan)})
        results[label] = {"before": before, "after": after, "reach_check": check, "samples": n}
    print_table("build_plan [ms], median over repeated builds", rows,
                [("case", "case", ""), ("samples", "samples", "{:d}"), ("before", "before [ms]", "{:.2f}"),
                 ("check", "reach check (in before's constructor) [ms]", "{:.2f}"),
                 ("after", "after [ms]", "{:.2f}"), ("ratio", "before/after", "{:.1f}"),
                 ("per_sample", "after per sample [us]", "{:.2f}"), ("diff", "max |plan diff|", "{:.1e}")])
    fine = dataclasses.replace(load_scenario("staircase"), time_step=1e-3)
    per_stage = stage_times(fine, _robot(fine), max(2, repeat // 5))
    n_fine = build_plan(fine, _robot(fine)).n_steps
    print_table(f"build_plan by stage, Case I, h = 1 ms ({n_fine} samples), medians", [
        {"stage": name, "ms": value * 1e3, "us": value / n_fine * 1e6} for name, value in per_stage.items()],
        [("stage", "stage (hexapod_pin.motion.build)", ""), ("ms", "[ms]", "{:.2f}"),
         ("us", "per sample [us]", "{:.2f}")])
    results["stages, Case I, h = 1 ms"] = per_stage
    warp = TimeWarp(2.5, 1.25, 8.75)
    old_warp = OldTimeWarp(2.5, 1.25, 8.75)
    tau = np.linspace(-0.1, 9.0, 1000)
    t_old, r_old = _time(lambda: old_warp.real_time(tau), repeat)
    t_new, r_new = _time(lambda: warp.real_time(tau), repeat)
    print_table("TimeWarp.real_time, 1000 values [us]", [
        {"impl": "bisection (before)", "median": t_old["median"]},
        {"impl": "closed form (after)", "median": t_new["median"], "ratio": t_old["median"] / t_new["median"],
         "diff": float(np.max(np.abs(np.asarray(r_old) - np.asarray(r_new))))}],
        [("impl", "implementation", ""), ("median", "median [us]", "{:.1f}"), ("ratio", "before/after", "{:.1f}"),
         ("diff", "max |t diff| [s]", "{:.1e}")])
    results["real_time_1000"] = {"before": t_old, "after": t_new}
    rim_rows, rim_results = rim_fixed_point_rows(repeat)
    print_table("pad-rim fixed point (support_pad_centres), process CPU [ms], medians", rim_rows,
                [("case", "case", ""), ("before", "whole arrays (before) [ms]", "{:.1f}"),
                 ("after", "support entries (after) [ms]", "{:.1f}"), ("ratio", "before/after", "{:.1f}"),
                 ("diff", "max |G diff| / tolerance", "{:.1e}")])
    results.update(rim_results)
    finish(args, "bench_plan", info, {k: v for k, v in results.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
