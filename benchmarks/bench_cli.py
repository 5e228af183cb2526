#!/usr/bin/env python3
"""End-to-end wall time of ``scripts/run_gait.py`` for Case I at the paper's h = 0.05 s and at 1 ms,
with and without plots and replay (each command in a fresh process, median of ``--repeat`` runs).

    python benchmarks/bench_cli.py [--quick] [--baseline DIR] [--bytecode cached|none] [--phases]
                                   [--save out.json] [--compare old.json]

``--baseline DIR`` (another checkout, e.g. ``git archive 913acdb | tar -x -C DIR``) runs DIR's CLI
(``PYTHONPATH=DIR``) alternately with this tree's, so both see the same load: the ratio this / DIR
is the figure to read on a shared machine. Each run also records the child's CPU time (user + sys),
which the load inflates less than the wall time.

``--bytecode cached`` (default): the children write and reuse bytecode in a private
``PYTHONPYCACHEPREFIX`` (one untimed warm-up run per tree and command), like an installed package;
``none``: ``PYTHONDONTWRITEBYTECODE=1``, every module of the tree is compiled from source on every
run (what a checkout run with that variable set pays: ~0.2 s of CPU for ~75 modules here).

``--phases``: what the CLI's time is made of, each in a fresh interpreter: the interpreter's start
(``-c pass``, ``-S -c pass``), the imports (numpy, pinocchio, proxsuite, ``hexapod_pin.pipeline``,
``hexapod_pin.cli``), and the run's own phases as the CLI logs them (``--verbose``).

The command lines are templates (``--variant NAME=ARGS`` replaces or adds one).
"""

from __future__ import annotations

import os
import re
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import ROOT, finish, machine_info, parser, print_machine, print_table

VARIANTS = {
    "h = 0.05 s, no plots, no replay": "--scenario staircase --out {out}/a --no-plots --no-html --quiet",
    "h = 0.05 s, plots + HTML replay": "--scenario staircase --out {out}/b --quiet",
    "h = 1 ms, no plots, no replay": "--scenario staircase --dt 0.001 --out {out}/c --no-plots --no-html --quiet",
    "h = 1 ms, plots + HTML replay": "--scenario staircase --dt 0.001 --out {out}/d --quiet",
}
QUICK_VARIANTS = ("h = 0.05 s, no plots, no replay",)
#: (row, python arguments) of --phases: fresh interpreters, cumulative imports.
PHASE_COMMANDS = (
    ("interpreter start, no site (-S -c pass)", ["-S", "-c", "pass"]),
    ("interpreter start (-c pass, site + .pth files)", ["-c", "pass"]),
    ("+ import numpy", ["-c", "import numpy"]),
    ("+ import pinocchio", ["-c", "import numpy, pinocchio"]),
    ("+ import proxsuite", ["-c", "import numpy, pinocchio, proxsuite"]),
    ("import hexapod_pin.pipeline", ["-c", "import hexapod_pin.pipeline"]),
    ("import hexapod_pin.cli", ["-c", "import hexapod_pin.cli"]),
)
_TIMINGS = re.compile(r"timings: (.*)$", re.MULTILINE)


class Tree:
    """A checkout whose CLI is run: its root on PYTHONPATH, its own scripts/run_gait.py."""

    def __init__(self, label: str, root: Path, env: dict[str, str]) -> None:
        self.label = label
        self.root = root
        self.env = dict(env, PYTHONPATH=str(root))
        self.script = root / "scripts" / "run_gait.py"

    def run(self, args: list[str], cwd: str) -> tuple[float, float, subprocess.CompletedProcess[str]]:
        """(wall [s], child CPU user + sys [s], the finished process) of ``python args``."""
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=self.env)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return wall, cpu, proc


