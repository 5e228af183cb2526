"""Robots of the ``example-robot-data`` package (solo12, anymal, ...) as :class:`LeggedRobot`.

example-robot-data 6.x ships URDF/SRDF files only, no Python loader. They live under
``cmeel.prefix/share/example-robot-data/robots/<name>_description/`` inside
site-packages; :func:`robots_dir` finds that folder through the package's installed
file list (``importlib.metadata``), never a hard-coded path. ``package://`` mesh URIs
resolve with the ``share`` folder as package directory.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from hexapod_pin.errors import ModelError, ParameterError
from hexapod_pin.model.robot import X_FORWARD, LeggedRobot
from hexapod_pin.params import FrictionParams


@dataclass(frozen=True)
class ZooEntry:
    """Where a robot lives in example-robot-data and which frames are its feet."""

    description: str
    urdf: str
    srdf: str
    foot_frames: tuple[str, ...]
    leg_names: tuple[str, ...]
    reference: str = "standing"
    #: Override of the URDF's effort limits [N m] where they are placeholders (solo12's 1000).
    torque_limit: float | None = None


ZOO: dict[str, ZooEntry] = {
    "solo12": ZooEntry(
        "solo_description",
        "robots/solo12.urdf",
        "srdf/solo.srdf",
        ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"),
        ("FL", "FR", "HL", "HR"),
        reference="standing",
        torque_limit=2.7,  # Solo-12 actuators: 0.025 N m/A x 12 A x gear 9 (Grimminger et al. 2020)
    ),
    "anymal": ZooEntry(
        "anymal_b_simple_description",
        "robots/anymal.urdf",
        "srdf/anymal.srdf",
        ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"),
        ("LF", "RF", "LH", "RH"),
        reference="standing",
    ),
}


@lru_cache(maxsize=1)
def robots_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data distribution."""
    import importlib.metadata  # here: ~30 ms to import, and a hexapod run never needs it

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ModelError("example-robot-data is not installed (pip install example-robot-data)") from None
    for file in dist.files or ():
        parts = Path(str(file)).parts
        if "example-robot-data" in parts and "robots" in parts:
            k = parts.index("robots")
            path = Path(str(dist.locate_file(Path(*parts[: k + 1]))))
            if path.is_dir():
                return path
    raise ModelError("example-robot-data is installed but its robots/ folder was not found")


def reference_joint_values(srdf: Path, name: str) -> dict[str, list[float]]:
    """The joint values of SRDF ``group_state`` ``name``: joint name -> values (root: xyz + quat xyzw)."""
    try:
        root = ET.parse(srdf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"{srdf}: cannot read the SRDF ({exc})") from None
    for state in root.findall("group_state"):
        if state.get("name") == name:
            try:
                values = {
                    joint.get("name", ""): [float(x) for x in (joint.get("value") or "").split()]
                    for joint in state.findall("joint")
                }
            except ValueError as exc:
                raise ModelError(f"{srdf}: group_state {name!r}: a joint value is not a number ({exc})") from None
            bad = [j for j, v in values.items() if not np.all(np.isfinite(v))]
            if bad:
                raise ModelError(f"{srdf}: group_state {name!r}: joint {bad[0]!r} has a non-finite value")
            return values
    names = [s.get("name") for s in root.findall("group_state")]
    raise ModelError(f"{srdf.name}: no group_state {name!r} (available: {names})")


def configuration_from_values(
    robot: LeggedRobot | pin.Model, values: dict[str, list[float]], *, source: str = "SRDF"
) -> np.ndarray:
    """q [Pinocchio order] from joint name -> values (``root_joint``: xyz + quat xyzw); other joints neutral.

    ``robot``: a :class:`LeggedRobot` or its Pinocchio model. Joints the model does not have are
    ignored (an SRDF may list fixed joints); a value of the wrong size raises :class:`ModelError`
    naming the joint.
    """
    model = robot.model if isinstance(robot, LeggedRobot) else robot
    q = pin.neutral(model)
    for joint_name, value in values.items():
        if joint_name == "root_joint":
            if len(value) != 7:
                raise ModelError(f"{source}: root_joint has {len(value)} values, expected 7 (xyz, quat xyzw)")
            q[:7] = value
        elif model.existJointName(joint_name):
            jm = model.joints[model.getJointId(joint_name)]
            if len(value) != jm.nq:
                raise ModelError(f"{source}: joint {joint_name!r} has {len(value)} values, expected {jm.nq}")
            q[jm.idx_q : jm.idx_q + jm.nq] = value
    return q


def load(
    name: str,
    *,
    reference: str | None = None,
    torque_limit: float | None = None,
    foot_frames: tuple[str, ...] | None = None,
    friction: FrictionParams | None = None,
    base_rotation_in_trunk: np.ndarray = X_FORWARD,
) -> tuple[LeggedRobot, np.ndarray]:
    """Load ``name`` (``solo12``, ``anymal``) -> (robot, reference configuration q [Pinocchio order]).

    ``reference``: the SRDF ``group_state`` (default the entry's, ``standing``); ``torque_limit``
    [N m]: overrides the entry's limit (else the URDF's effort limits); ``foot_frames``: other foot
    frames (same count, leg order); ``friction``: the ground's (default Table I);
    ``base_rotation_in_trunk``: A^{L0 B}, default :data:`~hexapod_pin.model.robot.X_FORWARD`
    (example-robot-data bases: x forward, y left). The robot's ``reference_configuration`` is
    the returned q.
    """
    if name not in ZOO:
        raise ParameterError("robot.zoo", name, "one of " + ", ".join(sorted(ZOO)))
    entry = ZOO[name]
    base = robots_dir() / entry.description
    urdf = base / entry.urdf
    feet = entry.foot_frames if foot_frames is None else tuple(foot_frames)
    if len(feet) != len(entry.foot_frames):
        raise ParameterError("robot.foot_frames", list(feet), f"{len(entry.foot_frames)} foot frames for {name}")
    model = LeggedRobot.read_urdf_model(urdf)
    values = reference_joint_values(base / entry.srdf, entry.reference if reference is None else reference)
    q = configuration_from_values(model, values, source=f"{entry.srdf} ({name})")
    robot = LeggedRobot.from_urdf(
        urdf,
        feet,
        leg_names=entry.leg_names,
        torque_limits=entry.torque_limit if torque_limit is None else torque_limit,
        package_dirs=[robots_dir().parent.parent],
        base_rotation_in_trunk=base_rotation_in_trunk,
        reference_configuration=q,
        name=name,
        friction=friction,
        model=model,
    )
    return robot, q.copy()
