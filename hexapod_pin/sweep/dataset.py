"""The sweep dataset: a hive-partitioned Parquet dataset of one row per point, written point by point.

Layout of a dataset directory::

    sweep.json                       manifest: the sweeps written here (spec text, axes, columns)
    points/sweep=<id>/pt-<hash>-<n>-<tag>.parquet   one file per finished chunk of n points
                                                     (from its first point's hash), written atomically
    points/sweep=<id>/part-<n>.parquet    compacted fragments (after a sweep completes with at
                                          least COMPACT_MIN_FILES point files)
    boundaries/<id>.parquet          boundary-search results (one row per line)
    robots/<sha256>.toml             the robot parameter files the points used (content-addressed)
    results/<hash>/results.npz       optional full Results of each point
    plots/*.png                      figures

A chunk's file appears only once it is complete (temporary file + rename), so killing the
client or a worker loses at most the points in flight. The file is written by a
:class:`ChunkSink`: on the worker that computed the chunk when the workers see the directory
(the LocalCluster, in process), else on the client from the rows the task returns; its name
comes from the task, so a task rerun after its worker died past the rename finds its file and
computes nothing again. Rows are keyed by ``point_hash``: a point
present twice (a crash between a compaction's write and its deletes, or a point retried after an
``error``: its new row goes to a new file) is read once (a non-error row first, then the newest).
``pandas.read_parquet(points/)`` reads it too; :func:`read_points` unifies the schemas of all
fragments and de-duplicates.

Two sweeps into one directory: a second sweep is merged when its axis columns have the types
they already have there (points shared by hash are computed once); otherwise it is refused, as is
any sweep while another one holds the directory's lock.
"""

from __future__ import annotations

import fcntl
import json
import os
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import pyarrow as pa
import pyarrow.parquet as pq

from hexapod_pin.errors import ParameterError
from hexapod_pin.io import atomic_path, atomic_write_text, ensure_writable_dir

if TYPE_CHECKING:
    from hexapod_pin.sweep.evaluate import PointOutcome
    from hexapod_pin.sweep.points import PointTask

FORMAT = "hexapod_pin.sweep/1"
#: A sweep's point files are merged into one part file when it completes with at least this many
#: (fewer small files read in less time than merging them takes: ~5 ms a file).
COMPACT_MIN_FILES = 32
_CORE_TYPES: dict[str, pa.DataType] = {
    "point_hash": pa.string(), "package_version": pa.string(), "line": pa.string(), "status": pa.string(),
    "feasible": pa.bool_(), "constraint": pa.string(), "infeasible_time": pa.float64(),
    "infeasible_step": pa.int64(), "infeasible_legs": pa.string(), "error": pa.string(), "worker": pa.string(),
    "wall_time": pa.float64(), "cpu_time": pa.float64(), "finished_at": pa.float64(), "run_id": pa.string(),
    "n_samples": pa.int64(), "relaxed_samples": pa.int64(), "scenario": pa.string(),
}


def value_type(value: Any) -> pa.DataType:
    """Arrow type of an axis value (tables and arrays are stored as JSON text)."""
    if isinstance(value, bool):
        return pa.bool_()
    if isinstance(value, int):
        return pa.int64()
    if isinstance(value, float):
        return pa.float64()
    return pa.string()


def _cell(value: Any) -> Any:
    return json.dumps(value, sort_keys=True) if isinstance(value, (list, dict, tuple)) else value


def rows_table(rows: list[dict[str, Any]], axis_types: dict[str, pa.DataType]) -> pa.Table:
    """Rows as an Arrow table with the dataset's column types (metrics float64, nullable; the
    columns of all rows, in the order they first appear; a row without a column has null there)."""
    fields = []
    for name in dict.fromkeys(k for row in rows for k in row):
        tp = _CORE_TYPES.get(name) or axis_types.get(name)
        fields.append(pa.field(name, tp if tp is not None else pa.float64()))
    schema = pa.schema(fields)
    return pa.Table.from_pylist([{k: _cell(v) for k, v in row.items()} for row in rows], schema=schema)


def write_rows(path: Path, rows: list[dict[str, Any]], axis_types: dict[str, pa.DataType]) -> Path:
    """Write ``rows`` as the Parquet file ``path``, atomically (temporary file + rename)."""
    with atomic_path(path) as tmp:
        pq.write_table(rows_table(rows, axis_types), tmp)
    return path


