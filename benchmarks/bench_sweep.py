#!/usr/bin/env python3
"""Sweep throughput: points/s with 1 and 2 Dask workers, the per-point overhead against a bare
``pipeline.run``, and the per-task overhead of the scheduler and of the sweep's client.

    python benchmarks/bench_sweep.py [--quick] [--points 16] [--repeat 2] [--save OUT.json]

(default ``--save benchmarks/results/bench_sweep.json``; about 2-4 minutes on 2 cores). All in
one process, so the ratios are what to read on a shared machine:

1. *bare*: ``pipeline.run`` of each point in this process, after a warm-up run; beside it, timed
   apart, the sweep's own steps per point: building and validating the point's scenario on the
   client (``Resolver.resolve``, which hashes it), rebuilding it on the worker (``scenario_of``),
   the metrics, writing the point's Parquet file;
2. *in process*: the same points through ``run_sweep(workers=0)``: (elapsed / n) - bare = the
   sweep's overhead per point;
3. *Dask*: the same points on two LocalClusters started (and warmed up) before the clock, one
   with 1 and one with 2 single-threaded workers, measured alternately ``--repeat`` times
   (median): points/s, the 2 / 1 speed-up; and, to say why it is what it is, the mean time a
   point took on its worker (rises when the workers do not get a core each), the workers'
   utilisation (sum of the points' worker times / (elapsed x workers)), the CPU the client and the
   in-process scheduler spent per point, and the Karp-Flatt serial fraction;
4. *many tiny points*: no-op tasks through the 2-worker scheduler (``client.map``, and one
   ``submit`` per task as the sweep does), and a sweep of tiny points (the hexapod standing, a
   few samples): the per-task cost of the scheduler and of the whole sweep machinery, which
   bounds how many workers one client keeps busy: workers <= point time / per-point cost;
5. *start-up*: ``run_sweep(workers=2)`` starting its own LocalCluster (what a user runs), against
   section 3's warm cluster: the workers' start, imports and caches (numba's), once per sweep --
   outside the rates of section 3, reported apart.

In section 3 the workers write their chunks (``shared_dir=True``: they see the directory, as
the LocalCluster's own workers do), so the client's CPU per point is the driver's alone; the
worker processes' CPU per point is printed beside it.

The points: the Table I hexapod with its payload walking one tripod cycle on flat ground at
h = 10 ms (~510 samples, ~0.35 s of CPU a run), at distinct speeds; the tiny ones stand on slopes of 0..8 deg.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import ROOT, finish, machine_info, parser, print_machine, print_table

os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")  # before distributed is imported; workers inherit it

STANDING = """
name = "standing_on_slope"
time_step = 0.1
n_cycles = 1
torque_limit = 100.0
[motion]
speed = 0.0
stroke = 0.0
support_time = 0.4
startup_time = 0.0
stop_time = 0.0
[terrain]
kind = "slope"
[gait]
kind = "stand"
"""


def _noop(x: int) -> int:
    return x


def _warm_worker(task: Any, partition: str) -> None:
    """On a worker: one point through the sweep's task function, its chunk written (pyarrow's
    and Parquet's first use in that process, as the sweep's first chunk would pay it)."""
    from hexapod_pin.sweep.dataset import ChunkSink
    from hexapod_pin.sweep.evaluate import compute_chunk

    compute_chunk([task], ChunkSink(partition, partition, {}, "warm-up"), f"warm-up-{os.getpid()}")


def walk_spec(work: Path, n: int) -> Any:
    from hexapod_pin.sweep import spec_from_mapping

    return spec_from_mapping({
        "sweep": {"name": "walk", "base": "flat_floor"}, "run": {"impacts": False},
        "set": {"n_cycles": 1, "time_step": 0.01, "with_payload": True},
        "axis": [{"field": "motion.speed", "range": {"start": 0.05, "stop": 0.08, "num": n}}]}, work)


def tiny_spec(work: Path, n: int) -> Any:
    from hexapod_pin.sweep import spec_from_mapping

    (work / "standing.toml").write_text(STANDING)
    return spec_from_mapping({"sweep": {"name": "tiny", "base": "standing.toml"}, "run": {"impacts": False},
                              "axis": [{"field": "terrain.angle_deg",
                                        "range": {"start": 0.0, "stop": 8.0, "num": n}}]}, work)


def per_point_steps(spec: Any, work: Path) -> dict[str, float]:
    """Mean seconds per point of each step, run one by one in this process (section 1)."""
    from hexapod_pin.pipeline import RunOptions, run
    from hexapod_pin.sweep.dataset import SweepDataset, value_type
    from hexapod_pin.sweep.design import design_points
    from hexapod_pin.sweep.evaluate import _base_row
    from hexapod_pin.sweep.metrics import point_metrics
    from hexapod_pin.sweep.points import Resolver, scenario_of

    resolver = Resolver(spec, work / "robots")
    values = design_points(spec)
    run(scenario_of(resolver.resolve(values[0])), options=RunOptions(impacts=False))  # warm-up
    steps: dict[str, list[float]] = {k: [] for k in ("resolve", "scenario_of", "run", "metrics", "write")}
    clock = time.perf_counter
    with SweepDataset(work / "steps", "steps") as dataset:
        dataset.write([dict(_base_row(resolver.resolve(values[0])), point_hash="warm-up")], {})  # pyarrow's first use
        for v in values:
            t0 = clock()
            task = resolver.resolve(v)
            t1 = clock()
            scenario = scenario_of(task)
            t2 = clock()
            out = run(scenario, options=RunOptions(impacts=False))
            t3 = clock()
            metrics = point_metrics(out.results, out.plan.trunk_position)
            t4 = clock()
            row = dict(_base_row(task), **metrics, status="feasible", feasible=True, wall_time=t3 - t1,
                       finished_at=time.time(), run_id="steps", scenario=json.dumps(task.scenario_mapping))
            dataset.write([row], {k: value_type(x) for k, x in task.axis_values.items()})  # a one-point chunk
            t5 = clock()
            for key, dt in zip(steps, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
                steps[key].append(dt)
    return {k: statistics.fmean(v) for k, v in steps.items()}


def background_cpu(seconds: float = 3.0) -> float:
    """CPU seconds per second this process spends doing nothing (the in-process schedulers' and
    clients' periodic callbacks): subtracted from the client's CPU during a sweep."""
    cpu0, t0 = time.process_time(), time.perf_counter()
    time.sleep(seconds)
    return (time.process_time() - cpu0) / (time.perf_counter() - t0)


#: ``--chunk``: points per Dask task (None: the sweep's default sizing).
CHUNK: int | None = None


def dask_run(spec: Any, out: Path, cluster: Any, workers: int, idle_cpu: float) -> dict[str, float]:
    """One sweep on ``cluster``: rate, the workers' mean point time and utilisation, client CPU per point."""
    import psutil
    from distributed import Client

    from hexapod_pin.sweep import read_points, run_sweep

    with Client(cluster.scheduler_address) as client:
        procs = [psutil.Process(pid) for pid in client.run(os.getpid).values()]

    def workers_cpu() -> float:
        return sum(sum(p.cpu_times()[:2]) for p in procs)

    cpu0, wcpu0 = time.process_time(), workers_cpu()
    report = run_sweep(spec, out, scheduler=cluster.scheduler_address, progress=False, plots=False, chunk=CHUNK,
                       shared_dir=True)  # the LocalCluster here sees `out`: its workers write, as run_sweep's own would
    main_cpu, wcpu = time.process_time() - cpu0, workers_cpu() - wcpu0
    cpu = main_cpu - idle_cpu * report.elapsed
    n = report.computed
    assert n == len(spec_points(spec)) and report.statuses.get("error", 0) == 0, report.statuses
    rows = read_points(out)
    worker_time, worker_cpu = float(rows["wall_time"].sum()), float(rows["cpu_time"].sum())
    return {"elapsed": report.elapsed, "rate": n / report.elapsed, "worker_point_time": worker_time / n,
            "worker_point_cpu": worker_cpu / n, "core_share": worker_cpu / worker_time,
            "utilisation": worker_time / (report.elapsed * workers), "client_cpu_per_point": cpu / n,
            "main_process_cpu_per_point": main_cpu / n, "worker_processes_cpu_per_point": wcpu / n,
            "tasks": report.tasks}


def spec_points(spec: Any) -> list[dict[str, Any]]:
    from hexapod_pin.sweep.design import design_points

    return design_points(spec)


def start_cluster(workers: int, spec: Any, work: Path, dask_defaults: bool = False) -> tuple[Any, Any]:
    """A LocalCluster of single-threaded workers as the sweep starts it (its Dask settings, unless
    ``dask_defaults``), each worker warmed up with one point and its chunk file (imports, caches)."""
    import dask
    from distributed import Client, LocalCluster

    from hexapod_pin.sweep.executors import LOCAL_CLUSTER_CONFIG
    from hexapod_pin.sweep.points import Resolver

    with dask.config.set({} if dask_defaults else LOCAL_CLUSTER_CONFIG):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=False)
    client = Client(cluster)
    task = Resolver(spec, work / "robots").resolve(spec_points(spec)[0])
    client.run(_warm_worker, task, str(work / f"warm_workers_{workers}"))
    return cluster, client


