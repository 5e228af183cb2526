"""Running sweeps: Dask equals serial, resume after killing the client or a worker, the friction
boundary, crashes, merging.

Kept fast: the points are the hexapod standing still (a few samples, ~20 ms a run), and one
2-worker LocalCluster serves the whole module (the killed-worker test comes last: its worker is
replaced by the nanny).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexapod_pin.errors import ParameterError
from hexapod_pin.results import Results
from hexapod_pin.summary import summarize
from hexapod_pin.sweep import load_spec, read_boundaries, read_points, run_sweep, spec_from_mapping
from hexapod_pin.sweep.dataset import SweepDataset, read_points_table
from hexapod_pin.sweep.evaluate import NONDETERMINISTIC, evaluate_point
from hexapod_pin.sweep.executors import DaskExecutor
from hexapod_pin.sweep.points import Resolver

ROOT = Path(__file__).resolve().parents[1]

#: The hexapod standing still on a slope (trunk parallel to it), all six feet down, no slip:
#: a few samples, about 0.2 s a run.
STANDING = textwrap.dedent("""
    name = "standing_on_slope"
    time_step = 0.1
    n_cycles = 1
    torque_limit = 100.0      # loose: friction alone limits the slope
    [motion]
    speed = 0.0
    stroke = 0.0
    support_time = 0.4
    startup_time = 0.0
    stop_time = 0.0
    [terrain]
    kind = "slope"
    angle_deg = 5.0
    [gait]
    kind = "stand"
    """)


@pytest.fixture(scope="module")
def standing(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("base") / "standing.toml"
    path.write_text(STANDING)
    return path


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskExecutor]:
    """The LocalCluster a sweep starts by default (``workers=2``), shared by the module's Dask tests."""
    executor = DaskExecutor(n_workers=2)
    workers = executor.client.scheduler_info()["workers"]
    assert len(workers) == 2 and all(w["nthreads"] == 1 for w in workers.values())
    yield executor
    executor.close()


def test_make_executor_picks_serial_localcluster_or_scheduler(monkeypatch) -> None:
    from hexapod_pin.sweep import executors

    calls: list[tuple] = []
    monkeypatch.setattr(executors, "DaskExecutor", lambda *args: calls.append(args) or "dask")
    assert isinstance(executors.make_executor(0, None), executors.SerialExecutor)
    assert executors.make_executor(None, None) == executors.make_executor(2, None) == "dask"
    assert executors.make_executor(0, "tcp://h:8786") == "dask"
    assert calls == [(None, None), (None, 2), ("tcp://h:8786", 0)]


def _walk_spec(tmp_path: Path) -> dict:
    # 2 x 2 points of a tripod walk up a slope (one cycle, coarse steps); the 40 kg payload
    # exceeds the +-6 N m joints (infeasible rows compare too)
    return {"sweep": {"name": "walk", "base": "slope"}, "set": {"n_cycles": 1, "time_step": 0.1},
            "run": {"impacts": False},
            "axis": [{"field": "terrain.angle_deg", "values": [0.0, 10.0]},
                     {"field": "payload", "values": [2.0, 40.0]}]}


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    cols = sorted(c for c in df.columns if c not in NONDETERMINISTIC and c not in ("sweep", "scenario"))
    return df[cols].sort_values("point_hash").reset_index(drop=True)


