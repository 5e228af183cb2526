"""scenario -> plan -> dynamics -> contact -> QP -> results, as one library call.

>>> from hexapod_pin.pipeline import run
>>> from hexapod_pin.scenario import load_scenario
>>> out = run(load_scenario("staircase"))          # doctest: +SKIP
>>> out.results.force_sum_in_world[:, 2].mean()    # ~ 65.7 N  # doctest: +SKIP

Per plan sample: Pinocchio RNEA + foot Jacobians give ``tau = U F + V`` and the base rows
(:mod:`hexapod_pin.dynamics`), the contact layer gives each support foot's patch-moment
map and friction regime, ProxSuite solves the torque-minimising QP
(:mod:`hexapod_pin.qp`). At each touchdown the impact (:mod:`hexapod_pin.impact`)
is resolved on a sub-grid of :data:`~hexapod_pin.impact.IMPACT_SAMPLES` extra samples
starting at the touchdown sample, so the results' time axis is the plan's plus those.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from hexapod_pin.contact.patch import (
    arm_vectors_in_terrain,
    moment_map_in_world,
    pad_tilt_from_foot_axis,
    patch_geometry,
)
from hexapod_pin.dynamics import Dynamics
from hexapod_pin.errors import InfeasibleError, ParameterError
from hexapod_pin.impact import IMPACT_SAMPLES, ImpactWindow, Landing, touchdown_impacts
from hexapod_pin.kinematics import LegGeometry, tibia_axes
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.params import RobotParams
from hexapod_pin.plan import MotionPlan, TouchdownEvent, build_plan
from hexapod_pin.qp import ForceDistributionQP
from hexapod_pin.qp.sequence import SequenceInputs, SequenceResult, solve_sequence
from hexapod_pin.qp.utilisation import friction_utilisation
from hexapod_pin.results import QP_NO_SUPPORT, QP_RELAXED, QP_SOLVED, Results
from hexapod_pin.robot_factory import robot_for
from hexapod_pin.scenario import Scenario
from hexapod_pin.terrain import Terrain, make_terrain

_LOG = logging.getLogger(__name__)
_RESULT_FIELDS = frozenset(f.name for f in fields(Results))  # friction_utilisation: optional (contract 4)


class RunOutput(NamedTuple):
    """Everything a run produced: inputs resolved, the plan, the results, the impacts."""

    scenario: Scenario
    robot: LeggedRobot
    terrain: Terrain
    plan: MotionPlan
    results: Results
    impacts: list[ImpactWindow]


@dataclass(frozen=True)
class RunOptions:
    """Knobs of :func:`run` beyond the scenario file.

    ``weight``: W of the objective (None: the scenario's ``qp.weight``, identity);
    ``relax``: None = the scenario's ``qp.relax``; ``impacts``: resolve touchdown impacts;
    ``patch_moments``: use the foot-pad patch-moment maps (False: point feet).
    """

    weight: np.ndarray | None = None
    relax: bool | None = None
    impacts: bool = True
    patch_moments: bool = True


def patch_moment_maps(robot: LeggedRobot, plan: MotionPlan, params: RobotParams) -> np.ndarray:
    """Patch-moment maps P (N, n, 3, 3) [m] in G0 about each foot frame (T = P F), Eqs. 9-50.

    The pad angle and tilt come from the foot frame's z axis against the terrain frame at the
    foot; the penetration is the contact law's boundary depth p (the paper's reading).
    """
    if robot.ik_kind == "analytic":  # closed-form tibia axes of the analytic leg kinematics, all steps at once
        axes_in_trunk = tibia_axes(LegGeometry.from_params(params), plan.joint_angles.reshape(plan.n_steps, -1, 3))
        axes = np.einsum("nij,nlj->nli", plan.trunk_rotation, axes_in_trunk)
    else:
        axes = np.array([robot.foot_rotations(q)[:, :, 2] for q in plan.q])
    rot = plan.terrain_rotation
    delta, tilt = pad_tilt_from_foot_axis(axes, rot)
    geometry = patch_geometry(np.full(delta.shape, params.contact.penetration_depth), delta, params.foot_pad)
    arm_centre, _ = arm_vectors_in_terrain(geometry, tilt)
    return moment_map_in_world(arm_centre, rot)


@functools.cache
def _installed_versions() -> tuple[tuple[str, str], ...]:
    """The versions of the distributions a run uses (hexapod_pin, pin, proxsuite, numpy), from the
    imported modules' ``__version__`` (importlib.metadata: ~70 ms to import, ~25 ms a call)."""
    import pinocchio
    import proxsuite

    from hexapod_pin import _version

    modules = {"hexapod_pin": _version, "pin": pinocchio, "proxsuite": proxsuite, "numpy": np}
    return tuple((dist, str(getattr(module, "__version__", "unknown"))) for dist, module in modules.items())


