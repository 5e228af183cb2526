"""The result of a run: feet forces, moments, joint torques and power over time.

Arrays have a leading time axis (N samples); leg axes follow the robot's leg
order (1..6 for the hexapod); joints follow Pinocchio's order (leg by leg,
coxa-femur-tibia). All forces and moments are the ground's action on the feet,
in the world frame G0.

:meth:`Results.save` writes ``results.npz`` (everything, with metadata) and
``results.csv`` (one row per time step, pandas-readable, plain column names) and its units
sidecar ``results_units.csv`` (``column,unit,description``, one row per column of results.csv),
each atomically. :meth:`Results.load` fails with one :class:`~hexapod_pin.errors.ParameterError`
naming the file and what is wrong for anything that is not a complete results file.
"""

from __future__ import annotations

import csv as csv_module
import io
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_pin.errors import ParameterError
from hexapod_pin.io import atomic_path, atomic_write_text, ensure_writable_dir, write_npz

#: QP status codes stored in ``Results.qp_status``.
QP_SOLVED, QP_RELAXED, QP_NO_SUPPORT = 0, 1, 2


@dataclass
class Results:
    """Time series of one run.

    Attributes (N samples, n legs, m joints):
        time: (N,) [s].
        support: (N, n) bool, leg in support.
        in_impact: (N, n) bool, the sample lies in that leg's touchdown impact window.
        foot_force_in_world: (N, n, 3) [N], total ground force on each foot (QP part + impact).
        impact_force_in_world: (N, n, 3) [N], the known compliant impact part of it.
        foot_moment_in_world: (N, n, 3) [N m], foot-pad patch moment.
        joint_torque: (N, m) [N m].
        joint_velocity: (N, m) [rad/s], from the plan.
        qp_status: (N,) int, QP_SOLVED / QP_RELAXED / QP_NO_SUPPORT.
        qp_iterations: (N,) int (0: the last answer's active set gave the optimum, no backend call; docs/qp.md);
        qp_solve_time: (N,) [s]; qp_slack: (N,) max slack (relaxed solves).
        leg_names, joint_names: labels; weight: robot weight [N]; metadata: scenario text, versions...
        friction_utilisation: optional (N, n) [-], |F_t| / (f mu F_n) of each support foot (1 = on the
            friction pyramid the QP allows, f = qp.friction_factor); NaN off support. None = not computed.
        balance_margin: optional (N,), the trunk planner's balance margin per sample (distance of the
            required centroidal wrench to the boundary of the support set's wrench cone), in the unit
            ``metadata["balance_margin_unit"]`` (default :data:`BALANCE_MARGIN_UNIT`, N); NaN where not
            computed. None = not computed.
    """

    time: np.ndarray
    support: np.ndarray
    in_impact: np.ndarray
    foot_force_in_world: np.ndarray
    impact_force_in_world: np.ndarray
    foot_moment_in_world: np.ndarray
    joint_torque: np.ndarray
    joint_velocity: np.ndarray
    qp_status: np.ndarray
    qp_iterations: np.ndarray
    qp_solve_time: np.ndarray
    qp_slack: np.ndarray
    leg_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    weight: float
    metadata: dict[str, Any] = field(default_factory=dict)  # JSON values (json.loads types them Any)
    friction_utilisation: np.ndarray | None = None
    balance_margin: np.ndarray | None = None

    def __post_init__(self) -> None:
        n_steps = self.time.shape[0]
        n_legs, n_joints = len(self.leg_names), len(self.joint_names)
        shapes = {
            "support": (n_steps, n_legs),
            "in_impact": (n_steps, n_legs),
            "foot_force_in_world": (n_steps, n_legs, 3),
            "impact_force_in_world": (n_steps, n_legs, 3),
            "foot_moment_in_world": (n_steps, n_legs, 3),
            "joint_torque": (n_steps, n_joints),
            "joint_velocity": (n_steps, n_joints),
            "qp_status": (n_steps,),
            "qp_iterations": (n_steps,),
            "qp_solve_time": (n_steps,),
            "qp_slack": (n_steps,),
        }
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name))
            if value.shape != shape:
                raise ParameterError(f"results.{name}", value.shape, f"an array of shape {shape}")
            if value.dtype.kind == "f" and not np.all(np.isfinite(value)):
                raise ParameterError(f"results.{name}", "non-finite values", "finite numbers (no NaN/inf)")
        self._check_optional(n_steps, n_legs)

    def _check_optional(self, n_steps: int, n_legs: int) -> None:
        """The optional series: None, or float arrays of their shape holding finite values or NaN."""
        for name, shape in (("friction_utilisation", (n_steps, n_legs)), ("balance_margin", (n_steps,))):
            raw = getattr(self, name)
            if raw is None:
                continue
            value = np.asarray(raw)
            if value.shape != shape or value.dtype.kind not in "fiu":
                raise ParameterError(f"results.{name}", f"{value.dtype} array of shape {value.shape}",
                                     f"a float array of shape {shape}")
            value = value.astype(float)
            if np.isinf(value).any():
                raise ParameterError(f"results.{name}", "infinite values", "finite numbers or NaN")
            if name == "friction_utilisation" and (value < 0.0).any():
                raise ParameterError(f"results.{name}", float(np.nanmin(value)), "values >= 0 (or NaN)")
            setattr(self, name, value)

    # ------------------------------------------------------------------ derived quantities
    @property
    def n_steps(self) -> int:
        return int(self.time.shape[0])

    @property
    def joint_power(self) -> np.ndarray:
        """Mechanical power of each joint, torque x joint velocity [W], (N, m)."""
        return self.joint_torque * self.joint_velocity

    @property
    def energy_per_joint(self) -> np.ndarray:
        """Energy the actuators spend, integral of |power| over time (trapezoid) [J], (m,)."""
        return np.trapezoid(np.abs(self.joint_power), self.time, axis=0)

    @property
    def total_energy(self) -> float:
        """Sum of :attr:`energy_per_joint` [J]."""
        return float(self.energy_per_joint.sum())

    @property
    def force_sum_in_world(self) -> np.ndarray:
        """Sum of all feet forces, (N, 3) [N]."""
        return self.foot_force_in_world.sum(axis=1)

    @property
    def moment_sum_in_world(self) -> np.ndarray:
        """Sum of all foot-pad moments, (N, 3) [N m]."""
        return self.foot_moment_in_world.sum(axis=1)

    @property
    def any_impact(self) -> np.ndarray:
        """(N,) bool: some leg is in its touchdown impact window."""
        return np.any(self.in_impact, axis=1)

    @property
    def balance_margin_unit(self) -> str:
        """Unit of :attr:`balance_margin` (``metadata["balance_margin_unit"]``, default N)."""
        return str(self.metadata.get("balance_margin_unit", BALANCE_MARGIN_UNIT))

    # ------------------------------------------------------------------ tabular view
    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (one value per time step), the layout of ``results.csv``."""
        cols: dict[str, np.ndarray] = {"time": self.time}
        axes = "xyz"
        for k, leg in enumerate(self.leg_names):
            cols[f"{leg}_support"] = self.support[:, k].astype(int)
            cols[f"{leg}_impact"] = self.in_impact[:, k].astype(int)
            for a in range(3):
                cols[f"{leg}_F{axes[a]}"] = self.foot_force_in_world[:, k, a]
            for a in range(3):
                cols[f"{leg}_T{axes[a]}"] = self.foot_moment_in_world[:, k, a]
            for a in range(3):
                cols[f"{leg}_Fimpact{axes[a]}"] = self.impact_force_in_world[:, k, a]
        for j, name in enumerate(self.joint_names):
            cols[f"{name}_torque"] = self.joint_torque[:, j]
            cols[f"{name}_velocity"] = self.joint_velocity[:, j]
            cols[f"{name}_power"] = self.joint_power[:, j]
        cols["qp_status"] = self.qp_status
        cols["qp_iterations"] = self.qp_iterations
        cols["qp_solve_time"] = self.qp_solve_time
        cols["qp_slack"] = self.qp_slack
        if self.friction_utilisation is not None:
            for k, leg in enumerate(self.leg_names):
                cols[f"{leg}_friction_utilisation"] = self.friction_utilisation[:, k]
        if self.balance_margin is not None:
            cols["balance_margin"] = self.balance_margin
        return cols

    def column_units(self) -> dict[str, tuple[str, str]]:
        """Per column of :meth:`columns`: (unit, description); ``-`` = dimensionless or a flag/count."""
        units: dict[str, tuple[str, str]] = {}
        for name in self.columns():
            units[name] = _column_unit(name, self.leg_names, self.joint_names, self.balance_margin_unit)
        return units

    def to_dataframe(self):  # noqa: ANN201 - pandas.DataFrame
        """The :meth:`columns` as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    # ------------------------------------------------------------------ files
    def save(self, directory: str | Path, stem: str = "results") -> dict[str, Path]:
        """Write ``<stem>.npz`` and ``<stem>.csv`` into ``directory`` atomically; return their paths."""
        directory = ensure_writable_dir(directory)
        arrays = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)
                  if f.name not in _NON_ARRAYS and getattr(self, f.name) is not None}
        meta = {"leg_names": list(self.leg_names), "joint_names": list(self.joint_names), "weight": self.weight}
        meta.update(self.metadata)
        npz = directory / f"{stem}.npz"
        with atomic_path(npz) as tmp:
            write_npz(tmp, {"metadata": np.array(json.dumps(meta, default=str)), **arrays})
        cols = self.columns()
        header = ",".join(cols)
        table = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
        row_format = ",".join(["%.10g"] * table.shape[1])  # one %-format per row: half the time of one per value
        lines = [header] + [row_format % tuple(row) for row in table.tolist()]
        csv = atomic_write_text(directory / f"{stem}.csv", "\n".join(lines) + "\n")
        buffer = io.StringIO()
        writer = csv_module.writer(buffer, lineterminator="\n")
        writer.writerow(["column", "unit", "description"])
        writer.writerows([name, unit, desc] for name, (unit, desc) in self.column_units().items())
        units = atomic_write_text(directory / f"{stem}_units.csv", buffer.getvalue())
        return {"npz": npz, "csv": csv, "units": units}

    @classmethod
    def load(cls, path: str | Path) -> Results:
        """Read a ``results.npz`` written by :meth:`save` (or its directory).

        Anything else (missing, not a zip, truncated, a key or the metadata missing or garbled,
        arrays of the wrong shape) raises one ParameterError naming the file and what is wrong.
        """
        if not isinstance(path, (str, Path)):
            raise ParameterError("results", path, "a results.npz path (str or pathlib.Path)")
        path = Path(path)
        if path.is_dir():
            path = path / "results.npz"
        if not path.is_file():
            raise ParameterError("results", str(path), "an existing results.npz")
        try:
            meta, arrays = _read_npz(path)
            leg_names = tuple(str(n) for n in meta.pop("leg_names"))
            joint_names = tuple(str(n) for n in meta.pop("joint_names"))
            weight = float(meta.pop("weight"))
        except ParameterError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ParameterError(f"results file {path}", _reason(exc), "a complete results.npz written by "
                                 "Results.save (re-run to regenerate it)") from None
        try:
            return cls(**arrays, leg_names=leg_names, joint_names=joint_names, weight=weight, metadata=meta)
        except ParameterError as exc:
            raise ParameterError(f"results file {path}: {exc.field}", exc.value, exc.expected) from None
        except TypeError as exc:
            raise ParameterError(f"results file {path}", _reason(exc), "a complete results.npz") from None