class PointDone(NamedTuple):
    """What the driver learns of a finished point (its row is in the dataset)."""

    point_hash: str
    status: str
    wall_time: float | None  # [s] on its worker; None when the point never ran (its worker died)
    error: str | None


def chunk_stem(first_hash: str, size: int) -> str:
    """A new chunk's file name stem: its first point's hash, its size, a random tag (``pt-<stem>.parquet``)."""
    return f"{first_hash[:16]}-{size}-{uuid.uuid4().hex[:8]}"


def _done(row: dict[str, Any]) -> PointDone:
    return PointDone(str(row["point_hash"]), str(row["status"]), row.get("wall_time"), row.get("error"))


@dataclass(frozen=True)
class ChunkSink:
    """Writes finished chunks into one sweep's partition (picklable: sent to the workers).

    ``partition`` and ``results`` are absolute directory paths; ``run_id`` and the scenario JSON
    complete each point's row.
    """

    partition: str
    results: str
    axis_types: dict[str, pa.DataType]
    run_id: str

    def path(self, name: str) -> Path:
        return Path(self.partition) / f"pt-{name}.parquet"

    def stored(self, name: str) -> list[PointDone] | None:
        """The points of chunk ``name`` if its file is already written (a rerun task), else None."""
        path = self.path(name)
        if not path.is_file():
            return None
        cols = ["point_hash", "status", "wall_time", "error"]
        return [_done(r) for r in pq.read_table(path, columns=cols).to_pylist()]

    def store(self, name: str, tasks: Sequence[PointTask], outcomes: Sequence[PointOutcome]) -> list[PointDone]:
        """Write a chunk's rows (one file, atomically) and Results; return what the driver needs."""
        rows = [dict(outcome.row, run_id=self.run_id,
                     scenario=json.dumps(task.scenario_mapping, sort_keys=True, default=str))
                for task, outcome in zip(tasks, outcomes, strict=True)]
        for task, outcome in zip(tasks, outcomes, strict=True):
            if outcome.results is not None:
                outcome.results.save(Path(self.results) / task.point_hash)
        os.makedirs(self.partition, exist_ok=True)
        write_rows(self.path(name), rows, self.axis_types)
        return [_done(row) for row in rows]


def _fragments(root: Path) -> list[Path]:
    return sorted(p for p in (root / "points").glob("sweep=*/*.parquet") if not p.name.startswith("."))


def read_points_table(root: str | Path) -> pa.Table | None:
    """Every row of a dataset (schemas unified, ``sweep`` from the partition), not de-duplicated."""
    tables = []
    for path in _fragments(Path(root)):
        table = pq.read_table(path)
        sweep = path.parent.name.split("=", 1)[1]
        tables.append(table.append_column("sweep", pa.array([sweep] * table.num_rows, pa.string())))
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="permissive")


def sweeps(root: str | Path) -> dict[str, dict[str, Any]]:
    """The sweeps recorded in a dataset's manifest, by sweep id (empty when there is none)."""
    manifest = Path(root) / "sweep.json"
    return json.loads(manifest.read_text()).get("sweeps", {}) if manifest.is_file() else {}


def read_points(root: str | Path, sweep: str | None = None):  # noqa: ANN201 - pandas.DataFrame
    """The dataset as a pandas DataFrame, one row per point hash (module docstring); with ``sweep``
    (an id or a name from the manifest) only that sweep's points, including those it reused."""
    import pandas as pd

    table = read_points_table(root)
    if table is None:
        return pd.DataFrame()
    df = table.to_pandas()
    df["_rank"] = (df["status"] != "error").astype(int)
    df = df.sort_values(["_rank", "finished_at"]).drop_duplicates("point_hash", keep="last")
    df = df.drop(columns="_rank").sort_values("finished_at").reset_index(drop=True)
    if sweep is not None:
        known = sweeps(root)
        info = known.get(sweep) or next((v for v in known.values() if v.get("name") == sweep), None)
        if info is None:
            raise ParameterError("sweep", sweep, "a sweep id or name of this dataset (" + ", ".join(
                f"{k} ({v.get('name')})" for k, v in known.items()) + ")")
        df = df[df["point_hash"].isin(set(info.get("point_hashes", [])))].reset_index(drop=True)
    return df


def read_boundaries(root: str | Path):  # noqa: ANN201 - pandas.DataFrame
    """Every boundary-search line of a dataset (column ``sweep`` names its sweep)."""
    import pandas as pd

    frames = []
    for path in sorted((Path(root) / "boundaries").glob("*.parquet")):
        df = pq.read_table(path).to_pandas()
        df["sweep"] = path.stem
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


