#!/usr/bin/env python3
"""Per-event cost and accuracy of the touchdown-impact integration: the impact integrator
(``hexapod_pin.contact.landing``, Radau IIA written for the law, compiled by numba in
``hexapod_pin.contact.landing_kernel``) against the solve_ivp path the pipeline used before, and
against other checkouts of the project on the same touchdowns.

    python benchmarks/bench_impact.py [--quick] [--save out.json] [--compare old.json] [--repeat N]
                                      [--baseline DIR ...] [--rounds R] [--cold N] [--compile]

Events: the touchdowns of Case I (staircase) and Case II (flat floor) at h = 0.05 s, three coupled
feet each (their locked-robot effective masses, touchdown speeds and static loads from
``pipeline.run``). In this process, timed per event, interleaved (new, old, new, old, ...), medians:

* ``new``: :func:`hexapod_pin.impact.resolve_landing` (integration until settled, peaks, widths,
  sub-grid forces): everything ``touchdown_impact`` does after the locked robot's CRBA;
* ``batch``: all the listed events of a scenario in one :func:`hexapod_pin.impact.resolve_landings`
  call (how ``pipeline.run`` integrates a run's landings), per event;
* ``old``: the solve_ivp path of 913acdb, kept here as it was (``solve_ivp(method="Radau")``, rtol 1e-8,
  ``max_step`` = horizon / 50, 5 ms, then the figures on its points).

Accuracy per foot against a tight reference (``solve_ivp`` Radau at rtol 1e-10,
``hexapod_pin.reference.landing_ivp``): impulse, peak force and duration, and each path's impulse
against the locked robot's momentum W^-1 v (issue 12 item 6).

``--baseline DIR`` (repeatable; e.g. ``/tmp/base913`` = ``git archive 913acdb``, or a worktree of the
numpy integrator, ``git worktree add /tmp/numpy_radau dbc2a1c``): the same touchdowns (the pipeline's
landing requests of this tree, saved to a file) timed in child processes with DIR's ``hexapod_pin`` and
with this tree's, alternating for ``--rounds`` rounds: ``touchdown_impact`` per event alone (the locked
robot's CRBA included, as the issue measured it), and a run's events together (``touchdown_impacts``;
a tree without it, 913acdb, integrates each event alone). Ratios this / DIR per round, medians; the
issue-equivalent per event is the ratio x 97 ms (the issue's ~100 ms per event, 0.58 s / 6) when DIR is
913acdb. The figures (peak, FWHM duration, impulse per foot) of each event alone are compared too.

``--cold N``: N fresh interpreters of this tree, each importing the impact layer, then numba, numba's
first dispatch (its registries, scipy.linalg), the kernel's first call from numba's cache and a second
call. ``--compile``: one more with an empty numba cache (``NUMBA_CACHE_DIR``): the one-off compile.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import ROOT, finish, machine_info, parser, print_machine, print_table, stats

OLD_HORIZON = 5e-3
SCENARIOS = ("staircase", "flat_floor")
ISSUE_MS_PER_EVENT = 97.0  # the issue: 0.58 s of impacts for 6 touchdown events (913acdb)

for _flag in ("--child-events", "--child-cold"):  # time another checkout: its hexapod_pin first on the path
    if _flag in sys.argv:
        while str(ROOT) in sys.path:
            sys.path.remove(str(ROOT))
        sys.path.insert(0, sys.argv[sys.argv.index(_flag) + 1])


def old_path(w: np.ndarray, v0: np.ndarray, static: np.ndarray, contact: Any) -> dict[str, np.ndarray]:
    """The pipeline's impact integration before the impact integrator, as it was (timed as the baseline)."""
    from scipy.integrate import solve_ivp

    from hexapod_pin.contact.normal import hunt_crossley

    k = v0.size

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[k:], w @ (static - hunt_crossley(y[:k], y[k:], contact).force)])

    def jac(_t: float, y: np.ndarray) -> np.ndarray:
        law = hunt_crossley(y[:k], y[k:], contact)
        out = np.zeros((2 * k, 2 * k))
        out[:k, k:] = np.eye(k)
        out[k:, :k] = -w * law.d_penetration[None, :]
        out[k:, k:] = -w * law.d_rate[None, :]
        return out

    atol = np.concatenate([np.full(k, 1e-6 * contact.penetration_depth), np.full(k, 1e-9)])
    sol = solve_ivp(rhs, (0.0, OLD_HORIZON), np.concatenate([np.zeros(k), v0]), method="Radau", rtol=1e-8,
                    atol=atol, jac=jac, max_step=OLD_HORIZON / 50)
    excess = np.maximum(hunt_crossley(sol.y[:k].T, sol.y[k:].T, contact).force - static, 0.0)
    peaks = excess.max(axis=0)
    durations = np.array([np.ptp(sol.t[excess[:, i] >= 0.5 * peaks[i]]) for i in range(k)])
    offsets = np.geomspace(OLD_HORIZON / 200.0, OLD_HORIZON, 24)
    forces = np.stack([np.interp(offsets, sol.t, excess[:, i]) for i in range(k)], axis=1)
    return {"peaks": peaks, "durations": durations, "impulses": np.trapezoid(excess, sol.t, axis=0),
            "forces": forces, "steps": np.array(sol.t.size - 1)}


