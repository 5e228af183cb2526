"""Sweep fields: dotted paths into a scenario mapping or into the robot parameter file.

A field is named as in a scenario file, by its dotted path (``terrain.angle_deg``,
``motion.speed``, ``gait.kind``, ``torque_limit``, ``qp.friction_factor``, ``robot_file`` ...),
or, with the prefix ``params.``, into the ``[robot]`` table of the robot parameter file
(``params.friction.mu_static``, ``params.actuator.torque_limit``, ``params.payload.mass``).
Short names (:data:`ALIASES`):

* ``payload`` [kg]: the payload's mass with its inertia scaled in proportion (the same box of
  uniform density): ``params.payload.mass`` and ``params.payload.inertia``;
* ``mu_s`` [-]: the static friction coefficient of the ground, ``params.friction.mu_static``.

Nothing is checked here beyond the path's syntax: the values are validated by building the
point's :class:`~hexapod_pin.scenario.Scenario` (and :class:`~hexapod_pin.params.RobotParams`)
through the same mapping -> dataclass path as a scenario file, so the messages are a scenario
file's.
"""

from __future__ import annotations

import copy
import re
from typing import Any, Literal, NamedTuple

from hexapod_pin.errors import ParameterError

PARAMS_PREFIX = "params."
#: Short field names -> the dotted path they stand for.
ALIASES: dict[str, str] = {"payload": "params.payload.mass", "mu_s": "params.friction.mu_static"}
_PART = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class FieldRef(NamedTuple):
    """A resolved field name: where it points and how a value is applied."""

    name: str  # as written in the spec (the dataset column)
    target: Literal["scenario", "params"]
    path: tuple[str, ...]  # keys inside the scenario mapping or the robot file's [robot] table
    scale_inertia: bool  # ``payload``: scale the inertia with the mass


def parse_field(name: object, where: str = "field") -> FieldRef:
    """Check a field name's syntax and resolve aliases; ParameterError names ``where``."""
    if not isinstance(name, str) or not name:
        raise ParameterError(where, name, "a dotted scenario field path such as 'terrain.angle_deg'")
    full = ALIASES.get(name, name)
    target: Literal["scenario", "params"] = "scenario"
    body = full
    if full.startswith(PARAMS_PREFIX):
        target, body = "params", full[len(PARAMS_PREFIX):]
    parts = tuple(body.split("."))
    if not all(_PART.match(p) for p in parts):
        raise ParameterError(where, name, "a dotted path of identifiers (e.g. 'terrain.angle_deg', "
                             "'params.payload.mass')")
    return FieldRef(name, target, parts, name == "payload")


def get_path(mapping: dict[str, Any], path: tuple[str, ...], name: str) -> Any:
    """The value at ``path`` in a nested mapping; ParameterError naming ``name`` when absent."""
    node: Any = mapping
    for k, key in enumerate(path):
        if not isinstance(node, dict) or key not in node:
            where = ".".join(path[:k + 1])
            raise ParameterError(name, None, f"a field present in the resolved mapping ({where} is not set)")
        node = node[key]
    return node


def set_path(mapping: dict[str, Any], path: tuple[str, ...], value: Any, name: str) -> dict[str, Any]:
    """A copy of ``mapping`` with ``value`` at ``path`` (missing tables are created). The tables
    along ``path`` are copied, the others shared with ``mapping`` (neither is modified)."""
    out = dict(mapping)
    node = out
    for k, key in enumerate(path[:-1]):
        child = node.get(key)
        if child is None:
            child = {}
        if not isinstance(child, dict):
            where = ".".join(path[:k + 1])
            raise ParameterError(name, value, f"a path into a table ({where} is a value, not a table)")
        child = node[key] = dict(child)
        node = child
    node[path[-1]] = copy.deepcopy(value)
    return out


def unset_path(mapping: dict[str, Any], path: tuple[str, ...]) -> dict[str, Any]:
    """A copy of ``mapping`` without the key at ``path`` (nothing happens when it is absent)."""
    out = copy.deepcopy(mapping)
    node: Any = out
    for key in path[:-1]:
        node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            return out
    node.pop(path[-1], None)
    return out


def flatten(mapping: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables -> {dotted path: leaf value} (a TOML ``[set]`` table with dotted keys)."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def apply_param(params: dict[str, Any], ref: FieldRef, value: Any, base: dict[str, Any]) -> dict[str, Any]:
    """Set a ``params.`` field in the robot file's ``[robot]`` mapping; ``payload`` also scales
    the payload inertia by ``value / base mass`` (``base``: the unmodified mapping)."""
    out = set_path(params, ref.path, value, ref.name)
    if ref.scale_inertia:
        try:
            ratio = float(value) / float(base["payload"]["mass"])
            out["payload"]["inertia"] = [ratio * float(j) for j in base["payload"]["inertia"]]
        except (TypeError, ValueError, KeyError, ZeroDivisionError):
            pass  # a bad mass is reported by the parameter validation, naming the field
    return out