def require_results(value: object, field: str = "results") -> Results:
    """``value`` if it is a :class:`Results`, else ParameterError naming ``field``."""
    if not isinstance(value, Results):
        raise ParameterError(field, type(value).__name__, "a hexapod_pin.results.Results")
    return value


#: Default unit of :attr:`Results.balance_margin`.
BALANCE_MARGIN_UNIT = "N"
_NON_ARRAYS = {"leg_names", "joint_names", "weight", "metadata"}
_OPTIONAL = {"friction_utilisation", "balance_margin"}


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, KeyError):
        return f"missing entry {text}"
    return f"{type(exc).__name__}: {text}"[:200]


def _read_npz(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Metadata and arrays of a results.npz; ParameterError naming the file on a broken archive."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as data:
            if not hasattr(data, "files"):
                raise ParameterError(f"results file {path}", "a single array", "an npz archive of a run")
            meta = json.loads(str(data["metadata"]))
            if not isinstance(meta, dict):
                raise ParameterError(f"results file {path}: metadata", type(meta).__name__, "a JSON object")
            arrays = {f.name: data[f.name] for f in fields(Results)
                      if f.name not in _NON_ARRAYS and (f.name not in _OPTIONAL or f.name in data.files)}
    except (zipfile.BadZipFile, EOFError, OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"results file {path}", _reason(exc), "an intact npz archive (the file is "
                             "corrupt or truncated; re-run to regenerate it)") from None
    except ValueError as exc:
        if "pickle" in str(exc):  # an object array: not written by Results.save
            raise ParameterError(f"results file {path}", "an object (pickled) array",
                                 "numeric arrays written by Results.save") from None
        raise
    return meta, arrays


_UNITS = {
    "support": ("-", "1 = leg in support"), "impact": ("-", "1 = sample in the leg's touchdown impact window"),
    "F": ("N", "ground force on the foot in G0 (QP part + impact)"),
    "T": ("N m", "foot-pad patch moment in G0"),
    "Fimpact": ("N", "impact part of the ground force in G0"),
    "torque": ("N m", "joint torque"), "velocity": ("rad/s", "joint velocity"),
    "power": ("W", "joint mechanical power torque x velocity"),
    "friction_utilisation": ("-", "|F_t| / (f mu F_n), 1 = on the allowed friction pyramid; NaN off support"),
}
_GLOBAL_UNITS = {
    "time": ("s", "time"), "qp_status": ("-", "0 solved, 1 relaxed, 2 no support"),
    "qp_iterations": ("-", "QP solver iterations"), "qp_solve_time": ("s", "QP solve wall time"),
    "qp_slack": ("-", "max constraint slack of a relaxed solve"),
}


def _column_unit(name: str, legs: tuple[str, ...], joints: tuple[str, ...], margin_unit: str) -> tuple[str, str]:
    if name in _GLOBAL_UNITS:
        return _GLOBAL_UNITS[name]
    if name == "balance_margin":
        return margin_unit, "balance margin of the planned motion; NaN where not computed"
    for prefix in sorted((*joints, *legs), key=len, reverse=True):
        if name.startswith(prefix + "_"):
            rest = name[len(prefix) + 1:]
            if rest in _UNITS:
                return _UNITS[rest]
            if rest[:-1] in _UNITS and rest[-1] in "xyz":
                unit, desc = _UNITS[rest[:-1]]
                return unit, f"{desc}, {rest[-1]} component"
    return "-", ""
