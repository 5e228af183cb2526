"""Generate the hexapod's URDF from :class:`~hexapod_pin.params.RobotParams`.

The generated files are committed under ``models/urdf/`` (``hexapod.urdf`` with the
payload, ``hexapod_no_payload.urdf`` without); ``python -m hexapod_pin.model.urdf``
rewrites them, and ``tests/test_urdf.py`` fails when they are stale.

Conventions (see ``docs/architecture.md``): right legs' link frames have x along
the link, outward; a left leg is the right leg rotated by pi about the trunk z
axis through its mount, so its femur/tibia axis is -y in its own frames. The
tibia's inertial frame is rotated by Ry(pi/2) (z along the tibia); the foot frame
``leg{i}_foot`` has the same orientation, at the centre of the pad's bottom face.
"""

from __future__ import annotations

import math
from pathlib import Path

from hexapod_pin.params import LegMount, LinkParams, RigidBodyParams, RobotParams, load_robot_params

REPO_ROOT = Path(__file__).resolve().parents[2]
URDF_DIR = REPO_ROOT / "models" / "urdf"
URDF_FILES = {True: "hexapod.urdf", False: "hexapod_no_payload.urdf"}

_COLORS = {
    "trunk": "0.20 0.35 0.60 1",
    "payload": "0.75 0.55 0.20 1",
    "coxa": "0.30 0.30 0.30 1",
    "femur": "0.85 0.45 0.10 1",
    "tibia": "0.85 0.45 0.10 1",
    "pad": "0.10 0.10 0.10 1",
}


def _f(x: float) -> str:
    """Format a float reproducibly (the committed file must regenerate byte for byte)."""
    if x == 0.0:
        return "0"
    return repr(float(x))


