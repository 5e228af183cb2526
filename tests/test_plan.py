"""MotionPlan: IK -> Pinocchio FK, derivative consistency (joints and free flyer), feet on the
terrain, swing clearance, continuity, the paper's timing, save/load and gait/path properties."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hexapod_pin.errors import ParameterError
from hexapod_pin.gait import GaitConfig, GaitSchedule
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.pipeline import robot_for
from hexapod_pin.plan import MotionPlan, build_plan
from hexapod_pin.scenario import Scenario, load_scenario
from hexapod_pin.terrain import make_terrain
from hexapod_pin.trajectory import PathConfig

SCENARIOS = ("staircase", "flat_floor")
DENSE_STEP = 1e-3  # [s] for the finite-difference and dense-sampling checks
PAPER_CYCLES = {"staircase": (3.0, 2.6, 3.0), "flat_floor": (2.88, 2.4, 2.88)}


@pytest.fixture(scope="module", params=SCENARIOS)
def plan(request: pytest.FixtureRequest) -> MotionPlan:
    scenario = load_scenario(request.param)
    return build_plan(scenario, robot_for(scenario))


@pytest.fixture(scope="module", params=SCENARIOS)
def dense_plan(request: pytest.FixtureRequest) -> MotionPlan:
    scenario = dataclasses.replace(load_scenario(request.param), time_step=DENSE_STEP)
    return build_plan(scenario, robot_for(scenario))


def _robot(plan: MotionPlan) -> LeggedRobot:
    return LeggedRobot.hexapod(plan.scenario.robot_params())


def _contact_points(plan: MotionPlan) -> np.ndarray:
    """The points standing on the ground (N, n, 3) [m] in G0: the pad's lowest rim point, from
    Pinocchio's foot frames at the planned q (the hexapods' default pad-rim contact, issue 12 item 1;
    the foot frame is the pad's bottom-face centre, the pad's axis its z axis)."""
    robot = _robot(plan)
    assert robot.params is not None
    radius = 0.5 * robot.params.foot_pad.diameter
    frames = [(robot.foot_positions(q), robot.foot_rotations(q)) for q in plan.q]
    centre, axis = np.array([f[0] for f in frames]), np.array([f[1][..., 2] for f in frames])
    normal = plan.terrain_rotation[..., :, 2]
    u = normal - np.einsum("...i,...i->...", normal, axis)[..., None] * axis
    return centre - radius * u / np.linalg.norm(u, axis=-1, keepdims=True)


def _slid_distance(plan: MotionPlan) -> np.ndarray:
    """How far (N, n) [m] the material contact point has slid since its support began: the planned slip
    velocity integrated over each support run (trapezoid). The contact point itself moves by this plus
    the pad's rolling on its rim (tests/test_pad_contact.py checks the slip against Pinocchio)."""
    out = np.zeros(plan.support.shape)
    for leg in range(plan.support.shape[1]):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], plan.support[:, leg].astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            v = plan.slip_velocity[a:b, leg]
            steps = 0.5 * np.diff(plan.time[a:b])[:, None] * (v[:-1] + v[1:])
            out[a:b, leg] = np.linalg.norm(np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)]), axis=-1)
    return out


def _touchdown_mask(plan: MotionPlan, width: int = 3) -> np.ndarray:
    mask = np.zeros(plan.n_steps, dtype=bool)
    for e in plan.touchdowns:
        mask[max(e.step - width, 0) : e.step + width] = True
    return mask


def test_shapes_and_no_nan(plan: MotionPlan) -> None:
    n, legs = plan.n_steps, 6
    assert plan.q.shape == (n, 25) and plan.v.shape == (n, 24) and plan.a.shape == (n, 24)
    assert plan.foot_position.shape == (n, legs, 3) and plan.terrain_rotation.shape == (n, legs, 3, 3)
    assert plan.support.dtype == bool and plan.near_singular.shape == (n, legs)
    for name in ("q", "v", "a", "foot_position", "foot_velocity", "foot_acceleration", "slip_velocity"):
        assert np.all(np.isfinite(getattr(plan, name))), name
    np.testing.assert_allclose(np.diff(plan.time), plan.scenario.time_step, atol=1e-12)
    assert not plan.near_singular.any()


