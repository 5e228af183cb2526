"""Command-line entry point: ``python scripts/run_gait.py`` / ``hexapod-run-gait``.

Runs a scenario end to end (plan -> dynamics -> QP -> results) and writes one output folder::

    out/<scenario>/
        results.npz, results.csv     the Results (npz: everything + metadata; csv: one row per sample)
        results_units.csv            unit and meaning of each results.csv column
        scenario.toml                the scenario actually run (overrides applied): --scenario it to repeat
        summary.md, summary.json     the summary table printed at the end
        replay.html                  self-contained meshcat replay (unless --no-html)
        plots/*.png, plots/*.svg     Figs. 4-6, joint power, energy, friction utilisation (unless --no-plots)
        .hexapod_pin_run.json        the record of the files this run wrote (and their hashes)

Output safety (:mod:`hexapod_pin.output_folder`): everything is written into a hidden staging
folder beside the target and moved into place only after the run and every file succeeded; a
run replaces or removes only the files an earlier run recorded (unchanged), never anything else;
``--out ""`` and scenario names that would escape ``./out`` are refused; a second run into a
folder another run is writing is refused (a lock beside it). SIGINT, SIGTERM and SIGHUP end the
run with no staging folder and no child process left, the previous output byte-identical
(:mod:`hexapod_pin.lifecycle`). Before the run :mod:`hexapod_pin.preflight` prints an estimate
(steps, memory, output size) and refuses one above its bounds unless ``--force``.

Errors a user can cause (bad scenario, field values, paths, files, an infeasible QP) print one
line ``error: <field or file>: ...`` on stderr and exit with status 2; a signal exits with
128 + its number. Progress goes to stdout (the step loop's bar to stderr, on a terminal); the
last line says what to open.

``--plot-only DIR`` re-draws ``DIR/plots`` from ``DIR/results.npz`` alone; ``--replay-only DIR``
rebuilds the plan from ``DIR/scenario.toml`` and re-writes ``DIR/replay.html`` (with ``--replay``
it serves it live instead, on localhost).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from hexapod_pin.errors import HexapodError, ParameterError
from hexapod_pin.lifecycle import Terminated, terminating_signals_raise
from hexapod_pin.output_folder import FolderLock, check_out_dir, check_owned, default_out, parse_out, staged

if TYPE_CHECKING:  # pragma: no cover - the heavy modules are imported when a command needs them
    from hexapod_pin.model.robot import LeggedRobot
    from hexapod_pin.pipeline import RunOutput
    from hexapod_pin.scenario import Scenario
    from hexapod_pin.viz import Visualizer

_LOG = logging.getLogger(__name__)

DEFAULT_SCENARIO = "staircase"
#: Files of an output folder this command writes (an earlier run's are replaced on a re-run).
OUTPUT_FILES = ("results.npz", "results.csv", "results_units.csv", "scenario.toml",
                "summary.md", "summary.json", "replay.html")
PLOTS_DIR = "plots"

_GAIT_KINDS = ("tripod", "ripple", "wave", "custom", "trot", "walk")
_TERRAIN_KINDS = ("flat", "slope", "banking", "staircase", "undulating", "heightmap")


# ---------------------------------------------------------------------- arguments
class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors on one line (``error: ... (see --help)``), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {' '.join(message.split())} (see {self.prog} --help)\n")


def _parser_outputs(p: argparse.ArgumentParser) -> None:
    w = p.add_argument_group("outputs")
    w.add_argument("--out", "-o", metavar="DIR", help="output folder (default: ./out/<scenario name>)")
    w.add_argument("--html", action=argparse.BooleanOptionalAction, default=True,
                   help="write the self-contained replay.html (default: on; --no-html to skip)")
    w.add_argument("--no-plots", dest="plots", action="store_false", help="do not draw the figures")
    w.add_argument("--replay", action="store_true",
                   help="after the run, serve a live meshcat replay on localhost, print its URL and wait for "
                        "Ctrl-C")
    w.add_argument("--plot-only", type=Path, metavar="DIR",
                   help="re-draw DIR/plots from DIR/results.npz (no run) and exit")
    w.add_argument("--replay-only", type=Path, metavar="DIR",
                   help="re-write DIR/replay.html from DIR/results.npz and DIR/scenario.toml (no run); "
                        "with --replay serve it live instead")
    w.add_argument("--force", action="store_true",
                   help="run even when the pre-run estimate exceeds the memory / output-size bounds")
    w.add_argument("--quiet", "-q", action="store_true", help="no progress, no summary table")
    w.add_argument("--verbose", "-v", action="store_true", help="log the library's progress messages")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (also documents every option)."""
    p = _Parser(
        prog="run_gait",
        description="Optimal feet forces and joint torques of a legged robot walking a scenario "
                    "(default: the paper's Case I, the hexapod with payload climbing a staircase). "
                    "Writes results, scenario, summary, plots and an HTML replay into one folder.",
        epilog="Output folder: results.npz, results.csv (+ results_units.csv), scenario.toml (repeat the run "
               "with --scenario OUT/scenario.toml), summary.md/.json, replay.html, plots/*.png|svg.",
    )
    p.add_argument("--scenario", "-s", default=None, metavar="NAME|FILE",
                   help=f"a built-in scenario name (see --list) or a scenario TOML file (default: {DEFAULT_SCENARIO})")
    p.add_argument("--list", action="store_true", help="list the built-in scenarios and exit")
    o = p.add_argument_group("scenario overrides (validated like the file's fields)")
    o.add_argument("--gait", choices=_GAIT_KINDS, metavar="KIND",
                   help="gait kind: " + ", ".join(_GAIT_KINDS) + " (its default duty factor; custom only for a "
                        "scenario whose file defines the custom gait)")
    o.add_argument("--duty-factor", type=float, metavar="BETA",
                   help="gait duty factor (fraction of a cycle in support)")
    o.add_argument("--terrain", choices=_TERRAIN_KINDS, metavar="KIND",
                   help="terrain kind: " + ", ".join(_TERRAIN_KINDS)
                        + " (default parameters of that kind; the initial trunk pose is then derived)")
    o.add_argument("--time-step", "--dt", type=float, metavar="H", help="time step h [s]")
    o.add_argument("--cycles", type=int, metavar="N", help="number of gait cycles")
    o.add_argument("--payload", action=argparse.BooleanOptionalAction, default=None,
                   help="with or without the payload body (the hexapod only)")
    o.add_argument("--torque-limit", type=float, metavar="NM", help="joint torque limit |tau| [N m]")
    o.add_argument("--relax", action="store_true",
                   help="solve a relaxed QP (slack on the constraints) instead of failing where no force "
                        "distribution exists; relaxed samples are counted in the summary")
    _parser_outputs(p)
    return p