def _v(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(_f(v) for v in values)


def _inertial(body: RigidBodyParams, rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> list[str]:
    """``<inertial>`` with the COM and inertia given in a frame rotated by ``rpy`` from the link frame."""
    jxx, jyy, jzz, jxy, jyz, jzx = body.inertia
    com = _rotate_rpy(rpy, body.com)
    return [
        "    <inertial>",
        f'      <origin xyz="{_v(com)}" rpy="{_v(rpy)}"/>',
        f'      <mass value="{_f(body.mass)}"/>',
        f'      <inertia ixx="{_f(jxx)}" ixy="{_f(jxy)}" ixz="{_f(jzx)}" iyy="{_f(jyy)}" iyz="{_f(jyz)}"'
        f' izz="{_f(jzz)}"/>',
        "    </inertial>",
    ]


def _rotate_rpy(rpy: tuple[float, float, float], v: tuple[float, float, float]) -> tuple[float, float, float]:
    """Rotate ``v`` by R = Rz(yaw) Ry(pitch) Rx(roll) (the URDF rpy convention)."""
    r, p, y = rpy
    x0, y0, z0 = v
    # Rx
    y1, z1 = math.cos(r) * y0 - math.sin(r) * z0, math.sin(r) * y0 + math.cos(r) * z0
    x1 = x0
    # Ry
    x2, z2 = math.cos(p) * x1 + math.sin(p) * z1, -math.sin(p) * x1 + math.cos(p) * z1
    y2 = y1
    # Rz
    x3, y3 = math.cos(y) * x2 - math.sin(y) * y2, math.sin(y) * x2 + math.cos(y) * y2
    return (_clean(x3), _clean(y3), _clean(z2))


def _clean(x: float) -> float:
    """Round away floating-point dust from pi/2 rotations (cos(pi/2) = 6e-17)."""
    return 0.0 if abs(x) < 1e-15 else x


def _visual(geometry: str, xyz: tuple[float, ...], rpy: tuple[float, ...], material: str) -> list[str]:
    return [
        "    <visual>",
        f'      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>',
        f"      <geometry>{geometry}</geometry>",
        f'      <material name="{material}"/>',
        "    </visual>",
    ]


def _collision(geometry: str, xyz: tuple[float, ...], rpy: tuple[float, ...]) -> list[str]:
    return [
        "    <collision>",
        f'      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>',
        f"      <geometry>{geometry}</geometry>",
        "    </collision>",
    ]


def _link_geometry(kind: str, link: LinkParams) -> list[str]:
    """Primitive visual of a leg link: a cylinder along its x axis (along z for the tibia)."""
    cyl = f'<cylinder radius="{_f(link.radius)}" length="{_f(link.length)}"/>'
    return _visual(cyl, (link.length / 2, 0.0, 0.0), (0.0, math.pi / 2, 0.0), kind)


def _joint(
    name: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    rpy: tuple[float, float, float],
    axis: tuple[float, float, float],
    lower: float,
    upper: float,
    effort: float,
    velocity: float,
) -> list[str]:
    return [
        f'  <joint name="{name}" type="revolute">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>',
        f'    <axis xyz="{_v(axis)}"/>',
        f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" velocity="{_f(velocity)}"/>',
        "  </joint>",
    ]


def _leg(params: RobotParams, mount: LegMount) -> list[str]:
    i = mount.number
    yaw = math.pi if mount.is_left else 0.0
    pitch_axis = (0.0, -1.0, 0.0) if mount.is_left else (0.0, 1.0, 0.0)
    effort = params.actuator.torque_limit
    lines: list[str] = []
    parent = "trunk"
    chain = (
        ("coxa", mount.position, (0.0, 0.0, yaw), (0.0, 0.0, 1.0)),
        ("femur", (params.coxa.length, 0.0, 0.0), (0.0, 0.0, 0.0), pitch_axis),
        ("tibia", (params.femur.length, 0.0, 0.0), (0.0, 0.0, 0.0), pitch_axis),
    )
    for kind, xyz, rpy, axis in chain:
        link = params.links[kind]
        limits = params.limits[kind]
        child = f"leg{i}_{kind}_link"
        lines += _joint(
            f"leg{i}_{kind}", parent, child, xyz, rpy, axis, limits.lower, limits.upper, effort, limits.velocity
        )
        inertia_rpy = (0.0, math.pi / 2, 0.0) if kind == "tibia" else (0.0, 0.0, 0.0)
        lines.append(f'  <link name="{child}">')
        lines += _inertial(link.body, inertia_rpy)
        lines += _link_geometry(kind, link)
        lines.append("  </link>")
        parent = child
    pad = params.foot_pad
    lines += [
        f'  <joint name="leg{i}_foot_joint" type="fixed">',
        f'    <parent link="leg{i}_tibia_link"/>',
        f'    <child link="leg{i}_foot"/>',
        f'    <origin xyz="{_f(pad.tibia_length_to_pad)} 0 0" rpy="0 {_f(math.pi / 2)} 0"/>',
        "  </joint>",
        f'  <link name="leg{i}_foot">',
    ]
    pad_geom = f'<cylinder radius="{_f(pad.diameter / 2)}" length="{_f(pad.thickness)}"/>'
    lines += _visual(pad_geom, (0.0, 0.0, -pad.thickness / 2), (0.0, 0.0, 0.0), "pad")
    lines += _collision(pad_geom, (0.0, 0.0, -pad.thickness / 2), (0.0, 0.0, 0.0))
    lines.append("  </link>")
    return lines


def quoteattr(value: str) -> str:
    """``value`` as a quoted XML attribute, what ``xml.sax.saxutils.quoteattr`` returns (that module
    imports urllib.request, ~20 ms of every CLI run)."""
    for char, entity in (("&", "&amp;"), (">", "&gt;"), ("<", "&lt;"), ("\n", "&#10;"), ("\r", "&#13;"),
                         ("\t", "&#9;")):  # fmt: skip
        value = value.replace(char, entity)
    if '"' not in value:
        return f'"{value}"'
    if "'" not in value:
        return f"'{value}'"
    return '"{}"'.format(value.replace('"', "&quot;"))


def generate_urdf(params: RobotParams) -> str:
    """The URDF text of the robot described by ``params`` (payload iff ``params.with_payload``)."""
    name = params.name + ("" if params.with_payload else "_no_payload")
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by hexapod_pin.model.urdf from hexapod_pin/data/hexapod.toml. Do not edit:",
        "     regenerate with `python -m hexapod_pin.model.urdf`. -->",
        f"<robot name={quoteattr(name)}>",
    ]
    lines += [f'  <material name="{k}"><color rgba="{c}"/></material>' for k, c in _COLORS.items()]
    trunk_box = f'<box size="{_v(params.trunk.size)}"/>'
    lines += ['  <link name="trunk">']
    lines += _inertial(params.trunk)
    lines += _visual(trunk_box, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "trunk")
    lines += _collision(trunk_box, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    lines += ["  </link>"]
    if params.with_payload:
        box = f'<box size="{_v(params.payload.size)}"/>'
        lines += [
            '  <joint name="payload_joint" type="fixed">',
            '    <parent link="trunk"/>',
            '    <child link="payload"/>',
            f'    <origin xyz="{_v(params.payload_offset)}" rpy="0 0 0"/>',
            "  </joint>",
            '  <link name="payload">',
        ]
        lines += _inertial(params.payload)
        lines += _visual(box, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "payload")
        lines += ["  </link>"]
    for mount in params.legs:
        lines += _leg(params, mount)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def urdf_path(with_payload: bool = True) -> Path:
    """Path of the committed URDF (with or without payload)."""
    return URDF_DIR / URDF_FILES[with_payload]


def write_urdfs(params: RobotParams | None = None, directory: Path | None = None) -> list[Path]:
    """Regenerate both committed URDF files from ``params`` (default: Table I)."""
    params = load_robot_params() if params is None else params
    directory = URDF_DIR if directory is None else Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for with_payload in (True, False):
        variant = params if with_payload else params.without_payload()
        path = directory / URDF_FILES[with_payload]
        path.write_text(generate_urdf(variant))
        written.append(path)
    return written


if __name__ == "__main__":
    for p in write_urdfs():
        print(f"wrote {p}")
