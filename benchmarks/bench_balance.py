"""The balance planner's cost as a fraction of ``pipeline.run`` (issue 13; target <= 20 %).

Case I (the built-in staircase) at h = 1 ms with ``motion.trunk_planner = "balance"``: the time
spent in the planner (the registered ``"balance"`` trunk planner, wrapped by a timer) over the
whole ``pipeline.run`` of the same call, with the built-in stance and with the paper's exact initial
stance (the planner has to move the trunk there), and ``pipeline.run`` with the cubic trunk in the
same process as the baseline. Each case twice: with the scenario's foot contact (the default row,
the one that counts) and with ``footholds.pad_contact = "centre"`` -- a proxy for a run whose plan
is fast (the pad-rim contact plan costs seconds at 1 ms; with a faster plan the planner's share of
the run grows toward the proxy's).

``--before REV`` (default ``ee08a59``, main before this session's planner work) also times the
planner of the git revision REV in this process: its four modules (``motion/trunk_balance.py``,
``balance_cone.py``, ``balance_qp.py``, ``balance_wholebody.py``) are loaded from ``git show`` under
another package name, everything else is this tree's. Its fraction rows run ``pipeline.run`` with
that planner registered; a second table times both planners alternately on the same trunk-stage
inputs (Case I paper / built-in stance at h, solo12 trot at 40 ms) and reports the largest trunk
position difference between them. ``--before none`` skips it.

Run: ``python benchmarks/bench_balance.py [--quick] [--repeat N] [--before REV] [--save OUT.json]``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
import types
from collections.abc import Callable
from typing import Any

import numpy as np
from _common import ROOT, parser

from hexapod_pin.motion import trunk_balance
from hexapod_pin.motion.trunk import TRUNK_PLANNERS
from hexapod_pin.pipeline import run
from hexapod_pin.plan import build_plan
from hexapod_pin.robot_factory import robot_for
from hexapod_pin.scenario import load_scenario, scenario_from_mapping

_MODULES = ("balance_cone", "balance_qp", "balance_wholebody", "trunk_balance")


def _case_one(h: float, planner: str, paper_stance: bool, centre: bool) -> dict[str, Any]:
    mapping = load_scenario("staircase").to_mapping()
    mapping["time_step"] = h
    mapping["motion"]["trunk_planner"] = planner
    if paper_stance:
        mapping["footholds"].pop("stance_deg")
    if centre:
        mapping["footholds"]["pad_contact"] = "centre"
    return mapping


def _solo12_trot() -> dict[str, Any]:
    return {"name": "solo12_trot", "time_step": 0.04, "n_cycles": 1, "robot": {"kind": "zoo", "name": "solo12"},
            "gait": {"kind": "trot", "n_legs": 4}, "motion": {"speed": 0.05, "stroke": 0.05}, "swing": {"height": 0.03}}


def _load_before(rev: str) -> types.ModuleType:
    """The planner modules of git revision ``rev`` as the package ``_balance_before`` (this tree's rest)."""
    package = "_balance_before"
    saved = TRUNK_PLANNERS["balance"]
    sys.modules[package] = types.ModuleType(package)
    try:
        for name in _MODULES:
            source = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:hexapod_pin/motion/{name}.py"],
                                    capture_output=True, text=True, check=True).stdout
            for other in _MODULES:
                source = source.replace(f"hexapod_pin.motion.{other}", f"{package}.{other}")
            module = types.ModuleType(f"{package}.{name}")
            module.__file__ = f"<{rev}:{name}.py>"
            sys.modules[module.__name__] = module
            exec(compile(source, module.__file__, "exec"), module.__dict__)  # noqa: S102 - a git revision's own code
    finally:
        TRUNK_PLANNERS["balance"] = saved  # its import registered the old planner as "balance"
    return sys.modules[f"{package}.trunk_balance"]


def _timed(planner: Callable[..., Any], spent: list[float]) -> Callable[..., Any]:
    def timed(context: Any) -> Any:
        start = time.perf_counter()
        try:
            return planner(context)
        finally:
            spent.append(time.perf_counter() - start)

    return timed