@pytest.mark.parametrize("shared_dir", [False, True], ids=["client-writes", "workers-write"])
def test_dask_localcluster_gives_exactly_the_serial_metrics(tmp_path: Path, standing: Path,
                                                            cluster: DaskExecutor, shared_dir: bool) -> None:
    # standing on slopes of 2 and 8 deg (feasible) and 15 deg (beyond the friction limit), two payloads
    spec = spec_from_mapping({"sweep": {"name": "dask", "base": str(standing)}, "run": {"impacts": False},
                              "axis": [{"field": "terrain.angle_deg", "values": [2.0, 8.0, 15.0]},
                                       {"field": "payload", "values": [2.0, 6.0]}]}, tmp_path)
    report = run_sweep(spec, tmp_path / "dask", scheduler=cluster.cluster.scheduler_address, progress=False,
                       plots=False, shared_dir=shared_dir)
    assert report.computed == 6 and report.statuses == {"feasible": 4, "infeasible": 2}
    dask_rows = read_points(tmp_path / "dask")
    pids = set(cluster.client.run(os.getpid).values())
    assert {int(w.rsplit(":", 1)[1]) for w in dask_rows["worker"]} <= pids  # run by the workers
    # the same points, each run serially in this process through the public evaluate_point
    resolver = Resolver(spec, tmp_path / "robots")
    serial = [evaluate_point(resolver.resolve({"terrain.angle_deg": a, "payload": p})).row
              for a in (2.0, 8.0, 15.0) for p in (2.0, 6.0)]
    serial_df = pd.DataFrame(serial)
    left, right = _comparable(dask_rows), _comparable(serial_df[[c for c in dask_rows if c in serial_df]])
    assert list(left.columns) == list(right.columns)
    floats = [c for c in left.columns if left[c].dtype.kind == "f"]
    others = [c for c in left.columns if c not in floats]
    pd.testing.assert_frame_equal(left[others], right[others], check_exact=True, check_dtype=False)
    # Floats: the same code on the same inputs, but one point run twice in one process can differ
    # in the last bit (SIMD reductions whose order follows the arrays' memory alignment): allow a
    # few ulps, far below any physical difference (the infeasible rows' times and families match exactly).
    a, b = left[floats].to_numpy(dtype=float), right[floats].to_numpy(dtype=float)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True)
    # friction utilisation |F_t| / (mu_s F_n) of the feet: at least tan(a) / mu_s somewhere (the feet
    # hold m g sin a with normal forces summing to m g cos a), at most 1 inside the QP's pyramid
    held = dask_rows[dask_rows["feasible"]]
    lower = np.tan(np.radians(held["terrain.angle_deg"].to_numpy())) / 0.3  # Table I mu_s
    assert np.all(held["friction_utilisation_max"].to_numpy() >= lower * (1.0 - 1e-9))
    assert np.all(held["friction_utilisation_max"].to_numpy() <= 1.0 + 1e-6)
    infeasible = dask_rows[dask_rows["status"] == "infeasible"]
    assert set(infeasible["terrain.angle_deg"]) == {15.0} and set(infeasible["constraint"]) == {"friction"}
    assert infeasible["infeasible_time"].notna().all()


def test_metrics_match_the_run_summary_and_the_planned_travel(tmp_path: Path) -> None:
    spec = spec_from_mapping({**_walk_spec(tmp_path), "run": {"save_results": True, "impacts": True}}, tmp_path)
    resolver = Resolver(spec, tmp_path / "robots")
    task = resolver.resolve({"terrain.angle_deg": 0.0, "payload": 2.0})
    outcome = evaluate_point(task)
    row, results = outcome.row, outcome.results
    assert isinstance(results, Results) and row["status"] == "feasible"
    summary = summarize(results)  # the CLI's summary, computed independently
    for jt in ("coxa", "femur", "tibia"):
        assert row[f"peak_torque_{jt}"] == pytest.approx(
            max(leg[jt] for leg in summary["peak_torque_outside_impacts"].values()), rel=1e-12)
        assert 0.0 < row[f"rms_torque_{jt}"] <= row[f"peak_torque_{jt}"]
    assert row["energy"] == pytest.approx(summary["energy_total"], rel=1e-12)
    assert row["peak_sum_fz"] == pytest.approx(summary["sum_fz_outside_impacts"]["max"], rel=1e-12)
    # straight walk: the trunk travels speed x (n T_c - T_s / 2) (the ramps' cubic steps give back
    # half their duration each; scenario module docstring)
    s = resolver.resolve({"terrain.angle_deg": 0.0, "payload": 2.0})
    from hexapod_pin.sweep.points import scenario_of

    sc = scenario_of(s, tmp_path / "w")
    travel = sc.motion.speed * (sc.n_cycles * sc.cycle_time - sc.start_offset)
    assert row["distance"] == pytest.approx(travel, rel=1e-9)
    assert row["cost_of_transport"] == pytest.approx(row["energy"] / (row["weight"] * travel), rel=1e-9)
    assert row["peak_sum_fz_impacts"] > row["weight"]  # touchdown spikes


