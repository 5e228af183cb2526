"""The force QP over a sequence of samples (a motion plan): dynamics + QP of every sample, batched.

:func:`solve_sequence` is the run loop's fast path. The work that does not depend on a solver's
answer is done once per chunk of samples and per support pattern, vectorised over those samples:
:meth:`~hexapod_pin.dynamics.Dynamics.steps` (Pinocchio's calls stay per sample; ``U, V, A_eq,
b_eq`` by one :func:`~hexapod_pin.dynamics.linear_structure` call) and
:meth:`~hexapod_pin.qp.workspace.Workspace.fill_batch` (the families' and cost terms' own ``write``
over a leading batch axis). Only the backend calls remain per sample, in time order, each on the warm
solver of its pattern's workspace (the one :meth:`ForceDistributionQP.solve` uses), so every solver
sees the same problems in the same order as in the per-sample loop; torques and the torque-limit
check are vectorised after the chunk. A solver that guesses its last answer's active set
(:mod:`hexapod_pin.qp.active_set`) gets the KKT points of a window of the group's samples on that set
from one batched solve, and is called only where a point does not check out (the per-sample loop's
decisions: the same checks on the same problems).

:func:`solve_sequence_reference` is the per-sample loop (``Dynamics.step`` + ``ForceDistributionQP.solve``)
it replaces; the tests hold the two equal. A sample the backend does not solve goes through the same
recovery as in :meth:`ForceDistributionQP.solve` (diagnosis, cold retry, relaxation or the error).
A solved sample whose torques break a limit (in the per-sample loop: recovered at once, changing the
warm start of the following samples) is found only after its chunk: then the whole sequence is
solved again by the reference loop on fresh workspaces, so the result is always the reference one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from hexapod_pin.dynamics import Dynamics, DynamicsBatch
from hexapod_pin.errors import InfeasibleError, ParameterError, SolverError
from hexapod_pin.qp.active_set import ActiveSetPoints, solve_on_active_set
from hexapod_pin.qp.force_qp import ForceDistributionQP, Solution
from hexapod_pin.qp.pattern import StepInputs
from hexapod_pin.qp.solvers import SolveResult
from hexapod_pin.qp.workspace import Workspace

#: samples per chunk: bounds the batch buffers (~1 MB per 512 tripod samples)
CHUNK = 512
#: samples of a group whose KKT points on one active set are solved at once: the first window after a
#: change of the guess, doubled while the guess holds up to the largest
GUESS_WINDOW, GUESS_WINDOW_MAX = 8, 256


class SequenceInputs(NamedTuple):
    """N samples: q (N, nq), v and a (N, nv), support (N, n_legs) bool, patch_maps (N, n_legs, 3, 3) [m]
    or None, terrain rotations A^{G0 G} (N, n_legs, 3, 3) or None, slip velocities (N, n_legs, 3) [m/s]
    in G0 or None, time (N,) [s]."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    support: np.ndarray
    patch_maps: np.ndarray | None
    terrain_rotation: np.ndarray | None
    slip_velocity: np.ndarray | None
    time: np.ndarray


class SequenceResult(NamedTuple):
    """Per sample: support-foot forces (N, n_legs, 3) [N] in G0 (zero off support), joint torques
    (N, nv - 6) [N m], no_support / relaxed flags (N,), backend iterations, backend time [s] and
    largest slack (N,) ([N m] or [N], 0 unless relaxed)."""

    forces_in_world: np.ndarray
    torques: np.ndarray
    no_support: np.ndarray
    relaxed: np.ndarray
    iterations: np.ndarray
    solve_time: np.ndarray
    slack: np.ndarray

    @classmethod
    def empty(cls, n: int, n_legs: int, n_joints: int) -> SequenceResult:
        return cls(np.zeros((n, n_legs, 3)), np.zeros((n, n_joints)), np.zeros(n, dtype=bool),
                   np.zeros(n, dtype=bool), np.zeros(n, dtype=int), np.zeros(n), np.zeros(n))  # fmt: skip

    def store(self, k: int, sol: Solution) -> None:
        """Sample ``k`` from a per-sample :class:`Solution`."""
        self.forces_in_world[k, list(sol.support_legs)] = sol.forces_in_world
        self.torques[k] = sol.torques
        self.relaxed[k] = sol.relaxed
        self.iterations[k] = sol.iterations
        self.solve_time[k] = sol.solve_time
        self.slack[k] = sol.slack_max


