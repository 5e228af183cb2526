"""Issue 13: the balance-aware trunk planner (motion/trunk_balance.py and its balance_* modules)."""

from __future__ import annotations

import copy
import math
import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hexapod_pin.errors import InfeasibleError, ParameterError
from hexapod_pin.model import zoo
from hexapod_pin.motion.balance_cone import balance_margin, margin_model, needed_friction, support_cone
from hexapod_pin.motion.balance_qp import _integration
from hexapod_pin.motion.trunk_balance import BalanceInputs, BalanceOptions, choose_knots, interpolate
from hexapod_pin.params import FrictionParams
from hexapod_pin.pipeline import RunOutput, run
from hexapod_pin.plan import build_plan
from hexapod_pin.robot_factory import robot_for
from hexapod_pin.scenario import load_scenario, scenario_from_mapping
from hexapod_pin.summary import summarize

FRICTION = FrictionParams(mu_static=0.6, mu_dynamic=0.5, v_static=0.01, v_dynamic=0.02)
FLAT = np.eye(3)
LONG_HEXAPOD = Path(__file__).resolve().parents[1] / "hexapod_pin" / "data" / "hexapod_long.toml"


def _cone(points: np.ndarray, friction: FrictionParams = FRICTION):
    n = points.shape[0]
    return support_cone(np.ones(n, dtype=bool), points, np.repeat(FLAT[None], n, 0), np.zeros((n, 3)), friction)


# --------------------------------------------------------------------------- the margin LP
def test_margin_of_one_foot_is_its_face_distance() -> None:
    """One foot carrying F: the margin is the least distance of F to the pyramid's faces (closed form)."""
    cone = _cone(np.zeros((1, 3)))
    mu = 0.6 / math.sqrt(2.0)
    for fx, fz in ((0.0, 100.0), (10.0, 100.0), (-25.0, 80.0)):
        force = np.array([fx, 0.0, fz])
        expected = min(mu * fz - fx, mu * fz + fx, mu * fz) / math.sqrt(1.0 + mu**2)
        com = np.array([0.0, 0.0, 0.3])
        moment = np.cross(-com, force)  # the foot's force about the centre of mass
        assert balance_margin(cone, com, force, moment, 100.0) == pytest.approx(expected, rel=1e-9)


def test_margin_is_negative_outside_the_cone_and_minus_inf_off_the_line() -> None:
    cone = _cone(np.zeros((1, 3)))
    force = np.array([60.0, 0.0, 100.0])  # |F_t| / F_n = 0.6 > mu_eff = 0.424
    com = np.array([0.0, 0.0, 0.3])
    assert balance_margin(cone, com, force, np.cross(-com, force), 100.0) < 0.0
    two = _cone(np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]]))
    weight = np.array([0.0, 0.0, 100.0])
    on_line = np.array([0.0, 0.0, 0.2])
    assert balance_margin(two, on_line, weight, np.zeros(3), 100.0) > 0.0
    off_line = np.array([0.0, 0.01, 0.2])  # 1 cm beside the line: a moment about it no force makes
    assert balance_margin(two, off_line, weight, np.zeros(3), 100.0) == -math.inf


def test_needed_friction_is_the_pyramid_ratio() -> None:
    """One foot with F_t / F_n = r along a pyramid axis needs mu_s = sqrt(2) r (mu_eff = mu_s / sqrt 2)."""
    com = np.array([0.0, 0.0, 0.3])
    for ratio in (0.1, 0.5, 1.3):
        force = np.array([ratio * 50.0, 0.0, 50.0])
        mu = needed_friction(np.ones(1, dtype=bool), np.zeros((1, 3)), FLAT[None], com, force,
                             np.cross(-com, force), 50.0, FRICTION)
        assert mu == pytest.approx(math.sqrt(2.0) * ratio, abs=2e-4)
    pull = np.array([0.0, 0.0, -10.0])  # a pulling foot: no friction helps
    assert needed_friction(np.ones(1, dtype=bool), np.zeros((1, 3)), FLAT[None], com, pull,
                           np.cross(-com, pull), 50.0, FRICTION) == math.inf


