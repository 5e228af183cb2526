"""Off-grid touchdown states (hexapod_pin.motion.touchdown_state, issue 12 item 6): the plan's stages at
the touchdown instants equal the plan's samples where an instant falls on the grid, move continuously
and consistently (finite differences) between samples, converge as h shrinks, and make the touchdown
impacts independent of the grid's phase."""

from __future__ import annotations

import dataclasses
from functools import partial
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest

from hexapod_pin.impact import IMPACT_RTOL, Landing, touchdown_impacts
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.motion.build import assemble_plan, foot_targets, gait_time
from hexapod_pin.motion.contacts import contact_schedule, sample_times
from hexapod_pin.motion.feet import foot_motion
from hexapod_pin.motion.ik import IKStage, JointMotion
from hexapod_pin.motion.motion_plan import MotionPlan
from hexapod_pin.motion.pose import initial_pose
from hexapod_pin.motion.reach import solve_on_terrain
from hexapod_pin.motion.touchdown_state import quintic_hermite, touchdown_states
from hexapod_pin.motion.trunk import TrunkContext, TrunkMotion, nominal_trunk
from hexapod_pin.motion.trunk_stage import plan_trunk
from hexapod_pin.pipeline import run
from hexapod_pin.plan import build_plan
from hexapod_pin.robot_factory import robot_for
from hexapod_pin.scenario import Scenario, load_scenario, scenario_from_mapping
from hexapod_pin.terrain import make_terrain

STATE_FIELDS = ("q", "v", "a", "trunk_position", "trunk_velocity", "foot_position", "foot_velocity",
                "foot_acceleration", "terrain_rotation", "slip_velocity", "support")


def _scenario(name: str, **values: object) -> Scenario:
    mapping = load_scenario(name).to_mapping()
    for key, value in {"n_cycles": 1, **values}.items():
        mapping[key] = {**mapping[key], **value} if isinstance(value, dict) else value  # tables: merged
    return scenario_from_mapping(mapping)


class Stages(NamedTuple):
    plan: MotionPlan
    context: TrunkContext
    trunk: TrunkMotion
    joints: JointMotion


def _stages(scenario: Scenario, robot: LeggedRobot) -> Stages:
    """build_plan's stages, kept (to evaluate the touchdown states at any time)."""
    terrain = make_terrain(scenario.terrain)
    pose = initial_pose(scenario, robot, terrain)
    contacts = contact_schedule(scenario, pose, terrain)
    time = sample_times(scenario, contacts)
    feet = foot_motion(scenario, contacts, time)
    nominal, clock = nominal_trunk(scenario, pose, contacts, time)
    ik = IKStage(robot, pose, feet, time, foot_targets(scenario, robot, pose, contacts, terrain, feet, time))
    context = TrunkContext(scenario, robot, terrain, time, gait_time(contacts, clock, time), clock,
                           contacts.schedule, contacts, feet, terrain.rotation(feet.position[..., :2])[..., :, 2],
                           nominal, pose, ik)
    trunk = plan_trunk(context)
    joints = solve_on_terrain(ik, trunk.state, scenario)
    return Stages(assemble_plan(scenario, pose, contacts, context, trunk, joints), context, trunk, joints)


def _at(stages: Stages, times: np.ndarray) -> MotionPlan:
    c = stages.context
    out = touchdown_states(c, stages.trunk, stages.joints, stages.plan,
                           partial(assemble_plan, c.scenario, c.pose, c.contacts), np.asarray(times, dtype=float))
    assert out is not None
    return out


def test_quintic_hermite_reproduces_a_quintic() -> None:
    """The interpolant is exact for a degree-5 polynomial (position, velocity, acceleration)."""
    c = np.array([0.3, -1.2, 2.0, 0.7, -3.1, 1.9])
    p, v, a = np.polynomial.Polynomial(c), np.polynomial.Polynomial(c).deriv(), np.polynomial.Polynomial(c).deriv(2)
    t0, t1, t = 0.2, 0.7, 0.43
    out = quintic_hermite(t0, t1, (p(t0), v(t0), a(t0)), (p(t1), v(t1), a(t1)), t)
    np.testing.assert_allclose(out, (p(t), v(t), a(t)), rtol=1e-12)


def _planner(name: str) -> dict[str, object]:
    """Scenario values of a case label: ``"<scenario>"`` or ``"<scenario>+balance"`` (the balance planner)."""
    return {"motion": {"trunk_planner": "balance"}} if name.endswith("+balance") else {}