def _versions() -> dict[str, str]:
    return dict(_installed_versions())


def run(
    scenario: Scenario,
    *,
    robot: LeggedRobot | None = None,
    options: RunOptions | None = None,
    progress: bool = False,
) -> RunOutput:
    """Run ``scenario`` end to end; raise :class:`InfeasibleError` naming the time, legs and family."""
    options = RunOptions() if options is None else options
    params = scenario.robot_params()
    robot = robot_for(scenario) if robot is None else robot
    terrain = make_terrain(scenario.terrain)
    plan = build_plan(scenario, robot)
    relax = scenario.qp.relax if options.relax is None else options.relax
    if options.weight is None and scenario.qp.weight != "identity":
        raise ParameterError("qp.weight", scenario.qp.weight, '"identity" (pass RunOptions(weight=W) for others)')

    n_steps, n_legs = plan.support.shape
    n_joints = robot.nv - 6
    maps = _moment_maps(robot, plan, params, options)
    landings = _landings(plan) if options.impacts else {}
    impacts: list[ImpactWindow] = []
    requests: list[Landing] = []
    reserved: list[list[int]] = []  # result rows of each landing: touchdown sample, then the sub-grid

    dynamics = Dynamics(robot)
    qp = _force_qp(scenario, robot, options.weight)

    n_rows = n_steps + (IMPACT_SAMPLES - 1) * len(landings)
    table = _Table(n_rows, n_legs, n_joints)
    solved = _solve_samples(plan, maps, dynamics, qp, relax, scenario.name if progress else None)
    row_of = table.fill(plan, solved, sorted(landings), IMPACT_SAMPLES - 1)
    for k, events in sorted(landings.items()):
        t, row = float(plan.time[k]), int(row_of[k])
        # the touchdown sample, then the impact sub-grid (rows reserved by table.fill, filled once all the
        # run's landings are integrated together): the QP's distribution plus the impacts' linear response
        # (module docstring of hexapod_pin.impact)
        legs = [e.leg - 1 for e in events]
        normals = plan.terrain_rotation[k, legs, :, 2]
        static = np.einsum("ki,ki->k", table.force[row, legs], normals)
        next_sample = float(plan.time[k + 1]) - t if k + 1 < n_steps else np.inf
        requests.append(Landing(k, legs, plan.q[k], np.array([e.velocity_in_world for e in events]), normals,
                                static, maps[k], next_sample))
        reserved.append(list(range(row, row + IMPACT_SAMPLES)))
    for request, rows, window in zip(requests, reserved, touchdown_impacts(robot, requests, params.contact)):
        if window is None:  # no foot moved into the ground: keep the row count by repeating the sample
            window = _no_impact(request.step, list(request.legs))
        impacts.append(window)
        _add_impact(table, rows, window)
    results = _results(scenario, robot, plan, table, maps, qp, impacts)
    _LOG.info("%s: %d samples (%d impact sub-samples), %d landings", scenario.name, results.n_steps,
              results.n_steps - n_steps, len(impacts))
    return RunOutput(scenario, robot, terrain, plan, results, impacts)


def _moment_maps(robot: LeggedRobot, plan: MotionPlan, params: RobotParams, options: RunOptions) -> np.ndarray:
    """Patch-moment maps (N, n, 3, 3) [m] of a robot with foot pads; zeros for point feet."""
    if options.patch_moments and robot.foot_model == "pad":
        return patch_moment_maps(robot, plan, params)
    return np.zeros((*plan.support.shape, 3, 3))


