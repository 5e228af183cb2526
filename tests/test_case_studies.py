"""The paper's two case studies end to end (issue 5 acceptance): Case I staircase, Case II flat floor.

Each claim of the paper's section 4 is a test. Where the honestly built model disagrees, the
test pins the measured value and README.md ("Reproduction") says why.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import quadprog

from hexapod_pin.distribution import ForceDistributionQP
from hexapod_pin.dynamics import Dynamics
from hexapod_pin.impact import IMPACT_RTOL
from hexapod_pin.pipeline import RunOutput, patch_moment_maps, run
from hexapod_pin.scenario import load_scenario

GRAVITY = np.array([0.0, 0.0, 9.81])


@pytest.fixture(scope="module")
def case1() -> RunOutput:
    return run(load_scenario("staircase"))


@pytest.fixture(scope="module")
def case2() -> RunOutput:
    return run(load_scenario("flat_floor"))


def _plan_rows(out: RunOutput) -> np.ndarray:
    """Indices of the plan's samples in the results (which also hold the impact sub-samples)."""
    idx = np.searchsorted(out.results.time, out.plan.time)
    np.testing.assert_array_equal(out.results.time[idx], out.plan.time)
    return idx


def _support_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    runs, start = [], None
    for k, s in enumerate(mask):
        if s and start is None:
            start = k
        if not s and start is not None:
            runs.append((start, k))
            start = None
    if start is not None:
        runs.append((start, len(mask)))
    return runs


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_momentum_balance_is_exact(case: str, request: pytest.FixtureRequest) -> None:
    """Sum of the feet forces = M (a_com + g) at every plan sample (Newton for the whole robot)."""
    out: RunOutput = request.getfixturevalue(case)
    robot, plan, res = out.robot, out.plan, out.results
    idx = _plan_rows(out)
    data = robot.model.createData()
    mass = robot.total_mass
    for k in range(plan.n_steps):
        pin.centerOfMass(robot.model, data, plan.q[k], plan.v[k], plan.a[k])
        qp_forces = res.foot_force_in_world[idx[k]] - res.impact_force_in_world[idx[k]]
        np.testing.assert_allclose(qp_forces.sum(axis=0), mass * (data.acom[0] + GRAVITY), atol=1e-7)


def test_case1_weight_carried_outside_impacts(case1: RunOutput) -> None:
    res = case1.results
    outside = ~res.any_impact
    fz = res.force_sum_in_world[outside, 2]
    assert res.weight == pytest.approx(65.73, abs=0.01)
    # the mean equals the weight within 0.5 %; the trunk's and legs' accelerations move each
    # sample by at most 2.5 % (the exact, acceleration-corrected balance is the test above)
    assert fz.mean() == pytest.approx(res.weight, rel=5e-3)
    assert np.all(np.abs(fz - res.weight) < 0.025 * res.weight)
    # horizontal force sums small (Fig. 5a, b)
    assert np.abs(res.force_sum_in_world[outside, :2]).max() < 0.02 * res.weight