def _spec_file(tmp_path: Path, standing: Path, n: int) -> Path:
    path = tmp_path / "resume.toml"
    path.write_text(textwrap.dedent(f"""
        [sweep]
        name = "resume"
        base = "{standing}"
        [run]
        impacts = false
        [[axis]]
        field = "terrain.angle_deg"
        range = {{ start = 0.0, stop = 7.0, num = {n} }}
        """))
    return path


#: Runs scripts/sweep.py in a child process whose in-process executor holds the point after the
#: first ``HOLD`` ones (writing its pid to MARKER first): the test kills the client there, with
#: exactly that point in flight, instead of racing a poll loop against ~20 ms points.
_HELD_CLIENT = """
import os, runpy, sys, time
import hexapod_pin.sweep.executors as executors
real, started = executors.evaluate_point, []
def held(task):
    if len(started) == HOLD:
        with open(MARKER + ".tmp", "w") as f:
            f.write(str(os.getpid()))
        os.replace(MARKER + ".tmp", MARKER)
        time.sleep(600)
    started.append(task.point_hash)
    return real(task)
executors.evaluate_point = held
sys.argv = [SCRIPT, *ARGS]
runpy.run_path(SCRIPT, run_name="__main__")
"""


def _wait_for(path: Path, proc: subprocess.Popen | None = None, timeout: float = 240.0) -> str:
    deadline = time.monotonic() + timeout
    while not path.is_file():
        assert proc is None or proc.poll() is None, "the sweep ended before the held point"
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.02)
    return path.read_text()


def test_resume_after_killing_the_client_computes_no_point_twice(tmp_path: Path, standing: Path) -> None:
    spec_path = _spec_file(tmp_path, standing, 8)
    out, marker, hold = tmp_path / "out", tmp_path / "held", 3
    script = str(ROOT / "scripts" / "sweep.py")
    args = ["run", str(spec_path), "--out", str(out), "--workers", "0", "--quiet", "--no-plots"]
    code = f"HOLD, MARKER, SCRIPT, ARGS = {hold}, {str(marker)!r}, {script!r}, {args!r}\n" + _HELD_CLIENT
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        assert int(_wait_for(marker, proc)) == proc.pid  # the client is computing point 4 of 8
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    first = read_points_table(out).to_pandas()
    assert len(first) == hold  # every finished point was written; only the one in flight is lost
    report = run_sweep(load_spec(spec_path), out, workers=0, progress=False, plots=False)
    assert report.points == 8 and report.reused == hold
    assert set(report.computed_hashes).isdisjoint(first["point_hash"])
    assert report.computed == 8 - hold
    table = read_points_table(out).to_pandas()
    assert len(table) == 8 and table["point_hash"].is_unique  # every point once, compacted
    again = read_points(out).set_index("point_hash")
    assert (again.loc[first["point_hash"], "run_id"].to_numpy() == first["run_id"].to_numpy()).all()
    report = run_sweep(load_spec(spec_path), out, workers=0, progress=False, plots=False)
    assert report.computed == 0 and report.reused == 8