def captured_landings(quick: bool) -> dict[str, list[Any]]:
    """Per scenario, the landing requests ``pipeline.run`` hands to ``touchdown_impacts`` (this tree)."""
    import hexapod_pin.pipeline as pipeline
    from hexapod_pin.scenario import load_scenario

    captured: dict[str, list[Any]] = {}
    original = pipeline.touchdown_impacts

    def spy(robot: Any, landings: Any, contact: Any) -> Any:
        captured.setdefault(current, []).extend(landings)
        return original(robot, landings, contact)

    pipeline.touchdown_impacts = spy  # type: ignore[assignment]
    try:
        for current in SCENARIOS[:1] if quick else SCENARIOS:
            pipeline.run(load_scenario(current))
    finally:
        pipeline.touchdown_impacts = original  # type: ignore[assignment]
    return {name: events[: 2 if quick else None] for name, events in captured.items()}


def save_landings(landings: dict[str, list[Any]], path: Path) -> None:
    arrays: dict[str, np.ndarray] = {}
    for name, events in landings.items():
        for i, e in enumerate(events):
            prefix = f"{name}/{i}/"
            arrays |= {prefix + "step": np.array(e.step), prefix + "legs": np.array(list(e.legs)), prefix + "q": e.q,
                       prefix + "velocities": e.velocities_in_world, prefix + "normals": e.normals_in_world,
                       prefix + "static": e.static_loads, prefix + "patch_maps": e.patch_maps,
                       prefix + "sub_grid_end": np.array(e.sub_grid_end), prefix + "time": np.array(e.time)}
    np.savez(path, **arrays)


# ---------------------------------------------------------------------- child: one tree on the saved touchdowns
def child_events(path: str, repeat: int) -> dict[str, Any]:
    """Time DIR's (``PYTHONPATH``) touchdown impacts on the saved touchdowns: per event alone, per scenario
    together; the figures of each event."""
    from hexapod_pin.model.robot import LeggedRobot
    from hexapod_pin.scenario import load_scenario

    data = np.load(path)
    out: dict[str, Any] = {"alone": {}, "together": {}, "figures": {}}
    fields = ("step", "legs", "q", "velocities", "normals", "static", "patch_maps", "sub_grid_end", "time")
    for name in sorted({key.split("/")[0] for key in data.files}):
        params = load_scenario(name).robot_params()
        robot = LeggedRobot.hexapod(params)
        n = len({key.split("/")[1] for key in data.files if key.startswith(name + "/")})
        events = [{field: data[f"{name}/{i}/{field}"] for field in fields} for i in range(n)]
        _together(robot, params.contact, events)  # warm-up (and the kernel's first call)
        for i, e in enumerate(events):
            window = _alone(robot, params.contact, e)
            times = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                _alone(robot, params.contact, e)
                times.append(time.perf_counter() - t0)
            out["alone"][f"{name} {i}"] = float(np.median(times))
            out["figures"][f"{name} {i}"] = {key: np.asarray(getattr(window, key)).tolist()
                                              for key in ("peak_forces", "durations", "impulses")}
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            _together(robot, params.contact, events)
            times.append((time.perf_counter() - t0) / len(events))
        out["together"][name] = float(np.median(times))
    return out


def _alone(robot: Any, contact: Any, e: dict[str, np.ndarray]) -> Any:
    import hexapod_pin.impact as impact

    return impact.touchdown_impact(robot, e["q"], int(e["step"]), [int(v) for v in e["legs"]], e["velocities"],
                                   e["normals"], e["static"], e["patch_maps"], contact)


