"""Run a sweep: validate every point, skip those already in the dataset, run the rest, record all.

Order of work: (1) every point's scenario is built and validated on the client (a boundary
search: both ends of every line) -- a bad axis value stops the sweep before any point runs, with
the scenario file's message naming the field; (2) the dataset directory is opened (locked) and
this sweep registered; (3) points whose hash is already there are reused (an ``error`` row is
retried unless ``retry_errors=False``); (4) the others run on the executor in chunks of
several points per task (:func:`chunk_size`), at most ``2 x threads + 2`` chunks ahead of the
workers (``2 x threads`` single points until a point's time is known), and each finished chunk
is written at once (atomically, one file; by the worker itself when it sees the dataset
directory): the driver records only which points finished, with their status. The boundary
table, the compaction and the figures come last.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
import uuid
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa

from hexapod_pin.errors import ParameterError
from hexapod_pin.sweep.boundary import Bisection, is_feasible
from hexapod_pin.sweep.dataset import PointDone, SweepDataset, value_type
from hexapod_pin.sweep.design import design_points
from hexapod_pin.sweep.executors import Executor, make_executor
from hexapod_pin.sweep.points import PointTask, Resolver
from hexapod_pin.sweep.progress import Progress
from hexapod_pin.sweep.spec import SweepSpec

_LOG = logging.getLogger(__name__)
#: Worker seconds of points a chunk aims at: the per-task cost of the scheduler and the client
#: (~10-20 ms a task, docs/sweeps.md "Benchmark") is a few percent of it, and a killed client
#: loses at most ~``2 x threads + 2`` such chunks.
CHUNK_SECONDS = 0.5


def chunk_size(limit: int, point_seconds: float | None, pending: int, capacity: int) -> int:
    """Points in the next task: ~``CHUNK_SECONDS`` of work (one point until a point's time is known),
    at most ``limit`` and at most ``pending / (2 x capacity)`` (the sweep's tail stays balanced)."""
    if point_seconds is None or limit <= 1:
        return 1
    size = min(limit, int(CHUNK_SECONDS / max(point_seconds, 1e-6)), pending // (2 * capacity))
    return max(1, size)


@dataclass
class SweepReport:
    """What a sweep did: counts by status, what was computed now and what was reused."""

    sweep_id: str
    out: Path
    points: int = 0
    computed: int = 0
    reused: int = 0
    tasks: int = 0  # executor tasks submitted (chunks, and the single points of split chunks)
    statuses: dict[str, int] = field(default_factory=dict)
    computed_hashes: list[str] = field(default_factory=list)
    hashes: set[str] = field(default_factory=set)  # every point of this sweep (computed or reused)
    boundary: Path | None = None
    plots: list[Path] = field(default_factory=list)
    elapsed: float = 0.0


def _line_id(values: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()[:12]


def _with_point_note(exc: ParameterError, values: dict[str, Any]) -> ParameterError:
    exc.add_note("in the sweep point " + ", ".join(f"{k} = {v!r}" for k, v in values.items()))
    return exc


def plan_work(spec: SweepSpec, resolver: Resolver) -> tuple[list[PointTask], list[Bisection]]:
    """Validate every point (grid sweep) or both ends of every line (boundary search)."""
    tasks: list[PointTask] = []
    lines: list[Bisection] = []
    for values in design_points(spec):
        try:
            if spec.search is None:
                tasks.append(resolver.resolve(values))
                continue
            name = spec.search.field.name
            ends = [resolver.resolve({**values, name: end}) for end in spec.search.scan_values]
            fixed = {k: v for k, v in ends[0].axis_values.items() if k != name}
            lines.append(Bisection(_line_id(fixed), fixed, spec.search))
        except ParameterError as exc:
            raise _with_point_note(exc, values) from None
    return tasks, lines


class _Driver:
    """The event loop: feeds the executor, writes finished points, advances the boundary lines."""

    def __init__(self, spec: SweepSpec, dataset: SweepDataset, resolver: Resolver, executor: Executor,
                 axis_types: dict[str, pa.DataType], report: SweepReport, retry_errors: bool,
                 chunk: int | None = None) -> None:
        self.spec, self.dataset, self.resolver, self.executor = spec, dataset, resolver, executor
        self.axis_types, self.report, self.retry_errors = axis_types, report, retry_errors
        self.chunk = chunk  # points per task; None: chunk_size()
        self._point_time = [0.0, 0]  # sum of the computed points' worker wall times [s], count
        self.existing = dataset.existing()
        self.pending: deque[PointTask] = deque()
        self.waiting: dict[str, list[Bisection | None]] = {}  # pending or in flight: hash -> consumers
        self.progress: Progress | None = None

    def cached(self, task: PointTask) -> dict[str, Any] | None:
        row = self.existing.get(task.point_hash)
        if row is None or (self.retry_errors and row.get("status") == "error"):
            return None
        return row

    def offer(self, task: PointTask, line: Bisection | None) -> None:
        """Schedule ``task`` (or reuse its row) for ``line`` (None: a grid point)."""
        self.report.hashes.add(task.point_hash)
        if task.point_hash in self.waiting:
            self.waiting[task.point_hash].append(line)
            return
        row = self.cached(task)
        if row is not None:
            self.report.reused += 1
            self._count(row["status"])
            self._deliver(line, task, str(row["status"]), row.get("error"))
            return
        self.waiting[task.point_hash] = [line]
        self.pending.append(task)

    def _count(self, status: str) -> None:
        self.report.points += 1
        self.report.statuses[status] = self.report.statuses.get(status, 0) + 1

    def _deliver(self, line: Bisection | None, task: PointTask, status: str, error: str | None) -> None:
        if line is None or self.spec.search is None:
            return
        value = task.axis_values[self.spec.search.field.name]
        line.record(float(value), is_feasible(status), error)
        self.advance(line)

    def advance(self, line: Bisection) -> None:
        assert self.spec.search is not None
        name = self.spec.search.field.name
        for value in line.wanted():
            try:
                task = self.resolver.resolve({**line.fixed, name: value}, line.line)
            except ParameterError as exc:  # an interior value the scenario refuses: not feasible
                line.record(value, False)
                _LOG.warning("line %s: %s = %g is not a valid scenario (%s)", line.line, name, value, exc)
                self.advance(line)
                continue
            self.offer(task, line)

    def finished(self, pairs: list[tuple[PointTask, PointDone]]) -> None:
        """Count and deliver the points of a finished chunk (its rows are in the dataset)."""
        for task, done in pairs:
            if done.wall_time is not None:
                self._point_time[0] += float(done.wall_time)
                self._point_time[1] += 1
            self.report.computed += 1
            self.report.computed_hashes.append(task.point_hash)
            self._count(done.status)
            for line in self.waiting.pop(task.point_hash):
                self._deliver(line, task, done.status, done.error)
        if self.progress is not None and pairs:
            self.progress.points([done.status for _, done in pairs])

    def next_chunk(self) -> list[PointTask]:
        if self.chunk is not None:
            size = max(1, min(self.chunk, self.executor.max_chunk))
        else:  # the tail rule counts every unfinished point: those in flight balance it too
            total, count = self._point_time
            size = chunk_size(self.executor.max_chunk, total / count if count else None, len(self.waiting),
                              self.executor.capacity())
        return [self.pending.popleft() for _ in range(min(size, len(self.pending)))]

    def loop(self, lines: list[Bisection]) -> None:
        while self.pending or self.waiting:
            threads = self.executor.capacity()  # until a point's time is known: one point ahead per thread
            window = 2 * threads + 2 if self._point_time[1] or self.chunk is not None else 2 * threads
            while self.pending and self.executor.in_flight() < window:
                self.executor.submit(self.next_chunk())
            self.finished(self.executor.next_done())
            if lines and self.progress is not None:
                self.progress.set_total(self.report.computed + len(self.waiting)
                                        + sum(line.remaining_runs for line in lines))


def run_sweep(spec: SweepSpec, out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, plots: bool = True, retry_errors: bool = True,
              chunk: int | None = None, shared_dir: bool | None = None) -> SweepReport:
    """Run (or resume) ``spec`` into the dataset directory ``out``; see the module docstring.

    ``workers``: 0 = in this process, None = one Dask worker per CPU core (LocalCluster), or the
    number of LocalCluster workers; ``scheduler``: the address of an existing Dask scheduler;
    ``chunk``: points per Dask task (default: sized by :func:`chunk_size`; in process always 1);
    ``shared_dir``: the workers see ``out`` at the same path and write their chunks themselves
    (default: yes for a LocalCluster, no for ``scheduler``: the client writes them).
    """
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise ParameterError("chunk", chunk, "a number of points per task >= 1")
    t0 = time.perf_counter()
    out = Path(out)
    with SweepDataset(out, spec.sweep_id) as dataset:
        resolver = Resolver(spec, dataset.robot_dir)
        tasks, lines = plan_work(spec, resolver)
        first = tasks[0] if tasks else None
        sample = first.axis_values if first else resolver.resolve(
            {**lines[0].fixed, spec.search.field.name: spec.search.low}).axis_values  # type: ignore[union-attr]
        axis_types = {name: value_type(v) for name, v in sample.items()}
        dataset.register({"name": spec.name, "description": spec.description,
                          "axes": [a.field.name for a in spec.axes],
                          "search": spec.search.field.name if spec.search else None,
                          "spec": _spec_text(spec)}, axis_types)
        report = SweepReport(spec.sweep_id, out)
        executor = make_executor(workers, scheduler)
        executor.bind(dataset.sink(axis_types, uuid.uuid4().hex[:12]), shared_dir)
        driver = _Driver(spec, dataset, resolver, executor, axis_types, report, retry_errors, chunk)
        try:
            for task in tasks:
                driver.offer(task, None)
            for line in lines:
                driver.advance(line)
            total = len(driver.pending) + sum(line.remaining_runs for line in lines)
            driver.progress = Progress(total, spec.name, progress)
            driver.loop(lines)
        finally:
            report.tasks = executor.submitted
            if driver.progress is not None:
                driver.progress.close()
            executor.close()
        if lines:
            report.boundary = dataset.write_boundary([row for line in lines for row in line.summary()])
        dataset.finish({"points": report.points, "computed": report.computed, "statuses": report.statuses,
                        "point_hashes": sorted(report.hashes)})
    if plots:
        from hexapod_pin.sweep.plots import plot_dataset

        report.plots = plot_dataset(out, spec.sweep_id)
    report.elapsed = time.perf_counter() - t0
    return report


def _spec_text(spec: SweepSpec) -> dict[str, Any]:
    return {"base": spec.base, "axes": [[a.field.name, a.kind, list(a.values), a.low, a.high] for a in spec.axes],
            "set": [[r.name, v] for r, v in spec.overrides], "unset": [u.name for u in spec.unset],
            "search": None if spec.search is None else [spec.search.field.name, spec.search.low, spec.search.high,
                                                        spec.search.tolerance, spec.search.scan],
            "sampling": spec.sampling, "samples": spec.samples, "seed": spec.seed}