def test_boundary_search_brackets_the_standing_friction_limit(tmp_path: Path, standing: Path) -> None:
    # Standing still on a slope of angle a, the feet must hold the weight's downhill part m g sin a
    # with normal forces summing to m g cos a. The QP's stick rows are the pyramid inscribed in the
    # cone, |F_x|, |F_y| <= (mu_s / sqrt 2) F_n per foot in the terrain frame G, whose y axis is the
    # uphill direction here: summed over the feet, m g sin a <= (mu_s / sqrt 2) m g cos a, so
    # tan a <= mu_s / sqrt 2, and equality is reachable (every foot at the same ratio). The limit
    # is a* = atan(mu_s / sqrt 2): 11.98 deg for Table I's mu_s = 0.3, 19.47 deg for 0.5.
    tolerance = 0.1
    spec = spec_from_mapping({
        "sweep": {"name": "friction", "base": str(standing)}, "run": {"impacts": False},
        "set": {"params": {"friction": {"mu_dynamic": 0.1}}},
        "axis": [{"field": "mu_s", "values": [0.3, 0.5]}],
        "search": {"field": "terrain.angle_deg", "low": 0.0, "high": 30.0, "tolerance": tolerance},
    }, tmp_path)
    report = run_sweep(spec, tmp_path / "out", workers=0, progress=False, plots=True)
    bounds = read_boundaries(tmp_path / "out").set_index("mu_s")
    for mu in (0.3, 0.5):
        line = bounds.loc[mu]
        limit = math.degrees(math.atan(mu / math.sqrt(2.0)))
        assert line["status"] == "bracketed" and line["feasible_side"] == "below"
        assert line["feasible_value"] <= limit < line["infeasible_value"]
        assert line["infeasible_value"] - line["feasible_value"] <= tolerance
        assert abs(line["boundary"] - limit) <= tolerance / 2
    points = read_points(tmp_path / "out")
    assert set(points.loc[points["status"] == "infeasible", "constraint"]) == {"friction"}
    assert report.computed == len(points) == 2 * spec.search.max_probes
    assert report.plots == [tmp_path / "out" / "plots" / "friction_boundary.png"] and report.plots[0].is_file()


def test_a_crashing_point_is_recorded_and_the_sweep_goes_on(tmp_path: Path, standing: Path, monkeypatch) -> None:
    import hexapod_pin.pipeline as pipeline

    real_run = pipeline.run

    def flaky(scenario, **kwargs):  # noqa: ANN001, ANN202
        if abs(scenario.terrain.angle_deg - 4.0) < 1e-9:
            raise RuntimeError("solver exploded\nsecond line")
        return real_run(scenario, **kwargs)

    monkeypatch.setattr(pipeline, "run", flaky)
    spec = spec_from_mapping({"sweep": {"name": "crash", "base": str(standing)},
                              "run": {"impacts": False, "save_results": True},
                              "axis": [{"field": "terrain.angle_deg", "values": [0.0, 4.0, 8.0]}]}, tmp_path)
    report = run_sweep(spec, tmp_path / "out", workers=0, progress=False, plots=False)
    assert report.statuses == {"feasible": 2, "error": 1}
    rows = read_points(tmp_path / "out").set_index("terrain.angle_deg")
    row = rows.loc[4.0]
    assert row["error"] == "RuntimeError: solver exploded" and not row["feasible"]
    assert not (tmp_path / "out" / "results" / row["point_hash"]).exists()
    for angle in (0.0, 8.0):  # each finished point's full Results beside its row
        res = Results.load(tmp_path / "out" / "results" / rows.loc[angle, "point_hash"])
        assert rows.loc[angle, "n_samples"] == res.n_steps
        assert rows.loc[angle, "peak_torque_with_impacts"] == np.abs(res.joint_torque).max()
    monkeypatch.setattr(pipeline, "run", real_run)  # a re-run retries the error only
    report = run_sweep(spec, tmp_path / "out", workers=0, progress=False, plots=False)
    assert report.computed == 1 and report.statuses == {"feasible": 3}
    assert len(read_points(tmp_path / "out")) == 3