def _together(robot: Any, contact: Any, events: list[dict[str, np.ndarray]]) -> list[Any]:
    """A run's events in one call (a tree without ``touchdown_impacts``: one after the other)."""
    import hexapod_pin.impact as impact

    if not hasattr(impact, "touchdown_impacts"):
        return [_alone(robot, contact, e) for e in events]
    requests = [impact.Landing(int(e["step"]), [int(v) for v in e["legs"]], e["q"], e["velocities"], e["normals"],
                               e["static"], e["patch_maps"], float(e["sub_grid_end"]), float(e["time"]))
                for e in events]
    return impact.touchdown_impacts(robot, requests, contact)


def child_cold() -> dict[str, float]:
    """One fresh interpreter: the impact layer's import, numba's, its first dispatch, the kernel's first call
    (cache load) and a second call [s]."""
    t0 = time.perf_counter()
    from hexapod_pin.impact import resolve_landing
    from hexapod_pin.params import load_robot_params

    contact = load_robot_params().contact
    w = np.linalg.inv(np.array([[0.57563, 0.03467, -0.1599], [0.03467, 1.96396, 1.33419],
                                [-0.1599, 1.33419, 1.74249]]))
    args = (w, np.full(3, 0.05), np.array([4.319, 33.305, 29.705]), contact)
    t1 = time.perf_counter()
    import numba
    from numba.core.registry import cpu_target

    t2 = time.perf_counter()
    cpu_target.target_context.refresh()  # what numba's first dispatch of any function loads
    t3 = time.perf_counter()
    resolve_landing(*args)
    t4 = time.perf_counter()
    resolve_landing(*args)
    t5 = time.perf_counter()
    assert numba.__version__
    return {"impact layer import": t1 - t0, "numba import": t2 - t1, "numba first dispatch": t3 - t2,
            "kernel first call (cache)": t4 - t3, "second call": t5 - t4, "total": t5 - t0}


