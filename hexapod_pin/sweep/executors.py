"""Where the points run: in this process (serial) or on a Dask cluster.

Both executors take *chunks* -- lists of :class:`~hexapod_pin.sweep.points.PointTask`, run one
after the other as one task -- and hand back finished ``(task, outcome)`` pairs in completion
order, as :class:`~hexapod_pin.sweep.dataset.PointDone` -- the chunk's rows are then in the
dataset, written by a :class:`~hexapod_pin.sweep.dataset.ChunkSink`: on the worker when it sees
the dataset directory (in process, the LocalCluster, ``shared_dir=True``), else on the client
from the rows the task returns. The in-process executor runs one point per chunk. :class:`DaskExecutor` starts a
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
from collections import deque
from collections.abc import Sequence
from typing import Any, Protocol

from hexapod_pin.sweep.dataset import ChunkSink, PointDone, chunk_stem
from hexapod_pin.sweep.evaluate import PointOutcome, compute_chunk, evaluate_point, one_line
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
    # A worker that died is restarted by its nanny; if it has not registered again within this
    # time, the cluster closes the nanny and runs one worker short for the rest of the sweep
    # (Dask: 15 s, which a restart -- imports, caches -- exceeds on a loaded machine).
    "distributed.deploy.lost-worker-timeout": "300s",
}


class Executor(Protocol):
    """Runs chunks of tasks; :meth:`next_done` blocks until one chunk has finished (or was split:
    then it returns no pair and the chunk's points are in flight again, one per task)."""

    #: The most points the executor takes in one chunk.
    max_chunk: int
    #: Tasks submitted so far.
    submitted: int

    def bind(self, sink: ChunkSink, shared_dir: bool | None = None) -> None:
        """Where finished chunks go (before the first submit); ``shared_dir``: the workers see the
        dataset directory (None: the executor's default)."""

    def submit(self, tasks: Sequence[PointTask]) -> None: ...

    def next_done(self) -> list[tuple[PointTask, PointDone]]: ...

    def in_flight(self) -> int: ...

    def capacity(self) -> int: ...

    def close(self) -> None: ...


class SerialExecutor:
    """Runs each task in this process when its result is asked for (no Dask; one point a chunk)."""

    max_chunk = 1

    def __init__(self) -> None:
        self._queue: deque[PointTask] = deque()
        self.sink: ChunkSink | None = None
        self.submitted = 0

    def bind(self, sink: ChunkSink, shared_dir: bool | None = None) -> None:
        self.sink = sink  # this process is the worker: it always writes

    def submit(self, tasks: Sequence[PointTask]) -> None:
        self._queue.extend(tasks)
        self.submitted += len(tasks)

    def next_done(self) -> list[tuple[PointTask, PointDone]]:
        task = self._queue.popleft()
        assert self.sink is not None, "bind() first"
        return list(zip([task], self.sink.store(chunk_name([task]), [task], [evaluate_point(task)]), strict=True))

    def in_flight(self) -> int:
        return len(self._queue)

    def capacity(self) -> int:
        return 1

    def close(self) -> None:
        self._queue.clear()


def chunk_name(tasks: Sequence[PointTask]) -> str:
    """A new chunk's file name stem (:func:`~hexapod_pin.sweep.dataset.chunk_stem`)."""
    return chunk_stem(tasks[0].point_hash, len(tasks))


def _pairs(tasks: Sequence[PointTask], done: Sequence[PointDone]) -> list[tuple[PointTask, PointDone]]:
    by_hash = {d.point_hash: d for d in done}
    return [(task, by_hash[task.point_hash]) for task in tasks]


def _error_outcome(task: PointTask, exc: BaseException) -> PointOutcome:
    """The row of a point whose task never returned (its worker died, the cluster failed)."""
    row: dict[str, Any] = {"point_hash": task.point_hash, "line": task.line, "status": "error", "feasible": False,
                           "error": one_line(exc), "wall_time": None, "cpu_time": None, "finished_at": time.time(),
                           **task.axis_values}
    return PointOutcome(row, None)


class DaskExecutor:
    """Runs tasks on a Dask cluster: a new LocalCluster (``n_workers``, default the CPU count) or
    the scheduler at ``address``. The chunks are written on the workers for a LocalCluster
    (they see the dataset directory), here for ``address`` (:meth:`bind` decides otherwise)."""

    max_chunk = CHUNK_MAX

    def __init__(self, address: str | None = None, n_workers: int | None = None) -> None:
        import dask
        from distributed import Client, LocalCluster, as_completed

        self.cluster = None
        self._settings: Any = None
        if address is None:
            n = n_workers if n_workers else (os.cpu_count() or 1)
            # read when the servers start (the nannies pass it on), the lost-worker timeout when a
            # worker leaves: held until close()
            self._settings = dask.config.set(LOCAL_CLUSTER_CONFIG)
            try:
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=":0", silence_logs=logging.CRITICAL)
                self.client = Client(self.cluster)
            except BaseException:
                self._settings.__exit__(None, None, None)
                raise
        else:
            self.client = Client(address)
        _LOG.info("Dask dashboard: %s", self.client.dashboard_link)
        self.sink: ChunkSink | None = None
        self._remote: ChunkSink | None = None  # the sink the workers get (None: they return rows)
        self._local_cluster = address is None
        self._done = as_completed()
        self._tasks: dict[str, tuple[list[PointTask], str]] = {}
        self._capacity: int | None = None
        self._capacity_at = 0.0
        self.submitted = 0

    def bind(self, sink: ChunkSink, shared_dir: bool | None = None) -> None:
        self.sink = sink
        self._remote = sink if (self._local_cluster if shared_dir is None else shared_dir) else None

    def submit(self, tasks: Sequence[PointTask]) -> None:
        tasks = list(tasks)
        self.submitted += 1
        name = chunk_name(tasks)
        key = f"hexapod-points-{name}"
        future = self.client.submit(compute_chunk, tasks, self._remote, name, key=key, pure=False)
        self._tasks[key] = (tasks, name)
        self._done.add(future)

    def next_done(self) -> list[tuple[PointTask, PointDone]]:
        assert self.sink is not None, "bind() first"
        future = next(self._done)
        tasks, name = self._tasks.pop(str(future.key))
        try:
            result = future.result()
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: recorded, the sweep goes on
            return self._failed(tasks, name, exc)
        finally:
            future.release()
        if self._remote is None:
            result = self.sink.store(name, tasks, result)
        return _pairs(tasks, result)

    def _failed(self, tasks: list[PointTask], name: str, exc: Exception) -> list[tuple[PointTask, PointDone]]:
        """A chunk whose task failed: its file if its worker wrote it before dying, the point's
        ``error`` row if it is one point, else its points rerun one per task."""
        assert self.sink is not None
        stored = self.sink.stored(name) if self._remote is not None else None
        if stored is not None:
            return _pairs(tasks, stored)
        if len(tasks) == 1:
            return _pairs(tasks, self.sink.store(name, tasks, [_error_outcome(tasks[0], exc)]))
        _LOG.warning("a chunk of %d points failed (%s): rerunning them one per task", len(tasks), one_line(exc))
        for task in tasks:
            self.submit([task])
        return []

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
        if self._settings is not None:
            self._settings.__exit__(None, None, None)
            self._settings = None


def make_executor(workers: int | None, scheduler: str | None) -> Executor:
    """``workers = 0``: in this process; otherwise Dask (``scheduler`` or a LocalCluster of ``workers``)."""
    if workers == 0 and scheduler is None:
        return SerialExecutor()
    return DaskExecutor(scheduler, workers)
