"""Where the points run: in this process (serial) or on a Dask cluster.

Both executors take *chunks* -- lists of :class:`~hexapod_pin.sweep.points.PointTask`, run one
after the other as one task -- and hand back finished ``(task, outcome)`` pairs in completion
order. The in-process executor runs one point per chunk. :class:`DaskExecutor` starts a
``distributed.LocalCluster`` sized to the machine (one single-threaded worker process per CPU
core, with :data:`LOCAL_CLUSTER_CONFIG`) unless given a scheduler address (an existing cluster:
``dask scheduler`` and ``dask worker ADDRESS`` on any machines with hexapod_pin installed). A
worker that dies is replaced by the cluster and its chunks are rescheduled; a chunk of several
points whose workers keep dying is split and its points rerun one per task, and a single point
whose workers keep dying is recorded as an ``error`` row.
"""

from __future__ import annotations

import logging
import os
import time
import uuid
from collections import deque
from collections.abc import Sequence
from typing import Any, Protocol

from hexapod_pin.sweep.evaluate import PointOutcome, evaluate_chunk, evaluate_point, one_line
from hexapod_pin.sweep.points import PointTask

_LOG = logging.getLogger(__name__)
#: Seconds between two questions to the scheduler about the cluster's size.
CAPACITY_REFRESH = 2.0
#: Most points in one Dask task (the driver sizes chunks to ~``runner.CHUNK_SECONDS`` of work).
CHUNK_MAX = 64
#: Dask settings of the embedded LocalCluster: its scheduler, nannies and the sweep's client share
#: the machine's cores with the workers, and idle they spent ~64 ms of CPU per second in this
#: process and ~48 ms/s in each worker (2 workers; benchmarks/bench_sweep.py). The event-loop
#: tick monitor (default every 20 ms, in every server), the workers' statistical profiler
#: (a stack sample every 10 ms) and the system monitor (500 ms) are what the sweep does not use;
#: with these values: ~14 ms/s here and ~5 ms/s per worker. The nannies (in this process) check
#: their worker's memory every second instead of every 100 ms (a psutil query each time).
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
}


class Executor(Protocol):
    """Runs chunks of tasks; :meth:`next_done` blocks until one chunk has finished (or was split:
    then it returns no pair and the chunk's points are in flight again, one per task)."""

    #: The most points the executor takes in one chunk.
    max_chunk: int
    #: Tasks submitted so far.
    submitted: int

    def submit(self, tasks: Sequence[PointTask]) -> None: ...

    def next_done(self) -> list[tuple[PointTask, PointOutcome]]: ...

    def in_flight(self) -> int: ...

    def capacity(self) -> int: ...

    def close(self) -> None: ...


class SerialExecutor:
    """Runs each task in this process when its result is asked for (no Dask; one point a chunk)."""

    max_chunk = 1

    def __init__(self) -> None:
        self._queue: deque[PointTask] = deque()
        self.submitted = 0

    def submit(self, tasks: Sequence[PointTask]) -> None:
        self._queue.extend(tasks)
        self.submitted += len(tasks)

    def next_done(self) -> list[tuple[PointTask, PointOutcome]]:
        task = self._queue.popleft()
        return [(task, evaluate_point(task))]

    def in_flight(self) -> int:
        return len(self._queue)

    def capacity(self) -> int:
        return 1

    def close(self) -> None:
        self._queue.clear()


def _error_outcome(task: PointTask, exc: BaseException) -> PointOutcome:
    """The row of a point whose task never returned (its worker died, the cluster failed)."""
    row: dict[str, Any] = {"point_hash": task.point_hash, "line": task.line, "status": "error", "feasible": False,
                           "error": one_line(exc), "wall_time": None, "cpu_time": None, "finished_at": time.time(),
                           **task.axis_values}
    return PointOutcome(row, None)


class DaskExecutor:
    """Runs tasks on a Dask cluster: a new LocalCluster (``n_workers``, default the CPU count) or
    the scheduler at ``address``."""

    max_chunk = CHUNK_MAX

    def __init__(self, address: str | None = None, n_workers: int | None = None) -> None:
        import dask
        from distributed import Client, LocalCluster, as_completed

        self.cluster = None
        if address is None:
            n = n_workers if n_workers else (os.cpu_count() or 1)
            with dask.config.set(LOCAL_CLUSTER_CONFIG):  # read when the servers start; the nannies pass it on
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=":0", silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster)
        else:
            self.client = Client(address)
        _LOG.info("Dask dashboard: %s", self.client.dashboard_link)
        self._done = as_completed()
        self._tasks: dict[str, list[PointTask]] = {}
        self._capacity: int | None = None
        self._capacity_at = 0.0
        self.submitted = 0

    def submit(self, tasks: Sequence[PointTask]) -> None:
        tasks = list(tasks)
        self.submitted += 1
        key = f"hexapod-points-{tasks[0].point_hash[:16]}-{len(tasks)}-{uuid.uuid4().hex[:8]}"
        future = self.client.submit(evaluate_chunk, tasks, key=key, pure=False)
        self._tasks[key] = tasks
        self._done.add(future)

    def next_done(self) -> list[tuple[PointTask, PointOutcome]]:
        future = next(self._done)
        tasks = self._tasks.pop(str(future.key))
        try:
            return list(zip(tasks, future.result(), strict=True))
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: recorded, the sweep goes on
            if len(tasks) == 1:
                return [(tasks[0], _error_outcome(tasks[0], exc))]
            _LOG.warning("a chunk of %d points failed (%s): rerunning them one per task", len(tasks), one_line(exc))
            for task in tasks:
                self.submit([task])
            return []
        finally:
            future.release()

    def in_flight(self) -> int:
        return len(self._tasks)

    def capacity(self) -> int:
        """Threads of the cluster's workers, asked of the scheduler at most every ``CAPACITY_REFRESH`` s
        (the driver asks once per finished point; a fresh answer costs a round trip)."""
        now = time.monotonic()
        if self._capacity is None or now - self._capacity_at > CAPACITY_REFRESH:
            self._capacity = max(1, sum(int(n) for n in self.client.nthreads().values()))
            self._capacity_at = now
        return self._capacity

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(workers: int | None, scheduler: str | None) -> Executor:
    """``workers = 0``: in this process; otherwise Dask (``scheduler`` or a LocalCluster of ``workers``)."""
    if workers == 0 and scheduler is None:
        return SerialExecutor()
    return DaskExecutor(scheduler, workers)
