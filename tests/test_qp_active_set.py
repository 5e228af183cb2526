"""The active-set guess (hexapod_pin.qp.active_set): a KKT point it keeps is the QP's optimum.

Unit level: on random convex QPs, the KKT point of quadprog's active set is kept and equals quadprog's
optimum; a set with an active row freed, or an inactive row held, and a Hessian that is singular on the
null space of A are refused (the checks can fail). Run level, Case I at h = 1 ms (2800 plan samples,
tripods, the plan's pad maps): the run loop with the guess (nearly every sample kept, ProxSuite not
called) equals quadprog's exact optimum (1e-9 N on the kept samples, ProxSuite's 1e-6 N on the others),
the loop without the guess and the per-sample loop, with the friction pyramid active (as shipped, and at
mu_s = 0.2) and with a torque limit active (leg 1's coxa at 0.3 N m). A negative control accepts every
guess unchecked and is caught by the same comparison; an infeasible sample raises the same error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from qp_support import robot_fixture  # noqa: F401 (fixture)

from hexapod_pin import pipeline
from hexapod_pin.dynamics import Dynamics
from hexapod_pin.errors import InfeasibleError
from hexapod_pin.model import LeggedRobot
from hexapod_pin.plan import build_plan
from hexapod_pin.qp import ForceDistributionQP, QPProblem, active_set
from hexapod_pin.qp.active_set import active_side, solve_on_active_set
from hexapod_pin.qp.sequence import SequenceInputs, solve_sequence, solve_sequence_reference
from hexapod_pin.qp.settings import QPSettings
from hexapod_pin.qp.solvers import make_solver
from hexapod_pin.scenario import load_scenario

#: plan samples 1700-4500: tripod B (1834-3124), six feet, tripod A (3125-4374), six feet, tripod B again (its
#: workspace's guess from 1250 samples before)
WINDOW = slice(1700, 4500)
COXA_1_LIMIT = 0.3  # [N m]: leg 1's coxa, binding over part of tripod A's stance (the active set changes)


def random_qp(rng: np.random.Generator, n: int = 6, n_eq: int = 2, n_in: int = 10) -> QPProblem:
    """A strictly convex QP with equalities and two-sided rows, several of them active at the optimum."""
    m = rng.normal(size=(n, n))
    c = rng.normal(size=(n_in, n))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    lower = np.where(rng.random(n_in) < 0.3, -np.inf, -0.2)
    return QPProblem(m @ m.T + 0.1 * np.eye(n), rng.normal(size=n) * 3, rng.normal(size=(n_eq, n)),
                     rng.normal(size=n_eq), c, lower, np.full(n_in, 0.2), n_in)  # fmt: skip


def exact(p: QPProblem) -> tuple[np.ndarray, np.ndarray]:
    """quadprog's optimum and multipliers z (ProxSuite's sign convention)."""
    solver = make_solver("quadprog", len(p.g), len(p.b), len(p.l), QPSettings(), polish=False, relaxed=False)
    res = solver.solve(p)
    assert res.solved
    return res.x, solver.duals()[1]


def batch(p: QPProblem, side: np.ndarray) -> active_set.ActiveSetPoints:
    return solve_on_active_set(p.H[None], p.g[None], p.A[None], p.b[None], p.C[None], p.l[None], p.u[None], side)


def test_the_optimum_is_kept_and_wrong_sets_are_refused() -> None:
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(40):
        p = random_qp(rng)
        try:
            x, z = exact(p)
        except (AssertionError, ValueError):  # an infeasible draw
            continue
        side = active_side(z, p.u)
        if not side.any():
            continue
        checked += 1
        pts = batch(p, side)
        assert pts.ok[0]
        np.testing.assert_allclose(pts.x[0], x, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(pts.z[0], z, rtol=0.0, atol=1e-7 * (1.0 + np.abs(z).max()))
        freed = side.copy()
        freed[np.flatnonzero(side)[0]] = 0  # an active row let go: the point breaks it (or another)
        assert not batch(p, freed).ok[0]
        free = np.flatnonzero(side == 0)
        if free.size:
            held = side.copy()
            held[free[0]] = 1 if np.isfinite(p.u[free[0]]) else -1  # an inactive row held: wrong sign or infeasible
            assert not batch(p, held).ok[0]
    assert checked >= 10


def test_a_hessian_singular_on_the_null_space_is_refused() -> None:
    """min 1/2 x1^2 - x2, x2 <= 1: the KKT system on {x2 <= 1} is regular, but H is singular on the
    null space of A (no equality): refused (the backend decides), while the same with H = I is kept."""
    c = np.array([[0.0, 1.0]])
    for h, kept in ((np.diag([1.0, 0.0]), False), (np.eye(2), True)):
        p = QPProblem(h, np.array([0.0, -1.0]), np.zeros((0, 2)), np.zeros(0), c, np.array([-np.inf]),
                      np.array([1.0]), 1)  # fmt: skip
        pts = batch(p, np.array([1], dtype=np.int8))
        assert bool(pts.ok[0]) is kept
        if kept:
            np.testing.assert_allclose(pts.x[0], [0.0, 1.0], atol=1e-15)


@pytest.fixture(scope="module")
def case_one(robot: LeggedRobot) -> SequenceInputs:
    scenario = dataclasses.replace(load_scenario("staircase"), time_step=1e-3)
    plan = build_plan(scenario, robot)
    maps = pipeline.patch_moment_maps(robot, plan, scenario.robot_params())
    w = WINDOW
    return SequenceInputs(plan.q[w], plan.v[w], plan.a[w], plan.support[w], maps[w], plan.terrain_rotation[w],
                          plan.slip_velocity[w], plan.time[w])  # fmt: skip


CASES = {"as shipped": {}, "mu_s = 0.2": {"mu_static": 0.2, "mu_dynamic": 0.1}, "coxa 1 limited": {"coxa": True}}


def qp_of(robot: LeggedRobot, case: str, **kwargs: object) -> ForceDistributionQP:
    kw = dict(CASES[case])
    if kw.pop("coxa", False):
        limits = robot.torque_limits.copy()
        limits[0] = COXA_1_LIMIT
        kw["torque_limits"] = limits
    return ForceDistributionQP(robot, **kw, **kwargs)  # type: ignore[arg-type]


def pyramid_active(qp: ForceDistributionQP, samples: SequenceInputs, forces: np.ndarray) -> np.ndarray:
    """(N,) a support foot on an edge of the friction pyramid (to 1e-6 N)."""
    in_terrain = np.einsum("nlji,nlj->nli", samples.terrain_rotation, forces)
    margin = np.abs(in_terrain[..., :2]).max(axis=-1) - qp.mu_eff * in_terrain[..., 2]
    return ((margin > -1e-6) & samples.support).any(axis=1)


@pytest.mark.parametrize("case", list(CASES))
def test_the_guess_equals_quadprog_and_the_loop_without_it(robot, case_one, case) -> None:
    s, dyn = case_one, Dynamics(robot)
    qp = qp_of(robot, case)
    guess = solve_sequence(qp, dyn, s)
    plain = solve_sequence(qp_of(robot, case, settings=QPSettings(guess_active_set=False)), dyn, s)
    ref = solve_sequence(qp_of(robot, case, backend="quadprog"), dyn, s)
    kept = guess.iterations == 0
    assert kept.mean() > 0.95 and (plain.iterations > 0).all()  # the path is exercised; off means off
    assert (guess.solve_time[kept] > 0.0).all()
    active = pyramid_active(qp, s, ref.forces_in_world)
    if case == "coxa 1 limited":
        active = np.abs(ref.torques[:, 0]) > COXA_1_LIMIT - 1e-6
    assert active.sum() > 100
    np.testing.assert_allclose(guess.forces_in_world[kept], ref.forces_in_world[kept], rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(guess.torques[kept], ref.torques[kept], rtol=0.0, atol=1e-9)
    for other in (ref, plain):
        np.testing.assert_allclose(guess.forces_in_world, other.forces_in_world, rtol=0.0, atol=1e-6)
        np.testing.assert_allclose(guess.torques, other.torques, rtol=0.0, atol=1e-6)
        np.testing.assert_array_equal(guess.relaxed, other.relaxed)
    loop = solve_sequence_reference(qp_of(robot, case), dyn, s)
    np.testing.assert_allclose(loop.forces_in_world, guess.forces_in_world, rtol=0.0, atol=1e-6)
    np.testing.assert_array_equal(loop.iterations == 0, kept)


def test_unchecked_guesses_are_caught(robot, case_one, monkeypatch) -> None:
    """Negative control: every guess kept unchecked (a pattern's active set never changes after its first
    solve, even where tripod B returns 1250 samples later) is caught by the comparison."""
    s, dyn = case_one, Dynamics(robot)
    ref = solve_sequence(qp_of(robot, "mu_s = 0.2", backend="quadprog"), dyn, s)
    monkeypatch.setattr(active_set, "FEASIBILITY", np.inf)
    monkeypatch.setattr(active_set, "SIGN", np.inf)
    bad = solve_sequence(qp_of(robot, "mu_s = 0.2"), dyn, s)
    assert (bad.iterations > 0).sum() == 3  # the first solve of each pattern only
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(bad.forces_in_world, ref.forces_in_world, rtol=0.0, atol=1e-6)


def test_duals_of_a_kept_guess_satisfy_kkt(robot, case_one) -> None:
    s, dyn = case_one, Dynamics(robot)
    qp = qp_of(robot, "coxa 1 limited")
    kept = 0
    for k in range(0, 60):
        step = dyn.step(s.q[k], s.v[k], s.a[k], s.support[k], patch_maps=s.patch_maps[k], time=float(s.time[k]))
        sol = qp.solve(step, s.terrain_rotation[k], s.slip_velocity[k])
        if sol.iterations:
            continue
        kept += 1
        y, z = qp.last_duals()
        p, f = qp.problem(step, s.terrain_rotation[k], s.slip_velocity[k]), sol.forces_in_world.ravel()
        grad = p.H @ f + p.g
        assert np.abs(grad + p.A.T @ y + p.C.T @ z).max() < 1e-8 * (1.0 + np.abs(grad).max())
        cf, scale = p.C @ f, np.abs(z).max() + 1.0
        assert np.all((z <= 1e-9 * scale) | (p.u - cf < 1e-7)) and np.all((z >= -1e-9 * scale) | (cf - p.l < 1e-7))
        assert (z != 0.0).any()  # rows held (friction, the coxa limit): not an interior point
    assert kept >= 50


def test_an_infeasible_sample_after_kept_guesses_raises_the_same_error(robot, case_one) -> None:
    """Leg 4's coxa (joint 9) at 0.8 N m: infeasible once the need rises past it (found by running it);
    both loops stop at the same sample with the same message, after keeping guesses before it."""
    s, dyn = case_one, Dynamics(robot)
    limits = robot.torque_limits.copy()
    limits[9] = 0.8
    errors = []
    for fn in (solve_sequence_reference, solve_sequence):
        with pytest.raises(InfeasibleError) as info:
            fn(ForceDistributionQP(robot, torque_limits=limits), dyn, s)
        errors.append(info.value)
    assert errors[0].step == errors[1].step and errors[0].step is not None and errors[0].step > 10
    assert errors[0].constraint == errors[1].constraint and str(errors[0]) == str(errors[1])
    before = SequenceInputs(*(None if x is None else x[: errors[0].step] for x in s))
    assert (solve_sequence(ForceDistributionQP(robot, torque_limits=limits), dyn, before).iterations == 0).mean() > 0.9
