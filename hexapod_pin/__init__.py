"""hexapod_pin: optimal feet-force and joint-torque distribution of legged robots.

Built on Pinocchio (dynamics) and ProxSuite (QP). The public API, all importable from here:

>>> import hexapod_pin as hp
>>> out = hp.run(hp.load_scenario("staircase"))        # doctest: +SKIP
>>> out.results.force_sum_in_world[:, 2].mean()         # doctest: +SKIP

See README.md for the user guide and docs/architecture.md for the modules.
"""

import logging

from hexapod_pin._version import __version__
from hexapod_pin.errors import (
    HexapodError,
    InfeasibleError,
    KinematicsError,
    ModelError,
    ParameterError,
    SolverError,
)
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.params import RobotParams, load_robot_params
from hexapod_pin.pipeline import RunOptions, RunOutput, run
from hexapod_pin.results import Results
from hexapod_pin.robot_factory import robot_for
from hexapod_pin.scenario import Scenario, builtin_scenarios, load_scenario

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "HexapodError",
    "InfeasibleError",
    "KinematicsError",
    "LeggedRobot",
    "ModelError",
    "ParameterError",
    "Results",
    "RobotParams",
    "RunOptions",
    "RunOutput",
    "Scenario",
    "SolverError",
    "__version__",
    "builtin_scenarios",
    "load_robot_params",
    "load_scenario",
    "robot_for",
    "run",
]
