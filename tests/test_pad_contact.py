"""The pad's real contact (footholds.pad_contact = "rim"): the lowest rim point of the tilted pad at
the contact law's depth on every support sample, checked on the rim of the Pinocchio foot frame."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pinocchio as pin
import pytest

from hexapod_pin.errors import ParameterError
from hexapod_pin.motion.pad_contact import rim_offset
from hexapod_pin.pipeline import robot_for
from hexapod_pin.plan import MotionPlan, build_plan
from hexapod_pin.scenario import Scenario, builtin_scenarios, load_scenario
from hexapod_pin.terrain import make_terrain

HEXAPOD_SCENARIOS = [n for n in builtin_scenarios() if load_scenario(n).robot.is_hexapod]
RIM_ANGLES = np.linspace(0.0, 2.0 * np.pi, 2881)[:-1]  # rim sampling: min error R sin(delta) dphi^2 / 8 < 2e-9 m


def _rim(scenario: Scenario) -> Scenario:
    return dataclasses.replace(scenario, footholds=dataclasses.replace(scenario.footholds, pad_contact="rim"))


@lru_cache(maxsize=4)
def _plan(name: str, time_step: float | None = None) -> MotionPlan:
    scenario = _rim(load_scenario(name))
    if time_step is not None:
        scenario = dataclasses.replace(scenario, time_step=time_step)
    return build_plan(scenario, robot_for(scenario))


def _axis(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth unit pad axis over time (pointing down, tilted and turning) and its derivatives
    by fourth-order central differences of the closed form (step 1e-3 s: error ~1e-12)."""
    return _stencil(_unit_axis, t, 1e-3)