# --------------------------------------------------------------------------- the offset spline
def test_interpolation_is_the_integrated_piecewise_linear_acceleration() -> None:
    rng = np.random.default_rng(3)
    knots = np.cumsum(np.concatenate([[0.0], rng.uniform(0.01, 0.05, 9)]))
    d_map, v_map = _integration(knots)
    u = rng.normal(size=(knots.size + 2, 2))
    d, v, a = d_map @ u, v_map @ u, u[2:]
    t = np.linspace(knots[0], knots[-1], 4001)
    pos, vel, acc = interpolate(t, knots, d, v, a)
    np.testing.assert_allclose(interpolate(knots, knots, d, v, a)[0], d, atol=1e-12)  # through the knots
    h = t[1] - t[0]
    # central differences, away from the knots (the jerk jumps there): exact for the quadratic
    # velocity, h^2 / 6 * |jerk| for the cubic position
    inner = np.min(np.abs(t[:, None] - knots[None]), axis=1) > 1.5 * h
    inner[[0, -1]] = False
    jerk = np.max(np.abs(np.diff(a, axis=0) / np.diff(knots)[:, None]))
    np.testing.assert_allclose(np.gradient(pos, h, axis=0)[inner], vel[inner], atol=h * h * jerk / 6 + 1e-12)
    np.testing.assert_allclose(np.gradient(vel, h, axis=0)[inner], acc[inner], atol=1e-9)
    np.testing.assert_allclose(np.interp(t, knots, a[:, 0]), acc[:, 0], atol=1e-12)  # piecewise linear


def test_knots_cover_support_changes_and_line_supports() -> None:
    t = np.arange(101) * 0.01
    support = np.ones((101, 4), dtype=bool)
    support[30:50, [1, 2]] = False  # two feet down: a line
    support[70:80, 0] = False  # three feet down
    feet = np.tile(np.array([[-0.2, 0.2, 0], [0.2, 0.2, 0], [-0.2, -0.2, 0], [0.2, -0.2, 0]]), (101, 1, 1))
    knots = choose_knots(t, support, feet, 0.05)
    # every 5th sample, both sides of each support change, every line sample
    expected = set(range(0, 101, 5)) | {29, 30, 49, 50, 69, 70, 79, 80} | set(range(30, 50))
    assert set(knots.tolist()) == expected


def test_bad_options_name_the_field() -> None:
    with pytest.raises(ParameterError, match="balance.margin_ratio"):
        BalanceOptions(margin_ratio=1.5)
    with pytest.raises(ParameterError, match="balance.knot_spacing"):
        BalanceOptions(knot_spacing=0.0)


def test_margin_gradient_matches_finite_differences() -> None:
    """The LP multipliers are the derivative of the margin in the wrench (inside one LP basis)."""
    feet = np.array([[-0.2, 0.25, 0.0], [0.2, 0.05, 0.01], [-0.15, -0.2, -0.02]])
    cone = _cone(feet)
    com = np.array([-0.03, 0.02, 0.3])
    force = np.array([3.0, -2.0, 100.0])
    moment = np.array([0.5, -0.4, 0.2])
    model = margin_model(cone, com, force, moment, 100.0)
    assert model.left.shape == (6, 0) and model.margin == model.projected > 0.0
    step = 1e-4
    for r in range(6):
        e = np.zeros(6)
        e[r] = step
        up = balance_margin(cone, com, force + e[:3], moment + e[3:], 100.0)
        down = balance_margin(cone, com, force - e[:3], moment - e[3:], 100.0)
        assert (up - down) / (2 * step) == pytest.approx(model.gradient[r], abs=1e-7)


