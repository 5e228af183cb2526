"""The whole robot at the touchdown instants, off the plan's uniform grid (issue 12 item 6).

The plan samples ``time = k h`` (a contract many modules read); a foot lands at its phase's exact
instant ``t_td``, up to one step before its first support sample. The impact needs the locked robot
there, so :func:`touchdown_states` evaluates the plan's own stages at the touchdown instants and
returns them as a small :class:`~hexapod_pin.motion.motion_plan.MotionPlan` (one sample per distinct
touchdown instant), attached to the plan as ``plan.touchdown_states``; the grid is unchanged.

Per stage, at a time ``t`` with neighbouring samples ``t_(k-1) < t <= t_k``:

* trunk: the nominal trunk (:func:`~hexapod_pin.motion.trunk.nominal_trunk`, a closed form of t)
  plus the trunk planner's correction of it (zero for ``"cubic"``). ``"balance"`` moves the trunk
  horizontally by a C2 cubic with piecewise-linear acceleration through knots that are grid samples,
  so between two samples its correction is that cubic's segment, evaluated by the planner's own
  :func:`~hexapod_pin.motion.trunk_balance.interpolate` from the samples' offset, rate and
  acceleration (exact for the spline; where the planner corrected a sample's acceleration, a line
  support, the correction is interpolated linearly). A planner that changes the attitude gets None
  (no off-grid states; the impacts then start at the first support sample, as before).
* feet, ``"centre"`` contact: :func:`~hexapod_pin.motion.feet.foot_motion` at t (a closed form).
* feet, ``"rim"`` contact (:mod:`hexapod_pin.motion.pad_contact`: pad centres from a fixed point over
  the whole grid, with the rolled distance integrated along each support run): a leg in the same
  phase at both samples and at t is read from the plan's pad-centre motion by the quintic Hermite
  interpolant of its position, velocity and acceleration at the two samples (error O(h^6 G^(6)));
  a leg whose phase changes between them (the landing legs) by the second-order Taylor expansion
  from the sample in its phase at t, the rule the pad-rim stage uses for its swings' end points,
  so the landing pad centre is where the replanned swing ends. The ground point under a support
  pad is its lowest rim point ``H = G - R e`` (:func:`~hexapod_pin.motion.pad_contact.rim_offset`,
  from the IK's tibia axis), the slip the nominal contact point's (as the stage does).
* legs: the plan's IK stage (:class:`~hexapod_pin.motion.ik.IKStage`) on that trunk and those feet:
  q, v, a of the whole robot (the landing feet in support, moving with their support motion: the
  state just after touchdown; the velocity into the ground before it is the touchdown event's).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from hexapod_pin.kinematics import tibia_axes
from hexapod_pin.motion.contacts import EPS, ContactSchedule, gait_time
from hexapod_pin.motion.feet import FootMotion, foot_motion, phase_table
from hexapod_pin.motion.ik import IKStage, JointMotion
from hexapod_pin.motion.motion_plan import MotionPlan
from hexapod_pin.motion.pad_contact import contact_points, pad_contact_of, rim_offset
from hexapod_pin.motion.pose import InitialPose
from hexapod_pin.motion.trunk import TrunkContext, TrunkMotion, nominal_trunk
from hexapod_pin.terrain import Terrain
from hexapod_pin.trajectory import TrunkState

#: Largest difference [rad] between a planner's and the nominal trunk attitude treated as none.
ATTITUDE_TOLERANCE = 1e-12


def quintic_hermite(t0: float, t1: float, start: tuple[np.ndarray, ...], end: tuple[np.ndarray, ...],
                    t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration at ``t`` of the quintic through (p, v, a) ``start`` at ``t0`` and
    ``end`` at ``t1`` (arrays of any equal shape; the coefficients of u = (t - t0) / (t1 - t0))."""
    h = t1 - t0
    p0, v0, a0 = start
    p1, v1, a1 = end
    big_p = p1 - p0 - h * v0 - 0.5 * h * h * a0
    big_v = h * (v1 - v0) - h * h * a0
    big_a = h * h * (a1 - a0)
    c = [p0, h * v0, 0.5 * h * h * a0, 10.0 * big_p - 4.0 * big_v + 0.5 * big_a,
         -15.0 * big_p + 7.0 * big_v - big_a, 6.0 * big_p - 3.0 * big_v + 0.5 * big_a]
    u = (t - t0) / h
    pos = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))))  # Horner
    vel = (c[1] + u * (2.0 * c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * 5.0 * c[5])))) / h
    acc = (2.0 * c[2] + u * (6.0 * c[3] + u * (12.0 * c[4] + u * 20.0 * c[5]))) / (h * h)
    return pos, vel, acc