def _unit_axis(s: np.ndarray) -> np.ndarray:
    v = np.stack([0.3 * np.sin(0.7 * s) + 0.1, 0.2 * np.cos(1.3 * s), -np.ones_like(s)], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _stencil(f, t: np.ndarray, d: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
    f2m, f1m, f0, f1p, f2p = (f(t + k * d) for k in (-2, -1, 0, 1, 2))
    first = (-f2p + 8 * f1p - 8 * f1m + f2m) / (12 * d)
    second = (-f2p + 16 * f1p - 30 * f0 + 16 * f1m - f2m) / (12 * d * d)
    return f0, first, second


def test_rim_offset_is_the_lowest_rim_point_and_its_derivatives() -> None:
    t = np.linspace(0.0, 5.0, 41)
    n = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    radius = 0.01
    a, ad, add = _axis(t)
    o, od, odd = rim_offset(a, ad, add, np.broadcast_to(n, a.shape), radius)
    for k in range(t.size):  # H = G - o is the rim point lowest along n (dense rim, independent)
        e1 = np.cross(a[k], [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a[k], e1)
        rim = radius * (np.cos(RIM_ANGLES)[:, None] * e1 + np.sin(RIM_ANGLES)[:, None] * e2)
        lowest = rim[np.argmin(rim @ n)]
        np.testing.assert_allclose(-o[k], lowest, atol=radius * (RIM_ANGLES[1] / 2) + 1e-15)
        assert float(-o[k] @ n) <= float((rim @ n).min()) + 1e-15
    # derivatives against fourth-order central differences of the offset itself (step 1e-3 s: the
    # truncation, ~(1e-3)^4 times the sixth derivative, is below 1e-11; it shrinks 81x per 3x step)
    def offset(s: np.ndarray) -> np.ndarray:
        return rim_offset(*_axis(s), np.broadcast_to(n, a.shape), radius)[0]

    _, fd1, fd2 = _stencil(offset, t, 1e-3)
    np.testing.assert_allclose(fd1, od, rtol=0, atol=1e-11)
    np.testing.assert_allclose(fd2, odd, rtol=0, atol=1e-9)
    assert np.abs(od).max() > 1e-4 and np.abs(odd).max() > 1e-4  # the test is not trivial


@pytest.mark.parametrize("name", HEXAPOD_SCENARIOS)
def test_lowest_rim_point_at_the_contact_depth(name: str) -> None:
    """On every support sample: the signed distance of the pad's lowest rim point (the rim of the
    Pinocchio foot frame at the planned q, sampled densely) to the terrain is -p to 1 um."""
    plan = _plan(name)
    robot = robot_for(plan.scenario)
    assert robot.params is not None
    radius, depth = 0.5 * robot.params.foot_pad.diameter, robot.params.contact.penetration_depth
    terrain = make_terrain(plan.scenario.terrain)
    cos, sin = np.cos(RIM_ANGLES)[:, None], np.sin(RIM_ANGLES)[:, None]
    worst, tilt = 0.0, []
    for k in range(plan.n_steps):
        origins, rotations = robot.foot_positions(plan.q[k]), robot.foot_rotations(plan.q[k])
        for leg in np.flatnonzero(plan.support[k]):
            np.testing.assert_allclose(origins[leg], plan.foot_position[k, leg], atol=1e-9)
            rim = origins[leg] + radius * (cos * rotations[leg][:, 0] + sin * rotations[leg][:, 1])
            distance = (rim[:, 2] - terrain.height(rim[:, :2])) * terrain.normal(rim[:, :2])[:, 2]
            worst = max(worst, abs(float(distance.min()) + depth))
            tilt.append(origins[leg][2] - terrain.height(origins[leg][:2]))
    assert worst <= 1e-6
    # negative control: the pad centre stands above the surface (the pad is tilted), unlike "centre"
    assert min(tilt) > 1e-4


def test_rim_plan_rates_and_continuity() -> None:
    """Dense staircase (h = 2 ms): joint rates and accelerations agree with central differences of
    q and v (the fixed point's derivatives are those of its positions); the pad centre leaves the
    ground with the support's velocity (no jump at lift-off)."""
    p = _plan("staircase", 2e-3)
    h = p.time_step
    td = np.zeros(p.n_steps, dtype=bool)
    for e in p.touchdowns:
        td[max(e.step - 3, 0): e.step + 3] = True
    keep = ~td[1:-1]
    fd_v = (p.q[2:, 7:] - p.q[:-2, 7:]) / (2 * h)
    assert np.abs(fd_v - p.v[1:-1, 6:]).max(axis=1)[keep].max() < 2e-2
    # foot targets: O(h^2) away from the C1 swing's acceleration jumps (there the central
    # difference errs by up to h |jump| / 4, as in the "centre" plan)
    jump_a = np.abs(np.diff(p.foot_acceleration, axis=0)).max(axis=(1, 2))
    kink = np.zeros(p.n_steps, dtype=bool)
    for k in np.flatnonzero(jump_a > 50 * np.median(jump_a) + 1e-3):
        kink[max(k - 1, 0): k + 3] = True
    smooth = keep & ~kink[1:-1]
    assert smooth.mean() > 0.95
    fd_foot = (p.foot_position[2:] - p.foot_position[:-2]) / (2 * h)
    assert np.abs(fd_foot - p.foot_velocity[1:-1]).max(axis=(1, 2))[smooth].max() < 1e-4
    lift = p.support[:-1] & ~p.support[1:]
    jump = np.linalg.norm(p.foot_velocity[1:] - p.foot_velocity[:-1], axis=-1)[lift]
    amax = np.linalg.norm(p.foot_acceleration, axis=-1).max()
    assert jump.max() <= amax * h * 1.01
    moving = np.linalg.norm(p.foot_velocity[:-1][lift], axis=-1)
    assert moving.max() > 1e-4  # the pad centre does move at lift-off (rolling on its rim)
    robot = robot_for(p.scenario)
    model, data = robot.model, robot.model.createData()
    for k in range(0, p.n_steps, 97):
        pin.forwardKinematics(model, data, p.q[k], p.v[k])
        for leg, fid in enumerate(robot.foot_frame_ids):
            vel = pin.getFrameVelocity(model, data, int(fid), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
            np.testing.assert_allclose(vel, p.foot_velocity[k, leg], atol=1e-9)


def test_rolled_distance_integrates_each_support_run_from_its_touchdown() -> None:
    """The Hermite rule against the closed form: r = (cos 3t, sin 3t, t^2), support runs restarting at
    their touchdown instants (between samples), h = 0.05 s: error O(h^5) ~ 1e-7 m over the run plus the
    start's second-order Taylor step back to the touchdown, lead^3 max|r''| / 6; zero in swing."""
    from hexapod_pin.motion.pad_contact import rolled_distance

    time = np.arange(0.0, 2.0 + 1e-9, 0.05)
    r = np.stack([np.cos(3 * time), np.sin(3 * time), time**2], -1)[:, None]
    rd = np.stack([-3 * np.sin(3 * time), 3 * np.cos(3 * time), 2 * time], -1)[:, None]
    support = ((time < 0.7) | (time > 1.12))[:, None]

    def integral(t0: float, t: np.ndarray) -> np.ndarray:
        prim = np.stack([np.sin(3 * t) / 3, -np.cos(3 * t) / 3, t**3 / 3], -1)
        return prim - np.stack([np.sin(3 * t0) / 3, -np.cos(3 * t0) / 3, t0**3 / 3], -1)

    first_late = int(np.flatnonzero(time > 1.12)[0])
    out = rolled_distance(r, rd, support, time, {(0, first_late): 1.13})
    early, late = time < 0.7, time > 1.12
    np.testing.assert_allclose(out[early, 0], integral(0.0, time[early]), atol=2e-6)
    lead = float(time[first_late]) - 1.13
    np.testing.assert_allclose(out[late, 0], integral(1.13, time[late]), atol=2e-6 + lead**3 * 9.0 / 6.0)
    assert np.all(out[~support[:, 0], 0] == 0.0)


@pytest.mark.parametrize("name", ["staircase", "flat_floor"])
def test_the_pad_rolls_on_its_rim_without_sliding(name: str) -> None:
    """On every support sample the material point of the pad at its lowest rim point H (Pinocchio's
    foot-frame spatial velocity at the planned q, v, carried to H) moves with the planned slip velocity:
    the pad rolls on its rim instead of sliding (the fixed point converges to 1e-10 m/s; the angular
    part is exact). Negative control: the pad centre itself moves by more than 1 mm/s (it rolls)."""
    p = _plan(name)
    robot = robot_for(p.scenario)
    assert robot.params is not None
    radius = 0.5 * robot.params.foot_pad.diameter
    model, data = robot.model, robot.model.createData()
    worst, centre_speed = 0.0, 0.0
    for k in range(p.n_steps):
        pin.forwardKinematics(model, data, p.q[k], p.v[k])
        pin.updateFramePlacements(model, data)
        for leg in np.flatnonzero(p.support[k]):
            fid = int(robot.foot_frame_ids[leg])
            vel = pin.getFrameVelocity(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            axis, normal = data.oMf[fid].rotation[:, 2], p.terrain_rotation[k, leg, :, 2]
            u = normal - (normal @ axis) * axis
            arm = -radius * u / np.linalg.norm(u)  # H - G
            material = vel.linear + np.cross(vel.angular, arm)
            worst = max(worst, float(np.linalg.norm(material - p.slip_velocity[k, leg])))
            centre_speed = max(centre_speed, float(np.linalg.norm(vel.linear - p.slip_velocity[k, leg])))
    assert worst < 1e-8, worst
    assert centre_speed > 1e-3


def test_rim_is_the_default_for_the_pad_robots_only() -> None:
    """footholds.pad_contact unset: "rim" for the hexapods (pads, analytic IK), "centre" otherwise."""
    from hexapod_pin.motion.pad_contact import resolved_pad_contact
    from hexapod_pin.motion.pose import robot_stances

    for name in ("staircase", "solo12_walk"):
        scenario = load_scenario(name)
        robot = robot_for(scenario)
        assert scenario.footholds.pad_contact is None
        expected = "rim" if name == "staircase" else "centre"
        assert resolved_pad_contact(scenario, robot, robot_stances(scenario, robot)[0]) == expected
    # the default plan is the rim plan
    staircase = load_scenario("staircase")
    default = build_plan(staircase, robot_for(staircase))
    np.testing.assert_array_equal(default.foot_position, _plan("staircase").foot_position)


def test_rim_needs_pads() -> None:
    scenario = _rim(load_scenario("solo12_walk"))
    with pytest.raises(ParameterError, match="footholds.pad_contact"):
        build_plan(scenario, robot_for(scenario))


def test_anderson_acceleration_reaches_the_fixed_point_of_a_linear_contraction() -> None:
    """x = A x + b with A's spectral radius 0.9: the accelerated iteration (depth 3) reaches the
    closed-form fixed point (I - A)^-1 b to 1e-12 in fewer steps than the plain one (depth 0), which
    it equals step by step."""
    from hexapod_pin.motion.pad_contact import _Anderson

    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    a = q @ np.diag([0.9, 0.7, 0.5, -0.4, 0.2, 0.1]) @ q.T
    b = rng.normal(size=6)
    exact = np.linalg.solve(np.eye(6) - a, b)

    def steps_to_converge(depth: int) -> int:
        accelerate, x = _Anderson(depth), np.zeros(6)
        for k in range(1, 1000):
            image = a @ x + b
            if np.max(np.abs(image - x)) < 1e-13:
                assert np.max(np.abs(image - exact)) < 1e-11
                return k
            x = accelerate(x, image)
            if depth == 0:
                assert np.array_equal(x, image)
        raise AssertionError("no convergence")

    plain, accelerated = steps_to_converge(0), steps_to_converge(3)
    assert accelerated < plain / 2, (accelerated, plain)


def _captured_fixed_point(name: str, time_step: float | None = None) -> tuple:
    """The arguments of the plan's ``support_pad_centres`` call (scenario ``name``, pad-rim contact)."""
    import hexapod_pin.motion.pad_contact as pad_contact

    captured: list[tuple] = []
    original = pad_contact.support_pad_centres

    def spy(*args):  # noqa: ANN002, ANN202
        captured.append(args)
        return original(*args)

    scenario = _rim(load_scenario(name))
    if time_step is not None:
        scenario = dataclasses.replace(scenario, time_step=time_step)
    pad_contact.support_pad_centres = spy
    try:
        build_plan(scenario, robot_for(scenario))
    finally:
        pad_contact.support_pad_centres = original
    assert len(captured) == 1
    return captured[0]


@pytest.mark.parametrize(("name", "time_step"), [("staircase", None), ("flat_floor", None), ("staircase", 2.5e-3)])
def test_support_entry_fixed_point_equals_the_whole_array_iteration(name: str, time_step: float | None) -> None:
    """The support-entry iteration (hexapod_pin.motion.rim_fixed_point) against the whole-array one it
    replaced (tests/pad_contact_reference.py): G, G', G'' and H, H', H'' on every entry. Both stop when an
    iterate changes by less than the tolerances tau = (1e-12 m, 1e-10 m/s, 1e-8 m/s^2); with the plain
    map's contraction rho <= 0.5 (the iteration without acceleration converges in 29 steps from 1 cm to
    1e-12 m: rho = 0.45), each result is within tau rho / (1 - rho) <= tau of the fixed point, so the two
    agree to 2 tau. At h = 2.5 ms the support-entry iteration starts from the fixed point on a 20 ms
    grid (nested iteration), the reference from the contact points."""
    from pad_contact_reference import support_pad_centres as reference

    from hexapod_pin.motion.pad_contact import support_pad_centres
    from hexapod_pin.motion.rim_fixed_point import TOLERANCE

    args = _captured_fixed_point(name, time_step)
    new, old = support_pad_centres(*args), reference(*args)
    feet = args[4]
    for level, tol in enumerate(TOLERANCE):
        np.testing.assert_allclose(new[0][level], old[0][level], rtol=0, atol=2 * tol)
        np.testing.assert_allclose(new[1][level], old[1][level], rtol=0, atol=2 * tol)
    np.testing.assert_array_equal(new[2][0], old[2][0])
    # swing entries are the nominal feet; support entries moved by the rim offset (the test is not trivial)
    swing = ~feet.support
    np.testing.assert_array_equal(new[0][0][swing], feet.position[swing])
    assert np.abs(new[0][0] - feet.position)[feet.support].max() > 1e-3


def test_rim_plan_equals_the_whole_array_iteration_plan() -> None:
    """Case I at h = 20 ms: the plan built with the support-entry fixed point and with the whole-array
    reference agree, feet to 2 tau (test above; the swings are re-planned linearly from the support's
    end states) and joints to first order in the legs' IK: q = IK(p), J q' = p', J q'' = p'' - J' q' (J the
    3x3 leg Jacobian, sigma_min its smallest singular value over the plan, |dJ| <= l |dq| with l the leg's
    length), so |dq| <= |dp| / sigma_min, |dq'| <= (|dp'| + l |q'| |dq|) / sigma_min and |dq''| <=
    (|dp''| + l (|q''| |dq| + 2 |q'| |dq'| + |q'|^2 |dq|)) / sigma_min, with |dp| <= sqrt(3) 2 tau."""
    from pad_contact_reference import support_pad_centres as reference

    import hexapod_pin.motion.pad_contact as pad_contact
    from hexapod_pin.kinematics import leg_jacobian
    from hexapod_pin.motion.rim_fixed_point import TOLERANCE

    scenario = dataclasses.replace(_rim(load_scenario("staircase")), time_step=0.02)
    robot = robot_for(scenario)
    new = build_plan(scenario, robot)
    original = pad_contact.support_pad_centres
    pad_contact.support_pad_centres = reference
    try:
        old = build_plan(scenario, robot)
    finally:
        pad_contact.support_pad_centres = original
    tol_p, tol_v, tol_a = (2 * t for t in TOLERANCE)
    np.testing.assert_allclose(new.foot_position, old.foot_position, rtol=0, atol=tol_p)
    np.testing.assert_allclose(new.foot_velocity, old.foot_velocity, rtol=0, atol=tol_v)
    np.testing.assert_allclose(new.foot_acceleration, old.foot_acceleration, rtol=0, atol=tol_a)
    from hexapod_pin.motion.pose import robot_stances

    geometry = robot_stances(scenario, robot)[0]
    assert geometry is not None
    joints = np.stack([new.q[:, robot.leg_q_indices[i]] for i in range(robot.n_legs)], axis=1)
    sigma = float(np.linalg.svd(leg_jacobian(geometry, joints), compute_uv=False).min())
    rates = np.abs(new.v[:, 6:]).max()
    accelerations = np.abs(new.a[:, 6:]).max()
    reach = geometry.coxa_length + geometry.max_reach
    root3 = np.sqrt(3.0)
    d_q = root3 * tol_p / sigma
    d_v = (root3 * tol_v + reach * rates * d_q) / sigma
    d_a = (root3 * tol_a + reach * (accelerations * d_q + 2 * rates * d_v + rates**2 * d_q)) / sigma
    np.testing.assert_allclose(new.q[:, 7:], old.q[:, 7:], rtol=0, atol=d_q)
    np.testing.assert_allclose(new.v[:, 6:], old.v[:, 6:], rtol=0, atol=d_v)
    np.testing.assert_allclose(new.a[:, 6:], old.a[:, 6:], rtol=0, atol=d_a)
    np.testing.assert_array_equal(new.q[:, :7], old.q[:, :7])


def test_coarse_entries_and_their_interpolation_are_exact_on_quintics() -> None:
    """The nested iteration's coarse grid keeps every run's first and last entry (touchdown lead and
    Hermite steps on the coarse times), and its interpolation reproduces G quintic in time exactly
    (the quintic Hermite interpolant of G, G', G'' at both ends and its derivatives). Negative control:
    a sextic c6 t^6 is off by c6 (t - t0)^3 (t - t1)^3, |c6| span^6 / 64 at a segment's midpoint."""
    from hexapod_pin.motion.rim_fixed_point import coarse_entries, interpolated, support_entries

    time = np.arange(0.0, 1.0 + 1e-9, 0.01)
    support = np.zeros((time.size, 2), dtype=bool)
    support[3:47, 0], support[60:101, 0], support[10:90, 1] = True, True, True
    entries = support_entries(support, time, {(0, 60): 0.595})
    coarse, index = coarse_entries(entries, time, 4)
    runs = np.unique(entries.first)
    assert set(runs) <= set(index) and set(np.flatnonzero(entries.step == 0.0)) <= set(index)
    np.testing.assert_array_equal(coarse.lead[coarse.first], entries.lead[entries.first][index][coarse.first])
    t_c = time[coarse.sample]
    for j in range(coarse.size - 1):
        if coarse.first[j + 1] == coarse.first[j]:
            assert coarse.step[j] == pytest.approx(t_c[j + 1] - t_c[j], abs=1e-15)
    rng = np.random.default_rng(5)

    def motion(c: np.ndarray, t: np.ndarray) -> np.ndarray:  # G = sum c_i t^i, G', G''
        powers = np.arange(c.shape[0])[:, None, None]
        base = np.maximum(powers - 1, 0)
        return np.stack([(c * t**powers).sum(0), (powers * c * t**base).sum(0),
                         (powers * (powers - 1) * c * t ** np.maximum(powers - 2, 0)).sum(0)])

    quintic = rng.normal(size=(6, 3, 1))
    fine = motion(quintic, time[entries.sample])
    np.testing.assert_allclose(interpolated(motion(quintic, t_c), index, entries, time), fine, rtol=0, atol=1e-11)
    sextic = np.concatenate([quintic, rng.normal(size=(1, 3, 1))])
    off = interpolated(motion(sextic, t_c), index, entries, time) - motion(sextic, time[entries.sample])
    expected = np.abs(sextic[6, :, 0]) * 0.04**6 / 64
    np.testing.assert_allclose(np.abs(off[0]).max(axis=1), expected, rtol=0, atol=1e-14)  # roundoff of O(1) values


def test_anderson_pseudo_solve_is_the_pseudo_inverse() -> None:
    """The Anderson fit's small solve equals numpy's pseudo-inverse (hermitian) on full-rank and
    rank-deficient Gram matrices (independent: SVD)."""
    from hexapod_pin.motion.anderson import _pseudo_solve

    rng = np.random.default_rng(11)
    for m, rank in ((1, 1), (3, 3), (3, 2)):
        a = rng.normal(size=(m, rank)) @ rng.normal(size=(rank, 7))
        gram, rhs = a @ a.T, rng.normal(size=m)
        np.testing.assert_allclose(_pseudo_solve(gram, rhs), np.linalg.pinv(gram, rcond=1e-12) @ rhs,
                                   rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["staircase", "undulating", "slope"])
def test_compiled_fixed_point_equals_the_numpy_passes_and_the_reference(name: str) -> None:
    """The compiled kernel (hexapod_pin.motion.rim_kernel) against the numpy passes over blocks of entries
    and the whole-array reference, on the staircase, the undulating terrain (its Hessian by central
    differences) and a slope: both iterations stop within tau rho / (1 - rho) <= tau of the fixed point
    (the equivalence test above), so they agree to 2 tau, G, G', G'' and H, H', H''."""
    from pad_contact_reference import support_pad_centres as reference

    from hexapod_pin.motion.pad_contact import support_pad_centres
    from hexapod_pin.motion.rim_fixed_point import TOLERANCE, kernel_terrain

    args = _captured_fixed_point(name)
    assert kernel_terrain(args[2]) is not None  # the kernel's terrain, not the numpy fallback
    compiled, passes, old = support_pad_centres(*args), support_pad_centres(*args, compiled=False), reference(*args)
    for other in (passes, old):
        for level, tol in enumerate(TOLERANCE):
            np.testing.assert_allclose(compiled[0][level], other[0][level], rtol=0, atol=2 * tol)
            np.testing.assert_allclose(compiled[1][level], other[1][level], rtol=0, atol=2 * tol)
    assert np.abs(compiled[0][0] - args[4].position)[args[4].support].max() > 1e-3  # not trivial


@pytest.mark.parametrize("name", ["staircase", "undulating", "slope", "banking", "flat_floor"])
def test_kernel_surface_is_the_terrain_surface(name: str) -> None:
    """The kernel's terrain (height, normal, surface velocity and acceleration along a path) equals
    surface_motion's on the Terrain classes at random points, to rounding."""
    from hexapod_pin.motion import rim_kernel
    from hexapod_pin.motion.rim_fixed_point import kernel_terrain, surface_motion

    terrain = make_terrain(load_scenario(name).terrain)
    kind, parameters = kernel_terrain(terrain)
    rng = np.random.default_rng(7)
    xy, vxy, axy = rng.uniform(-1.0, 2.0, (50, 2)), rng.normal(size=(50, 2)), rng.normal(size=(50, 2))
    depth = 1e-3
    expected = surface_motion(terrain, xy, vxy, axy, depth)
    got = np.array([rim_kernel._surface(kind, parameters, depth, tuple(p), tuple(v), tuple(a))
                    for p, v, a in zip(xy, vxy, axy)])
    for level in range(3):
        np.testing.assert_allclose(got[:, level], expected[level][:, 2], rtol=1e-12, atol=1e-12)
    assert np.ptp(got[:, 0]) > 1e-3 or name == "flat_floor"  # the points are not all alike


def test_kernel_terrain_leaves_height_maps_to_the_numpy_passes() -> None:
    from hexapod_pin.motion.rim_fixed_point import kernel_terrain

    assert kernel_terrain(make_terrain(load_scenario("heightmap").terrain)) is None


def test_kernel_pseudo_solve_is_the_pseudo_inverse() -> None:
    """The kernel's Anderson solve (cyclic Jacobi eigendecomposition) equals numpy's pseudo-inverse and
    eigendecomposition on full-rank and rank-deficient Gram matrices (independent: LAPACK)."""
    from hexapod_pin.motion.rim_kernel import pseudo_solve, symmetric_eigen

    rng = np.random.default_rng(13)
    for m, rank in ((1, 1), (2, 2), (3, 3), (3, 2), (3, 1)):
        a = rng.normal(size=(m, rank)) @ rng.normal(size=(rank, 7))
        gram, rhs = a @ a.T, rng.normal(size=m)
        np.testing.assert_allclose(pseudo_solve(gram, rhs), np.linalg.pinv(gram, rcond=1e-12) @ rhs,
                                   rtol=1e-9, atol=1e-12)
        w, v = symmetric_eigen(gram)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(gram), rtol=0, atol=1e-12 * np.abs(w).max())
        np.testing.assert_allclose(v @ np.diag(w) @ v.T, gram, rtol=0, atol=1e-12 * np.abs(gram).max())
    assert np.array_equal(pseudo_solve(np.zeros((2, 2)), np.ones(2)), np.zeros(2))


def test_compiled_fixed_point_raises_the_numpy_passes_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    """Out of reach (the trunk lifted 0.3 m) and too few iterations (one: the whole pass both start with):
    the compiled kernel raises the same KinematicsError, message and all, as the numpy passes."""
    import hexapod_pin.motion.rim_fixed_point as rim_fixed_point
    from hexapod_pin.errors import KinematicsError
    from hexapod_pin.motion.pad_contact import support_pad_centres

    args = list(_captured_fixed_point("staircase"))
    trunk = args[3]
    lifted = [*args[:3], trunk._replace(position=trunk.position + [0.0, 0.0, 0.3]), *args[4:]]

    def messages(call_args: list[object], match: str) -> list[str]:
        out = []
        for compiled in (True, False):
            with pytest.raises(KinematicsError, match=match) as error:
                support_pad_centres(*call_args, compiled=compiled)
            out.append(str(error.value))
        return out

    compiled_message, numpy_message = messages(lifted, "out of reach")
    assert compiled_message == numpy_message
    monkeypatch.setattr(rim_fixed_point, "MAX_ITERATIONS", 1)
    compiled_message, numpy_message = messages(args, "did not converge in 1 iterations")
    assert compiled_message == numpy_message


def test_support_entries_are_each_run_in_time_order() -> None:
    """support_entries (vectorised) against the per-run construction it replaced, on random support masks
    with and without touchdown instants: samples, legs, Hermite steps, run starts and touchdown leads."""
    from hexapod_pin.motion.rim_fixed_point import support_entries, support_runs

    rng = np.random.default_rng(17)
    for _ in range(100):
        n_samples, n_legs = int(rng.integers(1, 40)), int(rng.integers(1, 7))
        support = rng.random((n_samples, n_legs)) < rng.random()
        time = np.cumsum(rng.uniform(0.01, 0.1, n_samples))
        runs = support_runs(support)
        touchdowns = {(i, a): time[a] - rng.uniform(0.0, 0.05) for i, a, _ in runs if rng.random() < 0.5}
        got = support_entries(support, time, touchdowns)
        sample, leg, step, first, lead = [], [], [], [], []
        for i, a, b in runs:
            first += [len(sample)] * (b - a)
            sample += list(range(a, b))
            leg += [i] * (b - a)
            step += list(np.diff(time[a:b])) + [0.0]
            lead += [time[a] - touchdowns.get((i, a), time[a])] + [0.0] * (b - a - 1)
        for name, expected in zip(got._fields, (sample, leg, step, first, lead)):
            np.testing.assert_array_equal(getattr(got, name), np.asarray(expected).reshape(-1), err_msg=name)
        assert np.all(support[got.sample, got.leg])