_RUN_OPTIONS = ("scenario", "gait", "duty_factor", "terrain", "time_step", "cycles", "payload", "torque_limit",
                "out", "force")


def check_args(args: argparse.Namespace) -> None:
    """Options that conflict or would do nothing are refused (ParameterError naming them)."""
    if args.quiet and args.verbose:
        raise ParameterError("--quiet", "--verbose", "one of --quiet and --verbose, not both")
    modes = [name for name, on in (("--list", args.list), ("--plot-only", args.plot_only is not None),
                                   ("--replay-only", args.replay_only is not None)) if on]
    if len(modes) > 1:
        raise ParameterError(modes[0], " ".join(modes), "one of --list, --plot-only, --replay-only")
    if not modes:
        return
    ignored = [f"--{name.replace('_', '-')}" for name in _RUN_OPTIONS if getattr(args, name) not in (None, False)]
    ignored += ["--relax"] if args.relax else []
    ignored += ["--no-plots"] if not args.plots else []
    ignored += ["--no-html"] if not args.html else []
    ignored += ["--replay"] if args.replay and modes[0] != "--replay-only" else []
    if ignored:
        raise ParameterError(modes[0], " ".join(ignored), f"no run options with {modes[0]} (they would do nothing)")


def _gait_override(data: dict[str, Any], args: argparse.Namespace) -> bool:  # data: to_mapping (TOML values)
    gait = dict(data.get("gait", {}))
    changed = False
    if args.gait is not None and args.gait != gait.get("kind", "tripod"):
        if args.gait == "custom":
            raise ParameterError("--gait", "custom", "a kind with a built-in phase pattern (tripod, ripple, wave, "
                                 "trot, walk): a custom gait needs gait.phase_offsets and gait.duty_factor in the "
                                 "scenario file's [gait] table")
        gait = {"kind": args.gait, **({"n_legs": gait["n_legs"]} if "n_legs" in gait else {})}
        changed = True
    if args.duty_factor is not None:
        gait["duty_factor"] = args.duty_factor
        changed = True
    if changed:
        data["gait"] = gait
    return changed