def test_ik_reproduces_pinocchio_fk_every_step(plan: MotionPlan) -> None:
    robot = _robot(plan)
    err = max(np.abs(robot.foot_positions(plan.q[k]) - plan.foot_position[k]).max() for k in range(plan.n_steps))
    assert err < 1e-9
    # the trunk part of q is the planned pose
    for k in range(0, plan.n_steps, 10):
        rot = pin.Quaternion(plan.q[k, 3:7]).toRotationMatrix()
        np.testing.assert_allclose(rot, plan.trunk_rotation[k], atol=1e-12)


def test_joint_rates_and_accelerations_match_finite_differences(dense_plan: MotionPlan) -> None:
    """Central differences of the planned q (joints) and v at h = 1 ms, away from the touchdown
    velocity jumps (and, for accelerations, from acceleration discontinuities of the C1 cubic
    steps): |dq/dt - v| < 2e-2 rad/s, |dv/dt - a| < 2.5 rad/s^2 (O(h^2) truncation; joint
    accelerations reach ~140 rad/s^2)."""
    p, h = dense_plan, DENSE_STEP
    keep = ~_touchdown_mask(p)[1:-1]
    fd_v = (p.q[2:, 7:] - p.q[:-2, 7:]) / (2 * h)
    assert np.abs(fd_v - p.v[1:-1, 6:]).max(axis=1)[keep].max() < 2e-2
    jump = np.abs(np.diff(p.a, axis=0)).max(axis=1)
    disc = np.zeros(p.n_steps, dtype=bool)
    for k in np.flatnonzero(jump > 50 * np.median(jump) + 1e-3):
        disc[max(k - 2, 0) : k + 3] = True
    keep_a = keep & ~disc[1:-1]
    assert keep_a.mean() > 0.95
    fd_a = (p.v[2:] - p.v[:-2]) / (2 * h)
    assert np.abs(fd_a - p.a[1:-1]).max(axis=1)[keep_a].max() < 2.5


def test_free_flyer_velocity_is_local_and_matches_pin_difference(dense_plan: MotionPlan) -> None:
    p, h = dense_plan, DENSE_STEP
    model = _robot(p).model
    for k in range(1, p.n_steps - 1, 37):
        fd = pin.difference(model, p.q[k - 1], p.q[k + 1]) / (2 * h)
        np.testing.assert_allclose(fd[:6], p.v[k, :6], atol=1e-6)
        rt = p.trunk_rotation[k].T
        np.testing.assert_allclose(p.v[k, :3], rt @ p.trunk_velocity[k], atol=1e-12)
        np.testing.assert_allclose(p.v[k, 3:6], rt @ p.trunk_angular_velocity[k], atol=1e-12)
    fd_a = (p.v[2:, :6] - p.v[:-2, :6]) / (2 * h)
    assert np.abs(fd_a - p.a[1:-1, :6]).max() < 1e-3


def test_support_feet_on_terrain_with_bounded_slip(dense_plan: MotionPlan) -> None:
    p = dense_plan
    terrain = make_terrain(p.scenario.terrain)
    contact = _contact_points(p)
    gap = contact[..., 2] - terrain.height(contact[..., :2])
    slip = np.linalg.norm(contact - p.foothold, axis=-1)
    assert np.all(np.abs(gap[p.support]) <= 1e-9 + slip[p.support])
    assert _slid_distance(p)[p.support].max() <= 0.002
    assert np.all(terrain.distance_to_edge(p.foothold[..., :2])[p.support] >= p.scenario.footholds.edge_margin)
    # slip velocity: zero in swing, in the terrain plane in support
    assert np.all(p.slip_velocity[~p.support] == 0.0)
    normal = p.terrain_rotation[..., :, 2]
    assert np.abs(np.einsum("nli,nli->nl", p.slip_velocity, normal)).max() < 1e-12
    assert np.linalg.norm(p.slip_velocity, axis=-1).max() <= p.scenario.slip.speed + 1e-15


