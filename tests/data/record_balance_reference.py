"""Record the balance planner's answers on fixed inputs, with the planner of a git revision
(``tests/test_trunk_balance.py::test_planner_reproduces_its_recorded_trunks`` checks the current
planner against them; issue 13's speed-ups must not change the trunk beyond the QP solver's tolerance).

    PYTHONPATH=. python tests/data/record_balance_reference.py [REV]     # default REV: ee08a59

For each case the trunk stage's inputs are taken from this tree's plan (so the file holds them:
the test does not depend on how the plan builds them), then REV's ``plan_balanced_trunk`` (its four
modules loaded from ``git show``, as ``benchmarks/bench_balance.py --before`` does) runs on them with
the plan's leg IK on the fixed foot targets (``WholeBody``'s own, analytic or numerical), and its
trunk, margin, offset and iteration count are stored in ``tests/data/balance_reference.npz``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

from bench_balance import _capture, _load_before  # noqa: E402
from test_trunk_balance import REFERENCE, REFERENCE_CASES, reference_mapping, run_recorded_planner  # noqa: E402


def planner_inputs(context) -> dict[str, np.ndarray]:  # noqa: ANN001 - a TrunkContext
    """The arrays ``plan_balanced_trunk`` needs, from the trunk stage's context (as ``balance_trunk``)."""
    feet = context.feet
    ground = feet.position[..., :2] if feet.ground_xy is None else feet.ground_xy
    out = {"time": context.time, "support": feet.support, "terrain_rotation": context.terrain.rotation(ground),
           "slip_velocity": feet.slip_velocity, "foot_position": feet.position, "foot_velocity": feet.velocity,
           "foot_acceleration": feet.acceleration, "q_start": context.pose.q_start,
           "friction": np.array([context.robot.friction.mu_static, context.robot.friction.mu_dynamic,
                                 context.robot.friction.v_static, context.robot.friction.v_dynamic]),
           "friction_factor": np.array(context.scenario.qp.friction_factor),
           "torque_limits": np.asarray(context.robot.torque_limits, dtype=float)}
    for name, value in zip(context.nominal._fields, context.nominal):
        out[f"nominal_{name}"] = np.asarray(value)
    return out


def main() -> None:
    import tempfile

    from hexapod_pin.robot_factory import robot_for
    from hexapod_pin.scenario import scenario_from_mapping

    rev = sys.argv[1] if len(sys.argv) > 1 else "ee08a59"
    before = _load_before(rev)
    package = before.__name__.rsplit(".", 1)[0]
    record: dict[str, np.ndarray] = {"revision": np.array(rev)}
    with tempfile.TemporaryDirectory() as tmp:
        for key, case in REFERENCE_CASES.items():
            scenario = scenario_from_mapping(reference_mapping(case, Path(tmp)))
            arrays = planner_inputs(_capture(scenario.to_mapping()))
            result = run_recorded_planner(lambda name: sys.modules[f"{package}.{name}"], robot_for(scenario), arrays)
            print(f"{key}: {result.iterations} QP iterations, largest offset {np.abs(result.offset).max():.4g} m")
            for name, value in arrays.items():
                if value is not None:  # q_start: None for the analytic IK
                    record[f"{key}/in/{name}"] = np.asarray(value)
            for name in ("position", "velocity", "acceleration"):
                record[f"{key}/out/{name}"] = getattr(result.trunk, name)
            record[f"{key}/out/margin"] = result.margin
            record[f"{key}/out/iterations"] = np.array(result.iterations)
    np.savez_compressed(REFERENCE, **record)


if __name__ == "__main__":
    main()