def apply_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command-line overrides, rebuilt through ``scenario_from_mapping``
    (so every field is validated as in a file); unchanged when no override is given."""
    from hexapod_pin.scenario import scenario_from_mapping

    data = scenario.to_mapping()
    changed = _gait_override(data, args)
    if args.terrain is not None and args.terrain != data.get("terrain", {}).get("kind", "flat"):
        terrain = data.get("terrain", {})
        data["terrain"] = {"kind": args.terrain, **({"height": terrain["height"]} if "height" in terrain else {})}
        initial = dict(data.get("initial", {}))
        for key in ("trunk_position", "trunk_bryant_deg"):  # tied to the old terrain
            initial.pop(key, None)
        data["initial"] = initial
        changed = True
    if args.payload is not None and not scenario.robot.traits.from_parameters:
        raise ParameterError("--payload", args.payload, f"no --payload for robot kind {scenario.robot.kind!r} "
                                                        "(only the hexapod carries the payload body)")
    for attr, key in (("time_step", "time_step"), ("cycles", "n_cycles"), ("payload", "with_payload"),
                      ("torque_limit", "torque_limit")):
        value = getattr(args, attr)
        if value is not None:
            data[key] = value
            changed = True
    if args.relax:
        data["qp"] = {**data.get("qp", {}), "relax": True}
        changed = True
    return scenario_from_mapping(data) if changed else scenario


# ---------------------------------------------------------------------- progress
class Progress:
    """Phase lines on stdout ("drawing 6 figures ... 1.2 s"), silent when quiet."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet

    def say(self, text: str) -> None:
        if not self.quiet:
            print(text, flush=True)

    @contextlib.contextmanager
    def phase(self, text: str) -> Iterator[None]:
        t0 = time.perf_counter()
        self.say(f"{text} ...")
        yield
        self.say(f"  done in {time.perf_counter() - t0:.1f} s")


def _figure_names() -> list[str]:
    from hexapod_pin import plots

    return [f"{PLOTS_DIR}/{stem}.{fmt}" for stem in plots.FIGURES for fmt in plots.FORMATS]


def write_outputs(output: RunOutput, folder: Path, *, plots: bool = True, html: bool = True,
                  progress: Progress | None = None) -> dict[str, float]:
    """Write a :class:`~hexapod_pin.pipeline.RunOutput` into ``folder`` (an existing, empty staging
    folder); return the wall time [s] of each part. The figures render in child processes while
    this one writes the results and the HTML replay; on any error or signal they are stopped."""
    import tomli_w

    from hexapod_pin import plots as plots_mod
    from hexapod_pin.io import atomic_write_text
    from hexapod_pin.summary import summarize, write_summary

    progress = progress or Progress(True)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    job = None
    try:
        if plots:
            stems = plots_mod.figure_stems(output.results)
            progress.say(f"drawing {len(stems)} figures in the background ...")
            job = plots_mod.plot_all_async(output.results, folder / PLOTS_DIR)
        with progress.phase(f"writing results ({output.results.n_steps} rows), scenario and summary"):
            output.results.save(folder)
            atomic_write_text(folder / "scenario.toml", tomli_w.dumps(output.scenario.to_mapping()))
            write_summary(summarize(output.results), folder)
        times["results"] = time.perf_counter() - t0
        if html:
            from hexapod_pin import viz

            t1 = time.perf_counter()
            with progress.phase("writing replay.html"):
                viz.write_html(folder / "replay.html", output.robot, output.plan, output.results, output.terrain)
            times["html"] = time.perf_counter() - t1
        if job is not None:
            with progress.phase("waiting for the figures"):
                job.result()
            times["plots"] = time.perf_counter() - t0
    finally:
        if job is not None:
            job.close()
    return times