def test_line_support_model_names_the_missing_moment() -> None:
    """Two point feet: the one wrench direction no force makes is the moment about their line."""
    feet = np.array([[-0.2, 0.2, 0.0], [0.2, -0.2, 0.0]])
    model = margin_model(_cone(feet), np.array([0.0, 0.01, 0.25]), np.array([0.0, 0.0, 50.0]), np.zeros(3), 50.0)
    assert model.left.shape == (6, 1) and model.margin == -math.inf and model.projected > 0.0
    line = (feet[1] - feet[0]) / np.linalg.norm(feet[1] - feet[0])
    com = np.array([0.0, 0.01, 0.25])
    # l^T [Sum F; Sum (p_i - c) x F_i] = 0 for all forces  <=>  l = [(p_1 - c) x u; u] (u the line)
    expected = np.concatenate([np.cross(feet[0] - com, line), line])
    expected /= np.linalg.norm(expected)
    np.testing.assert_allclose(np.abs(model.left[:, 0] @ expected), 1.0, atol=1e-12)
# --------------------------------------------------------------------------- whole runs
G = np.array([0.0, 0.0, 9.81])


def _rnea_with_contacts(robot, q, v, a, forces, moments):  # noqa: ANN001, ANN202 - as test_generic_robots
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for leg, fid in enumerate(robot.foot_frame_ids):
        frame = model.frames[int(fid)]
        p = data.oMf[int(fid)].translation
        fext[frame.parentJoint] += data.oMi[frame.parentJoint].actInv(
            pin.Force(forces[leg], moments[leg] + np.cross(p, forces[leg])))
    return pin.rnea(model, data, q, v, a, fext)


def _check_physics(out: RunOutput) -> None:
    """Every plan sample solved; Sum F = M (a_com + g) (Pinocchio's COM acceleration of the planned
    motion) and the torques = rnea with the contact wrenches as external forces, as
    tests/test_generic_robots.py checks the cubic trunk."""
    robot, plan, res = out.robot, out.plan, out.results
    assert res.qp_status.max() <= 1
    idx = np.searchsorted(res.time, plan.time)
    data = robot.model.createData()
    for k in range(0, plan.n_steps, 3):
        j = idx[k]
        pin.centerOfMass(robot.model, data, plan.q[k], plan.v[k], plan.a[k])
        qp_sum = (res.foot_force_in_world[j] - res.impact_force_in_world[j]).sum(axis=0)
        np.testing.assert_allclose(qp_sum, robot.total_mass * (data.acom[0] + G), atol=1e-7 * res.weight)
        if res.in_impact[j].any():
            continue
        tau = _rnea_with_contacts(robot, plan.q[k], plan.v[k], plan.a[k], res.foot_force_in_world[j],
                                  res.foot_moment_in_world[j])
        np.testing.assert_allclose(tau[6:], res.joint_torque[j], atol=1e-9 * max(1.0, res.weight / 10.0))
        assert np.abs(tau[:6]).max() < 1e-9 * res.weight


def _quadruped(name: str, gait: str, **extra: object) -> dict:
    """A quadruped scenario at the defaults (no sway, the gait kind's duty factor), coarse time step."""
    robot: dict = {"kind": "zoo", "name": name}
    if name == "hyq":  # an example-robot-data quadruped no scenario uses: through the URDF table
        d = zoo.robots_dir() / "hyq_description"
        robot = {"kind": "urdf", "urdf": str(d / "robots" / "hyq_no_sensors.urdf"),
                 "foot_frames": ["lf_foot", "rf_foot", "lh_foot", "rh_foot"], "srdf": str(d / "srdf" / "hyq.srdf")}
    speed, stroke, height = {"solo12": (0.05, 0.05, 0.03), "anymal": (0.06, 0.1, 0.05), "hyq": (0.1, 0.1, 0.05)}[name]
    mapping = {"name": f"{name}_{gait}", "time_step": 0.04, "n_cycles": 1 if gait == "trot" else 2, "robot": robot,
               "gait": {"kind": gait, "n_legs": 4}, "motion": {"speed": speed, "stroke": stroke},
               "swing": {"height": height}}
    mapping.update(extra)
    return mapping


@lru_cache(maxsize=16)
def _run(key: str) -> RunOutput:
    return run(scenario_from_mapping(_MAPPINGS[key]()))


def _staircase(**changes: object) -> dict:
    mapping = load_scenario("staircase").to_mapping()
    mapping["motion"]["trunk_planner"] = "balance"
    for key, value in changes.items():
        mapping[key] = value
    return mapping


