"""Drive a :class:`~hexapod_pin.plan.MotionPlan` in MuJoCo: joint-space tracking + QP feed-forward.

The forward-simulation check of the analytical pipeline (the paper validated against
MSC.ADAMS, we validate against MuJoCo). The MJCF comes from :mod:`hexapod_pin.validate.mjcf`
(same parameter file as the URDF), on the scenario's terrain (:func:`terrain_mjcf`).

Control, per MuJoCo step (default 0.25 ms = :data:`~hexapod_pin.validate.mjcf.DEFAULT_TIMESTEP`):

``tau = clip(tau_ff(t) + kp (q*(t) - q) + kd (qdot*(t) - qdot), -tau_max, tau_max)``  [N m]

* ``q*(t)``, ``qdot*(t)``: the plan's joint angles, cubic-Hermite interpolated between the plan
  samples with the plan's own joint rates (``plan.v[:, 6:]``) as slopes (C1, exact at the samples);
* ``tau_ff(t)``: feed-forward joint torques (the QP's ``results.joint_torque``), linearly
  interpolated in time; impact sub-samples (``results.in_impact``) are left out, MuJoCo
  produces its own impacts; ``None`` = no feed-forward (pure PD);
* joints are mapped by name (:func:`~hexapod_pin.validate.mjcf.joint_qpos_indices`); the trunk is
  unactuated.

Start (documented in ``docs/mujoco.md``): the robot is put in the plan's initial configuration
``plan.q[0]`` (xyzw -> wxyz), raised so that the deepest foot-pad point is ``gap`` above its
terrain geom (``mj_geomDistance``; the default pad-rim plan has the lowest rim point at the contact
depth, 10 um inside; a ``"centre"`` plan would start the tilted pad ~1 mm inside), and left to settle for
``settle_time`` holding ``q*(0)`` with ``tau_ff(0)``. The clock of the records starts (t = 0)
when the motion starts, after the settling.

Records (at every ``record_every``-th step): per-foot contact force (G0) and moment (G0, about
the foot site ``leg{i}_foot``: contact-point lever arms, plus torsional/rolling moments with
condim 4/6), contact flags, applied actuator torques, feed-forward, joint angles, trunk pose and
its error against the plan (position in G0 [m], attitude as the rotation vector of
``A_plan^T A_mujoco`` in L0 [rad]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.spatial.transform import Rotation

from hexapod_pin.errors import ModelError, ParameterError, SolverError
from hexapod_pin.io import atomic_path
from hexapod_pin.params import JOINT_TYPES, RobotParams
from hexapod_pin.plan import MotionPlan
from hexapod_pin.validate.mjcf import (
    DEFAULT_TIMESTEP,
    FootIds,
    SolverOptions,
    foot_contact_wrenches,
    generate_mjcf,
    joint_dof_indices,
    joint_names,
    joint_qpos_indices,
    load_model,
    pad_geoms,
    terrain_mjcf,
)

#: Default PD gains per joint type (coxa, femur, tibia): kp [N m/rad], kd [N m s/rad].
#: kp = 100 N m/rad holds a 1 N m feed-forward error to 0.6 deg; the joint loop's natural
#: frequency on the lightest link (tibia about the knee, 3.6e-4 kg m^2) is 530 rad/s, 0.13 rad
#: per 0.25 ms step (explicit control is stable); kd = 0.5 damps it (zeta ~ 0.7 on the tibia).
DEFAULT_KP = (100.0, 100.0, 100.0)
DEFAULT_KD = (0.5, 0.5, 0.5)


@dataclass(frozen=True)
class SimSettings:
    """Settings of :func:`simulate_plan` (SI units).

    ``timestep`` [s] (<= 1 ms); ``kp`` [N m/rad], ``kd`` [N m s/rad] per joint type (coxa,
    femur, tibia) or per joint (18,); ``settle_time`` [s] holding the initial posture before the
    motion; ``gap`` [m] between the deepest pad point and the terrain at the start;
    ``duration`` [s] of the motion to simulate (None: the whole plan); ``record_every`` steps;
    ``condim`` of the foot contacts (3, 4, 6); ``contact_threshold`` [N]: a foot is "in contact"
    when its normal force exceeds it; ``fall_height`` [m] / ``fall_attitude_deg`` [deg]: the run
    is declared fallen (and stopped) when the trunk height or attitude error exceeds them;
    ``cone`` (``"elliptic"`` / ``"pyramidal"``) and ``solver`` (:class:`SolverOptions`: foot
    geometry, noslip, impratio) select MJCF variants for the investigations of ``docs/validation.md``.
    """

    timestep: float = DEFAULT_TIMESTEP
    kp: tuple[float, ...] = DEFAULT_KP
    kd: tuple[float, ...] = DEFAULT_KD
    settle_time: float = 0.5
    gap: float = 1e-4
    duration: float | None = None
    record_every: int = 1
    condim: int = 3
    contact_threshold: float = 0.05
    fall_height: float = 0.03
    fall_attitude_deg: float = 15.0
    cone: str = "elliptic"
    solver: SolverOptions = SolverOptions()

    def __post_init__(self) -> None:
        if not 0.0 < self.timestep <= 1e-3:
            raise ParameterError("timestep", self.timestep, "a MuJoCo time step in (0, 1e-3] s")
        for name in ("kp", "kd"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape not in ((3,), (18,)) or np.any(value < 0) or not np.all(np.isfinite(value)):
                raise ParameterError(name, getattr(self, name), "3 (per joint type) or 18 non-negative gains")
        if self.settle_time < 0.0:
            raise ParameterError("settle_time", self.settle_time, "a non-negative time [s]")
        if self.duration is not None and self.duration <= 0.0:
            raise ParameterError("duration", self.duration, "a positive duration [s] or None")
        if self.record_every < 1:
            raise ParameterError("record_every", self.record_every, "a positive number of steps")

    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) per joint, shape (18,) each, joints in :func:`joint_names` order."""
        out = []
        for g in (self.kp, self.kd):
            arr = np.asarray(g, dtype=float)
            out.append(np.tile(arr, 6) if arr.shape == (3,) else arr.copy())
        return out[0], out[1]