def _fraction_rows(h: float, repeat: int, planners: dict[str, Callable[..., Any]]) -> list[dict[str, Any]]:
    rows = []
    original = TRUNK_PLANNERS["balance"]
    try:
        for centre in (False, True):
            contact = "centre (fast-plan proxy)" if centre else "default"
            cases = [("Case I, cubic (baseline)", "cubic", False, "-")]
            for tag in planners:
                cases += [("Case I, balance", "balance", False, tag),
                          ("Case I paper stance, balance", "balance", True, tag)]
            for label, planner, paper, tag in cases:
                spent: list[float] = []
                if planner == "balance":
                    TRUNK_PLANNERS["balance"] = _timed(planners[tag], spent)
                scenario = scenario_from_mapping(_case_one(h, planner, paper, centre))
                totals = []
                for _ in range(repeat):
                    start = time.perf_counter()
                    run(scenario)
                    totals.append(time.perf_counter() - start)
                rows.append({"contact": contact, "label": label, "planner": tag, "run_s": min(totals),
                             "planner_s": min(spent) if spent else 0.0})
    finally:
        TRUNK_PLANNERS["balance"] = original
    return rows


def _capture(mapping: dict[str, Any]) -> Any:
    """The trunk-stage context the balance planner gets for ``mapping`` (one plan build)."""
    got: dict[str, Any] = {}
    original = TRUNK_PLANNERS["balance"]

    def keep(context: Any) -> Any:
        got["context"] = context
        return original(context)

    TRUNK_PLANNERS["balance"] = keep
    try:
        scenario = scenario_from_mapping(mapping)
        build_plan(scenario, robot_for(scenario))
    finally:
        TRUNK_PLANNERS["balance"] = original
    return got["context"]


def _planner_rows(h: float, repeat: int, before: types.ModuleType) -> list[dict[str, Any]]:
    """Old and new planner alternately on the same inputs: best times and the largest trunk difference."""
    cases = {f"Case I paper stance, h = {h * 1e3:g} ms": _case_one(h, "balance", True, False),
             f"Case I built-in stance, h = {h * 1e3:g} ms": _case_one(h, "balance", False, False),
             "solo12 trot, h = 40 ms": _solo12_trot()}
    rows = []
    for label, mapping in cases.items():
        context = _capture(mapping)
        times: dict[str, list[float]] = {"before": [], "after": []}
        trunks = {}
        for _ in range(repeat):
            for tag, planner in (("before", before.balance_trunk), ("after", trunk_balance.balance_trunk)):
                start = time.perf_counter()
                trunks[tag] = planner(context).state
                times[tag].append(time.perf_counter() - start)
        diff = float(np.max(np.abs(trunks["after"].position - trunks["before"].position)))
        rows.append({"case": label, "before_s": min(times["before"]), "after_s": min(times["after"]),
                     "max_position_difference_m": diff})
    return rows


def main() -> None:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--before", default="ee08a59", help="git revision whose planner to time too ('none': skip)")
    args = p.parse_args()
    h = 0.01 if args.quick else 0.001
    repeat = args.repeat or 1
    before = None if args.before == "none" else _load_before(args.before)
    planners: dict[str, Callable[..., Any]] = {"this tree": TRUNK_PLANNERS["balance"]}
    if before is not None:
        planners[args.before] = before.balance_trunk
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; "
          f"OPENBLAS_NUM_THREADS = {os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    rows = _fraction_rows(h, repeat, planners)
    print(f"\nCase I at h = {h * 1e3:g} ms (best of {repeat}); planner / run is the figure issue 13 targets (<= 20 %)")
    print(f"{'foot contact':26s} {'run':30s} {'planner':>10s} {'pipeline.run [s]':>17s} {'planner [s]':>12s} "
          f"{'planner / run':>14s}")
    for r in rows:
        print(f"{r['contact']:26s} {r['label']:30s} {r['planner']:>10s} {r['run_s']:17.3f} {r['planner_s']:12.3f} "
              f"{r['planner_s'] / r['run_s']:14.1%}")
    planner_rows = [] if before is None else _planner_rows(h, repeat, before)
    if planner_rows:
        print(f"\nplanner alone, {args.before} (before) and this tree (after), alternating in this process "
              f"(best of {repeat})")
        print(f"{'case':36s} {'before [s]':>11s} {'after [s]':>10s} {'after / before':>15s} {'max |dp| [m]':>13s}")
        for r in planner_rows:
            print(f"{r['case']:36s} {r['before_s']:11.3f} {r['after_s']:10.3f} {r['after_s'] / r['before_s']:15.3f} "
                  f"{r['max_position_difference_m']:13.2e}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    if args.save:
        import json

        with open(args.save, "w") as stream:
            json.dump({"h": h, "repeat": repeat, "load": load, "before": args.before, "rows": rows,
                       "planner_rows": planner_rows}, stream, indent=2)


if __name__ == "__main__":
    main()