def test_swing_clears_terrain(dense_plan: MotionPlan) -> None:
    """Dense sampling of every swing: the whole pad (radius 10 mm) stays above the terrain, and
    while the foot holds its apex it is at least ``swing.clearance`` above the ground under it."""
    p = dense_plan
    terrain = make_terrain(p.scenario.terrain)
    cfg = p.scenario.swing
    swing = ~p.support
    ring = 0.01 * np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
    xy = p.foot_position[..., :2][swing]
    z = p.foot_position[..., 2][swing]
    ground = np.max([terrain.height(xy + d) for d in np.vstack([[0.0, 0.0], ring])], axis=0)
    assert (z - ground).min() >= -1e-9
    worst_apex = np.inf
    for leg in range(6):
        runs = np.flatnonzero(np.diff(swing[:, leg].astype(int)))
        for start, end in zip(runs[::2], runs[1::2]):
            u = (np.arange(start + 1, end + 1) - start) / (end + 1 - start)
            hold = (u > cfg.rise + 0.01) & (u < 1 - cfg.descent - 0.01)
            ks = np.arange(start + 1, end + 1)[hold]
            if ks.size:
                under = terrain.height(p.foot_position[ks, leg, :2])
                worst_apex = min(worst_apex, float((p.foot_position[ks, leg, 2] - under).min()))
    assert worst_apex >= cfg.clearance - 1e-9


def test_continuity_at_phase_switches(dense_plan: MotionPlan) -> None:
    """Feet C1 except the touchdown impact (the velocity jumps by the event's velocity); trunk C2."""
    p, h = dense_plan, DENSE_STEP
    dv = np.linalg.norm(np.diff(p.foot_velocity, axis=0), axis=-1)  # (N-1, n)
    amax = np.linalg.norm(p.foot_acceleration, axis=-1).max()
    td = np.zeros_like(dv, dtype=bool)
    for e in p.touchdowns:
        td[e.step - 1, e.leg - 1] = True
        jump = p.foot_velocity[e.step, e.leg - 1] - p.foot_velocity[e.step - 1, e.leg - 1]
        np.testing.assert_allclose(-jump, e.velocity_in_world, atol=amax * h * 1.5 + 1e-4)
    assert dv[~td].max() <= amax * h * 1.01
    # lift-off: the foot is at rest at the end of support and at the start of swing
    lift = p.support[:-1] & ~p.support[1:]
    assert np.linalg.norm(p.slip_velocity[:-1][lift], axis=-1).max() < 1e-6  # slip (contact point) ends at rest
    # trunk: position/velocity/acceleration continuous (acceleration changes by O(jerk h))
    assert np.abs(np.diff(p.trunk_acceleration, axis=0)).max() < 1e-3
    assert np.abs(np.diff(p.trunk_velocity, axis=0)).max() < 1e-3
    # trunk starts and ends at rest
    assert np.abs(p.trunk_velocity[[0, -1]]).max() < 1e-12


def test_touchdown_events(plan: MotionPlan) -> None:
    speed = plan.scenario.swing.touchdown_speed
    assert len(plan.touchdowns) >= 12
    for e in plan.touchdowns:
        assert plan.support[e.step, e.leg - 1]
        assert e.step == 0 or not plan.support[e.step - 1, e.leg - 1]
        assert plan.time[e.step] >= e.time - 1e-9 and plan.time[e.step] - e.time < plan.scenario.time_step
        assert np.linalg.norm(e.velocity_in_world) == pytest.approx(speed)
        assert e.velocity_in_world[2] < 0


@pytest.mark.parametrize("name", SCENARIOS)
def test_cycle_times_close_to_paper(name: str) -> None:
    """Ours: T_c + T_s/2, T_c, T_c + T_s/2 (start-up and slow-down of the trunk)."""
    scenario = load_scenario(name)
    plan = build_plan(scenario, robot_for(scenario))
    paper = np.array(PAPER_CYCLES[name])
    assert plan.cycle_times.shape == (3,)
    np.testing.assert_allclose(plan.cycle_times, paper, rtol=0.10)
    assert plan.cycle_times.sum() == pytest.approx(paper.sum(), rel=0.10)
    assert plan.time[-1] >= plan.cycle_times.sum() - 1e-9


def test_case_i_trunk_parallel_to_stair_slope() -> None:
    scenario = load_scenario("staircase")
    plan = build_plan(scenario, robot_for(scenario))
    pitch = np.arctan2(plan.trunk_rotation[:, 2, 1], plan.trunk_rotation[:, 1, 1])
    np.testing.assert_allclose(pitch, np.arctan(0.05 / 0.25), atol=1e-12)
    np.testing.assert_allclose(plan.trunk_position[0], [0.0, 0.412, 0.235], atol=1e-12)
    v = plan.trunk_velocity
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() == pytest.approx(0.1, rel=1e-9)
    # velocity parallel to the slope
    moving = speed > 1e-6
    np.testing.assert_allclose(v[moving, 2] / v[moving, 1], 0.05 / 0.25, atol=1e-9)