def test_two_sweeps_merge_when_compatible_and_are_refused_otherwise(tmp_path: Path, standing: Path) -> None:
    out = tmp_path / "out"

    def spec(name: str, field: str, values: list) -> object:
        return spec_from_mapping({"sweep": {"name": name, "base": str(standing)}, "run": {"impacts": False},
                                  "axis": [{"field": field, "values": values}]}, tmp_path)

    run_sweep(spec("a", "terrain.angle_deg", [0.0, 3.0]), out, workers=0, progress=False, plots=False)
    report = run_sweep(spec("b", "terrain.angle_deg", [3.0, 6.0]), out, workers=0, progress=False, plots=False)
    assert report.computed == 1 and report.reused == 1  # the shared point is computed once
    assert len(read_points(out)) == 3
    assert sorted(read_points(out, sweep="b")["terrain.angle_deg"]) == [3.0, 6.0]
    manifest = out / "sweep.json"  # a dataset whose column has another type (e.g. an older format)
    data = json.loads(manifest.read_text())
    data["columns"]["terrain.angle_deg"] = "string"
    manifest.write_text(json.dumps(data))
    before = (manifest.read_bytes(), sorted(p.name for p in (out / "points").iterdir()))
    with pytest.raises(ParameterError, match="column 'terrain.angle_deg'"):
        run_sweep(spec("c", "terrain.angle_deg", [1.0]), out, workers=0, progress=False, plots=False)
    with SweepDataset(out, "x"), pytest.raises(ParameterError, match="locked"):  # another sweep writing
        run_sweep(spec("d", "terrain.angle_deg", [1.0]), out, workers=0, progress=False, plots=False)
    # refused sweeps wrote nothing: the manifest is as it was, no point of theirs ran
    assert (manifest.read_bytes(), sorted(p.name for p in (out / "points").iterdir())) == before
    other = tmp_path / "not_a_dataset"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match="no sweep.json"):
        run_sweep(spec("e", "terrain.angle_deg", [1.0]), other, workers=0, progress=False, plots=False)
    times = read_points(out)[["wall_time", "cpu_time"]].to_numpy()
    assert np.isfinite(times).all() and (times > 0).all() and (times[:, 1] <= times[:, 0] + 1e-3).all()