def _child(directory: Path, flags: list[str], env: dict[str, str] | None = None) -> Any:
    """Run this script in a child process with DIR's hexapod_pin; its last stdout line as JSON."""
    env = dict(os.environ, PYTHONPATH=str(directory), **(env or {}))
    proc = subprocess.run([sys.executable, __file__, *flags], capture_output=True, text=True, env=env,
                          cwd=str(directory))
    if proc.returncode != 0:
        raise SystemExit(f"child run in {directory} failed: {proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------- this process
def in_process(quick: bool, repeat: int, timing: dict[str, Any]) -> None:
    """The tables of this tree in this process: new / old per event, accuracy, batch per event."""
    from hexapod_pin.impact import resolve_landing, resolve_landings
    from hexapod_pin.scenario import load_scenario

    cases = []
    for name, events in captured_landings(quick).items():
        contact = load_scenario(name).robot_params().contact
        from hexapod_pin.impact import _prepare
        from hexapod_pin.model.robot import LeggedRobot

        robot = LeggedRobot.hexapod(load_scenario(name).robot_params())
        for e in events:
            prepared = _prepare(robot, e)
            if prepared is not None:
                cases.append((f"{name} step {e.step} legs {[leg + 1 for leg in prepared.legs]}",
                              prepared.locked.inverse_mass, prepared.speeds, prepared.static, contact))
    rows, accuracy = [], []
    for label, w, v0, static, contact in cases:
        new_t, old_t = [], []
        for _ in range(repeat):
            t0 = time.perf_counter()
            new = resolve_landing(w, v0, static, contact)
            new_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            old = old_path(w, v0, static, contact)
            old_t.append(time.perf_counter() - t0)
        s_new, s_old = stats(new_t), stats(old_t)
        timing[f"{label}: new"], timing[f"{label}: old"] = s_new, s_old
        rows.append({"event": label, "new": s_new["median"] / 1e3, "old": s_old["median"] / 1e3,
                     "ratio": s_old["median"] / s_new["median"], "steps_new": len(new.landing.time) - 1,
                     "steps_old": int(old["steps"])})
        accuracy += _accuracy(label, w, v0, static, contact, new, old)
    print_table("per-event cost (median) [ms], same process, interleaved", rows,
                [("event", "event", ""), ("new", "new [ms]", "{:.3f}"), ("old", "old solve_ivp [ms]", "{:.1f}"),
                 ("ratio", "old / new", "{:.0f}"), ("steps_new", "steps new", "{:d}"),
                 ("steps_old", "steps old", "{:d}")])
    print_table("worst foot vs the rtol = 1e-10 reference, and impulse vs W^-1 v [%]", accuracy,
                [("event", "event", ""), ("path", "path", ""), ("peaks", "peak", "{:.3f}"),
                 ("durations", "duration", "{:.3f}"), ("impulses", "impulse", "{:.4f}"),
                 ("momentum", "impulse vs W^-1 v", "{:.2e}")])
    batch_rows = []
    for scenario in sorted({label.split()[0] for label, *_ in cases}):
        group = [c for c in cases if c[0].split()[0] == scenario]
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            resolve_landings([c[1] for c in group], [c[2] for c in group], [c[3] for c in group], group[0][4])
            times.append((time.perf_counter() - t0) / len(group))
        s_batch = stats(times)
        timing[f"{scenario}: batch per event"] = s_batch
        old_median = np.median([r["old"] for r, c in zip(rows, cases) if c[0].split()[0] == scenario])
        batch_rows.append({"scenario": scenario, "events": len(group), "batch": s_batch["median"] / 1e3,
                           "ratio": old_median / (s_batch["median"] / 1e3)})
    print_table("per event when a run's landings are integrated together (pipeline.run) [ms]", batch_rows,
                [("scenario", "scenario", ""), ("events", "events", "{:d}"), ("batch", "per event [ms]", "{:.3f}"),
                 ("ratio", "old / batch", "{:.0f}")])
    new_all, old_all = np.median([r["new"] for r in rows]), np.median([r["old"] for r in rows])
    print(f"\nmedian over events: new {new_all:.3f} ms, old {old_all:.1f} ms, old / new {old_all / new_all:.0f}")


def _accuracy(label: str, w: np.ndarray, v0: np.ndarray, static: np.ndarray, contact: Any, new: Any,
              old: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    from hexapod_pin.contact.normal import hunt_crossley
    from hexapod_pin.impact import settling_time
    from hexapod_pin.reference.landing_ivp import solve_landing_ivp

    ref_landing = solve_landing_ivp(w, v0, static, contact, settling_time(w, static, contact), rtol=1e-10)
    t = np.linspace(0.0, 3e-3, 30001)
    y = ref_landing.sol(t)  # type: ignore[operator]
    k = v0.size
    excess = hunt_crossley(y[:k].T, y[k : 2 * k].T, contact).force - static
    peaks = excess.max(axis=0)
    ref = {"peaks": peaks, "impulses": ref_landing.excess_impulse[-1],
           "durations": np.array([np.ptp(t[excess[:, i] >= 0.5 * peaks[i]]) for i in range(k)])}
    momentum = np.linalg.solve(w, v0)
    new_fig = {"peaks": new.figures.peak_forces, "durations": new.figures.durations,
               "impulses": new.landing.excess_impulse}
    return [{"event": label, "path": name, **{key: 100 * np.max(np.abs(fig[key] / ref[key] - 1)) for key in ref},
             "momentum": 100 * np.max(np.abs(fig["impulses"] / momentum - 1))}
            for name, fig in (("new", new_fig), ("old", old))]


# ---------------------------------------------------------------------- trees in child processes
def against_baselines(baselines: list[str], rounds: int, repeat: int, quick: bool, results: dict[str, Any]) -> None:
    """This tree and each baseline on the same touchdowns, alternating child processes."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "landings.npz"
        save_landings(captured_landings(quick), path)
        trees = [str(ROOT), *baselines]
        runs: dict[str, list[dict[str, Any]]] = {tree: [] for tree in trees}
        for _ in range(rounds):
            for tree in trees:
                runs[tree].append(_child(Path(tree), ["--child-events", tree, str(path), "--repeat", str(repeat)]))
    rows = []
    mine = runs[str(ROOT)]
    for tree in trees:
        alone = [np.median(list(r["alone"].values())) for r in runs[tree]]
        together = [np.median(list(r["together"].values())) for r in runs[tree]]
        ratio_alone = np.median([np.median(list(m["alone"].values())) / a for m, a in zip(mine, alone)])
        ratio_together = np.median([np.median(list(m["together"].values())) / a for m, a in zip(mine, together)])
        rows.append({"tree": tree, "alone": 1e3 * np.median(alone), "together": 1e3 * np.median(together),
                     "ratio_alone": ratio_alone, "ratio_together": ratio_together,
                     "issue_alone": ratio_alone * ISSUE_MS_PER_EVENT,
                     "issue_together": ratio_together * ISSUE_MS_PER_EVENT,
                     "figures": _figure_difference(mine[0]["figures"], runs[tree][0]["figures"])})
        results[tree] = {"alone": {"median": rows[-1]["alone"]}, "together": {"median": rows[-1]["together"]},
                         "this / tree, alone": {"median": ratio_alone},
                         "this / tree, together": {"median": ratio_together}}
    print_table(f"touchdown_impact per event [ms], child processes alternating, {rounds} rounds (medians over events)",
                rows, [("tree", "tree", ""), ("alone", "alone [ms]", "{:.3f}"), ("together", "together [ms]", "{:.3f}"),
                       ("ratio_alone", "this / tree, alone", "{:.4f}"),
                       ("ratio_together", "this / tree, together", "{:.4f}"),
                       ("issue_alone", "x 97 ms, alone", "{:.2f}"), ("issue_together", "x 97 ms, together", "{:.2f}"),
                       ("figures", "figures: largest relative difference to this tree", "{:.2e}")])
    print("(x 97 ms = the issue-equivalent per event when the tree is 913acdb, the issue's ~100 ms per event)")


def _figure_difference(mine: dict[str, Any], theirs: dict[str, Any]) -> float:
    worst = 0.0
    for event, figures in mine.items():
        for key, values in figures.items():
            a, b = np.asarray(values), np.asarray(theirs[event][key])
            worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))))
    return worst


def cold(n: int, compile_too: bool, results: dict[str, Any]) -> None:
    """Fresh interpreters of this tree (numba's cache as it is, then optionally an empty one)."""
    runs = [_child(ROOT, ["--child-cold", str(ROOT)]) for _ in range(n)]
    rows = [{"stage": key, "median": 1e3 * float(np.median([r[key] for r in runs])),
             "max": 1e3 * float(np.max([r[key] for r in runs]))} for key in runs[0]]
    if compile_too:
        with tempfile.TemporaryDirectory() as tmp:
            compiled = _child(ROOT, ["--child-cold", str(ROOT)], {"NUMBA_CACHE_DIR": tmp})
        rows.append({"stage": "kernel first call, empty cache (the one-off compile)",
                     "median": 1e3 * compiled["kernel first call (cache)"]})
    print_table(f"cold process, {n} fresh interpreters [ms]", rows,
                [("stage", "stage", ""), ("median", "median [ms]", "{:.0f}"), ("max", "max [ms]", "{:.0f}")])
    results.update({row["stage"]: {"median": row["median"]} for row in rows})


def main() -> None:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--baseline", action="append", default=[], metavar="DIR",
                   help="another checkout to time on the same touchdowns (child processes); repeatable")
    p.add_argument("--rounds", type=int, default=None, help="alternating rounds of the child processes")
    p.add_argument("--cold", type=int, default=None, metavar="N", help="fresh interpreters for the cold cost")
    p.add_argument("--compile", action="store_true", help="also one cold run with an empty numba cache")
    p.add_argument("--child-events", nargs=2, metavar=("DIR", "FILE"), help=argparse_suppress())
    p.add_argument("--child-cold", metavar="DIR", help=argparse_suppress())
    args = p.parse_args()
    repeat = args.repeat or (3 if args.quick else 7)
    if args.child_events:
        print(json.dumps(child_events(args.child_events[1], repeat)))
        return
    if args.child_cold:
        print(json.dumps(child_cold()))
        return
    info = machine_info()
    print_machine(info)
    results: dict[str, Any] = {"events": {}, "trees": {}, "cold": {}}
    in_process(args.quick, repeat, results["events"])
    if args.baseline:
        against_baselines(args.baseline, args.rounds or (1 if args.quick else 3), repeat, args.quick,
                          results["trees"])
    cold(args.cold if args.cold is not None else (1 if args.quick else 3), args.compile, results["cold"])
    finish(args, "bench_impact", info, results)


def argparse_suppress() -> str:
    import argparse

    return argparse.SUPPRESS


if __name__ == "__main__":
    main()