def plan_sample_rows(plan: MotionPlan, results: Any) -> np.ndarray:
    """Row of ``results`` holding each plan sample (N,): the first row at the sample's exact time.

    ``results`` rows are the plan samples plus impact sub-samples at ``t_td + offset`` from each touchdown
    instant, in time order (a plan sample before a sub-sample at the same time); plan samples keep the
    QP's answer alone.
    """
    first: dict[float, int] = {}
    for r, t in enumerate(np.asarray(results.time, dtype=float).tolist()):
        first.setdefault(t, r)
    rows = np.array([first.get(t, -1) for t in plan.time.tolist()], dtype=int)
    if rows.min() < 0:
        raise ParameterError("results.time", "not the plan's samples", "results computed on this plan's time grid")
    return rows


@dataclass
class FeedForward:
    """Feed-forward joint torques ``torque`` (M, 18) [N m] at ``time`` (M,) [s] (increasing),
    joints in Pinocchio / :func:`joint_names` order."""

    time: np.ndarray
    torque: np.ndarray

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        self.torque = np.asarray(self.torque, dtype=float)
        if self.time.ndim != 1 or self.torque.shape != (self.time.size, 18):
            raise ParameterError("feedforward", (self.time.shape, self.torque.shape), "time (M,), torque (M, 18)")
        if self.time.size > 1 and np.any(np.diff(self.time) <= 0.0):
            raise ParameterError("feedforward.time", "non-increasing", "strictly increasing times [s]")

    @classmethod
    def from_results(cls, results: Any, plan: MotionPlan | None = None) -> FeedForward:
        """The QP torques of a :class:`~hexapod_pin.results.Results`, impact sub-samples left out.

        With ``plan``: exactly the plan samples' rows (the touchdown samples included, their torque is
        the QP's); without: the rows outside every impact window.
        """
        time = np.asarray(results.time, dtype=float)
        torque = np.asarray(results.joint_torque, dtype=float)
        if plan is not None:
            rows = plan_sample_rows(plan, results)
            return cls(time[rows], torque[rows])
        keep = ~np.asarray(results.in_impact, dtype=bool).any(axis=1)
        # several rows may share a time (sub-sample 0 of an impact window): keep the first
        _, first = np.unique(time[keep], return_index=True)
        return cls(time[keep][first], torque[keep][first])

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Torques (M, 18) [N m] at times ``t`` (M,) [s], linear, held constant outside the range."""
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, self.time, self.torque[:, j]) for j in range(18)], axis=1)

    def __call__(self, t: float) -> np.ndarray:
        """Torques (18,) [N m] at time ``t`` [s] (held constant outside the time range)."""
        if self.time.size == 1:
            return self.torque[0].copy()
        k = int(np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, self.time.size - 2))
        t0, t1 = self.time[k], self.time[k + 1]
        u = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return (1.0 - u) * self.torque[k] + u * self.torque[k + 1]


@dataclass
class SimRecord:
    """What :func:`simulate_plan` recorded (M samples; frames G0 / L0, SI units).

    time (M,) [s] from the start of the motion; foot_force (M, 6, 3) [N] ground on foot, G0;
    foot_moment (M, 6, 3) [N m] about the foot site, G0; contact (M, 6) bool (normal force >
    threshold); joint_torque (M, 18) [N m] applied by the motors (after clipping); feedforward
    (M, 18) [N m]; joint_angle, joint_reference (M, 18) [rad]; trunk_position,
    trunk_reference (M, 3) [m] in G0; trunk_rotation (M, 3, 3) A^{G0 L0}; position_error (M, 3)
    [m] (MuJoCo - plan, G0); attitude_error (M, 3) [rad] (rotation vector of A_plan^T A_mj, L0);
    saturated (M,) number of motors at their limit; fell: the run stopped on a fall; fell_at
    [s] or None; settle: numbers of the settling phase; weight [N]; timestep [s]; snapshots:
    MuJoCo qpos at the requested snapshot times [s]; foot_position (M, 6, 3) [m] of the foot sites
    in G0 (None in records made without it).
    """

    time: np.ndarray
    foot_force: np.ndarray
    foot_moment: np.ndarray
    contact: np.ndarray
    joint_torque: np.ndarray
    feedforward: np.ndarray
    joint_angle: np.ndarray
    joint_reference: np.ndarray
    trunk_position: np.ndarray
    trunk_reference: np.ndarray
    trunk_rotation: np.ndarray
    position_error: np.ndarray
    attitude_error: np.ndarray
    saturated: np.ndarray
    fell: bool
    fell_at: float | None
    weight: float
    timestep: float
    settle: dict[str, float] = field(default_factory=dict)
    snapshots: dict[float, np.ndarray] = field(default_factory=dict, repr=False)
    foot_position: np.ndarray | None = None

    @property
    def force_sum(self) -> np.ndarray:
        """Sum of the six foot forces (M, 3) [N], G0."""
        return self.foot_force.sum(axis=1)


# ---------------------------------------------------------------------- helpers
def terrain_geoms(model: Any) -> np.ndarray:
    """Ids of the world-body geoms the pads can touch (conaffinity bit 1)."""
    return np.flatnonzero((model.geom_bodyid == 0) & (model.geom_conaffinity & 1).astype(bool))


def pad_clearance(model: Any, data: Any, distmax: float = 0.05) -> np.ndarray:
    """Signed distance [m] of each pad to the nearest terrain geom (< 0: penetration), shape (6,)."""
    import mujoco

    out = np.full(6, distmax)
    fromto = np.zeros(6)
    for k, pad in enumerate(pad_geoms(model)):
        for g in terrain_geoms(model):
            out[k] = min(out[k], mujoco.mj_geomDistance(model, data, int(pad), int(g), distmax, fromto))
    return out


def pinocchio_to_mujoco_qpos(q: np.ndarray, model: Any) -> np.ndarray:
    """MuJoCo qpos (nq,) from a Pinocchio configuration (25,): xyzw -> wxyz, joints by name."""
    qpos = np.zeros(model.nq)
    qpos[:3] = q[:3]
    qpos[3:7] = [q[6], q[3], q[4], q[5]]
    qpos[joint_qpos_indices(model)] = q[7:25]
    return qpos


def mjcf_for_scenario(params: RobotParams, terrain_config: Any, settings: SimSettings | None = None) -> str:
    """The MJCF text of ``params`` on the scenario's terrain (``TerrainConfig``; None = flat z = 0)."""
    settings = SimSettings() if settings is None else settings
    terrain = None if terrain_config is None else terrain_mjcf(terrain_config)
    return generate_mjcf(params, terrain, timestep=settings.timestep, condim=settings.condim, cone=settings.cone,
                         solver=settings.solver)