def _paper_stance() -> dict:
    """Case I with the paper's exact initial stance (section 4.1 angles) for the walk too."""
    mapping = _staircase(name="staircase_paper_stance")
    mapping["footholds"].pop("stance_deg")
    return mapping


_MAPPINGS = {
    "paper": _paper_stance,
    "solo12_trot": lambda: _quadruped("solo12", "trot"),
    "solo12_walk": lambda: _quadruped("solo12", "walk"),
    "anymal_trot": lambda: _quadruped("anymal", "trot"),
    "anymal_walk": lambda: _quadruped("anymal", "walk"),
    "hyq_trot": lambda: _quadruped("hyq", "trot"),
    "hexapod_long": lambda: {"name": "hexapod_long_tripod", "robot_file": str(LONG_HEXAPOD), "time_step": 0.05,
                             "n_cycles": 2, "gait": {"kind": "tripod"}, "motion": {"speed": 0.1, "stroke": 0.1,
                                                                                    "trunk_planner": "balance"}},
}


@pytest.mark.parametrize("key", ["paper", "solo12_trot", "solo12_walk", "anymal_trot", "anymal_walk", "hyq_trot",
                                 "hexapod_long"])
def test_balanced_runs_are_feasible_and_physical(key: str) -> None:
    out = _run(key)
    _check_physics(out)
    margin = out.plan.balance_margin
    assert margin is not None and np.nanmin(margin) > 0.0
    assert np.isfinite(margin).sum() >= out.plan.n_steps // 4  # at the knots
    # the margin reaches Results (NaN off the knots) and the summary's minimum
    res = out.results
    np.testing.assert_array_equal(res.balance_margin[np.searchsorted(res.time, out.plan.time)], margin)
    assert summarize(res)["min_balance_margin"]["value"] == np.nanmin(margin)


def test_paper_stance_needs_the_planner() -> None:
    """Negative control: the cubic trunk on the paper's stance has no force distribution (issue 13)."""
    mapping = _paper_stance()
    mapping["motion"]["trunk_planner"] = "cubic"
    with pytest.raises(InfeasibleError):
        run(scenario_from_mapping(mapping))


@pytest.mark.parametrize("name", ["staircase", "turning", "crab"])
def test_balanced_cubic_paths_are_kept(name: str) -> None:
    """Where the cubic trunk is already balanced with the target margin the planner leaves it alone
    (bound: 1e-12 m, i.e. unchanged), turning and crab paths included."""
    mapping = load_scenario(name).to_mapping()
    cubic = build_plan(scenario_from_mapping(mapping), robot_for(scenario_from_mapping(mapping)))
    mapping["motion"]["trunk_planner"] = "balance"
    scenario = scenario_from_mapping(mapping)
    out = run(scenario)
    _check_physics(out)
    assert np.abs(out.plan.trunk_position - cubic.trunk_position).max() <= 1e-12
    assert np.nanmin(out.plan.balance_margin) >= target_margin_of(out)


def target_margin_of(out: RunOutput) -> float:
    robot = out.robot
    mu_eff = robot.friction.mu_static * out.scenario.qp.friction_factor / math.sqrt(2.0)
    return BalanceOptions().margin_ratio * mu_eff / math.sqrt(1.0 + mu_eff**2) * robot.weight / robot.n_legs


def test_walk_on_ice_is_reported_before_the_qp() -> None:
    """Friction no motion can walk on (the built-in slope with a tenth of its friction): InfeasibleError
    from the planner, naming the time, the support legs, the friction constraint and the coefficient it
    would need -- at least sqrt(2) tan(slope) (the pyramid inscribed in the cone must carry the weight's
    component along the slope)."""
    mapping = load_scenario("slope").to_mapping()
    mapping["motion"]["trunk_planner"] = "balance"
    mapping["qp"]["friction_factor"] = 0.1
    mapping["n_cycles"] = 1
    slope = math.radians(mapping["terrain"]["angle_deg"])
    with pytest.raises(InfeasibleError) as info:
        run(scenario_from_mapping(mapping))
    err = info.value
    assert err.constraint == "friction" and err.time is not None and len(err.support_legs) >= 3
    assert "no balanced trunk motion" in str(err)  # the planner's report, before the force QP
    match = re.search(r"needs mu_s >= ([0-9.]+)", str(err))
    assert match is not None
    assert float(match.group(1)) >= math.sqrt(2.0) * math.tan(slope) - 1e-3