def _landings(plan: MotionPlan) -> dict[int, list[TouchdownEvent]]:
    """Plan sample -> the touchdown events landing there."""
    landings: dict[int, list[TouchdownEvent]] = {}
    for event in plan.touchdowns:
        landings.setdefault(event.step, []).append(event)
    return landings


def _results(scenario: Scenario, robot: LeggedRobot, plan: MotionPlan, table: _Table, maps: np.ndarray,
             qp: ForceDistributionQP, impacts: list[ImpactWindow]) -> Results:
    """The filled table as :class:`Results`: foot-pad moments T = P F, friction utilisation per row."""
    step_of_row = table.step
    moments = np.einsum("rnij,rnj->rni", maps[step_of_row], table.force)
    utilisation = friction_utilisation(table.force, table.support, plan.terrain_rotation[step_of_row],
                                       plan.slip_velocity[step_of_row], qp.friction, qp.friction_factor)
    extra = {"friction_utilisation": utilisation} if "friction_utilisation" in _RESULT_FIELDS else {}
    if "balance_margin" in _RESULT_FIELDS and plan.balance_margin is not None:  # [N], NaN off the planner's knots
        extra["balance_margin"] = np.asarray(plan.balance_margin, dtype=float)[step_of_row]
    return Results(
        time=table.time,
        support=table.support,
        in_impact=table.in_impact,
        foot_force_in_world=table.force,
        impact_force_in_world=table.impact,
        foot_moment_in_world=moments,
        joint_torque=table.torque,
        joint_velocity=table.velocity,
        qp_status=table.status,
        qp_iterations=table.iterations,
        qp_solve_time=table.solve_time,
        qp_slack=table.slack,
        leg_names=tuple(leg.name for leg in robot.legs),
        joint_names=robot.joint_names,
        weight=robot.weight,
        metadata=_metadata(scenario, robot, impacts),
        **extra,
    )


def _force_qp(scenario: Scenario, robot: LeggedRobot, weight: np.ndarray | None) -> ForceDistributionQP:
    """The QP of the scenario's ``[qp]`` table (backend, friction factor, tangential weight)."""
    cfg = scenario.qp
    fr = robot.friction  # the ground's (robot_file's [robot.friction], Table I by default)
    return ForceDistributionQP(
        robot, weight=weight, torque_limits=robot.torque_limits,
        mu_static=fr.mu_static, mu_dynamic=fr.mu_dynamic, v_static=fr.v_static, v_dynamic=fr.v_dynamic,
        friction_factor=cfg.friction_factor, tangential_weight=cfg.tangential_weight, backend=cfg.backend,
    )  # fmt: skip


class _Table:
    """Preallocated result rows: the plan's samples and the impact sub-samples."""

    def __init__(self, n_rows: int, n_legs: int, n_joints: int) -> None:
        self.step = np.zeros(n_rows, dtype=int)  # plan sample of each row
        self.time = np.zeros(n_rows)
        self.support = np.zeros((n_rows, n_legs), dtype=bool)
        self.in_impact = np.zeros((n_rows, n_legs), dtype=bool)
        self.force = np.zeros((n_rows, n_legs, 3))
        self.impact = np.zeros((n_rows, n_legs, 3))
        self.torque = np.zeros((n_rows, n_joints))
        self.velocity = np.zeros((n_rows, n_joints))
        self.status = np.zeros(n_rows, dtype=int)
        self.iterations = np.zeros(n_rows, dtype=int)
        self.solve_time = np.zeros(n_rows)
        self.slack = np.zeros(n_rows)

    def fill(self, plan: MotionPlan, solved: SequenceResult, landing_steps: list[int], extra: int) -> np.ndarray:
        """The plan's samples in order, each landing sample followed by ``extra`` rows reserved for its
        impact sub-grid that copy its QP answer (no new solve: solve time 0). Returns each sample's row."""
        n_steps = plan.n_steps
        landing = np.zeros(n_steps, dtype=int)
        landing[landing_steps] = 1
        row_of = np.arange(n_steps) + extra * (np.cumsum(landing) - landing)
        step = np.repeat(np.arange(n_steps), 1 + extra * landing)  # plan sample of every row, in row order
        if len(step) != len(self.step):
            raise ValueError(f"{len(step)} rows for {len(self.step)} reserved")
        status = np.where(solved.no_support, QP_NO_SUPPORT, np.where(solved.relaxed, QP_RELAXED, QP_SOLVED))
        self.step[:] = step
        self.time[:] = plan.time[step]
        self.support[:] = plan.support[step]
        self.velocity[:] = plan.v[step, 6:]
        self.force[:] = solved.forces_in_world[step]
        self.torque[:] = solved.torques[step]
        self.status[:] = status[step]
        self.iterations[:] = solved.iterations[step]
        self.slack[:] = solved.slack[step]
        self.solve_time[row_of] = solved.solve_time
        return row_of