# ---------------------------------------------------------------------- commands
def _list() -> int:
    from hexapod_pin.scenario import builtin_scenarios, load_scenario

    for name in builtin_scenarios():
        try:
            desc = load_scenario(name).description
        except HexapodError as exc:  # a broken built-in file: still list it
            desc = f"(invalid: {exc})"
        print(f"{name:14s} {desc}")
    return 0


def _wait_live(vis: Visualizer) -> None:
    from hexapod_pin import viz

    try:
        with terminating_signals_raise():  # before the message: a signal right after it ends the replay
            print("meshcat replay running on localhost; press Ctrl-C to stop", flush=True)
            while True:
                time.sleep(0.5)
    except KeyboardInterrupt:  # Ctrl-C (or SIGTERM/SIGHUP) ends the replay normally
        pass
    finally:
        viz.close_live(vis)


def _existing_run_folder(folder: Path, what: str) -> Path:
    folder = check_out_dir(folder)
    if not (folder / "results.npz").is_file():
        raise ParameterError(what, str(folder), "a run's output folder (with results.npz)")
    return folder


def _plot_only(folder: Path, progress: Progress) -> int:
    from hexapod_pin import plots
    from hexapod_pin.results import Results

    folder = _existing_run_folder(folder, "--plot-only")
    results = Results.load(folder)
    with FolderLock(folder):
        check_owned(folder, _figure_names())
        with staged(folder, (f"{PLOTS_DIR}/",)) as tmp, progress.phase("drawing the figures"):
            paths = plots.plot_all(results, tmp / PLOTS_DIR, jobs=max(1, min(2, os.cpu_count() or 1)))
    progress.say(f"wrote {len(paths)} figures; open {folder / PLOTS_DIR}/")
    return 0


def _replay_only(folder: Path, live: bool, progress: Progress) -> int:
    from hexapod_pin import viz
    from hexapod_pin.plan import build_plan
    from hexapod_pin.results import Results
    from hexapod_pin.terrain import make_terrain

    folder = _existing_run_folder(folder, "--replay-only")
    results = Results.load(folder)
    scenario = _load_scenario_file(str(folder / "scenario.toml"))
    with progress.phase("rebuilding the motion plan"):
        robot = _robot_for(scenario)
        plan = build_plan(scenario, robot)
        terrain = make_terrain(scenario.terrain)
    if live:
        _wait_live(viz.replay_live(robot, plan, results, terrain))
        return 0
    with FolderLock(folder):
        check_owned(folder, ["replay.html"])
        with staged(folder, ("replay.html",)) as tmp, progress.phase("writing replay.html"):
            viz.write_html(tmp / "replay.html", robot, plan, results, terrain)
    progress.say(f"open {folder / 'replay.html'} in a browser")
    return 0


def _load_scenario_file(name_or_path: str) -> Scenario:
    """``load_scenario``; an error in a scenario file the user named is prefixed with that file."""
    from hexapod_pin.scenario import load_scenario

    try:
        return load_scenario(name_or_path)
    except ParameterError as exc:
        path = Path(name_or_path)
        if exc.field == "file" or not path.is_file():
            raise
        raise ParameterError(f"{path}: {exc.field}", exc.value, exc.expected) from None


def _prepare(args: argparse.Namespace, progress: Progress) -> tuple[Scenario, Path, LeggedRobot]:
    """The scenario (overrides applied), its output folder and robot; the pre-run estimate and checks."""
    from hexapod_pin import preflight

    if args.scenario is not None and not args.scenario.strip():
        raise ParameterError("--scenario", args.scenario, "a built-in scenario name (see --list) or a TOML file")
    scenario = apply_overrides(_load_scenario_file(args.scenario or DEFAULT_SCENARIO), args)
    out = check_out_dir(parse_out(args.out) if args.out is not None else default_out(scenario.name))
    if scenario.qp.weight != "identity":  # the only weight a file can name; others come from Python
        raise ParameterError("qp.weight", scenario.qp.weight, '"identity" (other weight matrices: from Python, '
                                                              "pipeline.RunOptions(weight=W))")
    preflight.check_terrain_extent(scenario)
    est = preflight.estimate(scenario, plots=args.plots)
    preflight.check_budget(est, force=args.force)
    progress.say(f"{scenario.name}: {est.describe()} -> {out}")
    return scenario, out, _robot_for(scenario)