def _hold_point_once(angle_deg: float, marker: str) -> None:
    """On a worker: the first run of the point at ``angle_deg`` (on any worker) writes this process's
    pid to ``marker`` and sleeps; the point's later runs and all other points run normally."""
    import hexapod_pin.pipeline as pipeline

    real = getattr(pipeline, "_real_run", pipeline.run)
    pipeline._real_run = real

    def held(scenario, **kwargs):  # noqa: ANN001, ANN202
        if abs(scenario.terrain.angle_deg - angle_deg) < 1e-9:
            try:
                fd = os.open(marker + ".claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return real(scenario, **kwargs)
            os.close(fd)
            Path(marker + ".tmp").write_text(str(os.getpid()))
            os.replace(marker + ".tmp", marker)
            time.sleep(600)
        return real(scenario, **kwargs)

    pipeline.run = held


def _restore_run() -> None:
    import hexapod_pin.pipeline as pipeline

    pipeline.run = getattr(pipeline, "_real_run", pipeline.run)


@pytest.mark.parametrize("shared_dir", [False, True], ids=["client-writes", "workers-write"])
def test_killing_a_worker_mid_point_loses_nothing_and_computes_no_point_twice(
        tmp_path: Path, standing: Path, cluster: DaskExecutor, shared_dir: bool) -> None:
    # Last test on the module's cluster. The worker that starts the 5 deg point is SIGKILLed while
    # it computes it; the nanny starts a new worker and the scheduler reruns that worker's points.
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the worker functions travel by value
    client, marker = cluster.client, tmp_path / "held"
    client.wait_for_workers(2, timeout=120)  # the first parameter's victim replaced
    pids_before = set(client.run(os.getpid).values())
    client.run(_hold_point_once, 5.0, str(marker))
    spec = load_spec(_spec_file(tmp_path, standing, 8))  # 0, 1, ..., 7 deg
    out, result = tmp_path / "out", {}

    def sweep() -> None:
        result["report"] = run_sweep(spec, out, scheduler=cluster.cluster.scheduler_address, progress=False,
                                     plots=False, shared_dir=shared_dir)

    thread = threading.Thread(target=sweep)
    thread.start()
    try:
        victim = int(_wait_for(marker))
        assert victim in pids_before
        os.kill(victim, signal.SIGKILL)
        written = read_points_table(out)  # the points finished before the kill
        written = {} if written is None else dict(zip(written["point_hash"].to_pylist(),
                                                      written["finished_at"].to_pylist(), strict=True))
    finally:
        thread.join(timeout=300)
        client.run(_restore_run)
    assert not thread.is_alive(), "the sweep did not complete after the worker died"
    report = result["report"]
    assert report.computed == 8 and report.reused == 0 and report.statuses == {"feasible": 8}
    table = read_points_table(out).to_pandas()
    assert len(table) == 8 and table["point_hash"].is_unique  # each point written once
    held = table.set_index("terrain.angle_deg").loc[5.0]
    assert not held["worker"].endswith(f":{victim}")  # the held point was rerun by another worker
    assert victim not in set(client.run(os.getpid).values())  # replaced by the nanny
    assert len(written) < 8  # killed mid-sweep; the rows written before the kill are kept as they were
    assert dict(zip(table["point_hash"], table["finished_at"], strict=True)).items() >= written.items()
    report = run_sweep(spec, out, scheduler=cluster.cluster.scheduler_address, progress=False, plots=False)
    assert report.computed == 0 and report.reused == 8


def _log_runs_and_die_after_a_store(log: str, claim: str) -> None:
    """On a worker: every point run appends its angle to ``log``; the first chunk file written
    (on any worker: it creates ``claim``) is followed by the end of the worker process, before
    the task returns -- the file is in the dataset, the scheduler never hears of it."""
    import hexapod_pin.pipeline as pipeline
    from hexapod_pin.sweep.dataset import ChunkSink

    real = getattr(pipeline, "_real_run", pipeline.run)
    pipeline._real_run = real
    real_store = getattr(ChunkSink, "_real_store", ChunkSink.store)
    ChunkSink._real_store = real_store

    def logged(scenario, **kwargs):  # noqa: ANN001, ANN202
        with open(log, "a") as fh:
            fh.write(f"{scenario.terrain.angle_deg}\n")
        return real(scenario, **kwargs)

    def store_and_die(self, name, tasks, outcomes):  # noqa: ANN001, ANN202
        done = real_store(self, name, tasks, outcomes)
        try:
            os.close(os.open(claim, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return done
        os._exit(70)

    pipeline.run = logged
    ChunkSink.store = store_and_die


def _restore_store() -> None:
    from hexapod_pin.sweep.dataset import ChunkSink

    ChunkSink.store = getattr(ChunkSink, "_real_store", ChunkSink.store)


def test_a_worker_dying_after_writing_its_chunk_costs_no_recomputation(
        tmp_path: Path, standing: Path, cluster: DaskExecutor) -> None:
    # The workers write their chunks (shared_dir). The worker that writes the first chunk's file
    # dies before its task returns; the scheduler reruns the task elsewhere, which finds the
    # file (named by the task) and returns its points without running them: every point run once.
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    client, log, claim = cluster.client, tmp_path / "runs.log", tmp_path / "claimed"
    client.wait_for_workers(2, timeout=120)
    client.run(_log_runs_and_die_after_a_store, str(log), str(claim))
    spec = load_spec(_spec_file(tmp_path, standing, 8))  # 0, 1, ..., 7 deg
    try:
        report = run_sweep(spec, tmp_path / "out", scheduler=cluster.cluster.scheduler_address, progress=False,
                           plots=False, chunk=2, shared_dir=True)
    finally:
        client.run(_restore_run)
        client.run(_restore_store)
    assert claim.is_file()  # a worker did die after a chunk's rename
    assert report.computed == 8 and report.tasks == 4 and report.statuses == {"feasible": 8}
    runs = sorted(float(x) for x in log.read_text().split())
    assert runs == [float(a) for a in range(8)]  # no point run twice, none lost
    table = read_points_table(tmp_path / "out").to_pandas()
    assert len(table) == 8 and table["point_hash"].is_unique
    assert len(list((tmp_path / "out" / "points").glob("sweep=*/pt-*.parquet"))) == 4  # one file a chunk


def test_a_localcluster_executor_lets_its_workers_write(tmp_path: Path, cluster: DaskExecutor) -> None:
    from hexapod_pin.sweep.executors import DaskExecutor as Executor

    with SweepDataset(tmp_path / "out", "s") as dataset:
        sink = dataset.sink({}, "run")
    assert cluster._local_cluster  # the module's cluster is the one a sweep starts by default
    import dask

    assert dask.config.get("distributed.deploy.lost-worker-timeout") == "300s"  # held while it is open
    remote = Executor.__new__(Executor)  # the attributes bind() reads, without a second cluster
    for local, shared, expected in ((True, None, sink), (False, None, None), (False, True, sink), (True, False, None)):
        remote._local_cluster = local
        remote.bind(sink, shared)
        assert remote._remote is expected and remote.sink is sink


def _exit_at_point(angle_deg: float) -> None:
    """On a worker: a run of the point at ``angle_deg`` ends the worker process (as a segfault would)."""
    import hexapod_pin.pipeline as pipeline

    real = getattr(pipeline, "_real_run", pipeline.run)
    pipeline._real_run = real

    def dying(scenario, **kwargs):  # noqa: ANN001, ANN202
        if abs(scenario.terrain.angle_deg - angle_deg) < 1e-9:
            os._exit(70)
        return real(scenario, **kwargs)

    pipeline.run = dying


def test_chunk_size_aims_at_half_a_second_and_keeps_the_tail_balanced(tmp_path: Path) -> None:
    from hexapod_pin.sweep.runner import CHUNK_SECONDS, chunk_size

    assert CHUNK_SECONDS == 0.5
    assert chunk_size(64, None, 1000, 2) == 1  # no point finished yet: one point a task
    assert chunk_size(64, 0.1, 1000, 2) == 5  # 0.5 s / 0.1 s
    assert chunk_size(64, 0.001, 1000, 2) == 64  # capped
    assert chunk_size(64, 0.1, 12, 2) == 3  # 12 left on 2 workers: at least 2 chunks each
    assert chunk_size(64, 0.1, 3, 2) == chunk_size(64, 2.0, 1000, 2) == chunk_size(1, 0.01, 1000, 2) == 1
    with pytest.raises(ParameterError, match="chunk"):
        run_sweep(spec_from_mapping({"sweep": {"name": "c", "base": "slope"},
                                     "axis": [{"field": "payload", "values": [1.0]}]}, Path(".")),
                  tmp_path / "unused", workers=0, chunk=0)
    assert not (tmp_path / "unused").exists()


def test_compaction_merges_the_point_files_from_its_threshold_on(tmp_path: Path) -> None:
    from hexapod_pin.sweep.dataset import COMPACT_MIN_FILES

    assert COMPACT_MIN_FILES == 32
    with SweepDataset(tmp_path / "out", "s") as dataset:
        for k in range(3):  # three chunks of 1, 2 and 3 rows
            dataset.write([{"point_hash": f"h{k}{j}", "status": "feasible", "energy": float(j),
                           "finished_at": 10.0 * k + j} for j in range(k + 1)],
                          {})
        assert dataset.compact(min_files=4) is None and len(list(dataset.partition.iterdir())) == 3
        before = read_points(tmp_path / "out").sort_values("point_hash").reset_index(drop=True)
        part = dataset.compact(min_files=3)
        assert part is not None and [p.name for p in dataset.partition.iterdir()] == [part.name]
    after = read_points(tmp_path / "out").sort_values("point_hash").reset_index(drop=True)
    assert len(after) == 6
    pd.testing.assert_frame_equal(before, after)


def _fail_at_points(exit_deg: float, raise_deg: float, claim: str) -> None:
    """On a worker: the first run of the point at ``exit_deg`` (on any worker: it creates ``claim``)
    ends the worker process; a run of the point at ``raise_deg`` raises."""
    import hexapod_pin.pipeline as pipeline

    real = getattr(pipeline, "_real_run", pipeline.run)
    pipeline._real_run = real

    def failing(scenario, **kwargs):  # noqa: ANN001, ANN202
        if abs(scenario.terrain.angle_deg - exit_deg) < 1e-9:
            try:
                os.close(os.open(claim, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return real(scenario, **kwargs)
            os._exit(70)
        if abs(scenario.terrain.angle_deg - raise_deg) < 1e-9:
            raise RuntimeError("solver exploded\nsecond line")
        return real(scenario, **kwargs)

    pipeline.run = failing


def test_chunked_tasks_record_a_crashing_point_and_the_rest_of_its_chunk(
        tmp_path: Path, standing: Path, cluster: DaskExecutor) -> None:
    # 8 points in chunks of 4: [0..3] and [4..7] deg. The 5 deg point raises inside its chunk: its
    # row has the one-line error, its chunk's other points are computed. The first run of the 3 deg
    # point kills its worker; with allowed_failures = 0 the scheduler gives that chunk up at once
    # (KilledWorker), and the sweep splits it and reruns its points one per task: all are computed
    # (without the split, the chunk's 4 points would be KilledWorker error rows).
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    client, scheduler = cluster.client, cluster.cluster.scheduler
    spec = load_spec(_spec_file(tmp_path, standing, 8))  # 0, 1, ..., 7 deg
    client.wait_for_workers(2, timeout=120)
    client.run(_fail_at_points, -1.0, 5.0, str(tmp_path / "unused"))  # first only the raising point
    allowed = scheduler.allowed_failures
    try:
        report = run_sweep(spec, tmp_path / "raise", scheduler=cluster.cluster.scheduler_address, progress=False,
                           plots=False, chunk=4)
        assert report.tasks == 2 and report.computed == 8
        rows = read_points(tmp_path / "raise").set_index("terrain.angle_deg")
        assert rows.loc[5.0, "status"] == "error" and rows.loc[5.0, "error"] == "RuntimeError: solver exploded"
        assert report.statuses == {"feasible": 7, "error": 1} and (rows.drop(index=5.0)["status"] == "feasible").all()
        assert len(read_points_table(tmp_path / "raise")) == 8  # every point once

        client.run(_fail_at_points, 3.0, 5.0, str(tmp_path / "claimed"))
        scheduler.allowed_failures = 0
        report = run_sweep(spec, tmp_path / "exit", scheduler=cluster.cluster.scheduler_address,
                           progress=False, plots=False, chunk=4)
    finally:
        scheduler.allowed_failures = allowed
        client.run(_restore_run)
    assert (tmp_path / "claimed").is_file()  # the 3 deg point did kill a worker
    # the dying chunk (and the other one if it was queued on the same worker) rerun one point a task
    assert report.tasks in (2 + 4, 2 + 4 + 4) and report.computed == 8
    assert report.statuses == {"feasible": 7, "error": 1}
    rows = read_points(tmp_path / "exit").set_index("terrain.angle_deg")
    assert rows.loc[5.0, "error"] == "RuntimeError: solver exploded" and rows.loc[3.0, "status"] == "feasible"
    table = read_points_table(tmp_path / "exit").to_pandas()
    assert len(table) == 8 and table["point_hash"].is_unique


def test_a_point_that_kills_its_worker_becomes_an_error_row_and_is_retried(
        tmp_path: Path, standing: Path, cluster: DaskExecutor) -> None:
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    client, scheduler = cluster.client, cluster.cluster.scheduler  # the LocalCluster's scheduler runs here
    client.wait_for_workers(2, timeout=120)
    client.run(_exit_at_point, 3.0)
    allowed = scheduler.allowed_failures
    scheduler.allowed_failures = 0  # a point is given up after one dead worker (default 3: after four)
    spec = load_spec(_spec_file(tmp_path, standing, 8))  # 0, 1, ..., 7 deg
    try:
        report = run_sweep(spec, tmp_path / "out", scheduler=cluster.cluster.scheduler_address, progress=False,
                           plots=False)
    finally:
        scheduler.allowed_failures = allowed
        client.run(_restore_run)
    rows = read_points(tmp_path / "out").set_index("terrain.angle_deg")
    errors = rows[rows["status"] == "error"]
    # the dying point is an error row; a point queued on the same worker when it died may be one too
    assert 3.0 in errors.index and len(errors) <= 2 and report.computed == 8
    assert errors["error"].str.startswith("KilledWorker: ").all() and (rows["status"] != "infeasible").all()
    assert report.statuses == {"feasible": 8 - len(errors), "error": len(errors)}
    report = run_sweep(spec, tmp_path / "out", scheduler=cluster.cluster.scheduler_address, progress=False,
                       plots=False)
    assert report.computed == len(errors) and report.reused == 8 - len(errors)  # only the errors are retried
    assert report.statuses == {"feasible": 8} and len(read_points(tmp_path / "out")) == 8