def _solve_samples(
    plan: MotionPlan, maps: np.ndarray, dynamics: Dynamics, qp: ForceDistributionQP, relax: bool,
    progress: str | None = None,
) -> SequenceResult:  # fmt: skip
    """The QP of every plan sample (:func:`hexapod_pin.qp.sequence.solve_sequence`): forces [N] in G0,
    torques [N m], QP stats; ``progress``: a label for a progress bar (None: no bar)."""
    samples = SequenceInputs(plan.q, plan.v, plan.a, plan.support, maps, plan.terrain_rotation, plan.slip_velocity,
                             plan.time)  # fmt: skip
    bar = None
    if progress is not None:
        from tqdm import tqdm

        bar = tqdm(total=plan.n_steps, desc=progress, unit="step", leave=False)
    try:
        return solve_sequence(qp, dynamics, samples, relax=relax, progress=None if bar is None else bar.update)
    except InfeasibleError as exc:  # the QP's message names the step, time, legs and family already
        k = int(exc.step) if exc.step is not None else 0
        legs = tuple(int(i) + 1 for i in np.flatnonzero(plan.support[k]))
        hint = "; qp.relax = true (CLI --relax) solves it with reported slack instead"
        raise InfeasibleError(str(exc) + hint, time=float(plan.time[k]), step=k, support_legs=legs,
                              constraint=exc.constraint) from None  # fmt: skip
    finally:
        if bar is not None:
            bar.close()


def _add_impact(table: _Table, rows: list[int], window: ImpactWindow) -> None:
    """Write an impact onto its reserved rows (the touchdown row, then copies of it on the sub-grid)."""
    legs = list(window.legs)
    table.in_impact[rows[0], legs] = True
    for j, sub in enumerate(rows[1:], start=1):
        table.time[sub] = table.time[rows[0]] + float(window.offsets[j])
        table.in_impact[sub, legs] = True
        f = window.forces[j]
        table.impact[sub, legs] = f[:, None] * window.normals_in_world
        table.torque[sub] += f @ window.torque_response
        table.force[sub] += table.impact[sub]


def _no_impact(step: int, legs: list[int]) -> ImpactWindow:
    """A landing without normal speed: zero impact on the common sub-grid."""
    k = len(legs)
    zeros = np.zeros(k)
    return ImpactWindow(step, tuple(legs), np.tile([0.0, 0.0, 1.0], (k, 1)), zeros, np.zeros((k, k)), zeros,
                        np.linspace(0.0, 1e-6, IMPACT_SAMPLES), np.zeros((IMPACT_SAMPLES, k)), np.zeros((k, 0)),
                        zeros, zeros, zeros)


def _metadata(scenario: Scenario, robot: LeggedRobot, impacts: list[ImpactWindow]) -> dict[str, Any]:  # JSON
    import tomli_w

    return {
        "scenario_name": scenario.name,
        "scenario_toml": tomli_w.dumps(scenario.to_mapping()),
        "robot": robot.name,
        "torque_limit": robot.torque_limits.tolist(),
        "versions": _versions(),
        "impacts": [
            {"leg": leg + 1, "step": w.step, "speed": float(w.touchdown_speeds[i]),
             "effective_mass": float(w.effective_mass[i, i]), "peak_force": float(w.peak_forces[i]),
             "duration": float(w.durations[i]), "impulse": float(w.impulses[i])}
            for w in impacts for i, leg in enumerate(w.legs)
        ],
    }