def taylor(sample: tuple[np.ndarray, ...], dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Second-order Taylor expansion of (p, v, a) by ``dt`` [s] (the acceleration held)."""
    p, v, a = sample
    return p + v * dt + 0.5 * a * dt * dt, v + a * dt, a


def trunk_at(context: TrunkContext, trunk: TrunkMotion, times: np.ndarray) -> TrunkState | None:
    """The planner's trunk at ``times`` (module docstring); None for a planner changing the attitude."""
    nominal, grid = nominal_trunk(context.scenario, context.pose, context.contacts, times)[0], context.nominal
    planned = trunk.state
    turned = max(float(np.max(np.abs(planned.rotation - grid.rotation))),
                 float(np.max(np.abs(planned.angular_velocity - grid.angular_velocity))),
                 float(np.max(np.abs(planned.angular_acceleration - grid.angular_acceleration))))
    if turned > ATTITUDE_TOLERANCE:
        return None
    d = planned.position - grid.position
    if not np.any(d) and np.array_equal(planned.velocity, grid.velocity) \
            and np.array_equal(planned.acceleration, grid.acceleration):
        return nominal
    from hexapod_pin.motion.trunk_balance import interpolate  # the balance planner's own spline

    off, vel, acc = interpolate(times, context.time, d, planned.velocity - grid.velocity,
                                planned.acceleration - grid.acceleration)
    return nominal._replace(position=nominal.position + off, velocity=nominal.velocity + vel,
                            acceleration=nominal.acceleration + acc)


def _closed_phase(contacts: ContactSchedule, times: np.ndarray) -> np.ndarray:
    """Each leg's phase index (m, n) at ``times``, a lift-off instant counted to the support ending there
    (the plan's closed support intervals; a touchdown instant starts the support)."""
    table, pid = phase_table(contacts, times)
    lifting = ~table.support[pid] & (np.abs(times[:, None] - table.t_start[pid]) <= EPS)
    return np.where(lifting, pid - 1, pid)


def _grid_phases(contacts: ContactSchedule, grid: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, ...]:
    """The sample at or after each time (k >= 1) and each leg's phase (:func:`_closed_phase`) at the
    times, at the samples k - 1 and at the samples k."""
    after = np.clip(np.searchsorted(grid, times - EPS), 1, grid.size - 1)
    at, before_phase, after_phase = np.split(_closed_phase(contacts, np.concatenate(
        [times, grid[after - 1], grid[after]])), 3)
    return after, at, before_phase, after_phase


def rim_feet_at(plan_feet: FootMotion, nominal: FootMotion, contacts: ContactSchedule, grid: np.ndarray,
                times: np.ndarray) -> FootMotion:
    """The pad-rim stage's foot targets (pad centres) at ``times`` (module docstring), the ground point
    still at the nominal feet (set by :func:`with_rim_ground`); ``nominal``: :func:`foot_motion` there."""
    after, at, before_phase, after_phase = _grid_phases(contacts, grid, times)
    series = (plan_feet.position, plan_feet.velocity, plan_feet.acceleration)
    pos, vel, acc = (np.array(x, copy=True) for x in (nominal.position, nominal.velocity, nominal.acceleration))
    for m, (k, t) in enumerate(zip(after.tolist(), times.tolist())):
        start = tuple(x[k - 1] for x in series)
        end = tuple(x[k] for x in series)
        smooth = quintic_hermite(float(grid[k - 1]), float(grid[k]), start, end, t)
        from_after, from_before = taylor(end, t - float(grid[k])), taylor(start, t - float(grid[k - 1]))
        for leg in range(pos.shape[1]):
            same_after, same_before = at[m, leg] == after_phase[m, leg], at[m, leg] == before_phase[m, leg]
            pick = smooth if same_after and same_before else from_after if same_after else (
                from_before if same_before else None)
            if pick is not None:
                pos[m, leg], vel[m, leg], acc[m, leg] = (x[leg] for x in pick)
    return nominal._replace(position=pos, velocity=vel, acceleration=acc)


def with_rim_ground(axes_in_world: np.ndarray, feet: FootMotion, nominal: FootMotion, terrain: Terrain,
                    radius: float, depth: float) -> FootMotion:
    """``feet`` with the pad-rim stage's ground points (the lowest rim point H = G - R e under each support
    pad, ``axes_in_world`` (m, n, 3) the tibia axes; the normal taken at H after one refinement) and
    material slip (the nominal contact point's)."""
    sup = feet.support
    ground = feet.position[..., :2].copy()
    normal = terrain.normal(ground)
    zeros = np.zeros_like(axes_in_world)
    for _ in range(2):
        offset = rim_offset(axes_in_world, zeros, zeros, normal, radius)[0]
        ground = np.where(sup[..., None], feet.position[..., :2] - offset[..., :2], feet.position[..., :2])
        normal = terrain.normal(ground)
    slip = np.where(sup[..., None], contact_points(terrain, nominal, depth)[1], 0.0)
    return feet._replace(slip_velocity=slip, ground_xy=ground)


#: ``assemble(context, trunk, joints)``: the plan of the stages' results (build_plan's assemble_plan).
Assemble = Callable[[TrunkContext, TrunkMotion, JointMotion], MotionPlan]


def touchdown_states(context: TrunkContext, trunk: TrunkMotion, joints: JointMotion, plan: MotionPlan,
                     assemble: Assemble, times: np.ndarray | None = None) -> MotionPlan | None:
    """The plan's stages at the distinct touchdown instants (or at ``times`` [s], each after the first
    sample), as a MotionPlan on those instants (made by ``assemble``); None without touchdowns or for a
    planner that turns the trunk (module docstring)."""
    if times is None:
        times = np.unique([e.time for e in plan.touchdowns])
    times = np.asarray(times, dtype=float)
    if times.size == 0 or plan.n_steps < 2:
        return None
    scenario, contacts = context.scenario, context.contacts
    trunk_td = trunk_at(context, trunk, times)
    if trunk_td is None:
        return None
    nominal = foot_motion(scenario, contacts, times)
    rim = joints.feet is not None
    feet = rim_feet_at(joints.feet, nominal, contacts, context.time, times) if joints.feet is not None else nominal
    ik = IKStage(context.robot, context.pose, feet, times)
    solved = ik.solve(trunk_td)
    if rim:
        feet = _rim_ground(context, trunk_td, solved, feet, nominal)
    clock = gait_time(contacts, contacts.warp.clock(times), times)
    sub = dataclasses.replace(context, time=times, gait_time=clock, feet=feet, nominal=trunk_td, ik=ik)
    return assemble(sub, TrunkMotion(trunk_td), solved._replace(feet=feet))


def _rim_ground(context: TrunkContext, trunk: TrunkState, solved: JointMotion, feet: FootMotion,
                nominal: FootMotion) -> FootMotion:
    pose: InitialPose = context.pose
    assert pose.geometry is not None  # the pad-rim contact needs the analytic leg IK
    robot = context.robot
    angles = np.stack([solved.q[:, robot.leg_q_indices[i]] for i in range(robot.n_legs)], axis=1)
    axes = np.einsum("mij,mlj->mli", trunk.rotation, tibia_axes(pose.geometry, angles))
    pad = pad_contact_of(robot)
    return with_rim_ground(axes, feet, nominal, context.terrain, pad.radius, pad.depth)


__all__ = ["Assemble", "quintic_hermite", "rim_feet_at", "taylor", "touchdown_states", "trunk_at", "with_rim_ground"]
