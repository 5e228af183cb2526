"""scenario -> plan -> dynamics -> contact -> QP -> results, as one library call.

>>> from hexapod_pin.pipeline import run
>>> from hexapod_pin.scenario import load_scenario
>>> out = run(load_scenario("staircase"))          # doctest: +SKIP
>>> out.results.force_sum_in_world[:, 2].mean()    # ~ 65.7 N  # doctest: +SKIP

Per plan sample: Pinocchio RNEA + foot Jacobians give ``tau = U F + V`` and the base rows
(:mod:`hexapod_pin.dynamics`), the contact layer gives each support foot's patch-moment
map and friction regime, ProxSuite solves the torque-minimising QP
(:mod:`hexapod_pin.qp`). At each touchdown the impact (:mod:`hexapod_pin.impact`)
is resolved from the robot at the touchdown instant (``plan.touchdown_states``, the QP solved
there too) on a sub-grid of :data:`~hexapod_pin.impact.IMPACT_SAMPLES` extra samples starting at
that instant, so the results' time axis is the plan's plus those, in time order (plan samples
inside a window keep the QP's answer alone).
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

    n_joints = robot.nv - 6
    maps = _moment_maps(robot, plan, params, options)
    dynamics = Dynamics(robot)
    qp = _force_qp(scenario, robot, options.weight)
    solved = _solve_samples(plan, maps, dynamics, qp, relax, scenario.name if progress else None)
    states = _touchdown_states(robot, plan, params, options, dynamics, qp, relax, solved, maps)
    landings = _landings(plan, states) if options.impacts else []
    requests: list[Landing] = []
    for j, events in landings:
        # the impact starts at the touchdown instant, from the robot there (the plan's stages off the grid,
        # hexapod_pin.motion.touchdown_state) with the QP's loads there (module docstring of hexapod_pin.impact)
        legs = [e.leg - 1 for e in events]
        normals = states.terrain_rotation[j, legs, :, 2]
        static = np.einsum("ki,ki->k", states.solved.forces_in_world[j, legs], normals)
        requests.append(Landing(events[0].step, legs, states.q[j], np.array([e.velocity_in_world for e in events]),
                                normals, static, states.maps[j], time=float(states.time[j])))
    impacts = [_no_impact(r.step, list(r.legs), r.time) if w is None else w
               for r, w in zip(requests, touchdown_impacts(robot, requests, params.contact))]
    table = _Table.of(plan, solved, maps, states, [(j, w) for (j, _), w in zip(landings, impacts)], n_joints)
    results = _results(scenario, robot, plan, table, qp, impacts)
    _LOG.info("%s: %d samples (%d impact sub-samples), %d landings", scenario.name, results.n_steps,
              results.n_steps - plan.n_steps, len(impacts))
    return RunOutput(scenario, robot, terrain, plan, results, impacts)


def _moment_maps(robot: LeggedRobot, plan: MotionPlan, params: RobotParams, options: RunOptions) -> np.ndarray:
    """Patch-moment maps (N, n, 3, 3) [m] of a robot with foot pads; zeros for point feet."""
    if options.patch_moments and robot.foot_model == "pad":
        return patch_moment_maps(robot, plan, params)
    return np.zeros((*plan.support.shape, 3, 3))


class _States(NamedTuple):
    """The robot where the impacts start (T states): the touchdown instants' states
    (``plan.touchdown_states``) or, without them, the landing feet's first support samples."""

    time: np.ndarray  # (T,) [s]
    exact: bool  # at the touchdown instants (else at the plan samples ``steps``)
    steps: np.ndarray  # (T,) the plan sample at or after each state
    q: np.ndarray
    v: np.ndarray
    support: np.ndarray
    terrain_rotation: np.ndarray
    slip_velocity: np.ndarray
    maps: np.ndarray
    solved: SequenceResult


def _touchdown_states(robot: LeggedRobot, plan: MotionPlan, params: RobotParams, options: RunOptions,
                      dynamics: Dynamics, qp: ForceDistributionQP, relax: bool, solved: SequenceResult,
                      maps: np.ndarray) -> _States:
    """The states the impacts start from, with the QP solved there."""
    td = plan.touchdown_states if options.impacts else None
    if td is not None:
        td_maps = _moment_maps(robot, td, params, options)
        return _States(td.time, True, np.searchsorted(plan.time, td.time - 1e-9), td.q, td.v, td.support,
                       td.terrain_rotation, td.slip_velocity, td_maps, _solve_samples(td, td_maps, dynamics, qp, relax))
    steps = np.unique([e.step for e in plan.touchdowns]).astype(int) if options.impacts else np.zeros(0, dtype=int)
    return _States(plan.time[steps], False, steps, plan.q[steps], plan.v[steps], plan.support[steps],
                   plan.terrain_rotation[steps], plan.slip_velocity[steps], maps[steps],
                   SequenceResult(*(np.asarray(x)[steps] for x in solved)))


def _landings(plan: MotionPlan, states: _States) -> list[tuple[int, list[TouchdownEvent]]]:
    """(state index, the touchdown events starting there), in time order."""
    landings: dict[int, list[TouchdownEvent]] = {}
    for event in plan.touchdowns:
        if states.exact:
            j = int(np.argmin(np.abs(states.time - event.time)))
        else:
            j = int(np.flatnonzero(states.steps == event.step)[0])
        landings.setdefault(j, []).append(event)
    return sorted(landings.items())