def test_save_load_round_trip(plan: MotionPlan, tmp_path: Path) -> None:
    path = plan.save(tmp_path / "plan.npz")
    back = MotionPlan.load(path)
    for f in dataclasses.fields(MotionPlan):
        a, b = getattr(plan, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype
    assert back.scenario == plan.scenario
    assert len(back.touchdowns) == len(plan.touchdowns)
    for e, f in zip(plan.touchdowns, back.touchdowns):
        assert (e.leg, e.step, e.time) == (f.leg, f.step, f.time)
        np.testing.assert_array_equal(e.velocity_in_world, f.velocity_in_world)


def test_support_follows_gait_schedule(plan: MotionPlan) -> None:
    sc = plan.scenario
    schedule = GaitSchedule(sc.gait, sc.cycle_time)
    g_end = sc.n_cycles * sc.cycle_time
    events = np.array([e.time for e in schedule.events(g_end)])
    g = plan.gait_time
    away = np.min(np.abs(g[:, None] - events[None]), axis=1) > 1e-6
    walking = away & (g < g_end - 1e-6) & (plan.time > 0)  # at t = 0 every foot stands
    assert plan.support[0].all()
    np.testing.assert_array_equal(plan.support[walking], schedule.support(g[walking]))
    assert plan.support[-1].all()


# --------------------------------------------------------------------------- properties


def _flat_scenario(gait: GaitConfig, path: PathConfig, speed: float, stroke: float) -> Scenario:
    base = load_scenario("flat_floor")
    motion = dataclasses.replace(base.motion, speed=speed, stroke=stroke)
    support = stroke / speed
    swing = support * (1 - gait.resolved_duty_factor) / gait.resolved_duty_factor
    step = min(0.05, support / 5, swing / 5)
    return dataclasses.replace(base, gait=gait, path=path, motion=motion, time_step=step, n_cycles=2)


gaits = st.one_of(
    st.builds(GaitConfig, kind=st.just("tripod"), duty_factor=st.floats(0.5, 0.75)),
    st.builds(GaitConfig, kind=st.just("ripple"), duty_factor=st.floats(0.67, 0.8)),
    st.builds(GaitConfig, kind=st.just("wave"), duty_factor=st.floats(0.84, 0.9)),
)
paths = st.one_of(
    st.just(PathConfig()),
    st.builds(PathConfig, kind=st.just("crab"), crab_angle_deg=st.floats(-60, 60)),
    st.builds(PathConfig, kind=st.just("turning"),
              turning_radius=st.floats(0.6, 3.0) | st.floats(-3.0, -0.6)),
    st.builds(PathConfig, kind=st.just("spinning"), clockwise=st.booleans()),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(gait=gaits, path=paths, speed=st.floats(0.02, 0.12), stroke=st.floats(0.02, 0.07))
def test_gait_and_path_invariants(gait: GaitConfig, path: PathConfig, speed: float, stroke: float) -> None:
    try:
        scenario = _flat_scenario(gait, path, speed, stroke)
    except ParameterError as exc:  # a stroke the legs cannot reach: refused at load, as it must be
        assert exc.field == "motion.stroke", exc
        assume(False)
    plan = build_plan(scenario, robot_for(scenario))
    for name in ("q", "v", "a", "foot_position", "foot_velocity", "foot_acceleration"):
        assert np.all(np.isfinite(getattr(plan, name))), name
    assert plan.support.sum(axis=1).min() >= 3
    # duty factor: fraction of gait time in support over the full cycles, per leg
    schedule = GaitSchedule(gait, scenario.cycle_time)
    g = plan.gait_time
    in_cycles = (g >= scenario.cycle_time) & (g < 2 * scenario.cycle_time)
    if in_cycles.sum() > 50:
        dg = np.gradient(g)
        frac = (plan.support[in_cycles] * dg[in_cycles, None]).sum(0) / dg[in_cycles].sum()
        np.testing.assert_allclose(frac, gait.resolved_duty_factor, atol=0.05)
        np.testing.assert_array_equal(schedule.duty_factor, gait.resolved_duty_factor)
    # feet on the ground in support, progress along the path
    assert np.abs(_contact_points(plan)[..., 2][plan.support]).max() < 1e-9 + 0.002


def test_walk_off_the_staircase_names_n_cycles_and_n_steps() -> None:
    import re

    from hexapod_pin.errors import KinematicsError

    base = load_scenario("staircase")
    short = dataclasses.replace(base, terrain=dataclasses.replace(base.terrain, n_steps=4))
    with pytest.raises(ParameterError) as info:
        build_plan(short, robot_for(short))
    assert info.value.field == "terrain.n_steps" and info.value.value == 4
    assert "n_cycles" in str(info.value) and isinstance(info.value.__cause__, KinematicsError)
    need = int(re.search(r"terrain.n_steps >= (\d+)", str(info.value)).group(1))  # type: ignore[union-attr]
    enough = dataclasses.replace(base, terrain=dataclasses.replace(base.terrain, n_steps=need))
    plan = build_plan(enough, robot_for(enough))  # the stated number of steps is enough
    last_riser = enough.terrain.start + (need - 1) * enough.terrain.step_breadth
    assert plan.foot_position[..., 1].max() <= last_riser
    # negative control: a reach failure with the stairs long enough stays a KinematicsError
    high = dataclasses.replace(base, initial=dataclasses.replace(base.initial, trunk_position=(0.0, 0.412, 0.40)))
    with pytest.raises(KinematicsError):
        build_plan(high, robot_for(high))


def test_quaternions_equal_scipy_per_sample_and_are_sign_continuous() -> None:
    """The plan's closed-form (Shepperd) quaternions equal scipy's ``Rotation.as_quat`` of each matrix up to
    the sign, including rotations by pi about each axis (where three of the four formulas divide by
    zero); along a path the sign never flips between neighbours."""
    from scipy.spatial.transform import Rotation

    from hexapod_pin.motion.ik import quaternions_xyzw

    rotations = Rotation.random(2000, random_state=3)
    special = Rotation.from_rotvec(np.concatenate([np.eye(3) * np.pi, np.eye(3) * (np.pi - 1e-9), np.zeros((1, 3))]))
    for rot in (rotations, special):
        quat = quaternions_xyzw(rot.as_matrix())
        for q, expected in zip(quat, rot.as_quat()):
            assert min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-15 * 4
    path = Rotation.from_rotvec(np.linspace(0.0, 3.0 * np.pi, 500)[:, None] * np.array([0.3, -0.5, 0.8]))
    quat = quaternions_xyzw(path.as_matrix())
    assert np.all(np.einsum("ij,ij->i", quat[1:], quat[:-1]) > 0.0)
    assert quat[0, 3] >= 0.0


def test_phase_table_is_made_once_per_schedule_and_anew_for_other_phases() -> None:
    """feet.phase_table keeps one read-only table per contact schedule; a schedule with other phases
    (dataclasses.replace) gets its own, which follows them (negative control: a changed phase time)."""
    import copy

    from hexapod_pin.motion.contacts import contact_schedule, sample_times
    from hexapod_pin.motion.feet import phase_table
    from hexapod_pin.motion.pose import initial_pose
    from hexapod_pin.terrain import make_terrain

    scenario = load_scenario("staircase")
    terrain = make_terrain(scenario.terrain)
    contacts = contact_schedule(scenario, initial_pose(scenario, robot_for(scenario), terrain), terrain)
    time = sample_times(scenario, contacts)
    table, pid = phase_table(contacts, time)
    again, pid_again = phase_table(contacts, time)
    assert again is table and np.array_equal(pid, pid_again)
    with pytest.raises(ValueError, match="read-only"):
        table.t_start[0] = 1.0
    phases = copy.deepcopy(contacts.phases)
    phases[0][1].t_start += 0.01
    other, _ = phase_table(dataclasses.replace(contacts, phases=phases), time)
    assert other is not table
    assert other.t_start[1] == pytest.approx(table.t_start[1] + 0.01, abs=1e-15)
    np.testing.assert_array_equal(np.delete(other.t_start, 1), np.delete(table.t_start, 1))
