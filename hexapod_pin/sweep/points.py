"""One sweep point: its fully resolved scenario, content hash and the task a worker runs.

A point's scenario is built exactly as a scenario file's: the base scenario's mapping
(:meth:`Scenario.to_mapping`), ``unset`` keys removed, the ``[set]`` overrides and the point's
axis values written at their dotted paths, then
:func:`~hexapod_pin.scenario.scenario_from_mapping` -- which validates every field with the
scenario file's messages. ``params.*`` fields edit the ``[robot]`` table of the scenario's robot
parameter file (``robot_file``, default Table I), validated as
:class:`~hexapod_pin.params.RobotParams` (errors name ``params.<field>``); the edited file is
content-addressed: written once as ``<robot_dir>/<sha256>.toml`` and sent to the workers as text,
so a remote worker needs no shared file system for it.

The point's hash is the SHA-256 of the canonical JSON of the resolved scenario mapping (every
default filled in, the robot file replaced by its content digest), the run options and the
package version: equal hashes mean the same computation.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import tomli_w

import hexapod_pin
from hexapod_pin.errors import ParameterError
from hexapod_pin.io import atomic_write_text
from hexapod_pin.params import RobotParams, default_params_path
from hexapod_pin.scenario import Scenario, load_scenario, scenario_from_mapping
from hexapod_pin.schema import from_mapping, read_toml, to_mapping
from hexapod_pin.sweep.fields import FieldRef, apply_param, get_path, set_path, unset_path
from hexapod_pin.sweep.spec import SweepSpec

#: Prefix of a robot file named by its content digest in a task's scenario mapping.
ROBOT_REF = "sha256:"


@dataclass(frozen=True)
class PointTask:
    """Everything a worker needs to run one point (picklable, no file references but absolute paths)."""

    point_hash: str
    scenario_mapping: dict[str, Any]  # resolved; robot_file = "sha256:<digest>"
    robot_text: str  # the robot parameter file's text
    axis_values: dict[str, Any]  # resolved values, by field name
    impacts: bool = True
    patch_moments: bool = True
    save_results: bool = False
    line: str | None = None  # boundary-search line id


@lru_cache(maxsize=32)
def _robot_table(path: str) -> dict[str, Any]:
    data = read_toml(path)
    table = data.get("robot")
    if not isinstance(table, dict):
        raise ParameterError("robot_file", path, "a robot parameter file with a [robot] table")
    return table


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def materialise_robot(text: str, directory: Path | None = None) -> Path:
    """The robot parameter file with this text, content-addressed (written once, atomically)."""
    directory = Path(tempfile.gettempdir()) / "hexapod_pin_sweep" / "robots" if directory is None else directory
    path = directory / f"{_digest(text)}.toml"
    if not path.is_file():
        os.makedirs(directory, exist_ok=True)
        atomic_write_text(path, text)
    return path


def scenario_of(task: PointTask, robot_dir: Path | None = None) -> Scenario:
    """Rebuild a task's :class:`Scenario` (the worker side of :meth:`Resolver.resolve`; not checked
    again: the client built and checked it from the same mapping and robot file text)."""
    mapping = dict(task.scenario_mapping)
    mapping["robot_file"] = str(materialise_robot(task.robot_text, robot_dir))
    return scenario_from_mapping(mapping, check=False)


def point_hash(resolved: dict[str, Any], impacts: bool, patch_moments: bool) -> str:
    """Content hash of a resolved scenario mapping with the run options and package version."""
    body = {"scenario": resolved, "impacts": impacts, "patch_moments": patch_moments,
            "version": hexapod_pin.__version__}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()


class Resolver:
    """Builds and validates the points of one spec; ``robot_dir`` receives the edited robot files."""

    def __init__(self, spec: SweepSpec, robot_dir: Path) -> None:
        self.spec = spec
        self.robot_dir = robot_dir
        mapping = load_scenario(spec.base).to_mapping()
        for ref in spec.unset:
            mapping = unset_path(mapping, ref.path) if ref.target == "scenario" else mapping
        self._base = mapping
        self._set = [(r, self._absolute(r, v)) for r, v in spec.overrides]
        self._robots: dict[str, tuple[RobotParams, str, str]] = {}  # params JSON -> params, file text, its path

    def _absolute(self, ref: FieldRef, value: Any) -> Any:
        if ref.target == "scenario" and ref.path == ("robot_file",) and isinstance(value, str):
            path = Path(value)
            return str(path if path.is_absolute() else (self.spec.base_dir / path).resolve())
        return value

    def resolve(self, values: dict[str, Any], line: str | None = None) -> PointTask:
        """The task of the point with these axis values; ParameterError (the scenario file's) if invalid."""
        assignments = self._set + [(self._ref(name), self._absolute(self._ref(name), v)) for name, v in values.items()]
        mapping = self._base
        for ref, value in assignments:
            if ref.target == "scenario":
                mapping = set_path(mapping, ref.path, value, ref.name)
        source = mapping.get("robot_file") or str(default_params_path())
        base_params = _robot_table(str(source))
        params_map = base_params
        for ref, value in assignments:
            if ref.target == "params":
                params_map = apply_param(params_map, ref, value, base_params)
        params, text, robot_path = self._robot(params_map)
        mapping = dict(mapping, robot_file=robot_path)
        scenario = scenario_from_mapping(mapping)
        resolved = scenario.to_mapping()
        resolved["robot_file"] = ROBOT_REF + _digest(text)
        run = self.spec.run
        resolved_values = {name: self._resolved_value(self._ref(name), v, resolved, params)
                           for name, v in values.items()}
        return PointTask(point_hash(resolved, run.impacts, run.patch_moments), resolved, text, resolved_values,
                         run.impacts, run.patch_moments, run.save_results, line)

    def _robot(self, params_map: dict[str, Any]) -> tuple[RobotParams, str, str]:
        """The validated parameters, the file text and its path, once per distinct ``[robot]`` table."""
        key = json.dumps(params_map, sort_keys=True, default=str)
        known = self._robots.get(key)
        if known is None:
            params = from_mapping(RobotParams, params_map, "params")
            text = tomli_w.dumps({"robot": params_map})
            known = self._robots[key] = (params, text, str(materialise_robot(text, self.robot_dir)))
        return known

    def _ref(self, name: str) -> FieldRef:
        for ref in self.spec.axes:
            if ref.field.name == name:
                return ref.field
        if self.spec.search is not None and self.spec.search.field.name == name:
            return self.spec.search.field
        raise ParameterError("axis", name, "a field of the spec's axes")  # a bug in the caller

    @staticmethod
    def _resolved_value(ref: FieldRef, given: Any, resolved: dict[str, Any], params: RobotParams) -> Any:
        if ref.path == ("robot_file",):
            return given
        source = resolved if ref.target == "scenario" else to_mapping(params)
        try:
            return get_path(source, ref.path, ref.name)
        except ParameterError:
            return given