@pytest.mark.parametrize(("name", "step"), [("staircase", 0.05), ("staircase", 0.001), ("flat_floor", 0.05),
                                            ("flat_floor", 0.001), ("staircase+balance", 0.05)])
def test_state_on_a_grid_point_is_the_plan_sample(name: str, step: float) -> None:
    """(a) h chosen so that the first touchdown falls on the grid: its off-grid state is the plan's
    sample there, every field, to rounding (the balance planner's trunk included)."""
    extra = _planner(name)
    name = name.split("+")[0]
    probe = _scenario(name, **extra)
    robot = robot_for(probe)
    t_td = build_plan(probe, robot).touchdowns[0].time  # the gait's instant, whatever the step
    h = t_td / round(t_td / step)
    plan = build_plan(_scenario(name, time_step=h, **extra), robot)
    k = int(np.argmin(np.abs(plan.time - t_td)))
    assert abs(plan.time[k] - t_td) < 1e-9 and plan.touchdowns[0].step == k
    assert plan.touchdown_states is not None
    state = plan.touchdown_states
    for field in STATE_FIELDS:
        np.testing.assert_allclose(getattr(state, field)[0], getattr(plan, field)[k], rtol=0, atol=1e-12,
                                   err_msg=field)


@pytest.fixture(scope="module", params=["staircase", "flat_floor", "staircase+balance"])
def coarse(request: pytest.FixtureRequest) -> Stages:
    scenario = _scenario(request.param.split("+")[0], **_planner(request.param))
    robot = robot_for(scenario)
    stages = _stages(scenario, robot)
    built = build_plan(scenario, robot)  # the stages above are build_plan's
    np.testing.assert_array_equal(stages.plan.q, built.q)
    assert built.touchdown_states is not None
    np.testing.assert_array_equal(_at(stages, built.touchdown_states.time).q, built.touchdown_states.q)
    return stages


def test_state_is_consistent_between_samples(coarse: Stages) -> None:
    """(b) Between the samples around the first touchdown (h = 0.05 s) the states' velocities are the
    central differences of their configurations, and their accelerations of their velocities, to the
    differences' O(eps^2) error (halving eps divides the mismatch by ~4); the states tend to the
    sample after as t -> t_k (continuity, O(t_k - t))."""
    plan, robot = coarse.plan, coarse.context.robot
    t_td = plan.touchdowns[0].time
    k = plan.touchdowns[0].step
    assert plan.time[k - 1] < t_td < plan.time[k] - 4e-3
    t_mid = 0.5 * (t_td + plan.time[k])
    errors = []
    for eps in (2e-3, 1e-3):
        s = _at(coarse, np.array([t_mid - eps, t_mid, t_mid + eps]))
        fd_v = pin.difference(robot.model, s.q[0], s.q[2]) / (2.0 * eps)
        fd_a = (s.v[2] - s.v[0]) / (2.0 * eps)
        errors.append((np.abs(fd_v - s.v[1]).max(), np.abs(fd_a - s.a[1]).max()))
    (v1, a1), (v2, a2) = errors
    assert v2 < 0.3 * v1 and a2 < 0.3 * a1, errors
    assert v2 < 1e-3 and a2 < 1e-1, errors  # rad/s, rad/s^2 (the joints' third and fourth derivatives ~ 1e3)
    gaps = np.array([4e-3, 2e-3, 1e-3])
    near = _at(coarse, plan.time[k] - gaps)
    dq = [np.abs(pin.difference(robot.model, near.q[i], plan.q[k])).max() for i in range(3)]
    assert dq[2] < 0.6 * dq[1] < 0.36 * dq[0]  # O(t_k - t): halving the gap halves the difference
    assert near.support[:, [e.leg - 1 for e in plan.touchdowns[:3]]].all()  # the landing feet stand
    if coarse.trunk.state is not coarse.context.nominal:  # the balance planner: its offset between samples
        offset = near.trunk_position - nominal_trunk(plan.scenario, coarse.context.pose, coarse.context.contacts,
                                                     plan.time[k] - gaps)[0].position
        grid = coarse.trunk.state.position - coarse.context.nominal.position
        assert np.abs(grid[k - 1 : k + 1]).max() > 1e-4  # the planner moved the trunk here
        lo, hi = np.minimum(grid[k - 1], grid[k]) - 1e-6, np.maximum(grid[k - 1], grid[k]) + 1e-6
        assert np.all((offset >= lo) & (offset <= hi))  # between its neighbouring samples' offsets


