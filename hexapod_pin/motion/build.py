"""The motion plan, built by a short composition of named stages (:mod:`hexapod_pin.motion`).

:func:`build_plan` turns a :class:`~hexapod_pin.scenario.Scenario` into a :class:`MotionPlan`:
gait timing on the trunk's clock (:class:`~hexapod_pin.trajectory.TimeWarp`), trunk motion
along the path over the terrain trend, footholds, swing and slip trajectories
(:mod:`hexapod_pin.trajectory`), then the leg IK with joint rates and accelerations from the
leg Jacobian: analytic for the parametric hexapod (:mod:`hexapod_pin.kinematics`), numerical
with Pinocchio for any other robot (:mod:`hexapod_pin.leg_ik`, starting from the robot's
reference configuration). The dynamics reads the plan and never calls back into planning.

Stages (each a function testable alone): :func:`~hexapod_pin.motion.pose.initial_pose` (stances,
trunk start, path), :func:`~hexapod_pin.motion.contacts.contact_schedule` (phases, footholds),
:func:`~hexapod_pin.motion.feet.foot_motion` (support and swing feet on the time grid),
:func:`~hexapod_pin.motion.trunk_stage.plan_trunk` (the trunk planner, see
:mod:`hexapod_pin.motion.trunk`), :class:`~hexapod_pin.motion.ik.IKStage` (the leg IK).

Robots other than the hexapod: the nominal stance is the reference configuration's feet
relative to the trunk (``initial.joint_angles_deg`` / ``footholds.stance_deg`` override leg
joints), and the planner's trunk frame L0 (x right, y forward, z up) is the robot's base frame
rotated by the constant ``robot.base_rotation_in_trunk`` A^{L0 B}: ``q``'s quaternion is
A^{G0 B} = A^{G0 L0} A^{L0 B} and ``v``, ``a`` are in B (LOCAL); ``trunk_rotation`` stays
A^{G0 L0}.

Footholds: a support phase touching down at gait time ``g`` puts its foot at the stance
position relative to the trunk (the initial joint angles) *at mid-support* ``g + T_s / 2``,
propagated along the trunk path and projected vertically on the terrain; on stairs it is moved
along the direction of motion, as little as possible, to keep ``edge_margin`` + the slip
allowance away from every riser. The legs standing at the start keep their initial footholds
(the stance projected on the terrain, moved off the edges the same way), so ``q[0]`` differs
from the scenario's initial joint angles by that projection.

Pinocchio conventions (``docs/architecture.md``): ``q = [P0 in G0, quaternion xyzw of A^{G0 L0},
joints]``; the free-flyer velocity is LOCAL: ``v[:3] = R^T P0_dot``, ``v[3:6] = R^T omega``; its
acceleration ``a[:3] = R^T P0_ddot - v[3:6] x v[:3]``, ``a[3:6] = R^T omega_dot`` (the time
derivative of ``v``, as Pinocchio's ``pin.difference`` finite differences give).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from functools import partial

import numpy as np

from hexapod_pin.errors import ParameterError
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.motion.contacts import ContactSchedule, contact_schedule, gait_time, sample_times
from hexapod_pin.motion.feet import FootMotion, foot_motion
from hexapod_pin.motion.ik import IKStage, JointMotion
from hexapod_pin.motion.motion_plan import MotionPlan
from hexapod_pin.motion.pad_contact import pad_contact_of, resolved_pad_contact, rim_contact_feet
from hexapod_pin.motion.pose import InitialPose, initial_pose
from hexapod_pin.motion.reach import solve_on_terrain
from hexapod_pin.motion.touchdown_state import touchdown_states
from hexapod_pin.motion.trunk import TrunkContext, TrunkMotion, nominal_trunk
from hexapod_pin.motion.trunk_stage import plan_trunk
from hexapod_pin.scenario import Scenario, checked_scenario
from hexapod_pin.terrain import Terrain, make_terrain
from hexapod_pin.trajectory import TrunkState

_LOG = logging.getLogger(__name__)


def build_plan(scenario: Scenario, robot: LeggedRobot) -> MotionPlan:
    """Plan the whole run of ``scenario`` for ``robot``
    (:func:`hexapod_pin.robot_factory.robot_for` builds the scenario's robot).

    Raises :class:`~hexapod_pin.errors.KinematicsError` (leg, time, distance) when a planned foot
    is out of reach, :class:`~hexapod_pin.errors.ParameterError` for inconsistent scenario
    values found while planning (initial attitude off the terrain trend, no room on a tread, a
    walk longer than its staircase) and for the checks of
    :func:`~hexapod_pin.scenario.check_scenario` (robot parameter file, leg counts, reach; run once
    per scenario value).
    """
    checked_scenario(scenario)
    terrain = make_terrain(scenario.terrain)
    pose = initial_pose(scenario, robot, terrain)
    contacts = contact_schedule(scenario, pose, terrain)
    time = sample_times(scenario, contacts)
    feet = foot_motion(scenario, contacts, time)
    _log_landing_heights(scenario, contacts)
    nominal, clock = nominal_trunk(scenario, pose, contacts, time)
    ik = IKStage(robot, pose, feet, time, foot_targets(scenario, robot, pose, contacts, terrain, feet, time))
    feet_terrain = terrain.rotation(feet.position[..., :2])  # A^{G0 G} below the foot targets, (N, n, 3, 3)
    context = TrunkContext(scenario, robot, terrain, time, gait_time(contacts, clock, time), clock,
                           contacts.schedule, contacts, feet, feet_terrain[..., :, 2], nominal, pose, ik)
    trunk = plan_trunk(context)
    joints = solve_on_terrain(ik, trunk.state, scenario)
    plan = assemble_plan(scenario, pose, contacts, context, trunk, joints, feet_terrain)
    plan.touchdown_states = touchdown_states(context, trunk, joints, plan,  # off the grid (issue 12 item 6)
                                             partial(assemble_plan, scenario, pose, contacts, cycles=plan.cycle_times))
    return plan


def foot_targets(scenario: Scenario, robot: LeggedRobot, pose: InitialPose, contacts: ContactSchedule,
                 terrain: Terrain, feet: FootMotion, time: np.ndarray) -> Callable[[TrunkState], FootMotion] | None:
    """The IK stage's trunk-dependent foot targets: the pad-rim contact
    (``footholds.pad_contact = "rim"``, :mod:`hexapod_pin.motion.pad_contact`), else None."""
    if resolved_pad_contact(scenario, robot, pose.geometry) != "rim":
        return None
    pad_contact_of(robot)  # a robot with pads
    if pose.geometry is None:
        raise ParameterError("footholds.pad_contact", "rim", "'centre' for a robot without the analytic leg IK")
    geometry = pose.geometry
    return partial(rim_contact_feet, scenario, robot, geometry, contacts, terrain, feet=feet, time=time)


def terrain_normals(terrain: Terrain, feet: FootMotion) -> np.ndarray:
    """Unit terrain normals (N, n, 3) in G0 vertically below the foot targets."""
    return terrain.rotation(feet.position[..., :2])[..., :, 2]


def cycle_times(scenario: Scenario, contacts: ContactSchedule) -> np.ndarray:
    """Real durations (n_cycles,) [s] between the gait-cycle boundaries (the last ends with the plan)."""
    inner = contacts.real_time(np.arange(1, scenario.n_cycles) * scenario.cycle_time)
    bounds = np.concatenate([[0.0], np.atleast_1d(inner), [contacts.t_last]])
    return np.diff(bounds)


def _log_landing_heights(scenario: Scenario, contacts: ContactSchedule) -> None:
    """Informative: footholds sit on the terrain, ``swing.landing_height`` only describes them."""
    lh = contacts.landing_heights
    if scenario.swing.landing_height is None or lh.size == 0:
        return
    off = np.abs(lh - scenario.swing.landing_height) > scenario.swing.clearance
    if np.any(off):
        _LOG.info(
            "%d of %d swings land %.4g..%.4g m above their lift-off point, not %.4g m (swing.landing_height)",
            int(off.sum()), lh.size, lh.min(), lh.max(), scenario.swing.landing_height,
        )


def assemble_plan(scenario: Scenario, pose: InitialPose, contacts: ContactSchedule, context: TrunkContext,
                  trunk: TrunkMotion, joints: JointMotion, feet_terrain: np.ndarray | None = None, *,
                  cycles: np.ndarray | None = None) -> MotionPlan:
    """The :class:`MotionPlan` of the stages' results; ``feet_terrain`` (N, n, 3, 3): the terrain
    frames A^{G0 G} below ``context.feet``'s targets when already computed (used where the plan's
    feet are those); ``cycles``: :func:`cycle_times` when already computed (the touchdown states reuse
    the plan's)."""
    state = trunk.state
    feet = context.feet if joints.feet is None else joints.feet
    if feet_terrain is None or feet is not context.feet or feet.ground_xy is not None:
        ground_xy = feet.position[..., :2] if feet.ground_xy is None else feet.ground_xy
        feet_terrain = context.terrain.rotation(ground_xy)
    notes = {
        "gait_start_offset": contacts.g0,
        "trunk_stop_time": contacts.warp.t_stop,
        "end_time": contacts.t_last,
        "horizontal_speed": pose.speed,
        "body_height": pose.body_height,
    }
    margin = None if trunk.balance_margin is None else np.asarray(trunk.balance_margin, dtype=float)
    return MotionPlan(
        time=context.time, gait_time=context.gait_time, q=joints.q, v=joints.v, a=joints.a,
        trunk_position=state.position, trunk_rotation=state.rotation, trunk_velocity=state.velocity,
        trunk_angular_velocity=state.angular_velocity, trunk_acceleration=state.acceleration,
        trunk_angular_acceleration=state.angular_acceleration,
        foot_position=feet.position, foot_velocity=feet.velocity, foot_acceleration=feet.acceleration,
        support=feet.support, terrain_rotation=feet_terrain,
        slip_velocity=feet.slip_velocity, foothold=feet.foothold, near_singular=joints.near_singular,
        touchdowns=feet.touchdowns, cycle_times=cycle_times(scenario, contacts) if cycles is None else cycles,
        scenario=scenario,
        notes=notes, balance_margin=margin,
    )


__all__ = ["assemble_plan", "build_plan", "cycle_times", "gait_time", "terrain_normals"]