def speedup_section(spec: Any, clusters: dict[int, Any], work: Path, repeat: int) -> dict[str, dict[str, float]]:
    """Section 3: alternate 1- and 2-worker sweeps of the same points; the median of each quantity."""
    runs: dict[int, list[dict[str, float]]] = {1: [], 2: []}
    idle = background_cpu()
    for r in range(repeat):
        for w in (1, 2):
            runs[w].append(dask_run(spec, work / f"dask{w}_{r}", clusters[w], w, idle))
    out = {f"workers_{w}": {k: statistics.median(run[k] for run in runs[w]) for k in runs[w][0]} for w in runs}
    out["background"] = {"idle_cpu_per_s": idle}
    return out


def cold_section(spec: Any, work: Path, warm_elapsed: float) -> dict[str, float]:
    """Section 5: the sweep as a user runs it, ``run_sweep(workers=2)`` starting its own
    LocalCluster (worker processes, their imports, numba's cache load, the first point's caches),
    against the same points on the warm 2-worker cluster of section 3: the start-up, once per sweep."""
    t0 = time.perf_counter()
    report = run_sweep_cold(spec, work / "cold")
    elapsed = time.perf_counter() - t0
    return {"cold_elapsed": elapsed, "warm_elapsed": warm_elapsed, "startup": elapsed - warm_elapsed,
            "cold_rate": report.computed / elapsed}