def model_for_scenario(params: RobotParams, terrain_config: Any, settings: SimSettings | None = None) -> Any:
    """The compiled ``MjModel`` of :func:`mjcf_for_scenario`."""
    return load_model(mjcf_for_scenario(params, terrain_config, settings))


def _joint_reference(plan: MotionPlan) -> CubicHermiteSpline:
    return CubicHermiteSpline(plan.time, plan.q[:, 7:25], plan.v[:, 6:24], axis=0, extrapolate=False)


class _TrunkReference:
    """Plan trunk position (cubic Hermite with the G0 velocity) and attitude (slerp) at any t."""

    def __init__(self, plan: MotionPlan) -> None:
        from scipy.spatial.transform import Slerp

        self.t0, self.t1 = float(plan.time[0]), float(plan.time[-1])
        self.position = CubicHermiteSpline(plan.time, plan.trunk_position, plan.trunk_velocity, axis=0)
        self.slerp = Slerp(plan.time, Rotation.from_matrix(plan.trunk_rotation))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (M, 3) [m] and rotations (M, 3, 3) A^{G0 L0} at times ``t`` (clamped to the plan)."""
        tc = np.clip(np.asarray(t, dtype=float), self.t0, self.t1)
        return np.asarray(self.position(tc)), self.slerp(tc).as_matrix()


# ---------------------------------------------------------------------- simulation
def simulate_plan(
    plan: MotionPlan,
    feedforward: FeedForward | None = None,
    *,
    settings: SimSettings | None = None,
    params: RobotParams | None = None,
    model: Any = None,
    snapshot_times: Sequence[float] = (),
) -> SimRecord:
    """Simulate the plan in MuJoCo (module docstring: control law, start, records).

    ``params``: the robot (default: the plan scenario's); ``model``: a prebuilt ``MjModel``
    (default: :func:`model_for_scenario` on the scenario's terrain); ``snapshot_times`` [s]: keep
    MuJoCo's qpos at these times (for :func:`render_snapshots`). Raises
    :class:`~hexapod_pin.errors.SolverError` when MuJoCo's state becomes non-finite.
    """
    settings = SimSettings() if settings is None else settings
    params = plan.scenario.robot_params() if params is None else params
    if model is None:
        model = model_for_scenario(params, plan.scenario.terrain, settings)
    sim = _Simulation(plan, feedforward, settings, params, model)
    settle = sim.start()
    rec, fell_at, snapshots = sim.run(snapshot_times)
    normal = rec["foot_force"][..., 2]
    return SimRecord(**rec, contact=normal > settings.contact_threshold, fell=fell_at is not None, fell_at=fell_at,
                     weight=float(params.weight), timestep=settings.timestep, settle=settle, snapshots=snapshots)


class _Simulation:
    """One MuJoCo run of a plan: model, data, joint maps, gains, references (:func:`simulate_plan`)."""

    def __init__(self, plan: MotionPlan, feedforward: FeedForward | None, settings: SimSettings,
                 params: RobotParams, model: Any) -> None:
        import mujoco

        self.plan, self.feedforward, self.settings = plan, feedforward, settings
        self.model = model
        model.opt.timestep = settings.timestep
        self.data = mujoco.MjData(model)
        self.qadr, self.vadr = joint_qpos_indices(model), joint_dof_indices(model)
        self.act = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_motor") for n in joint_names()], dtype=int)
        if self.act.min() < 0:
            raise ModelError("the MuJoCo model lacks a leg{i}_{joint}_motor actuator")
        self.trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self.kp, self.kd = settings.gains()
        self.limit = float(params.actuator.torque_limit)
        self.ids = FootIds(model)

    def control(self, q_ref: np.ndarray, qd_ref: np.ndarray, tau_ff: np.ndarray) -> np.ndarray:
        """Apply ``clip(tau_ff + kp (q* - q) + kd (qd* - qd))`` [N m]; returns it."""
        d = self.data
        tau = tau_ff + self.kp * (q_ref - d.qpos[self.qadr]) + self.kd * (qd_ref - d.qvel[self.vadr])
        tau = np.clip(tau, -self.limit, self.limit)
        d.ctrl[self.act] = tau
        return tau

    def start(self) -> dict[str, float]:
        """Initial state (plan q[0], lifted to ``gap`` above the terrain) and the settling; its numbers."""
        import mujoco

        model, data, plan, s = self.model, self.data, self.plan, self.settings
        data.qpos[:] = pinocchio_to_mujoco_qpos(plan.q[0], model)
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        clearance = pad_clearance(model, data)
        lift = s.gap - float(clearance.min())
        data.qpos[2] += lift
        mujoco.mj_forward(model, data)
        q0 = plan.q[0, 7:25].copy()
        ff0 = np.zeros(18) if self.feedforward is None else self.feedforward(float(plan.time[0]))
        for _ in range(int(round(s.settle_time / s.timestep))):
            self.control(q0, np.zeros(18), ff0)
            mujoco.mj_step(model, data)
        f_settle, _ = foot_contact_wrenches(model, data, self.ids)
        return {
            "lift": lift, "initial_min_clearance": float(clearance.min()),
            "initial_max_clearance": float(clearance.max()), "sum_fz": float(f_settle[:, 2].sum()),
            "max_joint_speed": float(np.abs(data.qvel[self.vadr]).max()),
            "trunk_height_error": float(data.xpos[self.trunk][2] - plan.trunk_position[0, 2]),
        }

    def references(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step times (n+1,) [s], joint references q*, qd* and feed-forward (n+1, 18) on the step grid."""
        s, plan = self.settings, self.plan
        t_end = float(plan.time[-1]) if s.duration is None else min(float(plan.time[-1]), s.duration)
        n_steps = int(math.floor(t_end / s.timestep + 1e-9))
        times = np.arange(n_steps + 1) * s.timestep
        tc = np.minimum(times, float(plan.time[-1]))
        ref = _joint_reference(plan)
        ff = np.zeros((n_steps + 1, 18)) if self.feedforward is None else self.feedforward.sample(times)
        return times, np.asarray(ref(tc)), np.asarray(ref(tc, 1)), ff

    def run(self, snapshot_times: Sequence[float]) -> tuple[dict[str, np.ndarray], float | None, dict]:
        """The motion: control and step, record every ``record_every`` steps, stop on a fall."""
        import mujoco

        s = self.settings
        times, q_refs, qd_refs, ff_all = self.references()
        rec_times = times[:: s.record_every]
        rec = _empty_record(rec_times.size)
        p_refs, r_refs = _TrunkReference(self.plan).sample(rec_times)
        snap_steps = {int(round(t / s.timestep)): float(t) for t in snapshot_times}
        snapshots: dict[float, np.ndarray] = {}
        cos_fall = math.cos(math.radians(s.fall_attitude_deg))
        fell_at: float | None = None
        m, n_steps = 0, times.size - 1
        for step in range(n_steps + 1):
            if step in snap_steps:
                snapshots[snap_steps[step]] = self.data.qpos.copy()
            tau = self.control(q_refs[step], qd_refs[step], ff_all[step])
            if step % s.record_every == 0:
                cos_a = self._record(rec, m, times[step], tau, q_refs[step], ff_all[step], p_refs[m], r_refs[m])
                m += 1
                if abs(rec["position_error"][m - 1][2]) > s.fall_height or cos_a < cos_fall:
                    fell_at = float(times[step])
                    break
            if step == n_steps:
                break
            mujoco.mj_step(self.model, self.data)
            if not np.isfinite(self.data.qpos[2]):
                raise SolverError(f"MuJoCo state became non-finite at t = {times[step]:.4f} s")
        rec["attitude_error"][:m] = Rotation.from_matrix(
            np.einsum("nji,njk->nik", r_refs[:m], rec["trunk_rotation"][:m])).as_rotvec()
        return {key: value[:m] for key, value in rec.items()}, fell_at, snapshots

    def _record(self, rec: dict[str, np.ndarray], m: int, t: float, tau: np.ndarray, q_ref: np.ndarray,
                ff: np.ndarray, p_ref: np.ndarray, r_ref: np.ndarray) -> float:
        """Store sample ``m`` (state before the step: the forces of the last constraint solve); returns
        the cosine of the attitude error angle (from the trace, cheap)."""
        data = self.data
        forces, moments = foot_contact_wrenches(self.model, data, self.ids)
        rot = data.xmat[self.trunk].reshape(3, 3).copy()
        rec["time"][m] = t
        rec["foot_force"][m], rec["foot_moment"][m] = forces, moments
        rec["joint_torque"][m] = data.actuator_force[self.act]
        rec["feedforward"][m] = ff
        rec["joint_angle"][m] = data.qpos[self.qadr]
        rec["joint_reference"][m] = q_ref
        rec["trunk_position"][m] = data.xpos[self.trunk]
        rec["foot_position"][m] = data.site_xpos[self.ids.sites]
        rec["trunk_reference"][m] = p_ref
        rec["trunk_rotation"][m] = rot
        rec["position_error"][m] = data.xpos[self.trunk] - p_ref
        rec["saturated"][m] = int(np.sum(np.abs(tau) >= self.limit - 1e-12))
        return 0.5 * (float(np.sum(r_ref * rot)) - 1.0)


def _empty_record(n: int) -> dict[str, np.ndarray]:
    return {
        "time": np.zeros(n), "foot_force": np.zeros((n, 6, 3)), "foot_moment": np.zeros((n, 6, 3)),
        "joint_torque": np.zeros((n, 18)), "feedforward": np.zeros((n, 18)),
        "joint_angle": np.zeros((n, 18)), "joint_reference": np.zeros((n, 18)),
        "trunk_position": np.zeros((n, 3)), "trunk_reference": np.zeros((n, 3)),
        "foot_position": np.zeros((n, 6, 3)), "trunk_rotation": np.zeros((n, 3, 3)), "position_error": np.zeros((n, 3)),
        "attitude_error": np.zeros((n, 3)), "saturated": np.zeros(n, dtype=int),
    }


def render_snapshots(
    mjcf: str,
    snapshots: dict[float, np.ndarray],
    out_dir: str | Path,
    stem: str,
    *,
    width: int = 800,
    height: int = 600,
    timeout: float = 120.0,
) -> tuple[list[Path], str | None]:
    """Render each snapshot qpos of the model ``mjcf`` offscreen to ``<stem>_t<time>.png``.

    Paper Figs. 7 and 12 style. MuJoCo picks its GL backend when it is first imported and a
    failing backend can abort the process, so the rendering runs in a child Python process per
    backend: ``MUJOCO_GL`` if set, else ``egl`` then ``osmesa``. Returns the written files and
    ``None``, or ``[]`` and the reasons when no backend works (no exception: rendering is
    optional). The camera looks at the trunk from the front-left and above (azimuth 135 deg).
    """
    import os
    import subprocess
    import sys
    import tempfile

    from hexapod_pin.io import ensure_writable_dir

    out = ensure_writable_dir(out_dir)
    if not snapshots:
        return [], None
    backends = [os.environ["MUJOCO_GL"]] if "MUJOCO_GL" in os.environ else ["egl", "osmesa"]
    errors = []
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "model.xml").write_text(mjcf)
        times = np.array(sorted(snapshots))
        np.savez(Path(tmp) / "qpos.npz", time=times, qpos=np.array([snapshots[t] for t in times]))
        for backend in backends:
            env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
            cmd = [sys.executable, "-m", "hexapod_pin.validate.mujoco_sim", "render", tmp, str(out), stem,
                   str(width), str(height)]
            try:
                proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
            except subprocess.TimeoutExpired:
                errors.append(f"{backend}: timed out")
                continue
            if proc.returncode == 0:
                return [Path(line) for line in proc.stdout.split()], None
            tail = (proc.stderr.strip().splitlines() or [f"exit code {proc.returncode}"])[-1]
            errors.append(f"{backend}: {tail}")
    return [], "; ".join(errors)


def _render_main(tmp: str, out: str, stem: str, width: int, height: int) -> None:
    """Child-process side of :func:`render_snapshots` (MUJOCO_GL already set by the parent)."""
    import matplotlib.image
    import mujoco

    model = load_model(Path(tmp) / "model.xml")
    stored = np.load(Path(tmp) / "qpos.npz")
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    data = mujoco.MjData(model)
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for t, qpos in zip(stored["time"], stored["qpos"]):
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            cam = mujoco.MjvCamera()
            cam.lookat[:] = data.xpos[trunk] - np.array([0.0, 0.0, 0.08])
            cam.distance, cam.azimuth, cam.elevation = 1.2, 135.0, -20.0
            renderer.update_scene(data, camera=cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False  # shadow maps alias on 3 m boxes
            image = renderer.render()
            path = Path(out) / f"{stem}_t{float(t):05.2f}.png"
            with atomic_path(path) as tmp_png:
                matplotlib.image.imsave(tmp_png, image, format="png")
            print(path)


def joint_type_index() -> dict[str, np.ndarray]:
    """Joint columns (of the 18) of each joint type: ``{"coxa": [0, 3, ...], ...}``."""
    return {j: np.arange(k, 18, 3) for k, j in enumerate(JOINT_TYPES)}


__all__ = [
    "DEFAULT_KD",
    "DEFAULT_KP",
    "FeedForward",
    "SimRecord",
    "SimSettings",
    "foot_contact_wrenches",
    "joint_type_index",
    "mjcf_for_scenario",
    "model_for_scenario",
    "pad_clearance",
    "pinocchio_to_mujoco_qpos",
    "plan_patch_maps",
    "plan_sample_rows",
    "qp_results_for_plan",
    "render_snapshots",
    "simulate_plan",
    "standing_plan",
    "terrain_geoms",
]


def standing_plan(plan: MotionPlan, duration: float = 1.0, sample: int = 0) -> MotionPlan:
    """A plan holding sample ``sample`` of ``plan`` for ``duration`` [s], all six feet down, v = a = 0.

    Two samples (t = 0 and ``duration``) of the same configuration; same scenario, terrain
    rotations and footholds. For the quasi-static standing checks.
    """
    from dataclasses import replace

    if duration <= 0.0:
        raise ParameterError("duration", duration, "a positive duration [s]")

    def hold(x: np.ndarray) -> np.ndarray:
        return np.repeat(np.asarray(x)[sample : sample + 1], 2, axis=0)

    def still(x: np.ndarray) -> np.ndarray:
        return np.zeros_like(hold(x))

    return replace(
        plan, time=np.array([0.0, float(duration)]), gait_time=hold(plan.gait_time), q=hold(plan.q),
        trunk_position=hold(plan.trunk_position), trunk_rotation=hold(plan.trunk_rotation),
        foot_position=hold(plan.foot_position), support=np.ones((2, plan.n_legs), dtype=bool),
        terrain_rotation=hold(plan.terrain_rotation), foothold=hold(plan.foot_position),
        near_singular=hold(plan.near_singular), touchdowns=[], cycle_times=np.array([float(duration)]),
        v=still(plan.v), a=still(plan.a), trunk_velocity=still(plan.trunk_velocity),
        trunk_angular_velocity=still(plan.trunk_angular_velocity), trunk_acceleration=still(plan.trunk_acceleration),
        trunk_angular_acceleration=still(plan.trunk_angular_acceleration), foot_velocity=still(plan.foot_velocity),
        foot_acceleration=still(plan.foot_acceleration), slip_velocity=still(plan.slip_velocity),
    )


def plan_patch_maps(plan: MotionPlan, robot: Any, patch_moments: bool = True) -> np.ndarray | None:
    """The patch-moment maps (N, n, 3, 3) [m] of a robot with foot pads (``T = P F`` about each foot
    frame, the same as ``hexapod_pin.pipeline.patch_moment_maps``, tested equal), None for point feet
    or without ``patch_moments``. With the pad-rim contact they put the force's line of action through
    the rim. Built here from :mod:`hexapod_pin.contact.patch` (the package keeps the pipeline an
    entry point, imported only by the public API, the sweep and the CLI)."""
    if not patch_moments or getattr(robot, "foot_model", "point") != "pad":
        return None
    from hexapod_pin.contact.patch import (
        arm_vectors_in_terrain,
        moment_map_in_world,
        pad_tilt_from_foot_axis,
        patch_geometry,
    )
    from hexapod_pin.kinematics import LegGeometry, tibia_axes

    params = plan.scenario.robot_params()
    axes_in_trunk = tibia_axes(LegGeometry.from_params(params), plan.joint_angles.reshape(plan.n_steps, -1, 3))
    axes = np.einsum("nij,nlj->nli", plan.trunk_rotation, axes_in_trunk)
    delta, tilt = pad_tilt_from_foot_axis(axes, plan.terrain_rotation)
    geometry = patch_geometry(np.full(delta.shape, params.contact.penetration_depth), delta, params.foot_pad)
    arm_centre, _ = arm_vectors_in_terrain(geometry, tilt)
    return np.asarray(moment_map_in_world(arm_centre, plan.terrain_rotation))


def qp_results_for_plan(plan: MotionPlan, robot: Any = None, *, relax: bool = True,
                        patch_moments: bool = True) -> Any:
    """The force-distribution QP at every plan sample, as a :class:`~hexapod_pin.results.Results`.

    No impact windows: ``Dynamics`` + ``ForceDistributionQP`` (the scenario's ``[qp]`` friction factor
    and tangential weight) on ``plan.q, v, a, support`` with the plan's terrain rotations and slip
    velocities, and the pipeline's patch moments for a robot with pads (``patch_moments``;
    :func:`plan_patch_maps`); with ``relax`` an infeasible sample is solved slack-relaxed
    (``qp_status`` 1). A stand-in for ``hexapod_pin.pipeline.run`` (which adds impacts) and the
    reference of the standing checks.
    """
    from hexapod_pin.distribution import ForceDistributionQP
    from hexapod_pin.dynamics import Dynamics
    from hexapod_pin.errors import InfeasibleError
    from hexapod_pin.model.robot import LeggedRobot
    from hexapod_pin.results import QP_RELAXED, QP_SOLVED, Results

    robot = LeggedRobot.hexapod(plan.scenario.robot_params()) if robot is None else robot
    cfg = plan.scenario.qp
    dyn = Dynamics(robot)
    qp = ForceDistributionQP(robot, friction_factor=cfg.friction_factor, tangential_weight=cfg.tangential_weight)
    maps = plan_patch_maps(plan, robot, patch_moments)
    n, n_legs = plan.support.shape
    forces, moments = np.zeros((n, n_legs, 3)), np.zeros((n, n_legs, 3))
    torques = np.zeros((n, robot.nv - 6))
    status = np.zeros(n, dtype=int)
    iterations = np.zeros(n, dtype=int)
    solve_time, slack = np.zeros(n), np.zeros(n)
    for k in range(n):
        d = dyn.step(plan.q[k], plan.v[k], plan.a[k], plan.support[k], time=float(plan.time[k]),
                     patch_maps=None if maps is None else maps[k])
        try:
            sol = qp.solve(d, plan.terrain_rotation[k], plan.slip_velocity[k], relax=False, step=k)
        except InfeasibleError:
            if not relax:
                raise
            sol = qp.solve(d, plan.terrain_rotation[k], plan.slip_velocity[k], relax=True, step=k)
        forces[k, list(d.support_legs)] = sol.forces_in_world
        torques[k] = sol.torques
        status[k] = QP_RELAXED if sol.relaxed else QP_SOLVED
        iterations[k], solve_time[k], slack[k] = sol.iterations, sol.solve_time, sol.slack_max
    if maps is not None:
        moments = np.einsum("nlij,nlj->nli", maps, forces)
    return Results(
        time=plan.time.copy(), support=plan.support.copy(), in_impact=np.zeros((n, n_legs), dtype=bool),
        foot_force_in_world=forces, impact_force_in_world=np.zeros((n, n_legs, 3)), foot_moment_in_world=moments,
        joint_torque=torques, joint_velocity=plan.v[:, 6:].copy(), qp_status=status, qp_iterations=iterations,
        qp_solve_time=solve_time, qp_slack=slack, leg_names=tuple(leg.name for leg in robot.legs),
        joint_names=robot.joint_names, weight=robot.weight,
        metadata={"source": "hexapod_pin.validate.mujoco_sim.qp_results_for_plan"},
    )


if __name__ == "__main__":
    import sys

    if len(sys.argv) == 7 and sys.argv[1] == "render":
        _render_main(sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5]), int(sys.argv[6]))
    else:
        sys.exit("usage: python -m hexapod_pin.validate.mujoco_sim render TMPDIR OUTDIR STEM WIDTH HEIGHT")
