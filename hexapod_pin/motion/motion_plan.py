"""The motion plan container: every kinematic input of the dynamics, as arrays over time.

Built by :func:`hexapod_pin.motion.build.build_plan`; read by the dynamics, the contact layer, the
viewers and the MuJoCo replay. Frames and conventions: :mod:`hexapod_pin.motion.build`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hexapod_pin.errors import ParameterError
from hexapod_pin.scenario import Scenario, scenario_from_mapping


class TouchdownEvent(NamedTuple):
    """A foot landing: ``leg`` (1-based), ``step`` (index of the first support sample),
    ``time`` [s] of the touchdown, ``velocity_in_world`` (3,) [m/s] of the foot just before it."""

    leg: int
    step: int
    time: float
    velocity_in_world: np.ndarray


_ARRAY_FIELDS = (
    "time",
    "gait_time",
    "q",
    "v",
    "a",
    "trunk_position",
    "trunk_rotation",
    "trunk_velocity",
    "trunk_angular_velocity",
    "trunk_acceleration",
    "trunk_angular_acceleration",
    "foot_position",
    "foot_velocity",
    "foot_acceleration",
    "support",
    "terrain_rotation",
    "slip_velocity",
    "foothold",
    "near_singular",
    "cycle_times",
)


@dataclass
class MotionPlan:
    """Kinematic inputs of the dynamics at N samples for n legs (leg axis in order 1..n).

    Attributes (G0 = world frame, L0 = trunk frame):
        time (N,) [s]; gait_time (N,) [s]: the gait schedule's clock (the trunk clock plus the
        start offset; :class:`~hexapod_pin.gait.GaitSchedule` of the scenario evaluated at it gives
        the support pattern until the last cycle ends); q (N, nq), v (N, nv), a (N, nv):
        Pinocchio configuration, velocity and acceleration (free-flyer velocity LOCAL, see the module docstring);
        trunk_position (N,3) [m] of P0 in G0; trunk_rotation (N,3,3) A^{G0 L0};
        trunk_velocity (N,3) [m/s], trunk_angular_velocity (N,3) [rad/s],
        trunk_acceleration (N,3) [m/s^2], trunk_angular_acceleration (N,3) [rad/s^2], in G0;
        foot_position (N,n,3) [m], foot_velocity (N,n,3) [m/s], foot_acceleration (N,n,3)
        [m/s^2] of the foot frames (pad bottom centre) in G0; support (N,n) bool (closed
        intervals: lift-off instants count as support); terrain_rotation (N,n,3,3) A^{G0 G} at
        each foot's ground point (vertically below it); slip_velocity (N,n,3) [m/s] in G0 (zero
        in swing); foothold (N,n,3) [m] current (support) or next (swing) foothold;
        near_singular (N,n) bool; touchdowns: list of :class:`TouchdownEvent`;
        cycle_times (n_cycles,) [s]; scenario: the :class:`Scenario` used; balance_margin (N,)
        or None: the trunk planner's per-sample balance margin (units documented by the planner,
        see :mod:`hexapod_pin.motion.trunk`), None when the planner computes none;
        touchdown_states: the plan's stages at the distinct touchdown instants, off the grid
        (:mod:`hexapod_pin.motion.touchdown_state`; not saved by :meth:`save`), or None.
    """

    time: np.ndarray
    gait_time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    trunk_position: np.ndarray
    trunk_rotation: np.ndarray
    trunk_velocity: np.ndarray
    trunk_angular_velocity: np.ndarray
    trunk_acceleration: np.ndarray
    trunk_angular_acceleration: np.ndarray
    foot_position: np.ndarray
    foot_velocity: np.ndarray
    foot_acceleration: np.ndarray
    support: np.ndarray
    terrain_rotation: np.ndarray
    slip_velocity: np.ndarray
    foothold: np.ndarray
    near_singular: np.ndarray
    touchdowns: list[TouchdownEvent]
    cycle_times: np.ndarray
    scenario: Scenario
    notes: dict[str, float] = field(default_factory=dict)
    balance_margin: np.ndarray | None = None
    touchdown_states: MotionPlan | None = None

    @property
    def n_steps(self) -> int:
        return int(self.time.shape[0])

    @property
    def n_legs(self) -> int:
        return int(self.support.shape[1])

    @property
    def time_step(self) -> float:
        return self.scenario.time_step

    @property
    def joint_angles(self) -> np.ndarray:
        """Leg joint angles (N, nq - 7) [rad] (Pinocchio order: leg1 coxa, femur, tibia, leg2 ...)."""
        return self.q[:, 7:]

    def save(self, path: str | Path) -> Path:
        """Write the plan to an ``.npz`` file (arrays + touchdowns + the scenario as JSON)."""
        path = Path(path)
        arrays = {name: getattr(self, name) for name in _ARRAY_FIELDS}
        td = self.touchdowns
        arrays["touchdown_leg"] = np.array([e.leg for e in td], dtype=int)
        arrays["touchdown_step"] = np.array([e.step for e in td], dtype=int)
        arrays["touchdown_time"] = np.array([e.time for e in td], dtype=float)
        arrays["touchdown_velocity"] = np.array([e.velocity_in_world for e in td], dtype=float).reshape(-1, 3)
        arrays["scenario_json"] = np.array(json.dumps(self.scenario.to_mapping()))
        arrays["notes_json"] = np.array(json.dumps(self.notes))
        if self.balance_margin is not None:
            arrays["balance_margin"] = np.asarray(self.balance_margin, dtype=float)
        with path.open("wb") as stream:
            np.savez_compressed(stream, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> MotionPlan:
        """Read a plan written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise ParameterError("plan", str(path), "an existing .npz plan file")
        with np.load(path, allow_pickle=False) as data:
            values = {name: np.array(data[name]) for name in _ARRAY_FIELDS}
            touchdowns = [
                TouchdownEvent(int(leg), int(step), float(t), np.array(vel, dtype=float))
                for leg, step, t, vel in zip(
                    data["touchdown_leg"], data["touchdown_step"], data["touchdown_time"],
                    data["touchdown_velocity"],
                )
            ]
            scenario = scenario_from_mapping(json.loads(str(data["scenario_json"])), check=False)
            notes = json.loads(str(data["notes_json"]))
            margin = np.array(data["balance_margin"]) if "balance_margin" in data.files else None
        return cls(**values, touchdowns=touchdowns, scenario=scenario, notes=notes, balance_margin=margin,
                   touchdown_states=None)


__all__ = ["MotionPlan", "TouchdownEvent"]