def _robot_for(scenario: Scenario) -> LeggedRobot:
    """The scenario's robot, loaded (and its files validated) before anything is planned."""
    from hexapod_pin.robot_factory import robot_for

    return robot_for(scenario)


def _run(args: argparse.Namespace, progress: Progress) -> int:
    from hexapod_pin.output_folder import read_manifest
    from hexapod_pin.pipeline import RunOptions, run
    from hexapod_pin.summary import format_text, summarize

    t0 = time.perf_counter()
    scenario, out, robot = _prepare(args, progress)
    t_prepare = time.perf_counter() - t0
    with FolderLock(out):
        check_owned(out, [*OUTPUT_FILES, *_figure_names()])
        if read_manifest(out):
            progress.say(f"replacing the earlier run's files in {out} (other files there are kept)")
        with progress.phase("planning the motion and solving the force distribution"):
            output = run(scenario, robot=robot, options=RunOptions(relax=True if args.relax else None),
                         progress=not args.quiet and sys.stderr.isatty())
        t_run = time.perf_counter() - t0
        info = {"scenario": scenario.name, "source": str(args.scenario or DEFAULT_SCENARIO)}
        with staged(out, (*OUTPUT_FILES, f"{PLOTS_DIR}/"), info=info) as folder:
            times = write_outputs(output, folder, plots=args.plots, html=args.html, progress=progress)
            t_written = time.perf_counter()
        times["commit"] = time.perf_counter() - t_written
    total = time.perf_counter() - t0
    _LOG.info("timings: prepare %.3f s, run %.3f s, %s, total %.3f s", t_prepare, t_run - t_prepare,
              ", ".join(f"{k} {v:.3f} s" for k, v in times.items()), total)
    if not args.quiet:
        print(format_text(summarize(output.results)))
        print(f"\nwrote {out} in {total:.2f} s (run {t_run:.2f} s)")
    if args.replay:
        from hexapod_pin import viz

        _wait_live(viz.replay_live(output.robot, output.plan, output.results, output.terrain))
    progress.say(_what_to_open(out, plots=args.plots, html=args.html))
    return 0


def _what_to_open(out: Path, *, plots: bool, html: bool) -> str:
    parts = [f"{out / 'summary.md'} (the numbers)"]
    if html:
        parts.append(f"{out / 'replay.html'} (3-D replay, in a browser)")
    if plots:
        parts.append(f"{out / PLOTS_DIR}/ (the figures)")
    return "open " + ", ".join(parts)


def _dispatch(args: argparse.Namespace) -> int:
    progress = Progress(args.quiet)
    if args.list:
        return _list()
    if args.plot_only is not None:
        return _plot_only(args.plot_only, progress)
    if args.replay_only is not None:
        return _replay_only(args.replay_only, args.replay, progress)
    return _run(args, progress)


def _error(message: str) -> int:
    print(f"error: {' '.join(message.split())}", file=sys.stderr)  # one line
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``), run, return the exit status (0; 2 on an error;
    128 + n on signal n)."""
    args = build_parser().parse_args(None if argv is None else list(argv))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        with terminating_signals_raise():
            check_args(args)
            return _dispatch(args)
    except HexapodError as exc:
        return _error(str(exc))
    except BrokenPipeError:  # `run_gait --list | head -1`: the reader is gone, nothing to report
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # a file the user named cannot be read or written
        where = exc.filename if exc.filename is not None else "file"
        return _error(f"{where}: {exc.strerror or exc}")
    except Terminated as exc:
        _error(f"{exc}; nothing was written (an earlier output folder is unchanged)")
        return exc.exit_status
    except KeyboardInterrupt:
        _error("interrupted; nothing was written (an earlier output folder is unchanged)")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