def test_case2_sum_of_normal_forces(case2: RunOutput) -> None:
    res = case2.results
    assert res.weight == pytest.approx(24.09, abs=0.01)  # paper: computed 24-25 N
    fz = res.force_sum_in_world[~res.any_impact, 2]
    assert fz.mean() == pytest.approx(24.1, rel=5e-3)
    # measured 22.8..24.9 N (paper: 24-25 N computed, 20-23.5 N measured): without payload the six
    # legs are 73 % of the mass, and their swing accelerations show in the sum (exact balance above)
    first = np.isin(np.arange(res.n_steps), _plan_rows(case2)[[w.step for w in case2.impacts]])
    others = res.force_sum_in_world[~res.any_impact & ~first, 2]
    assert 22.5 < others.min() and others.max() < 25.0
    # the landing feet's first support samples, outside the impact windows since those start at the
    # touchdown instants (up to one step earlier): measured 24.09..25.39 N, above 25 N at the first
    # four, the landing legs' arrival decelerations (M a_com, the exact balance above)
    landing = res.force_sum_in_world[first & ~res.any_impact, 2]
    assert 22.5 < landing.min() and landing.max() < 25.5


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_impact_spikes_at_every_touchdown(case: str, request: pytest.FixtureRequest) -> None:
    out: RunOutput = request.getfixturevalue(case)
    res = out.results
    landed = sorted((e.step, e.leg - 1) for e in out.plan.touchdowns)
    assert sorted((w.step, leg) for w in out.impacts for leg in w.legs) == landed and landed
    assert np.all(np.diff(res.time) >= 0.0)  # the rows in time order
    for window in out.impacts:
        # the window starts at the touchdown instant, at most one step before the first support sample
        assert out.plan.time[window.step] - out.plan.time_step - 1e-9 < window.time <= out.plan.time[window.step]
        # its rows (after a plan sample at the same time; plan samples inside it carry the impact too)
        rows = np.searchsorted(res.time, window.time + window.offsets, side="right") - 1
        start = rows[0]
        legs = list(window.legs)
        assert res.in_impact[rows][:, legs].all()
        np.testing.assert_allclose(res.time[rows] - res.time[start], window.offsets)
        # each landing foot's force: the QP's share plus its impact, whose peak the sub-grid hits
        leg_fz = res.foot_force_in_world[rows][:, legs, 2]
        np.testing.assert_allclose(leg_fz.max(axis=0) - leg_fz[0], window.peak_forces * window.normals_in_world[:, 2],
                                   rtol=1e-9)
        assert res.force_sum_in_world[rows, 2].max() > res.weight + 0.5 * window.peak_forces.max()
        # momentum: each foot absorbs the locked robot's normal momentum at it, W^-1 v_n (issue 12 item 6).
        # The integrator keeps the locked robot's momentum exactly (a linear invariant of Radau IIA), so
        # what is not absorbed is W^-1 v_end, v_end what the feet still move when the window ends; after
        # ten loading time constants that is within the integrator's speed tolerance IMPACT_RTOL v_n
        momentum = window.effective_mass @ window.touchdown_speeds
        np.testing.assert_allclose(window.impulses + window.effective_mass @ window.final_speeds, momentum,
                                   rtol=1e-12)
        assert np.all(np.abs(window.final_speeds) <= IMPACT_RTOL * window.touchdown_speeds)
        bound = IMPACT_RTOL * np.abs(window.effective_mass) @ window.touchdown_speeds
        assert np.all(np.abs(window.impulses - momentum) <= bound)
        np.testing.assert_allclose(window.impulses, momentum, rtol=1e-2)  # the 1 % per foot
        # the effective-mass matrix couples the feet: a symmetric positive definite matrix, not diagonal
        assert np.all(np.linalg.eigvalsh(window.effective_mass) > 0)
        assert np.abs(window.effective_mass - np.diag(np.diag(window.effective_mass))).max() > 0.01
        # the impact loads the landing legs' joints and, through the coupling, the others
        torque_jump = np.abs(res.joint_torque[rows] - res.joint_torque[start]).max(axis=0).reshape(-1, 3)
        others = [i for i in range(res.support.shape[1]) if i not in legs]
        assert torque_jump[legs].max() > 1.0
        assert torque_jump[others].max() > 1e-3


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_torque_limits_hold_outside_impacts(case: str, request: pytest.FixtureRequest) -> None:
    res = request.getfixturevalue(case).results
    assert np.abs(res.joint_torque[~res.any_impact]).max() <= 6.0 + 1e-6
    assert np.all(res.qp_status == 0)  # solved, never relaxed or infeasible
    assert res.qp_iterations.max() < 100


def test_case1_torque_patterns(case1: RunOutput) -> None:
    """Fig. 6: joint i2 carries the largest torque in support; support torques exceed swing torques."""
    res = case1.results
    outside = ~res.any_impact
    for leg in range(6):
        tau = np.abs(res.joint_torque[:, 3 * leg : 3 * leg + 3])
        support = res.support[:, leg] & outside
        swing = ~res.support[:, leg] & outside
        mean_support = tau[support].mean(axis=0)
        assert mean_support[1] > mean_support[0] and mean_support[1] > mean_support[2]
        assert np.all(mean_support > tau[swing].mean(axis=0))