def test_anymal_trots_up_the_slope_with_table_one_friction() -> None:
    """The built-in anymal_slope_trot: up 10 deg with mu_s = 0.3 (the cubic trunk cannot trot at
    all), feasible with the planner at every sample, with a positive balance margin at its knots."""
    out = run(load_scenario("anymal_slope_trot"))
    _check_physics(out)
    assert out.scenario.terrain.kind == "slope" and out.robot.friction.mu_static == 0.3
    assert np.nanmin(out.plan.balance_margin) > 0.0


# --------------------------------------------------------------------------- the whole-body model
def _plan_body(out: RunOutput):  # noqa: ANN202 - (WholeBody on the plan's own q, v, a, sample indices)
    from hexapod_pin.motion.balance_wholebody import FootMotion, WholeBody

    plan = out.plan
    ks = np.flatnonzero(~out.results.in_impact[np.searchsorted(out.results.time, plan.time)].any(axis=1))[::4]
    body = WholeBody(out.robot, FootMotion(plan.foot_position, plan.foot_velocity, plan.foot_acceleration),
                     ik=lambda trunk, index: (plan.q[index], plan.v[index], plan.a[index]),
                     pads=(plan.support, plan.terrain_rotation))
    return body, ks


@pytest.mark.parametrize("key", ["hexapod_long", "solo12_walk"])
def test_planner_torque_model_is_the_force_qp_one(key: str) -> None:
    """tau = joint_bias - Sum J_i^T F_i of the planner (pad patch centres for the hexapod, foot points
    for solo12) with the force QP's own foot forces gives the QP's joint torques (which
    _check_physics ties to rnea with the contact wrenches): the torque faces are the QP's rows."""
    out = _run(key)
    body, ks = _plan_body(out)
    c = body.centroidal(None, ks)  # type: ignore[arg-type] - the IK above ignores the trunk
    res = out.results
    rows = np.searchsorted(res.time, out.plan.time[ks])
    tau = c.joint_bias - np.einsum("mlij,mli->mj", c.foot_jacobian, res.foot_force_in_world[rows])
    np.testing.assert_allclose(tau, res.joint_torque[rows], atol=1e-9 * max(1.0, res.weight / 10.0))
    pads = np.abs(c.pad_arm).max()
    assert (pads > 1e-4) if out.robot.foot_model == "pad" else (pads == 0.0)  # the hexapod's pads do act