def check_inputs(samples: SequenceInputs, n_legs: int) -> None:
    """Every array of ``samples`` with N samples of ``n_legs`` legs, else :class:`ParameterError`."""
    n = len(samples.time)
    shapes = {"support": (samples.support, (n, n_legs)), "patch_maps": (samples.patch_maps, (n, n_legs, 3, 3)),
              "terrain_rotation": (samples.terrain_rotation, (n, n_legs, 3, 3)),
              "slip_velocity": (samples.slip_velocity, (n, n_legs, 3))}  # fmt: skip
    for name, (array, shape) in shapes.items():
        if array is not None and np.shape(array) != shape:
            raise ParameterError(name, np.shape(array), f"an array of shape {shape}")
    if np.asarray(samples.support).dtype != bool:
        raise ParameterError("support", np.asarray(samples.support).dtype, "a boolean mask (N, n_legs)")
    for name in ("q", "v", "a"):
        if len(getattr(samples, name)) != n:
            raise ParameterError(name, len(getattr(samples, name)), f"{n} samples (one per time)")


def _groups(masks: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The distinct rows of a boolean (G, m) array, each with the indices of the rows equal to it."""
    codes = masks.astype(np.int64) @ (np.int64(1) << np.arange(masks.shape[1], dtype=np.int64))
    values, first, inverse = np.unique(codes, return_index=True, return_inverse=True)
    return [(masks[first[c]], np.flatnonzero(inverse == c)) for c in range(len(values))]


class _Replay(Exception):
    """A solved sample broke a torque limit: the sequence is solved again by the reference loop."""


def _at_sample(exc: InfeasibleError, k: int, t: float) -> InfeasibleError:
    """``exc`` with the sample index and time of the sequence (the relaxed solve's error lacks the step)."""
    return InfeasibleError(str(exc), time=t, step=k, support_legs=exc.support_legs, constraint=exc.constraint)


def solve_sequence_reference(
    qp: ForceDistributionQP, dynamics: Dynamics, samples: SequenceInputs, *, relax: bool = False,
    progress: Callable[[int], object] | None = None,
) -> SequenceResult:  # fmt: skip
    """The per-sample loop: ``Dynamics.step`` + ``ForceDistributionQP.solve`` at every sample, in order."""
    n, n_legs = samples.support.shape
    out = SequenceResult.empty(n, n_legs, qp.n_joints)
    for k in range(n):
        t = float(samples.time[k])
        support = samples.support[k]
        if not support.any():  # a flight phase: no force, the torques are the bias
            out.torques[k] = dynamics.step(samples.q[k], samples.v[k], samples.a[k], support, time=t).V
            out.no_support[k] = True
            continue
        maps = None if samples.patch_maps is None else samples.patch_maps[k]
        dyn = dynamics.step(samples.q[k], samples.v[k], samples.a[k], support, patch_maps=maps, time=t)
        rot = None if samples.terrain_rotation is None else samples.terrain_rotation[k]
        slip = None if samples.slip_velocity is None else samples.slip_velocity[k]
        try:
            out.store(k, qp.solve(dyn, rot, slip, relax=relax, step=k))
        except InfeasibleError as exc:
            raise _at_sample(exc, k, t) from None
        if progress is not None:
            progress(1)
    return out


def solve_sequence(
    qp: ForceDistributionQP, dynamics: Dynamics, samples: SequenceInputs, *, relax: bool = False,
    progress: Callable[[int], object] | None = None,
) -> SequenceResult:  # fmt: skip
    """The same result as :func:`solve_sequence_reference`, batched (module docstring)."""
    check_inputs(samples, qp.n_legs)
    n, n_legs = samples.support.shape
    out = SequenceResult.empty(n, n_legs, qp.n_joints)
    try:
        for start in range(0, n, CHUNK):
            stop = min(n, start + CHUNK)
            _Chunk(qp, dynamics, samples, start, stop).solve(relax, out)
            if progress is not None:
                progress(stop - start)
    except _Replay:
        qp.reset()
        return solve_sequence_reference(qp, dynamics, samples, relax=relax)
    return out


class _Group:
    """The samples of one chunk with one (support, sliding feet) pattern: their batch and scaled problems."""

    def __init__(self, ws: Workspace, dyn: DynamicsBatch, inputs: StepInputs, index: np.ndarray) -> None:
        self.ws, self.dyn, self.inputs, self.index = ws, dyn, inputs, index
        self.solver = ws.solver
        buf = self.buf = ws.fill_batch(inputs)
        buf.BL[:, 1, : buf.n_eq] = buf.BL[:, 0, : buf.n_eq]  # the stacked upper bounds [b; u] (bind(ready=True))
        self.x = np.zeros((len(index), ws.n))  # the backend's answers (scaled)
        self.done = np.zeros(len(index), dtype=bool)  # stored by the recovery path
        # KKT points of samples start:stop on the active set `side`, with their share of the wall time [s]
        self.window: tuple[np.ndarray, int, int, ActiveSetPoints, float] | None = None
        self.window_len = GUESS_WINDOW

    def backend(self, i: int) -> SolveResult:
        """Sample ``i`` solved by the backend (its scaled problem as views of the batch buffers)."""
        buf, solver = self.buf, self.solver
        if solver.stacked_rows:
            solver.bind(buf.M[i], buf.BL[i, 0], buf.BL[i, 1], ready=True)
        return solver.solve_backend(buf.problem(self.ws.spans, i))

    def kept(self, i: int, stop: int) -> tuple[int, float]:
        """How many of positions ``i:stop`` keep their KKT point on the solver's active set, from ``i`` on
        (0: sample ``i`` needs the backend), and the time share [s] of each; those are stored, the solver told."""
        side = self.solver.active
        if side is None:
            return 0, 0.0
        points, j, dt = self.guess(i, side)
        ok = points.ok[j : j + stop - i]
        n = len(ok) if ok.all() else int(np.argmin(ok))
        if n:
            self.x[i : i + n] = points.x[j : j + n]
            self.solver.accept(points, j + n - 1, dt)
        return n, dt

    def guess(self, i: int, side: np.ndarray) -> tuple[ActiveSetPoints, int, float]:
        """Sample ``i``'s KKT point on the active set ``side`` (its window's points, the position, the time share)."""
        w = self.window
        if w is not None and w[1] <= i < w[2] and (w[0] is side or np.array_equal(w[0], side)):
            return w[3], i - w[1], w[4]
        held = w is not None and i == w[2] and np.array_equal(w[0], side)
        self.window_len = min(2 * self.window_len, GUESS_WINDOW_MAX) if held else GUESS_WINDOW
        stop = min(len(self.index), i + self.window_len)
        b, t0 = self.buf, time.perf_counter()
        sl = slice(i, stop)
        points = solve_on_active_set(b.H[sl], b.g[sl], b.A[sl], b.b[sl], b.C[sl], b.l[sl], b.u[sl], side)
        self.window = (side, i, stop, points, (time.perf_counter() - t0) / (stop - i))
        return points, 0, self.window[4]

    def recover(self, qp: ForceDistributionQP, i: int, res: object, relax: bool, k: int) -> Solution:
        """Sample ``i`` the backend did not solve: the per-sample recovery on the workspace's own buffers."""
        dyn, ws = self.dyn.sample(i), self.ws
        ws.fill(self.inputs.sample(i))
        ws.bind()
        return qp.recover(dyn, ws, res, relax, k)  # type: ignore[arg-type]

    def finish(self, qp: ForceDistributionQP, out: SequenceResult, until: int | None = None) -> None:
        """Forces, torques and the torque-limit check of the solved samples (those before sample ``until``)."""
        keep = ~self.done if until is None else ~self.done & (self.index < until)
        if not keep.any():
            return
        index = self.index[keep]
        forces = self.x[keep] * qp.force_scale
        torques = np.matmul(self.dyn.U[keep], forces[..., None])[..., 0]
        torques += self.dyn.V[keep]
        if not (np.abs(torques) <= self.ws.torque_bound).all():
            raise _Replay
        legs = list(self.dyn.support_legs)
        out.forces_in_world[index[:, None], legs] = forces.reshape(len(index), len(legs), 3)
        out.torques[index] = torques


class _Chunk:
    """Samples ``start:stop`` of a sequence, grouped by pattern, solved in time order."""

    def __init__(self, qp: ForceDistributionQP, dynamics: Dynamics, samples: SequenceInputs, start: int,
                 stop: int) -> None:  # fmt: skip
        self.qp, self.samples, self.start, self.stop = qp, samples, start, stop
        self.groups: list[_Group] = []
        self.slot: list[tuple[_Group, int] | None] = [None] * (stop - start)  # sample -> (group, position)
        self.bias: list[tuple[np.ndarray, np.ndarray]] = []  # no-support samples: (index, V)
        for mask, index in _groups(samples.support[start:stop]):
            self._add(dynamics, mask, start + index)

    def _add(self, dynamics: Dynamics, mask: np.ndarray, index: np.ndarray) -> None:
        s = self.samples
        legs = tuple(int(i) for i in np.flatnonzero(mask))
        if not legs:
            dyn = dynamics.steps(s.q[index], s.v[index], s.a[index], legs, time=s.time[index])
            self.bias.append((index, dyn.V))
            return
        maps = None if s.patch_maps is None else s.patch_maps[index]
        dyn = dynamics.steps(s.q[index], s.v[index], s.a[index], legs, patch_maps=maps, time=s.time[index])
        rot = None if s.terrain_rotation is None else s.terrain_rotation[index]
        slip = None if s.slip_velocity is None else s.slip_velocity[index]
        if slip is None:
            sliding = np.zeros((len(index), len(legs)), dtype=bool)
        else:
            sliding = self.qp.sliding_mask(slip, rot)[:, list(legs)]
        for kind, sel in _groups(sliding):
            ws = self.qp.workspace(legs, tuple(leg for leg, on in zip(legs, kind) if on))
            part = dyn if len(sel) == len(index) else dyn.take(sel)
            inputs = StepInputs(part, None if rot is None else rot[sel], None if slip is None else slip[sel])
            group = _Group(ws, part, inputs, index[sel])
            self.groups.append(group)
            for i, k in enumerate(index[sel].tolist()):
                self.slot[k - self.start] = (group, i)

    def runs(self) -> list[tuple[_Group, int, int, int]]:
        """Maximal runs of consecutive samples of one group: (group, first position, end position, first sample)."""
        out: list[tuple[_Group, int, int, int]] = []
        for k, slot in enumerate(self.slot, self.start):
            if slot is None:
                continue
            group, i = slot
            if out and out[-1][0] is group and out[-1][2] == i and out[-1][3] + i - out[-1][1] == k:
                out[-1] = (group, out[-1][1], i + 1, out[-1][3])
            else:
                out.append((group, i, i + 1, k))
        return out

    def solve(self, relax: bool, out: SequenceResult) -> None:
        for index, bias in self.bias:
            out.torques[index] = bias
            out.no_support[index] = True
        qp, k = self.qp, self.start
        try:
            for group, first, stop, k0 in self.runs():
                i = first
                while i < stop:
                    k = k0 + i - first
                    n, dt = group.kept(i, stop)  # the last answer's active set first (qp.active_set)
                    if n:
                        out.solve_time[k : k + n] = dt  # iterations stay 0
                        i += n
                        continue
                    res = group.backend(i)
                    out.iterations[k] = res.iterations
                    out.solve_time[k] = res.solve_time
                    if res.solved:
                        group.x[i] = res.x
                    else:
                        group.done[i] = True
                        out.store(k, group.recover(qp, i, res, relax, k))
                    i += 1
        except (InfeasibleError, SolverError) as exc:
            self._finish(out, until=k)  # an earlier sample's torque violation comes first (_Replay)
            if isinstance(exc, SolverError):
                raise
            raise _at_sample(exc, k, float(self.samples.time[k])) from None
        finally:
            for group in self.groups:
                group.ws.bind()
        self._finish(out)

    def _finish(self, out: SequenceResult, until: int | None = None) -> None:
        for group in self.groups:
            group.finish(self.qp, out, until)
