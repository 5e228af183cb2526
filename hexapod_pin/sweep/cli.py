"""``hexapod-sweep`` / ``scripts/sweep.py``: run, resume and plot parameter sweeps.

::

    hexapod-sweep run SPEC [--out DIR] [--workers N | --scheduler ADDRESS]   # SPEC: file or example name
    hexapod-sweep plot DIR                                                  # (re)draw the figures
    hexapod-sweep examples                                                  # list the built-in specs
    hexapod-sweep figures [--figures docs/figures]                          # the README's example study

Without ``--scheduler`` a ``dask.distributed.LocalCluster`` with one worker per CPU core runs the
points (``--workers 0``: in this process, no Dask). Re-running the same command resumes.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from hexapod_pin.errors import HexapodError, ParameterError
from hexapod_pin.sweep.spec import SweepSpec, load_spec

#: The built-in example study of the README (section "Design studies").
EXAMPLE_STUDY = ("payload_stairs", "payload_slope", "cot_speed")


def examples_dir() -> Path:
    """Directory of the built-in example specs."""
    return Path(str(resources.files("hexapod_pin.sweep") / "examples"))


def example_names() -> list[str]:
    """Names of the built-in example specs, sorted."""
    return sorted(p.stem for p in examples_dir().glob("*.toml"))


def find_spec(name_or_path: str) -> SweepSpec:
    """A spec file by path, or a built-in example by name."""
    path = Path(name_or_path)
    if path.suffix.lower() != ".toml" and not path.exists():
        if name_or_path not in example_names():
            raise ParameterError("spec", name_or_path,
                                 "a sweep spec file or a built-in example (" + ", ".join(example_names()) + ")")
        path = examples_dir() / f"{name_or_path}.toml"
    return load_spec(path)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hexapod-sweep", description=__doc__.split("\n\n")[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details (INFO)")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run or resume a sweep")
    run.add_argument("spec", help="sweep spec file (TOML) or built-in example name")
    run.add_argument("--out", type=Path, help="dataset directory (default: sweeps/<spec name>)")
    _cluster_options(run)
    run.add_argument("--no-plots", action="store_true", help="do not draw the figures at the end")
    run.add_argument("--keep-errors", action="store_true", help="do not retry points recorded as errors")
    plot = sub.add_parser("plot", help="draw the figures of a dataset into DIR/plots")
    plot.add_argument("dataset", type=Path)
    sub.add_parser("examples", help="list the built-in example specs")
    figures = sub.add_parser("figures", help="run the built-in example study and copy its figures")
    figures.add_argument("--out", type=Path, default=Path("sweeps/example_study"), help="dataset directory")
    figures.add_argument("--figures", type=Path, default=Path("docs/figures"), help="where the PNGs go")
    _cluster_options(figures)
    return parser


def _cluster_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster workers (default: one per CPU core; 0: run in this process)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler (tcp://host:8786)")
    parser.add_argument("--chunk", type=int, default=None,
                        help="points per Dask task (default: ~0.5 s of work each, sized as points finish)")
    parser.add_argument("--shared-dir", action="store_true", default=None,
                        help="the --scheduler's workers see the dataset directory at the same path: they write "
                             "their chunks (a LocalCluster's always do)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _run(args: argparse.Namespace) -> int:
    from hexapod_pin.sweep.runner import run_sweep

    spec = find_spec(args.spec)
    out = args.out if args.out is not None else Path("sweeps") / spec.name
    report = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
                       plots=not args.no_plots, retry_errors=not args.keep_errors, chunk=args.chunk,
                       shared_dir=args.shared_dir)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(report.statuses.items()))
    print(f"{spec.name}: {report.points} points ({counts}); {report.computed} computed, {report.reused} reused, "
          f"{report.elapsed:.1f} s -> {out}")
    for path in [p for p in (report.boundary,) if p] + report.plots:
        print(f"  {path}")
    return 0


def _figures(args: argparse.Namespace) -> int:
    from hexapod_pin.sweep.runner import run_sweep

    args.figures.mkdir(parents=True, exist_ok=True)
    for name in EXAMPLE_STUDY:
        report = run_sweep(find_spec(name), args.out, workers=args.workers, scheduler=args.scheduler,
                           progress=not args.quiet, chunk=args.chunk, shared_dir=args.shared_dir)
        for path in report.plots:
            target = args.figures / f"sweep_{path.name}"
            shutil.copyfile(path, target)
            print(f"{name}: {report.points} points, {report.computed} computed, {report.elapsed:.1f} s -> {target}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run, return the exit status (0, 2 on an error)."""
    args = build_parser().parse_args(None if argv is None else list(argv))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if not args.verbose:  # the embedded cluster's scheduler logs every worker at INFO
        logging.getLogger("distributed").setLevel(logging.WARNING)
    try:
        if args.command == "examples":
            for name in example_names():
                print(f"{name}: {find_spec(name).description}")
            return 0
        if args.command == "plot":
            from hexapod_pin.sweep.plots import plot_dataset

            for path in plot_dataset(args.dataset):
                print(path)
            return 0
        if args.command == "figures":
            return _figures(args)
        return _run(args)
    except HexapodError as exc:
        notes = " ".join(getattr(exc, "__notes__", []))
        print(f"error: {' '.join(str(exc).split())}" + (f" ({notes})" if notes else ""), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted (re-run the same command to resume)", file=sys.stderr)
        return 130