def _env(bytecode: str, pycache: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")}
    if bytecode == "none":
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    else:
        env["PYTHONPYCACHEPREFIX"] = pycache
    return env


def _time_alternating(trees: list[Tree], args_of: dict[str, list[str]], repeat: int, warm: bool,
                      cwd: str) -> dict[str, dict[str, Any]]:
    """Per tree: median / min wall and median CPU of ``python args`` over ``repeat`` alternating runs."""
    if warm:
        for tree in trees:
            tree.run(args_of[tree.label], cwd)
    walls: dict[str, list[float]] = {t.label: [] for t in trees}
    cpus: dict[str, list[float]] = {t.label: [] for t in trees}
    for _ in range(repeat):
        for tree in trees:
            wall, cpu, proc = tree.run(args_of[tree.label], cwd)
            if proc.returncode != 0:  # a failed run is no timing
                raise SystemExit(f"{tree.label}: {shlex.join(args_of[tree.label])} failed ({proc.returncode}): "
                                 f"{proc.stderr[-2000:]}")
            walls[tree.label].append(wall)
            cpus[tree.label].append(cpu)
    return {label: {"median": float(np.median(walls[label])), "min": float(min(walls[label])),
                    "cpu": float(np.median(cpus[label]))} for label in walls}  # fmt: skip


def _rows(name: str, timed: dict[str, dict[str, Any]], trees: list[Tree]) -> dict[str, Any]:
    new = timed[trees[0].label]
    row: dict[str, Any] = {"variant": name, **new}
    if len(trees) > 1:
        old = timed[trees[1].label]
        row.update(base=old["median"], base_cpu=old["cpu"], ratio=new["median"] / old["median"],
                   cpu_ratio=new["cpu"] / old["cpu"])
    return row


def _logged_phases(tree: Tree, out: str, repeat: int) -> dict[str, float]:
    """The CLI's own ``timings:`` log line (``--verbose``), median per phase over ``repeat`` runs."""
    args = [str(tree.script), "--scenario", "staircase", "--out", f"{out}/{tree.label}/phases", "--no-plots",
            "--no-html", "--verbose"]
    runs: list[dict[str, float]] = []
    for _ in range(repeat):
        _, _, proc = tree.run(args, out)
        match = _TIMINGS.search(proc.stderr)
        if match is None:
            return {}
        runs.append({k: float(v) for k, v in re.findall(r"(\w[\w ]*?) ([\d.]+) s", match.group(1))})
    return {k: float(np.median([r[k] for r in runs if k in r])) for k in runs[0]}


def _phases(trees: list[Tree], repeat: int, warm: bool, out: str) -> list[dict[str, Any]]:
    rows = []
    for name, args in PHASE_COMMANDS:
        timed = _time_alternating(trees, {t.label: args for t in trees}, repeat, warm, out)
        rows.append(_rows(name, timed, trees))
    for tree in trees:
        for phase, seconds in _logged_phases(tree, out, repeat).items():
            rows.append({"variant": f"{tree.label}: CLI log, {phase}", "median": seconds})
    return rows


def _print(title: str, rows: list[dict[str, Any]], trees: list[Tree]) -> None:
    cols = [("variant", "command", ""), ("median", "wall [s]", "{:.3f}"), ("min", "min [s]", "{:.3f}"),
            ("cpu", "CPU [s]", "{:.3f}")]  # fmt: skip
    if len(trees) > 1:
        cols += [("base", f"baseline wall [s] ({trees[1].root})", "{:.3f}"), ("base_cpu", "baseline CPU [s]", "{:.3f}"),
                 ("ratio", "wall this / baseline", "{:.3f}"),
                 ("cpu_ratio", "CPU this / baseline", "{:.3f}")]  # fmt: skip
    print_table(title, rows, cols)


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--variant", action="append", default=[], metavar="NAME=ARGS")
    p.add_argument("--baseline", metavar="DIR", help="another checkout, run alternately with this one")
    p.add_argument("--bytecode", choices=("cached", "none"), default="cached",
                   help="children reuse bytecode (default) or compile every module on every run")
    p.add_argument("--phases", action="store_true", help="also time the interpreter start, imports and run phases")
    args = p.parse_args()
    repeat = args.repeat or (3 if args.quick else 7)
    info = machine_info()
    print_machine(info)
    print(f"bytecode: {args.bytecode}; repeats: {repeat} (alternating trees)")
    variants = {k: v for k, v in VARIANTS.items() if not args.quick or k in QUICK_VARIANTS}
    for v in args.variant:
        name, _, cmd = v.partition("=")
        variants[name] = cmd
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as out:
        env = _env(args.bytecode, f"{out}/pycache")
        trees = [Tree("this", ROOT, env)]
        if args.baseline:
            trees.append(Tree("baseline", Path(args.baseline).resolve(), env))
        rows = []
        for name, template in variants.items():
            args_of = {t.label: [str(t.script), *shlex.split(template.format(out=f"{out}/{t.label}"))]
                       for t in trees}  # one output folder per tree (a run refuses another program's files)
            timed = _time_alternating(trees, args_of, repeat, args.bytecode == "cached", out)
            rows.append(_rows(name, timed, trees))
        _print("end-to-end CLI wall time (fresh interpreter per run)", rows, trees)
        results["cli"] = {r["variant"]: {k: v for k, v in r.items() if k != "variant"} for r in rows}
        if args.phases:
            phase_rows = _phases(trees, repeat, args.bytecode == "cached", out)
            _print("what the CLI's time is made of (fresh interpreter per row; CLI log rows: one phase)",
                   phase_rows, trees)
            results["phases"] = {r["variant"]: {k: v for k, v in r.items() if k != "variant"} for r in phase_rows}
    finish(args, "bench_cli", info, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
