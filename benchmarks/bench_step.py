#!/usr/bin/env python3
"""Per-step cost of the run loop (dynamics + QP + store) over Case I (staircase) at h = 1 ms, for every QP
backend, batched (the pipeline's path) beside the per-sample loop it replaced, in the same process.

    python benchmarks/bench_step.py [--quick] [--repeat N] [--save out.json] [--compare old.json]

Two loops over the same plan samples (the plan's states, terrain rotations, slip velocities and the
pad maps ``pipeline.run`` uses), each with fresh ``Dynamics`` and ``ForceDistributionQP``:

* **per-sample** (baseline): ``qp.sequence.solve_sequence_reference`` = ``Dynamics.step`` +
  ``ForceDistributionQP.solve`` + storing the answer at every sample (the loop of ``pipeline.run``
  before the batched path; its ProxSuite figure is issue 16's "today");
* **batched**: ``qp.sequence.solve_sequence`` (``pipeline.run``'s loop): ``Dynamics.steps`` and
  ``Workspace.fill_batch`` per chunk and support pattern, the backend calls per sample.

The passes interleave the loops and backends (so the machine's load hits them alike); the figure per
step is a pass's wall time / samples (the batched work has no per-sample time of its own), median over
the passes (and the fastest pass). The batched path is split by timing its parts in the same passes:
the Pinocchio calls (inside ``Dynamics.steps``), the vectorised numpy (``linear_structure`` +
``fill_batch``), the backend calls (``SolveResult.solve_time``: with ProxSuite's active-set guess, for the
kept samples their share of the batched KKT solve) and the rest (grouping, the per-sample
loop, torques and limit check, store). ``pipeline.run`` (Case I, h = 1 ms) is timed per backend with
the batched loop and, for ProxSuite, with the per-sample loop.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from _common import Case, finish, machine_info, parser, print_machine, print_table, stats

from hexapod_pin import dynamics as dynamics_module
from hexapod_pin.dynamics import Dynamics
from hexapod_pin.qp import BACKENDS, ForceDistributionQP
from hexapod_pin.qp.sequence import SequenceInputs, solve_sequence, solve_sequence_reference
from hexapod_pin.qp.workspace import Workspace

LOOPS = {"per-sample": solve_sequence_reference, "batched": solve_sequence}
PARTS = ("pinocchio", "numpy", "backend", "rest")


def inputs(case: Case) -> SequenceInputs:
    """The first ``case.n`` plan samples as the pipeline feeds them (pad maps included)."""
    from hexapod_pin.pipeline import patch_moment_maps

    p, n = case.plan, case.n
    maps = patch_moment_maps(case.robot, p, case.scenario.robot_params())[:n]
    return SequenceInputs(p.q[:n], p.v[:n], p.a[:n], p.support[:n], maps, p.terrain_rotation[:n],
                          p.slip_velocity[:n], p.time[:n])  # fmt: skip


class _Parts:
    """Accumulates the batched path's parts [s] by wrapping Dynamics.steps, linear_structure, fill_batch."""

    def __init__(self) -> None:
        self.total = dict.fromkeys(("steps", "structure", "fill"), 0.0)
        self._saved = (Dynamics.steps, dynamics_module.linear_structure, Workspace.fill_batch)
        Dynamics.steps = self._timed("steps", Dynamics.steps)  # type: ignore[method-assign]
        dynamics_module.linear_structure = self._timed("structure", dynamics_module.linear_structure)
        Workspace.fill_batch = self._timed("fill", Workspace.fill_batch)  # type: ignore[method-assign]

    def _timed(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        total, clock = self.total, time.perf_counter

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                total[name] += clock() - t0

        return wrapper

    def restore(self) -> None:
        Dynamics.steps, dynamics_module.linear_structure, Workspace.fill_batch = self._saved  # type: ignore[method-assign]


def passes(case: Case, samples: SequenceInputs, repeat: int) -> dict[str, Any]:
    """Per (backend, loop): pass walls [s]; batched parts [s] per pass; forces and iterations of the last pass."""
    walls: dict[tuple[str, str], list[float]] = {}
    parts: dict[str, list[dict[str, float]]] = {b: [] for b in BACKENDS}
    answers: dict[tuple[str, str], Any] = {}
    for r in range(repeat + 1):  # pass 0 warms up (imports, first-call costs)
        for b in BACKENDS:
            for name, loop in LOOPS.items():
                qp, dyn = ForceDistributionQP(case.robot, backend=b), Dynamics(case.robot)
                clock = _Parts() if name == "batched" else None
                t0 = time.perf_counter()
                out = loop(qp, dyn, samples)
                wall = time.perf_counter() - t0
                if clock is not None:
                    clock.restore()
                if not r:
                    continue
                walls.setdefault((b, name), []).append(wall)
                answers[(b, name)] = out
                if clock is not None:
                    t = clock.total
                    backend = float(out.solve_time.sum())
                    pin_calls = t["steps"] - t["structure"]
                    numpy_part = t["structure"] + t["fill"]
                    parts[b].append({"pinocchio": pin_calls, "numpy": numpy_part, "backend": backend,
                                     "rest": wall - pin_calls - numpy_part - backend, "wall": wall})  # fmt: skip
    return {"walls": walls, "parts": parts, "answers": answers}


def bare_pinocchio(case: Case, samples: SequenceInputs) -> np.ndarray:
    """Per-sample wall [s] of the bare Pinocchio calls a step needs (rnea, joint Jacobians, foot Jacobians)."""
    model = case.robot.model
    data = model.createData()
    ids = [int(i) for i in case.robot.foot_frame_ids]
    ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    out = np.empty(case.n)
    clock = time.perf_counter
    for k in range(case.n):
        feet = [ids[i] for i in np.flatnonzero(samples.support[k])]
        t0 = clock()
        pin.rnea(model, data, samples.q[k], samples.v[k], samples.a[k])
        pin.computeJointJacobians(model, data, samples.q[k])
        for fid in feet:
            pin.getFrameJacobian(model, data, fid, ref)
        out[k] = clock() - t0
    return out


def loop_rows(case: Case, res: dict[str, Any]) -> list[dict[str, Any]]:
    n = case.n
    per_step = {key: np.asarray(w) / n * 1e6 for key, w in res["walls"].items()}  # [us] per pass
    prox = float(np.median(per_step[("proxsuite", "per-sample")]))
    rows = []
    for b in BACKENDS:
        for name in LOOPS:
            x = per_step[(b, name)]
            base = float(np.median(per_step[(b, "per-sample")]))
            ref_f = res["answers"][("proxsuite", "per-sample")].forces_in_world
            rows.append({"loop": f"{b}, {name}", "median": float(np.median(x)), "min": float(x.min()),
                         "vs_prox": float(np.median(x)) / prox, "vs_same": float(np.median(x)) / base,
                         "dF": float(np.abs(res["answers"][(b, name)].forces_in_world - ref_f).max())})  # fmt: skip
    return rows


def part_rows(case: Case, res: dict[str, Any], irreducible_pin: float) -> list[dict[str, Any]]:
    rows = []
    for b in BACKENDS:
        med = {p: float(np.median([x[p] for x in res["parts"][b]])) / case.n * 1e6 for p in (*PARTS, "wall")}
        times = res["answers"][(b, "batched")].solve_time
        call = float(np.median(times[times > 0]))
        rows.append({"name": b, **med, "call_median": call * 1e6, "irreducible": irreducible_pin + call * 1e6})
    return rows


LOOP_COLUMNS = [("loop", "backend, loop", ""), ("median", "per step [us] (median pass)", "{:.1f}"),
                ("min", "fastest pass [us]", "{:.1f}"), ("vs_prox", "/ ProxSuite per-sample", "{:.2f}"),
                ("vs_same", "/ same backend per-sample", "{:.2f}"),
                ("dF", "max abs(F - F_ProxSuite per-sample) [N]", "{:.1e}")]  # fmt: skip
PART_COLUMNS = [("name", "backend (batched)", ""), ("pinocchio", "Pinocchio calls [us]", "{:.1f}"),
                ("numpy", "vectorised numpy [us]", "{:.1f}"), ("backend", "backend calls [us]", "{:.1f}"),
                ("rest", "rest: grouping, loop, store [us]", "{:.1f}"), ("wall", "whole [us]", "{:.1f}"),
                ("call_median", "backend call, median [us]", "{:.1f}"),
                ("irreducible", "irreducible: bare Pinocchio + backend call [us]", "{:.1f}")]  # fmt: skip


def bench_pipeline(case: Case, repeat: int) -> list[dict[str, Any]]:
    """pipeline.run (Case I, h = 1 ms, all samples, impacts included) per backend; ProxSuite also per-sample."""
    from hexapod_pin import pipeline

    rows = []
    variants = [(b, "batched") for b in BACKENDS] + [("proxsuite", "per-sample")]
    walls: dict[tuple[str, str], list[float]] = {v: [] for v in variants}
    for r in range(repeat + 1):
        for b, name in variants:
            scenario = dataclasses.replace(case.scenario, qp=dataclasses.replace(case.scenario.qp, backend=b))
            pipeline.solve_sequence = LOOPS[name]  # type: ignore[attr-defined]
            try:
                t0 = time.perf_counter()
                pipeline.run(scenario)
                wall = time.perf_counter() - t0
            finally:
                pipeline.solve_sequence = solve_sequence  # type: ignore[attr-defined]
            if r:
                walls[(b, name)].append(wall)
    n = case.plan.n_steps
    prox = float(np.median(walls[("proxsuite", "per-sample")]))
    for (b, name), w in walls.items():
        wall = float(np.median(w))
        rows.append({"run": f"{b}, {name} loop", "wall": wall * 1e3, "per_step": wall / n * 1e6,
                     "vs_prox": wall / prox})  # fmt: skip
    return rows


def main() -> int:
    args = parser(__doc__.splitlines()[0]).parse_args()
    repeat = args.repeat or (2 if args.quick else 5)
    info = machine_info()
    print_machine(info)
    case = Case("staircase", 1e-3, 1500 if args.quick else None)
    samples = inputs(case)
    print(f"Case I (staircase), h = 1 ms: {case.plan.n_steps} plan steps (timing {case.n}), {repeat} passes "
          f"(+1 warm-up), loops and backends interleaved")  # fmt: skip
    res = passes(case, samples, repeat)
    pin_bare = stats(bare_pinocchio(case, samples))["median"]
    lrows = loop_rows(case, res)
    print_table("whole step (dynamics + QP + store), per backend and loop", lrows, LOOP_COLUMNS)
    prows = part_rows(case, res, pin_bare)
    print_table("batched path by part (amortised per step, median pass)", prows, PART_COLUMNS)
    print(f"\nbare Pinocchio calls per sample (rnea + computeJointJacobians + foot Jacobians): median "
          f"{pin_bare:.1f} us")  # fmt: skip
    best = min((r for r in lrows if r["loop"].endswith("batched")), key=lambda r: r["median"])
    print(f"fastest batched: {best['loop']}: {best['median']:.1f} us per step = {best['vs_prox']:.2f} x the ProxSuite "
          f"per-sample loop (issue 16: <= 30 us; the ProxSuite per-sample loop was 60.5-65.5 us idle)")  # fmt: skip
    pipe = bench_pipeline(case, 1 if args.quick else min(repeat, 3))
    pipe_columns = [("run", "backend, loop", ""), ("wall", "wall [ms] (median)", "{:.0f}"),
                    ("per_step", "per plan step [us]", "{:.1f}"), ("vs_prox", "/ ProxSuite per-sample", "{:.2f}")]
    print_table("pipeline.run, Case I, h = 1 ms (impacts included)", pipe, pipe_columns)
    results = {
        "loops": {r["loop"]: {"median": r["median"], "ratio_to_proxsuite": r["vs_prox"]} for r in lrows},
        "parts": {f"{r['name']}: {p}": {"median": r[p]} for r in prows for p in (*PARTS, "wall")},
        "pipeline": {r["run"]: {"median": r["per_step"]} for r in pipe},
    }
    finish(args, "bench_step", info, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