class SweepDataset:
    """A dataset directory opened for writing by one sweep (holds its lock until :meth:`close`)."""

    def __init__(self, root: str | Path, sweep_id: str) -> None:
        self.root = ensure_writable_dir(root)
        self.sweep_id = sweep_id
        manifest = self.root / "sweep.json"
        ours = {".lock", "robots", "points"}  # what an interrupted first open leaves behind
        if not manifest.is_file() and any(p.name not in ours for p in self.root.iterdir()):
            raise ParameterError("out", str(self.root), "an empty directory or a sweep dataset (no sweep.json here)")
        self._lock = open(self.root / ".lock", "a+")  # noqa: SIM115 - held for the object's lifetime
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ParameterError("out", str(self.root), "a dataset no other sweep is writing (it is locked)") from None
        empty: dict[str, Any] = {"format": FORMAT, "columns": {}, "sweeps": {}}
        self.manifest: dict[str, Any] = json.loads(manifest.read_text()) if manifest.is_file() else empty
        if self.manifest.get("format") != FORMAT:
            self.close()
            raise ParameterError("out", str(self.root), f"a dataset of format {FORMAT}")
        self.partition = self.root / "points" / f"sweep={sweep_id}"  # created by the first point written
        self.robot_dir = ensure_writable_dir(self.root / "robots")

    def close(self) -> None:
        if not self._lock.closed:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def __enter__(self) -> SweepDataset:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def register(self, info: dict[str, Any], axis_types: dict[str, pa.DataType]) -> None:
        """Record this sweep in the manifest; refuse axis columns whose type differs from the dataset's."""
        columns = self.manifest["columns"]
        for name, tp in axis_types.items():
            old = columns.get(name)
            if old is not None and old != str(tp):
                raise ParameterError("out", str(self.root), f"a dataset whose column {name!r} has this sweep's "
                                     f"type {tp} (it has {old}): write this sweep to another directory")
        columns.update({name: str(tp) for name, tp in axis_types.items()})
        entry = self.manifest["sweeps"].setdefault(self.sweep_id, {"created": time.time()})
        entry.update(info)
        self._save_manifest()

    def _save_manifest(self) -> None:
        atomic_write_text(self.root / "sweep.json", json.dumps(self.manifest, indent=2, default=str) + "\n")

    def finish(self, info: dict[str, Any]) -> None:
        """Update this sweep's manifest entry (counts, finish time) and compact its fragments."""
        self.manifest["sweeps"][self.sweep_id].update(info, finished=time.time())
        self._save_manifest()
        self.compact()

    def existing(self) -> dict[str, dict[str, Any]]:
        """Rows already in the dataset (any sweep), by point hash."""
        df = read_points(self.root)
        if df.empty:
            return {}
        return {str(r["point_hash"]): r for r in df.to_dict("records")}

    def write(self, rows: list[dict[str, Any]], axis_types: dict[str, pa.DataType]) -> Path:
        """Write the rows of one finished chunk atomically, as one new file (module docstring)."""
        name = f"pt-{chunk_stem(str(rows[0]['point_hash']), len(rows))}.parquet"
        return write_rows(ensure_writable_dir(self.partition) / name, rows, axis_types)

    def sink(self, axis_types: dict[str, pa.DataType], run_id: str) -> ChunkSink:
        """The writer of this sweep's chunks (absolute paths: it may run on a worker)."""
        return ChunkSink(str(self.partition.resolve()), str((self.root / "results").resolve()), axis_types, run_id)

    def compact(self, min_files: int = COMPACT_MIN_FILES) -> Path | None:
        """Merge this sweep's point files into one part file (written before the point files go),
        when there are at least ``min_files`` (and at least 2)."""
        points = sorted(self.partition.glob("pt-*.parquet"))
        if len(points) < max(2, min_files):
            return None
        table = pa.concat_tables([pq.read_table(p) for p in points], promote_options="permissive")
        path = self.partition / f"part-{uuid.uuid4().hex[:12]}.parquet"
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        for p in points:
            os.unlink(p)
        return path

    def write_boundary(self, rows: list[dict[str, Any]]) -> Path:
        """This sweep's boundary-search lines (one row each), replacing the previous file."""
        path = ensure_writable_dir(self.root / "boundaries") / f"{self.sweep_id}.parquet"
        table = pa.Table.from_pylist([{k: _cell(v) for k, v in r.items()} for r in rows])
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        return path