@pytest.mark.parametrize("key", ["hexapod_long", "solo12_walk"])
def test_wrench_and_torque_sensitivities_match_finite_differences(key: str) -> None:
    """d[M a_com; dL/dt] and d rnea[6:] per m/s^2 of horizontal trunk acceleration (q, v fixed) against
    central differences of the whole chain (the plan's leg IK at the changed trunk acceleration, then
    Pinocchio): both are affine in it, so the differences are exact up to rounding."""
    from hexapod_pin.motion.balance_wholebody import FootMotion, WholeBody
    from hexapod_pin.trajectory import TrunkState

    out = _run(key)
    plan = out.plan
    trunk = TrunkState(plan.trunk_position, plan.trunk_rotation, plan.trunk_velocity, plan.trunk_angular_velocity,
                       plan.trunk_acceleration, plan.trunk_angular_acceleration, np.zeros((plan.n_steps, 3)))
    body = WholeBody(out.robot, FootMotion(plan.foot_position, plan.foot_velocity, plan.foot_acceleration),
                     plan.q[0])
    ks = np.arange(1, plan.n_steps - 1, max(1, plan.n_steps // 6))
    base = body.centroidal(trunk, ks, np.ones(ks.size, dtype=bool))
    step = 1e-3  # [m/s^2]
    for x in range(2):
        diff = []
        for sign in (1.0, -1.0):
            acc = trunk.acceleration.copy()
            acc[:, x] += sign * step
            diff.append(body.centroidal(trunk._replace(acceleration=acc), ks))
        wrench = [np.concatenate([d.force, d.moment_rate], axis=1) for d in diff]
        np.testing.assert_allclose((wrench[0] - wrench[1]) / (2 * step), base.sensitivity[:, :, x],
                                   atol=1e-6 * body.mass)
        np.testing.assert_allclose((diff[0].joint_bias - diff[1].joint_bias) / (2 * step),
                                   base.torque_sensitivity[:, :, x], atol=1e-6 * body.mass)


def test_too_heavy_payload_is_reported_before_the_qp(tmp_path: Path) -> None:
    """Table I's hexapod with a 12 kg payload (instead of 4.244 kg) on the Case II tripod walk: no trunk
    motion keeps the joints within Table I's 6 N m. The planner says so before the force QP, naming the
    time, the support legs, the torque limits and the limit it would need; that number is the one the
    force QP needs too: with 2 % more the whole run (planner and every sample's force QP) is feasible,
    physical, and within it."""
    robot_file = _table_one_variant(tmp_path, "[robot.payload]\nmass = 4.244", "[robot.payload]\nmass = 12.0")
    mapping = load_scenario("flat_floor").to_mapping()
    mapping.update(robot_file=str(robot_file), with_payload=True, n_cycles=1)
    mapping["motion"]["trunk_planner"] = "balance"
    mapping["footholds"]["pad_contact"] = "centre"  # foot targets independent of the trunk (docs: Limits)
    with pytest.raises(InfeasibleError) as info:
        run(scenario_from_mapping(mapping))
    err = info.value
    assert err.constraint == "torque_limits" and err.time is not None and len(err.support_legs) == 3
    assert "no balanced trunk motion" in str(err)  # the planner's report, before the force QP
    match = re.search(r"max \|tau\| <= ([0-9.]+) N m", str(err))
    assert match is not None
    need = float(match.group(1))
    assert need > 6.0
    mapping["torque_limit"] = 1.02 * need
    out = run(scenario_from_mapping(mapping))
    _check_physics(out)
    res = out.results
    assert np.abs(res.joint_torque[~res.in_impact.any(axis=1)]).max() <= 1.02 * need * (1 + 1e-9)


def _table_one_variant(tmp_path: Path, old: str, new: str) -> Path:
    """Table I's parameter file with one line changed, written under ``tmp_path``."""
    text = (Path(__file__).resolve().parents[1] / "hexapod_pin" / "data" / "hexapod.toml").read_text()
    changed = text.replace(old, new)
    assert changed != text
    path = tmp_path / "hexapod_variant.toml"
    path.write_text(changed)
    return path


def test_torque_limits_shape_the_trunk(tmp_path: Path) -> None:
    """The Case II tripod walk with Table I's payload 4 cm off the trunk's centre line, joints limited
    to 3 N m: the trunk the planner finds with the friction pyramids alone (balanced: it walks with
    Table I's 6 N m) has no force distribution within 3 N m -- the force QP says so, naming the torque
    limits; with the torque faces in the margin the planner moves the trunk and every sample's force QP
    is feasible within 3 N m."""
    from hexapod_pin.motion.trunk import TRUNK_PLANNERS, register_trunk_planner
    from hexapod_pin.motion.trunk_balance import balance_trunk

    robot_file = _table_one_variant(tmp_path, "payload_offset = [0.0, 0.0, 0.065]",
                                    "payload_offset = [0.04, 0.0, 0.065]")
    mapping = load_scenario("flat_floor").to_mapping()
    mapping.update(robot_file=str(robot_file), with_payload=True, n_cycles=1)
    mapping["motion"]["trunk_planner"] = "balance"
    mapping["footholds"]["pad_contact"] = "centre"  # foot targets independent of the trunk (docs: Limits)
    limited = dict(mapping, torque_limit=3.0)
    saved = TRUNK_PLANNERS["balance"]
    register_trunk_planner("balance", lambda context: balance_trunk(context, BalanceOptions(torque_limits=False)))
    try:
        _check_physics(run(scenario_from_mapping(mapping)))  # balanced, with Table I's torque limits
        with pytest.raises(InfeasibleError) as info:
            run(scenario_from_mapping(limited))
    finally:
        register_trunk_planner("balance", saved)
    assert "torque_limits" in str(info.value.constraint) and "force distribution infeasible" in str(info.value)
    out = run(scenario_from_mapping(limited))
    _check_physics(out)
    res = out.results
    assert np.abs(res.joint_torque[~res.in_impact.any(axis=1)]).max() <= 3.0 * (1 + 1e-9)
    assert np.nanmin(out.plan.balance_margin) >= 0.0


# --------------------------------------------------------------------------- recorded answers (speed-ups)
REFERENCE = Path(__file__).resolve().parent / "data" / "balance_reference.npz"
#: DAQP's primal feasibility tolerance (its default; the planner's margin LPs and trunk QP use it). Their
#: rows are scaled by 1 / W, so a solution it accepts is defined to this fraction of the weight in the
#: margins, and the trunk QP's unknowns to it in the QP's own units: offsets in l = LENGTH_SCALE (1 cm),
#: velocities in l / T, accelerations in l / T^2 (T the smoothing time, 0.1 s).
DAQP_PRIMAL_TOLERANCE = 1e-6

#: case -> the scenario mapping (staircase: Case I with the paper's exact stance, its own h = 50 ms,
#: forces at the pad centres; solo12: a trot with line supports; the payload case: Table I with the
#: payload 4 cm off the centre line and 3 N m joints, where torque faces bind)
REFERENCE_CASES = {
    "paper_stance": {"scenario": "staircase", "time_step": 0.05, "pop_stance": True, "pad_contact": "centre"},
    "solo12_trot": {"mapping": {"name": "solo12_trot", "time_step": 0.04, "n_cycles": 1,
                                "robot": {"kind": "zoo", "name": "solo12"}, "gait": {"kind": "trot", "n_legs": 4},
                                "motion": {"speed": 0.05, "stroke": 0.05}, "swing": {"height": 0.03}}},
    "payload_torque": {"scenario": "flat_floor", "time_step": 0.08, "pad_contact": "centre", "n_cycles": 1,
                       "with_payload": True, "torque_limit": 3.0,
                       "robot_text": ("payload_offset = [0.0, 0.0, 0.065]", "payload_offset = [0.04, 0.0, 0.065]")},
}


def reference_mapping(case: dict, robot_dir: Path) -> dict:
    """The scenario mapping of a :data:`REFERENCE_CASES` entry (a changed Table I file written under ``robot_dir``)."""
    if "mapping" in case:
        return copy.deepcopy(case["mapping"])
    mapping = load_scenario(case["scenario"]).to_mapping()
    mapping["time_step"] = case["time_step"]
    mapping["motion"]["trunk_planner"] = "balance"
    if case.get("pop_stance"):
        mapping["footholds"].pop("stance_deg")
    mapping["footholds"]["pad_contact"] = case["pad_contact"]
    for key in ("n_cycles", "with_payload", "torque_limit"):
        if key in case:
            mapping[key] = case[key]
    if "robot_text" in case:
        old, new = case["robot_text"]
        text = (LONG_HEXAPOD.parent / "hexapod.toml").read_text()
        assert old in text
        path = robot_dir / "hexapod_variant.toml"
        path.write_text(text.replace(old, new))
        mapping["robot_file"] = str(path)
    return mapping


def run_recorded_planner(module_of, robot, arrays: dict[str, np.ndarray], options=None):  # noqa: ANN001, ANN201
    """``plan_balanced_trunk`` of the modules ``module_of(name)`` on the recorded ``arrays`` (``options``:
    a :class:`BalanceOptions`, None: the defaults)."""
    from hexapod_pin.params import FrictionParams
    from hexapod_pin.trajectory import TrunkState

    wholebody, trunk_balance = module_of("balance_wholebody"), module_of("trunk_balance")
    friction = FrictionParams(*(float(x) for x in arrays["friction"]))
    inputs = BalanceInputs(arrays["time"], arrays["support"], arrays["terrain_rotation"], arrays["slip_velocity"],
                           friction, float(arrays["friction_factor"]), arrays["torque_limits"])
    nominal = TrunkState(*(arrays[f"nominal_{name}"] for name in TrunkState._fields))
    feet = wholebody.FootMotion(arrays["foot_position"], arrays["foot_velocity"], arrays["foot_acceleration"])
    body = wholebody.WholeBody(robot, feet, arrays.get("q_start"), pads=(arrays["support"], arrays["terrain_rotation"]))
    return trunk_balance.plan_balanced_trunk(inputs, nominal, body, options)


def _recorded_run(key: str, tmp_path: Path, options: BalanceOptions | None = None):  # noqa: ANN202
    """(this tree's planner on ``key``'s recorded inputs, the record, the robot's weight [N])."""
    from hexapod_pin.motion import balance_wholebody, trunk_balance

    record = np.load(REFERENCE)
    scenario = scenario_from_mapping(reference_mapping(REFERENCE_CASES[key], tmp_path))
    arrays = {name.split("/", 2)[2]: record[name] for name in record.files if name.startswith(f"{key}/in/")}
    modules = {"balance_wholebody": balance_wholebody, "trunk_balance": trunk_balance}
    robot = robot_for(scenario)
    return run_recorded_planner(modules.__getitem__, robot, arrays, options), record, robot.weight


def _recorded_deviation(result, record, key: str, weight: float) -> float:  # noqa: ANN001
    """The largest deviation from the record, each quantity in units of its tolerance (<= 1: reproduced)."""
    from hexapod_pin.motion.balance_qp import LENGTH_SCALE

    period = BalanceOptions().smoothing_time
    scale = {"position": LENGTH_SCALE, "velocity": LENGTH_SCALE / period, "acceleration": LENGTH_SCALE / period**2}
    worst = [np.max(np.abs(getattr(result.trunk, name) - record[f"{key}/out/{name}"])) / (DAQP_PRIMAL_TOLERANCE * unit)
             for name, unit in scale.items()]
    margin, recorded = result.margin, record[f"{key}/out/margin"]
    np.testing.assert_array_equal(np.isnan(margin), np.isnan(recorded))  # the same knots
    known = ~np.isnan(margin)
    worst.append(np.max(np.abs(margin[known] - recorded[known])) / (DAQP_PRIMAL_TOLERANCE * weight))
    return float(max(worst))


@pytest.mark.parametrize("key", list(REFERENCE_CASES))
def test_planner_reproduces_its_recorded_trunks(key: str, tmp_path: Path) -> None:
    """The planner on recorded inputs gives the trunk, margins and iteration count recorded with the
    planner before this session's speed-ups (``tests/data/record_balance_reference.py``, revision in
    the file), to the QP solver's tolerance (:data:`DAQP_PRIMAL_TOLERANCE` in the QP's units): the
    batched LPs, the batched whole-body algebra and the whitened trunk QP solve the same problems.
    Cases: the paper's stance (a line-free tripod walk, pads), a solo12 trot (line supports, the exact
    line correction) and Table I with an off-centre payload and 3 N m joints (torque faces bind: offset
    gradients, the offset trust rows, six re-linearisations with accepted and rejected steps)."""
    result, record, weight = _recorded_run(key, tmp_path)
    assert _recorded_deviation(result, record, key, weight) <= 1.0
    assert result.iterations == int(record[f"{key}/out/iterations"])


def test_recorded_trunk_check_can_fail(tmp_path: Path) -> None:
    """Negative control: a 1 % higher margin target (a different problem) is caught by the same check."""
    result, record, weight = _recorded_run("paper_stance", tmp_path, BalanceOptions(margin_ratio=0.202))
    assert _recorded_deviation(result, record, "paper_stance", weight) > 1.0