def test_case1_force_patterns(case1: RunOutput) -> None:
    """Fig. 4: middle legs vary least; climbing, front legs load up and rear legs unload."""
    res, plan = case1.results, case1.plan
    idx = _plan_rows(case1)
    fz = res.foot_force_in_world[idx, :, 2]
    spread = [fz[plan.support[:, leg], leg].std() for leg in range(6)]
    assert max(spread[2], spread[3]) < min(spread[0], spread[1], spread[4], spread[5])
    for leg in range(6):
        for a, b in _support_runs(plan.support[:, leg]):
            if b - a < 10:
                continue
            slope = np.polyfit(plan.time[a + 1 : b - 1], fz[a + 1 : b - 1, leg], 1)[0]  # [N/s]
            if leg in (0, 1):
                assert slope > 2.0
            elif leg in (4, 5):
                assert slope < -2.0
            else:
                assert abs(slope) < 1.0


def test_case1_pairs_half_a_cycle_apart(case1: RunOutput) -> None:
    """Legs 1-2, 3-4, 5-6 alike but out of phase by 180 deg (tripod): one stands while the other swings."""
    plan = case1.plan
    idx = _plan_rows(case1)
    fz = case1.results.foot_force_in_world[idx, :, 2]
    half = int(round(0.5 * plan.scenario.cycle_time / plan.scenario.time_step))
    middle = slice(plan.n_steps // 3, 2 * plan.n_steps // 3)  # the steady middle cycle
    for left, right in ((0, 1), (2, 3), (4, 5)):
        both = plan.support[middle, left] & plan.support[middle, right]
        assert not both.any()
        a = fz[middle, left]
        b = np.roll(fz[:, right], -half)[middle]
        assert np.corrcoef(a, b)[0, 1] > 0.9


def test_case1_foot_moments(case1: RunOutput) -> None:
    """Fig. 5(d, e): foot moments small outside impacts. Measured: -0.32..+0.28 N m (paper -0.01..+0.4)."""
    res = case1.results
    rows = ~res.any_impact
    moments = res.foot_moment_in_world[rows][res.support[rows]]
    assert np.abs(moments).max() < 0.4
    assert np.abs(moments).max() > 0.05  # the patch moment is there, not zero
    # T = r x F with |r| <= the pad radius: |T| <= (d/2) |F|
    forces = res.foot_force_in_world[rows][res.support[rows]]
    assert np.all(np.linalg.norm(moments, axis=1) <= 0.010 * np.linalg.norm(forces, axis=1) + 1e-12)


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_qp_agrees_with_quadprog_on_every_step(case: str, request: pytest.FixtureRequest) -> None:
    """The ProxSuite optimum = quadprog's (an independent dual active-set solver) to 1e-6 N."""
    out: RunOutput = request.getfixturevalue(case)
    robot, plan, res = out.robot, out.plan, out.results
    idx = _plan_rows(out)
    maps = patch_moment_maps(robot, plan, robot.params)
    dynamics = Dynamics(robot)
    qp = ForceDistributionQP(robot)
    worst = 0.0
    for k in range(plan.n_steps):
        dyn = dynamics.step(plan.q[k], plan.v[k], plan.a[k], plan.support[k], patch_maps=maps[k])
        p = qp.problem(dyn, plan.terrain_rotation[k], plan.slip_velocity[k])
        c = np.vstack([p.A, p.C, -p.C])
        b = np.concatenate([p.b, p.l, -p.u])
        finite = np.isfinite(b)
        reference = quadprog.solve_qp(p.H, -p.g, c[finite].T, b[finite], p.A.shape[0])[0]
        ours = res.foot_force_in_world[idx[k], list(dyn.support_legs)].reshape(-1)
        worst = max(worst, float(np.abs(ours - reference).max()))
    assert worst < 1e-6