def test_states_converge_as_the_step_shrinks() -> None:
    """The touchdown state at h = 0.05 s is the h = 1 ms one to O(h^3): the interpolation and the
    Taylor extrapolation of the landing pad centres (measured 7e-6 rad at 0.05 s, 5e-7 at 0.02 s)."""
    scenario = _scenario("staircase")
    robot = robot_for(scenario)

    def state(h: float) -> np.ndarray:
        states = build_plan(dataclasses.replace(scenario, time_step=h), robot).touchdown_states
        assert states is not None
        return states.q[0]

    fine = state(1e-3)
    diffs = [np.abs(state(h) - fine).max() for h in (0.05, 0.02)]
    assert diffs[0] < 1e-4 and diffs[1] < diffs[0] * (0.02 / 0.05) ** 2  # better than second order


@pytest.fixture(scope="module")
def case1_runs() -> dict[float, object]:
    return {h: run(_scenario("staircase", time_step=h)) for h in (0.05, 1e-3)}


def test_impacts_do_not_depend_on_the_grid_phase(case1_runs: dict[float, object]) -> None:
    """(d) Case I's impacts at h = 0.05 s (touchdowns up to 25 ms before their first support sample)
    equal those at h = 1 ms: the robot and the QP's loads are the same touchdown states to O(h^3)
    (1e-5 relative, test above), so the static loads and the impulses W^-1 v agree to 1e-4; peaks
    and durations to the integrator's tolerance IMPACT_RTOL (its step control may choose other steps).
    Negative control: the locked robot of the first support sample (the old start) moves the
    impulses by more than 1 %."""
    coarse, fine = case1_runs[0.05], case1_runs[1e-3]
    assert len(coarse.impacts) == len(fine.impacts) >= 2
    lags = [coarse.plan.time[w.step] - w.time for w in coarse.impacts]
    assert max(lags) > 0.01
    for a, b in zip(coarse.impacts, fine.impacts):
        assert a.legs == b.legs and a.time == b.time
        np.testing.assert_allclose(a.static_loads, b.static_loads, rtol=1e-4)
        np.testing.assert_allclose(a.impulses, b.impulses, rtol=1e-4)
        np.testing.assert_allclose(a.peak_forces, b.peak_forces, rtol=IMPACT_RTOL)
        np.testing.assert_allclose(a.durations, b.durations, rtol=IMPACT_RTOL)
    # the rows: in time order, the window from the touchdown instant
    res = coarse.results
    assert np.all(np.diff(res.time) >= 0.0)
    first = coarse.impacts[0]
    rows = np.searchsorted(res.time, first.time + first.offsets, side="right") - 1
    assert res.in_impact[rows][:, list(first.legs)].all() and res.time[rows[0]] == first.time
    # at h = 1 ms the first support sample lies inside its window: marked, with the QP's answer alone
    # (the MuJoCo feed-forward and the comparison read the plan samples as the distribution's)
    res_fine, inside = fine.results, 0
    plan_rows = np.searchsorted(res_fine.time, fine.plan.time)
    for w in fine.impacts:
        k = plan_rows[w.step]
        if res_fine.time[k] <= w.time + w.offsets[-1]:
            inside += 1
            assert res_fine.in_impact[k, list(w.legs)].all()
            assert not np.any(res_fine.impact_force_in_world[k])
    assert inside >= 1
    # negative control: the same landing (same speeds, loads, point feet) from the configuration of the
    # first support sample, the old start, against the touchdown state's
    out, k = coarse, first.step
    assert out.plan.touchdown_states is not None
    velocities = np.array([e.velocity_in_world for e in out.plan.touchdowns if e.step == k])
    flat = np.zeros((out.plan.n_legs, 3, 3))
    new, old = touchdown_impacts(out.robot, [
        Landing(k, list(first.legs), q, velocities, first.normals_in_world, first.static_loads, flat)
        for q in (out.plan.touchdown_states.q[0], out.plan.q[k])], out.robot.params.contact)
    assert new is not None and old is not None
    assert np.max(np.abs(old.impulses - new.impulses) / new.impulses) > 1e-2
