"""Run one sweep point: the function the Dask workers (or the in-process runner) call.

Outcome statuses: ``feasible`` (the run finished, no relaxed sample), ``relaxed`` (it finished
with ``qp.relax`` slack), ``infeasible`` (:class:`~hexapod_pin.errors.InfeasibleError`: the
binding constraint family, time, step and support legs are recorded), ``invalid`` (another
:class:`~hexapod_pin.errors.HexapodError`, e.g. a foot out of reach: the design point cannot be
run as specified) and ``error`` (any other exception: a crash, recorded with its one-line
message; the sweep goes on).
"""

from __future__ import annotations

import os
import socket
import time
from typing import Any, NamedTuple

import hexapod_pin
from hexapod_pin.errors import HexapodError, InfeasibleError
from hexapod_pin.results import Results
from hexapod_pin.sweep.dataset import ChunkSink, PointDone
from hexapod_pin.sweep.metrics import point_metrics
from hexapod_pin.sweep.points import PointTask, scenario_of

STATUSES = ("feasible", "relaxed", "infeasible", "invalid", "error")
#: Columns that differ between two runs of the same point (excluded when comparing runs).
NONDETERMINISTIC = ("wall_time", "cpu_time", "worker", "finished_at", "run_id")


class PointOutcome(NamedTuple):
    """A finished point: its dataset row and, when asked for, its full Results."""

    row: dict[str, Any]
    results: Results | None = None


def one_line(exc: BaseException) -> str:
    """``Type: first line of the message`` (at most 500 characters)."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}"[:500]


def _base_row(task: PointTask) -> dict[str, Any]:
    return {"point_hash": task.point_hash, "package_version": hexapod_pin.__version__, "line": task.line,
            "status": "error", "feasible": False, "constraint": None, "infeasible_time": None,
            "infeasible_step": None, "infeasible_legs": None, "error": None,
            "worker": f"{socket.gethostname()}:{os.getpid()}", **task.axis_values}


def evaluate_point(task: PointTask) -> PointOutcome:
    """Run one point and return its row; never raises for a failure of the point itself."""
    from hexapod_pin.pipeline import RunOptions, run

    t0, cpu0 = time.perf_counter(), time.thread_time()
    row = _base_row(task)
    results = None
    try:
        scenario = scenario_of(task)
        out = run(scenario, options=RunOptions(impacts=task.impacts, patch_moments=task.patch_moments))
        row.update(point_metrics(out.results, out.plan.trunk_position))
        row["status"] = "relaxed" if row["relaxed_samples"] else "feasible"
        row["feasible"] = row["status"] == "feasible"
        results = out.results if task.save_results else None
    except InfeasibleError as exc:
        row.update(status="infeasible", constraint=exc.constraint, infeasible_time=exc.time,
                   infeasible_step=exc.step, error=one_line(exc),
                   infeasible_legs=",".join(str(leg) for leg in exc.support_legs) or None)
    except HexapodError as exc:
        row.update(status="invalid", error=one_line(exc))
    except Exception as exc:  # noqa: BLE001 - a crash of one point is a recorded result
        row.update(status="error", error=one_line(exc))
    row["wall_time"] = time.perf_counter() - t0
    row["cpu_time"] = time.thread_time() - cpu0  # this thread's CPU: below wall_time when the core is shared
    row["finished_at"] = time.time()
    return PointOutcome(row, results)


def evaluate_chunk(tasks: list[PointTask]) -> list[PointOutcome]:
    """Run several points one after the other (one Dask task); each is caught as in :func:`evaluate_point`."""
    return [evaluate_point(task) for task in tasks]


def compute_chunk(tasks: list[PointTask], sink: ChunkSink | None, name: str) -> list[PointDone] | list[PointOutcome]:
    """One Dask task. With a ``sink`` (the worker sees the dataset): write the chunk's file ``name``
    and return only what the driver needs -- or, if that file exists (this task rerun after its
    worker died past the rename), return its points without computing them again. Without: the
    outcomes, which the client writes."""
    if sink is None:
        return evaluate_chunk(tasks)
    done = sink.stored(name)
    if done is not None:
        return done
    return sink.store(name, tasks, evaluate_chunk(tasks))
