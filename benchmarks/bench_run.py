#!/usr/bin/env python3
"""Per-run cost of ``pipeline.run`` by phase, Case I at h = 0.05 s and h = 1 ms, and the CLI's wall time.

    python benchmarks/bench_run.py [--quick] [--save out.json] [--compare old.json] [--baseline DIR]

With ``--baseline`` it also prints ``build_plan``'s CPU time this tree / DIR measured in alternating
child processes (both under the same load), the ratio the idle estimates in docs/performance.md use.

Phases: robot (``robot_for``: cold build, and what a run pays with the process's robot cache), plan
(``build_plan``), dynamics + QP (``_solve_samples``; ``_solve_sample`` per plan sample before), patch maps
(``patch_moment_maps``), impacts (``touchdown_impacts``; ``touchdown_impact`` before), results
(``_results``: moments, friction utilisation, ``Results`` + metadata; ``Results`` + metadata
where there is no ``_results``), other (the rest of ``run``: tables, the loop).
They are timed by wrapping those names in
``hexapod_pin.pipeline`` (nothing in the library is instrumented), so the same script times an
older checkout: ``--baseline DIR`` (e.g. a ``git worktree add /tmp/base 913acdb``) measures DIR's
``hexapod_pin`` in a child process in the same session, and the tables show new / baseline.
A phase whose function a checkout does not call shows as n/a (its time lands in "other").
The CLI row runs ``scripts/run_gait.py --scenario staircase --no-plots --no-html --quiet`` in a
fresh interpreter (wall time including the interpreter's start and imports).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _common import ROOT, finish, machine_info, parser, print_machine, print_table

for _flag in ("--child", "--child-plan"):  # time another checkout: its hexapod_pin first on the path, not ours
    if _flag in sys.argv:
        while str(ROOT) in sys.path:
            sys.path.remove(str(ROOT))
        sys.path.insert(0, sys.argv[sys.argv.index(_flag) + 1])

PHASES = {  # phase -> alternatives (the first a checkout has wins): names in hexapod_pin.pipeline to time
    "robot": (("robot_for",),),
    "plan": (("build_plan",),),
    "patch maps": (("patch_moment_maps",),),
    "dynamics + QP": (("_solve_samples",), ("_solve_sample",)),
    "impacts": (("touchdown_impacts",), ("touchdown_impact",)),
    "results": (("_results",), ("Results", "_metadata")),
}
CASES = {"Case I, h = 0.05 s": 0.05, "Case I, h = 1 ms": 0.001}
TARGETS = {"run, Case I, h = 0.05 s": ("[ms]", 50.0), "run, Case I, h = 1 ms": ("per plan step [us]", 50.0),
           "CLI": ("wall [s]", 1.0), "build_plan, Case I, h = 0.05 s": ("[ms]", 10.0),
           "build_plan, Case I, h = 1 ms": ("per sample [us]", 10.0),
           "impacts, Case I, h = 0.05 s": ("per touchdown event (a run's, together) [ms]", 2.0)}  # fmt: skip


class _PhaseClock:
    """Wraps the phase functions of ``hexapod_pin.pipeline``; accumulates their wall time [s]."""

    def __init__(self, pipeline: Any) -> None:
        self.pipeline = pipeline
        self.total = {phase: 0.0 for phase in PHASES}
        self.found = {phase: False for phase in PHASES}
        self._saved: dict[str, Any] = {}
        for phase, alternatives in PHASES.items():
            names = next((a for a in alternatives if all(hasattr(pipeline, n) for n in a)), ())
            for name in names:
                self.found[phase] = True
                self._saved[name] = getattr(pipeline, name)
                setattr(pipeline, name, self._timed(phase, self._saved[name]))

    def _timed(self, phase: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        clock, total = time.perf_counter, self.total

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                total[phase] += clock() - t0

        return wrapper

    def reset(self) -> None:
        for phase in self.total:
            self.total[phase] = 0.0


def _run_case(time_step: float, repeat: int) -> dict[str, Any]:
    """Median per-phase and total wall time [s] of ``repeat`` runs (after one warm-up run)."""
    from hexapod_pin import pipeline
    from hexapod_pin.scenario import load_scenario

    scenario = dataclasses.replace(load_scenario("staircase"), time_step=time_step)
    clock = _PhaseClock(pipeline)
    pipeline.run(scenario)  # warm-up: imports, caches, first-call costs
    totals, cpu, phases, n_steps = [], [], [], 0
    for _ in range(repeat):
        clock.reset()
        t0, c0 = time.perf_counter(), time.process_time()
        out = pipeline.run(scenario)
        totals.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        phases.append(dict(clock.total))
        n_steps = out.plan.n_steps
    med = {p: float(np.median([x[p] for x in phases])) if clock.found[p] else None for p in PHASES}
    total = float(np.median(totals))
    med["other"] = total - sum(v for v in med.values() if v is not None)
    return {"total": total, "cpu": float(np.median(cpu)), "phases": med, "n_steps": n_steps,
            "n_impacts": len(out.impacts), "robot_cold": _robot_cold(scenario, repeat)}


def _robot_cold(scenario: Any, repeat: int) -> float:
    """Median wall time [s] of building the robot from scratch (URDF generation + model + checks)."""
    from hexapod_pin import pipeline

    build: Callable[[], object] = functools.partial(pipeline.robot_for, scenario)
    import hexapod_pin

    package = Path(hexapod_pin.__file__).parent
    if (package / "robot_factory.py").exists():  # (the editable install would find main's otherwise)
        from hexapod_pin.robot_factory import robot_for

        build = functools.partial(robot_for, scenario, cache=False)
    # before the robot cache: pipeline.robot_for always builds
    walls = []
    for _ in range(max(3, repeat)):
        t0 = time.perf_counter()
        build()
        walls.append(time.perf_counter() - t0)
    return float(np.median(walls))


def _cli_wall(repeat: int, root: Path) -> float:
    """Median wall time [s] of the CLI's Case I without plots or replay, fresh interpreter each time;
    bytecode cached in a private PYTHONPYCACHEPREFIX after one untimed run, as an installed package
    (``bench_cli.py --bytecode none``: what PYTHONDONTWRITEBYTECODE=1 adds)."""
    walls = []
    with tempfile.TemporaryDirectory() as out:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env.update(PYTHONPATH=str(root), PYTHONPYCACHEPREFIX=f"{out}/pycache")
        cmd = [sys.executable, str(root / "scripts" / "run_gait.py"), "--scenario", "staircase", "--out",
               f"{out}/case1", "--no-plots", "--no-html", "--quiet"]
        for i in range(repeat + 1):
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=out, env=env)
            if i:  # the first run writes the bytecode
                walls.append(time.perf_counter() - t0)
            if proc.returncode != 0:
                raise SystemExit(f"CLI failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return float(np.median(walls))


def measure(quick: bool, repeat: int | None, root: Path) -> dict[str, Any]:
    """Every figure of this benchmark for the hexapod_pin on the path (and CLI of ``root``)."""
    reps = {"Case I, h = 0.05 s": repeat or (2 if quick else 7), "Case I, h = 1 ms": repeat or (1 if quick else 3)}
    out: dict[str, Any] = {name: _run_case(h, reps[name]) for name, h in CASES.items()}
    out["CLI"] = _cli_wall(repeat or (1 if quick else 5), root)
    return out


def _plan_cpu(repeat: int) -> dict[str, float]:
    """Median process CPU time [s] of ``build_plan`` for Case I at h = 0.05 s and h = 1 ms (this
    process's hexapod_pin; ``build_plan(scenario)`` in checkouts before the robot argument)."""
    import inspect

    import hexapod_pin
    from hexapod_pin.plan import build_plan
    from hexapod_pin.scenario import load_scenario

    if (Path(hexapod_pin.__file__).parent / "robot_factory.py").exists():  # else main's, via the editable install
        from hexapod_pin.robot_factory import robot_for
    else:  # older checkouts
        from hexapod_pin.pipeline import robot_for
    out = {}
    for name, h in CASES.items():
        scenario = dataclasses.replace(load_scenario("staircase"), time_step=h)
        args = (scenario, robot_for(scenario)) if len(inspect.signature(build_plan).parameters) > 1 else (scenario,)
        build_plan(*args)
        cpu = []
        for _ in range(repeat):
            c0 = time.process_time()
            build_plan(*args)
            cpu.append(time.process_time() - c0)
        out[name] = float(np.median(cpu))
    return out


def _alternating_plan_ratio(directory: str, rounds: int) -> dict[str, float]:
    """build_plan CPU time this tree / ``directory``, the two measured in alternating child processes
    (``rounds`` each), so both see the same load: median of the per-round ratios."""
    ratios: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(rounds):
        times = [_child_json(root, ["--child-plan", root]) for root in (directory, str(ROOT))]
        for name in CASES:
            ratios[name].append(times[1][name] / times[0][name])
    return {name: float(np.median(r)) for name, r in ratios.items()}


def _child_json(directory: str, flags: list[str]) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=directory)
    proc = subprocess.run([sys.executable, __file__, *flags], capture_output=True, text=True, env=env, cwd=directory)
    if proc.returncode != 0:
        raise SystemExit(f"child run failed: {proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _baseline(directory: str, quick: bool, repeat: int | None) -> dict[str, Any]:
    cmd = [sys.executable, __file__, "--child", directory] + (["--quick"] if quick else [])
    cmd += ["--repeat", str(repeat)] if repeat else []
    env = dict(os.environ, PYTHONPATH=directory)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=directory)
    if proc.returncode != 0:
        raise SystemExit(f"baseline run failed: {proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _rows(new: dict[str, Any], old: dict[str, Any] | None) -> list[dict[str, Any]]:
    rows = []
    for name in CASES:
        n = new[name]
        o = old[name] if old else None
        for phase in [*PHASES, "other"]:
            value = n["phases"][phase]
            base = o["phases"].get(phase) if o else None
            rows.append(_row(f"{name}: {phase}", value, base, 1e3))
        rows.append(_row(f"{name}: robot, cold build", n["robot_cold"], o["robot_cold"] if o else None, 1e3))
        rows.append(_row(f"{name}: **run**", n["total"], o["total"] if o else None, 1e3))
        rows.append(_row(f"{name}: run, process CPU time", n["cpu"], o.get("cpu") if o else None, 1e3))
        rows.append(_row(f"{name}: run per plan step [us]", n["total"] / n["n_steps"] * 1e3,
                         o["total"] / o["n_steps"] * 1e3 if o else None, 1e3))
        rows.append(_row(f"{name}: plan per sample [us]", n["phases"]["plan"] / n["n_steps"] * 1e3,
                         o["phases"]["plan"] / o["n_steps"] * 1e3 if o else None, 1e3))
        rows.append(_row(f"{name}: impacts per touchdown event", _per_event(n), _per_event(o) if o else None, 1e3))
    rows.append(_row("CLI Case I, no plots, incl. interpreter start [s]", new["CLI"] / 1e3,
                     old["CLI"] / 1e3 if old else None, 1e3))
    return rows


def _per_event(case: dict[str, Any]) -> float | None:
    """Impact time [s] per touchdown event of a run (None where the checkout has no impact phase)."""
    impacts = case["phases"].get("impacts")
    return None if impacts is None or not case["n_impacts"] else impacts / case["n_impacts"]


def _row(name: str, value: float | None, base: float | None, scale: float) -> dict[str, Any]:
    row: dict[str, Any] = {"row": name, "new": "n/a" if value is None else value * scale}
    if base is not None:
        row["baseline"] = base * scale
        row["ratio"] = value / base if value is not None and base > 0 else "n/a"
    return row


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--baseline", metavar="DIR", help="another checkout to time in the same session (child process)")
    p.add_argument("--child", metavar="DIR", help=argparse.SUPPRESS)
    p.add_argument("--child-plan", metavar="DIR", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:  # print the measurement of DIR's hexapod_pin as one JSON line
        print(json.dumps(measure(args.quick, args.repeat, Path(args.child))))
        return 0
    if args.child_plan:
        print(json.dumps(_plan_cpu(args.repeat or 3)))
        return 0
    info = machine_info()
    print_machine(info)
    print(f"OPENBLAS_NUM_THREADS = {os.environ.get('OPENBLAS_NUM_THREADS', 'unset')} (children inherit it)")
    old = _baseline(args.baseline, args.quick, args.repeat) if args.baseline else None
    new = measure(args.quick, args.repeat, ROOT)
    for name in CASES:
        print(f"{name}: {new[name]['n_steps']} plan samples, {new[name]['n_impacts']} touchdown events")
    rows = _rows(new, old)
    cols = [("row", "per run (medians) [ms unless stated]", ""), ("new", "this tree", "{:.2f}")]
    if old:
        cols += [("baseline", f"baseline ({args.baseline})", "{:.2f}"), ("ratio", "this / baseline", "{:.3f}")]
    print_table("pipeline.run cost by phase", rows, cols)
    coarse, fine = new["Case I, h = 0.05 s"], new["Case I, h = 1 ms"]
    targets = {"run, Case I, h = 0.05 s": coarse["total"] * 1e3,
               "run, Case I, h = 1 ms": fine["total"] / fine["n_steps"] * 1e6, "CLI": new["CLI"],
               "build_plan, Case I, h = 0.05 s": coarse["phases"]["plan"] * 1e3,
               "build_plan, Case I, h = 1 ms": fine["phases"]["plan"] / fine["n_steps"] * 1e6,
               "impacts, Case I, h = 0.05 s": (_per_event(coarse) or math.nan) * 1e3}  # fmt: skip
    print("\ntargets (issue 17):")
    for key, (unit, goal) in TARGETS.items():
        print(f"  {key}: {unit} {targets[key]:.3g} (target <= {goal:g}) {'met' if targets[key] <= goal else 'MISSED'}")
    results = {"rows": {r["row"]: {"median": r["new"]} for r in rows if isinstance(r["new"], float)}}
    if old:
        results["baseline"] = {r["row"]: {"median": r["baseline"]} for r in rows if "baseline" in r}
        alternating = _alternating_plan_ratio(args.baseline, 2 if args.quick else 4)
        print("\nbuild_plan process CPU time, this / baseline, alternating child processes (same load):")
        for name, ratio in alternating.items():
            print(f"  {name}: {ratio:.3f}")
        results["build_plan CPU ratio, alternating"] = alternating
    finish(args, "bench_run", info, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