def _results(scenario: Scenario, robot: LeggedRobot, plan: MotionPlan, table: _Table,
             qp: ForceDistributionQP, impacts: list[ImpactWindow]) -> Results:
    """The filled table as :class:`Results`: foot-pad moments T = P F, friction utilisation per row."""
    moments = np.einsum("rnij,rnj->rni", table.maps, table.force)
    utilisation = friction_utilisation(table.force, table.support, table.rotation, table.slip, qp.friction,
                                       qp.friction_factor)
    extra = {"friction_utilisation": utilisation} if "friction_utilisation" in _RESULT_FIELDS else {}
    if "balance_margin" in _RESULT_FIELDS and plan.balance_margin is not None:  # [N], NaN off the planner's knots
        margin = np.append(np.asarray(plan.balance_margin, dtype=float), np.nan)  # NaN off the grid
        extra["balance_margin"] = margin[np.where(table.step < plan.n_steps, table.step, plan.n_steps)]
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
    """The result rows in time order: the plan's samples and, per impact, its window on the sub-grid
    from the touchdown instant. ``step``: the state of each row (a plan sample k < N, or N + j: the
    touchdown state j)."""

    @classmethod
    def of(cls, plan: MotionPlan, solved: SequenceResult, maps: np.ndarray, states: _States,
           windows: list[tuple[int, ImpactWindow]], n_joints: int) -> _Table:
        """The rows of ``plan``'s samples (their QP answers) and of each window (state j's QP answer,
        no new solve: solve time 0 beyond the window's first row), sorted by time (a plan sample before
        a window row at the same time), then the impacts added to every row inside their windows."""
        n = plan.n_steps
        source = [np.arange(n)] + [np.full(len(w.offsets), n + j) for j, w in windows]
        time = np.concatenate([plan.time] + [states.time[j] + w.offsets for j, w in windows])
        kind = np.concatenate([np.zeros(n, dtype=int)] + [np.ones(len(w.offsets), dtype=int) for _, w in windows])
        first = np.concatenate([np.ones(n, dtype=bool)] + [np.arange(len(w.offsets)) == 0 for _, w in windows])
        order = np.lexsort((kind, time))
        table = cls(plan, solved, maps, states, np.concatenate(source)[order], time[order], first[order], n_joints)
        for (_, window), rows in zip(windows, np.split(np.argsort(order)[n:], np.cumsum(
                [len(w.offsets) for _, w in windows])[:-1]) if windows else []):
            table.add_impact(window, rows)
        return table

    def __init__(self, plan: MotionPlan, solved: SequenceResult, maps: np.ndarray, states: _States,
                 step: np.ndarray, time: np.ndarray, first: np.ndarray, n_joints: int) -> None:
        both = SequenceResult(*(np.concatenate([x, y]) for x, y in zip(solved, states.solved)))
        status = np.where(both.no_support, QP_NO_SUPPORT, np.where(both.relaxed, QP_RELAXED, QP_SOLVED))
        self.step = step
        self.time = time
        self.support = np.concatenate([plan.support, states.support])[step]
        self.in_impact = np.zeros(self.support.shape, dtype=bool)
        self.force = both.forces_in_world[step]
        self.impact = np.zeros_like(self.force)
        self.torque = both.torques[step]
        self.velocity = np.concatenate([plan.v[:, 6:], states.v[:, 6:]])[step]
        self.status = status[step]
        self.iterations = both.iterations[step]
        self.solve_time = np.where(first, both.solve_time[step], 0.0)
        self.slack = both.slack[step]
        self.maps = np.concatenate([maps, states.maps])[step]
        self.rotation = np.concatenate([plan.terrain_rotation, states.terrain_rotation])[step]
        self.slip = np.concatenate([plan.slip_velocity, states.slip_velocity])[step]
        assert n_joints == self.torque.shape[1]

    def add_impact(self, window: ImpactWindow, rows: np.ndarray) -> None:
        """Add an impact to its window's rows (f_imp on the sub-grid: the impact force along the normals,
        its torque response) and mark the window's legs in_impact there and on the plan rows inside the
        window, which keep the QP's answer alone (the plan samples are the distribution's: the MuJoCo
        feed-forward and the comparison read them)."""
        legs = list(window.legs)
        inside = (self.time >= self.time[rows[0]]) & (self.time <= self.time[rows[-1]])
        self.in_impact[np.ix_(np.flatnonzero(inside), np.asarray(legs, dtype=int))] = True
        for sub, f in zip(rows, window.forces):
            self.impact[sub, legs] += f[:, None] * window.normals_in_world
            if window.torque_response.size:
                self.torque[sub] += f @ window.torque_response
            self.force[sub, legs] += f[:, None] * window.normals_in_world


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


def _no_impact(step: int, legs: list[int], time: float) -> ImpactWindow:
    """A landing without normal speed: zero impact on the common sub-grid."""
    k = len(legs)
    zeros = np.zeros(k)
    return ImpactWindow(step, tuple(legs), np.tile([0.0, 0.0, 1.0], (k, 1)), zeros, np.zeros((k, k)), zeros,
                        np.linspace(0.0, 1e-6, IMPACT_SAMPLES), np.zeros((IMPACT_SAMPLES, k)), np.zeros((k, 0)),
                        zeros, zeros, zeros, time=time)


def _metadata(scenario: Scenario, robot: LeggedRobot, impacts: list[ImpactWindow]) -> dict[str, Any]:  # JSON
    import tomli_w

    return {
        "scenario_name": scenario.name,
        "scenario_toml": tomli_w.dumps(scenario.to_mapping()),
        "robot": robot.name,
        "torque_limit": robot.torque_limits.tolist(),
        "versions": _versions(),
        "impacts": [
            {"leg": leg + 1, "step": w.step, "time": float(w.time), "speed": float(w.touchdown_speeds[i]),
             "effective_mass": float(w.effective_mass[i, i]), "peak_force": float(w.peak_forces[i]),
             "duration": float(w.durations[i]), "impulse": float(w.impulses[i])}
            for w in impacts for i, leg in enumerate(w.legs)
        ],
    }