def run_sweep_cold(spec: Any, out: Path) -> Any:
    from hexapod_pin.sweep import run_sweep

    return run_sweep(spec, out, workers=2, progress=False, plots=False, chunk=CHUNK)


def tiny_section(work: Path, cluster: Any, client: Any, n_noop: int, n_tiny: int) -> dict[str, float]:
    """Section 4: per-task cost of no-op tasks (map, submit) and of tiny sweep points, on 2 workers."""
    from distributed import as_completed

    from hexapod_pin.sweep.evaluate import evaluate_point
    from hexapod_pin.sweep.points import Resolver

    spec = tiny_spec(work, n_tiny)
    client.run(evaluate_point, Resolver(spec, work / "robots").resolve(spec_points(spec)[0]))  # warm-up
    client.gather(client.map(_noop, range(200)))
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n_noop)))
    per_map = (time.perf_counter() - t0) / n_noop
    n_submit = max(100, n_noop // 4)
    t0 = time.perf_counter()
    for future in as_completed([client.submit(_noop, i, pure=False) for i in range(n_submit)]):
        future.result()
    per_submit = (time.perf_counter() - t0) / n_submit
    t0 = time.perf_counter()
    for _ in range(50):
        client.nthreads()
    round_trip = (time.perf_counter() - t0) / 50
    tiny = dask_run(spec, work / "tiny", cluster, 2, background_cpu())
    return {"noop_map_per_task": per_map, "noop_submit_per_task": per_submit, "round_trip": round_trip,
            "tiny_rate": tiny["rate"],
            "tiny_per_point": 1.0 / tiny["rate"], "tiny_worker_point_time": tiny["worker_point_time"],
            "tiny_client_cpu_per_point": tiny["client_cpu_per_point"],
            "tiny_main_process_cpu_per_point": tiny["main_process_cpu_per_point"], "tiny_tasks": tiny["tasks"]}


def report(steps: dict[str, float], inproc: float, dask: dict[str, dict[str, float]], tiny: dict[str, float],
           n: int) -> dict[str, Any]:
    """Print the tables; return the derived numbers (saved with the raw ones)."""
    bare = steps["run"]
    one, two = dask["workers_1"], dask["workers_2"]
    speedup = two["rate"] / one["rate"]
    serial_fraction = (1.0 / speedup - 0.5) / 0.5  # Karp-Flatt, p = 2
    ms = "{:.1f}"
    print_table(f"per point, {n} walking points (bare run: {1e3 * bare:.0f} ms)", [
        {"q": "bare `pipeline.run` (in process)", "v": 1e3 * bare},
        {"q": "client: build + validate + hash the scenario (`Resolver.resolve`)", "v": 1e3 * steps["resolve"]},
        {"q": "worker: rebuild the scenario from the task (`scenario_of`)", "v": 1e3 * steps["scenario_of"]},
        {"q": "worker: metrics of the Results", "v": 1e3 * steps["metrics"]},
        {"q": "client: write the point's Parquet file", "v": 1e3 * steps["write"]},
        {"q": "sweep in process (`workers=0`), elapsed / points", "v": 1e3 * inproc},
        {"q": "sweep overhead per point (in process - bare)", "v": 1e3 * (inproc - bare)},
    ], [("q", "quantity", ""), ("v", "ms", ms)])
    print(f"\noverhead = {100 * (inproc - bare) / bare:.0f} % of a bare run")
    rows = [{"q": "points / s", "a": one["rate"], "b": two["rate"]},
            {"q": "mean time of a point on its worker [ms]", "a": 1e3 * one["worker_point_time"],
             "b": 1e3 * two["worker_point_time"]},
            {"q": "CPU time of a point on its worker [ms]", "a": 1e3 * one["worker_point_cpu"],
             "b": 1e3 * two["worker_point_cpu"]},
            {"q": "share of a core a worker got while computing (CPU / wall time of its points)",
             "a": one["core_share"], "b": two["core_share"]},
            {"q": "worker utilisation (sum of point times / (elapsed x workers))", "a": one["utilisation"],
             "b": two["utilisation"]},
            {"q": "client + scheduler CPU per point [ms] (the idle background of "
                  f"{1e3 * dask['background']['idle_cpu_per_s']:.0f} ms/s taken out)",
             "a": 1e3 * one["client_cpu_per_point"], "b": 1e3 * two["client_cpu_per_point"]},
            {"q": "CPU per point of this process, all of it (client, scheduler, nannies, background) [ms]",
             "a": 1e3 * one["main_process_cpu_per_point"], "b": 1e3 * two["main_process_cpu_per_point"]},
            {"q": "CPU per point of the worker processes, all of it [ms]",
             "a": 1e3 * one["worker_processes_cpu_per_point"], "b": 1e3 * two["worker_processes_cpu_per_point"]},
            {"q": "Dask tasks (chunks) for the points", "a": one["tasks"], "b": two["tasks"]}]
    print_table("LocalCluster, 1 and 2 single-threaded workers (median of the repeats)", rows,
                [("q", "quantity", ""), ("a", "1 worker", "{:.3g}"), ("b", "2 workers", "{:.3g}")])
    slowdown = two["worker_point_time"] / one["worker_point_time"]
    print(f"\nspeed-up 2 / 1 workers: {speedup:.2f}x (target >= 1.7x) = 2 x (utilisation "
          f"{two['utilisation']:.2f} / {one['utilisation']:.2f}) / (point time x{slowdown:.2f}); "
          f"Karp-Flatt serial fraction {serial_fraction:.2f}")
    cpu_bound = 2.0 * two["core_share"] / one["core_share"] * one["worker_point_cpu"] / two["worker_point_cpu"]
    print(f"the cores the two workers got allow {cpu_bound:.2f}x (2 x core-share ratio x CPU-per-point ratio); "
          f"load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    client = two["client_cpu_per_point"]
    idle_bound = 2.0 * two["worker_point_cpu"] / (two["worker_point_cpu"] + client)
    print(f"on an idle 2-core machine the client's {1e3 * client:.0f} ms of CPU per point shares the cores with "
          f"the two workers: at most 2 T / (T + c) = {idle_bound:.2f}x for T = {1e3 * two['worker_point_cpu']:.0f} ms")
    point_cpu = two["worker_point_cpu"]  # T: what a point costs a worker with a core of its own
    print_table("many tiny points (2 workers): per-task cost and the scaling it allows", [
        {"q": "no-op tasks, `client.map`", "v": 1e3 * tiny["noop_map_per_task"],
         "w": point_cpu / tiny["noop_map_per_task"]},
        {"q": "no-op tasks, one `submit` each (the sweep's pattern)", "v": 1e3 * tiny["noop_submit_per_task"],
         "w": point_cpu / tiny["noop_submit_per_task"]},
        {"q": f"tiny sweep points (standing, {1e3 * tiny['tiny_worker_point_time']:.0f} ms on a worker): "
              "elapsed / points", "v": 1e3 * tiny["tiny_per_point"], "w": point_cpu / tiny["tiny_per_point"]},
        {"q": "  of which client + scheduler CPU", "v": 1e3 * tiny["tiny_client_cpu_per_point"],
         "w": point_cpu / tiny["tiny_client_cpu_per_point"]},
        {"q": "(a client -> scheduler round trip, `client.nthreads()`)", "v": 1e3 * tiny["round_trip"],
         "w": point_cpu / tiny["round_trip"]},
    ], [("q", "per task", ""), ("v", "ms", "{:.2f}"), ("w", f"workers kept busy at T = {1e3 * point_cpu:.0f} ms "
                                                    "(T / cost)", "{:.0f}")])
    return {"speedup": speedup, "karp_flatt_serial_fraction": serial_fraction, "worker_slowdown": slowdown,
            "speedup_allowed_by_core_shares": cpu_bound, "speedup_bound_idle_2_cores": idle_bound,
            "overhead_per_point": inproc - bare,
            "max_workers_per_client": point_cpu / tiny["tiny_client_cpu_per_point"],
            "max_workers_per_scheduler": point_cpu / tiny["noop_submit_per_task"]}


def main() -> int:
    p = parser(__doc__.split("\n\n")[0])
    p.add_argument("--points", type=int, default=16, help="walking points per measurement")
    p.add_argument("--noop", type=int, default=2000, help="no-op tasks through the scheduler")
    p.add_argument("--tiny", type=int, default=120, help="tiny sweep points")
    p.add_argument("--chunk", type=int, default=None, help="points per Dask task (default: the sweep's sizing)")
    p.add_argument("--dask-defaults", action="store_true",
                   help="LocalClusters with Dask's default settings instead of the sweep's")
    p.set_defaults(save=str(ROOT / "benchmarks" / "results" / "bench_sweep.json"))
    args = p.parse_args()
    if args.quick:
        args.points, args.noop, args.tiny, args.repeat = 6, 300, 30, 1
    repeat = args.repeat or 2
    Path(args.save).parent.mkdir(parents=True, exist_ok=True)
    info = machine_info()
    print_machine(info)
    t_start = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    from hexapod_pin.sweep import run_sweep

    spec = walk_spec(work, args.points)
    steps = per_point_steps(spec, work)
    run_sweep(walk_spec(work / "warm", 2), work / "warm", workers=0, progress=False, plots=False)  # imports
    inproc = run_sweep(spec, work / "inproc", workers=0, progress=False, plots=False).elapsed / args.points
    global CHUNK
    CHUNK = args.chunk
    clusters = {w: start_cluster(w, spec, work, args.dask_defaults) for w in (1, 2)}  # (cluster, client)
    try:
        dask = speedup_section(spec, {w: c[0] for w, c in clusters.items()}, work, repeat)
        tiny = tiny_section(work, *clusters[2], args.noop, args.tiny)
    finally:
        for cluster, client in clusters.values():
            client.close()
            cluster.close()
    cold = cold_section(spec, work, dask["workers_2"]["elapsed"])
    derived = report(steps, inproc, dask, tiny, args.points)
    print(f"\nstart-up, not in the rates above (the clusters there were started and warmed up before the clock): "
          f"run_sweep(workers=2) starting its own LocalCluster took {cold['cold_elapsed']:.2f} s for the "
          f"{args.points} points against {cold['warm_elapsed']:.2f} s on the warm cluster: "
          f"{cold['startup']:.2f} s of start-up once per sweep ({cold['cold_rate']:.2f} points/s all included)")
    print(f"\nbenchmark wall time {time.perf_counter() - t_start:.0f} s")
    finish(args, "bench_sweep", info, {"per_point_steps": steps, "inproc_per_point": {"mean": inproc},
                                       **dask, "tiny": tiny, "cold": cold, "derived": derived})
    return 0


if __name__ == "__main__":
    sys.exit(main())
