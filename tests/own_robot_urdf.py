"""A generated test robot shipped the way ROS users ship theirs (values ours).

:func:`write_robot_package` writes a ROS package ``my_robot_description`` (``package.xml``,
``urdf/robot.urdf``, ``meshes/head.obj``): a differential-drive base with a round body
(a collision cylinder), two drive wheels and a caster; a torso lift (prismatic) on the
way to the arm; a pan-tilt head whose link collides as a ``package://`` mesh; a 7-joint
arm (pan, lift, roll, flex, roll, flex, roll: three continuous roll joints; pitch axes
+y as most published arms have them); a two-finger gripper (prismatic fingers); no
``<transmission>`` and no ``drake:`` tag.  The sizes and limits are in the spirit of a
published research mobile manipulator; every number is ours.

The geometry the tests work out by hand: the platform's origin is on the floor under
the body's centre; the arm's shoulder pan axis is at (0.03, 0, 0.73 + torso) m from it,
the shoulder lift 0.117 m ahead of that and 0.06 m up; then the links along x:
upper arm 0.219 + 0.133 = 0.352 m (lift to elbow), forearm 0.197 + 0.1245 = 0.3215 m
(elbow to wrist flex), wrist flex to the tool point 0.1385 + 0.166 + 0.05 = 0.3545 m.
"""

from __future__ import annotations

import math
from pathlib import Path

PACKAGE = "my_robot_description"

#: Body: a cylinder of this radius and length, its centre this high (m).
BODY_RADIUS, BODY_LENGTH, BODY_Z = 0.28, 0.32, 0.20
#: Torso lift joint: origin on the platform, limits (m).
TORSO_XYZ, TORSO_LIMITS = (-0.09, 0.0, 0.38), (0.0, 0.38)
#: Shoulder pan joint's origin on the torso link.
SHOULDER_PAN_XYZ = (0.12, 0.0, 0.35)
#: Shoulder lift's origin on the pan link.
SHOULDER_LIFT_XYZ = (0.117, 0.0, 0.06)
#: Offsets along x from each joint to the next: lift->roll, roll->elbow, elbow->roll,
#: roll->wrist flex, wrist flex->wrist roll, wrist roll->gripper, gripper->tool.
ARM_STEPS = (0.219, 0.133, 0.197, 0.1245, 0.1385, 0.166, 0.05)
ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint",
              "elbow_flex_joint", "forearm_roll_joint", "wrist_flex_joint",
              "wrist_roll_joint")
#: The joints neither on the arm nor wheels: locked.
LOCKED = ("torso_lift_joint", "head_pan_joint", "head_tilt_joint",
          "l_gripper_finger_joint", "r_gripper_finger_joint")
WHEELS = ("l_wheel_joint", "r_wheel_joint", "caster_wheel_joint")
#: The URDF's velocity limits of the arm joints (rad/s).
ARM_VELOCITY = (1.256, 1.454, 1.571, 1.521, 1.571, 2.268, 2.268)
ARM_LIMITS = ((-1.6056, 1.6056), (-1.221, 1.518), None, (-2.251, 2.251), None,
              (-2.16, 2.16), None)
ARM_MASSES = (2.5, 2.8, 2.3, 2.2, 1.7, 1.6, 1.5)

HEAD_OBJ = """# a 0.12 m cube: the head's shell
v -0.06 -0.06 -0.06
v 0.06 -0.06 -0.06
v 0.06 0.06 -0.06
v -0.06 0.06 -0.06
v -0.06 -0.06 0.06
v 0.06 -0.06 0.06
v 0.06 0.06 0.06
v -0.06 0.06 0.06
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
"""


def _inertial(mass, length=0.1, radius=0.05, xyz=(0.0, 0.0, 0.0)):
    """A solid cylinder along x (its inertia about its centre)."""
    ixx = mass * radius ** 2 / 2
    iyy = mass * (3 * radius ** 2 + length ** 2) / 12
    return (f'<inertial><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{iyy:.6g}" ixy="0" ixz="0" '
            'iyz="0"/></inertial>')


def _link(name, inertial, extra=""):
    return f'  <link name="{name}">{inertial}{extra}</link>\n'


def _joint(name, kind, parent, child, xyz, axis=None, limits=None, velocity=None,
           effort=None, rpy="0 0 0"):
    text = (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy}"/>')
    if axis is not None:
        text += f'<axis xyz="{axis}"/>'
    if velocity is not None:
        lo, hi = limits if limits is not None else (0, 0)
        bounds = f' lower="{lo}" upper="{hi}"' if limits is not None else ""
        text += f'<limit{bounds} effort="{effort or 30}" velocity="{velocity}"/>'
    return text + "</joint>\n"


def robot_urdf(*, head_mesh: str = f"package://{PACKAGE}/meshes/head.obj",
               gripper_collision: str | None = None) -> str:
    """The URDF text (``gripper_collision``: a mesh file for the gripper's collision
    instead of its box, e.g. an ``.stl``)."""
    parts = ['<?xml version="1.0"?>\n<robot name="my_robot">\n']
    m_body = 40.0
    ixx = m_body * (3 * BODY_RADIUS ** 2 + BODY_LENGTH ** 2) / 12
    izz = m_body * BODY_RADIUS ** 2 / 2
    body = (f'<origin xyz="0 0 {BODY_Z}"/><geometry><cylinder radius="{BODY_RADIUS}" '
            f'length="{BODY_LENGTH}"/></geometry>')
    parts.append(_link(
        "base_link",
        f'<inertial><origin xyz="0 0 {BODY_Z}"/><mass value="{m_body}"/><inertia '
        f'ixx="{ixx:.6g}" iyy="{ixx:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'
        '</inertial>', f'<visual>{body}</visual><collision>{body}</collision>'))
    wheel = ('<visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" '
             'length="0.04"/></geometry></visual>')
    for side, y in (("l", 0.19), ("r", -0.19)):
        parts.append(_link(f"{side}_wheel_link", _inertial(1.0, 0.04, 0.06), wheel))
        parts.append(_joint(f"{side}_wheel_joint", "continuous", "base_link",
                            f"{side}_wheel_link", (0.0, y, 0.06), "0 1 0", velocity=17.4,
                            effort=8.85))
    parts.append(_link("caster_wheel_link", _inertial(0.3, 0.02, 0.03)))
    parts.append(_joint("caster_wheel_joint", "continuous", "base_link", "caster_wheel_link",
                        (-0.2, 0.0, 0.03), "0 1 0", velocity=50))
    torso_box = ('<origin xyz="0 0 0.3"/><geometry><box size="0.2 0.3 0.6"/></geometry>')
    parts.append(_link("torso_lift_link", _inertial(8.0, 0.6, 0.1, (0, 0, 0.3)),
                       f"<visual>{torso_box}</visual>"))
    parts.append(_joint("torso_lift_joint", "prismatic", "base_link", "torso_lift_link",
                        TORSO_XYZ, "0 0 1", TORSO_LIMITS, 0.1, 450))
    parts.append(_link("head_pan_link", _inertial(1.0)))
    parts.append(_joint("head_pan_joint", "revolute", "torso_lift_link", "head_pan_link",
                        (0.05, 0.0, 0.65), "0 0 1", (-1.57, 1.57), 1.57))
    head = f'<geometry><mesh filename="{head_mesh}"/></geometry>'
    parts.append(_link("head_tilt_link", _inertial(1.2, 0.12, 0.06),
                       f"<visual>{head}</visual><collision>{head}</collision>"))
    parts.append(_joint("head_tilt_joint", "revolute", "head_pan_link", "head_tilt_link",
                        (0.14, 0.0, 0.06), "0 1 0", (-0.76, 1.45), 1.57))
    # the arm
    links = ["shoulder_pan_link", "shoulder_lift_link", "upperarm_roll_link",
             "elbow_flex_link", "forearm_roll_link", "wrist_flex_link", "wrist_roll_link"]
    origins = [SHOULDER_PAN_XYZ, SHOULDER_LIFT_XYZ] + [(s, 0.0, 0.0) for s in ARM_STEPS[:5]]
    axes = ["0 0 1", "0 1 0", "1 0 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"]
    parent = "torso_lift_link"
    for k, (name, link) in enumerate(zip(ARM_JOINTS, links)):
        length = ARM_STEPS[k] if k < len(ARM_STEPS) else 0.1
        parts.append(_link(link, _inertial(ARM_MASSES[k], length, 0.05, (length / 2, 0, 0))))
        kind = "continuous" if ARM_LIMITS[k] is None else "revolute"
        parts.append(_joint(name, kind, parent, link, origins[k], axes[k], ARM_LIMITS[k],
                            ARM_VELOCITY[k], 33.8))
        parent = link
    gripper_geometry = (f'<geometry><mesh filename="{gripper_collision}"/></geometry>'
                        if gripper_collision else
                        '<origin xyz="-0.07 0 0"/><geometry><box size="0.14 0.13 0.07"/>'
                        '</geometry>')
    parts.append(_link("gripper_link", _inertial(1.5, 0.14, 0.05, (-0.07, 0, 0)),
                       f"<collision>{gripper_geometry}</collision>"))
    parts.append(_joint("gripper_axis", "fixed", "wrist_roll_link", "gripper_link",
                        (ARM_STEPS[5], 0.0, 0.0)))
    parts.append(_link("tool_link", ""))
    parts.append(_joint("tool_joint", "fixed", "gripper_link", "tool_link",
                        (ARM_STEPS[6], 0.0, 0.0)))
    for side, sign in (("l", 1), ("r", -1)):
        parts.append(_link(f"{side}_gripper_finger_link", _inertial(0.08, 0.06, 0.01)))
        parts.append(_joint(f"{side}_gripper_finger_joint", "prismatic", "gripper_link",
                            f"{side}_gripper_finger_link", (0.0, sign * 0.015, 0.0),
                            f"0 {sign} 0", (0.0, 0.05), 0.05, 60))
    parts.append("</robot>\n")
    return "".join(parts)


def write_robot_package(folder: Path, **options) -> Path:
    """Write the package under ``folder`` (``folder/my_robot_description``); the URDF's
    path.  ``options`` as for :func:`robot_urdf`."""
    root = Path(folder) / PACKAGE
    (root / "urdf").mkdir(parents=True, exist_ok=True)
    (root / "meshes").mkdir(exist_ok=True)
    (root / "package.xml").write_text(
        '<?xml version="1.0"?>\n<package format="2">\n'
        f'  <name>{PACKAGE}</name>\n  <version>0.1.0</version>\n'
        '  <description>test robot</description>\n'
        '  <maintainer email="nobody@example.com">nobody</maintainer>\n'
        '  <license>BSD</license>\n</package>\n')
    (root / "meshes" / "head.obj").write_text(HEAD_OBJ)
    urdf = root / "urdf" / "robot.urdf"
    urdf.write_text(robot_urdf(**options))
    return urdf


def shoulder_height(torso: float = 0.0) -> float:
    """Height of the shoulder lift axis above the floor (m)."""
    return TORSO_XYZ[2] + torso + SHOULDER_PAN_XYZ[2] + SHOULDER_LIFT_XYZ[2]


def h_by_hand(q, torso: float = 0.0):
    """h for q = [x, y, psi, pan, lift, roll1, flex, roll2, wflex, roll3] with the roll
    joints at 0 (a planar chain turned by the pan and the heading); lift, flex > 0 turn
    about +y (down)."""
    x, y, psi, pan, lift, _, flex, _, wflex, _ = q
    l1 = ARM_STEPS[0] + ARM_STEPS[1]
    l2 = ARM_STEPS[2] + ARM_STEPS[3]
    l3 = ARM_STEPS[4] + ARM_STEPS[5] + ARM_STEPS[6]
    a, b, c = -lift, -(lift + flex), -(lift + flex + wflex)   # elevation angles
    reach = SHOULDER_LIFT_XYZ[0] + l1 * math.cos(a) + l2 * math.cos(b) + l3 * math.cos(c)
    z = shoulder_height(torso) + l1 * math.sin(a) + l2 * math.sin(b) + l3 * math.sin(c)
    px = TORSO_XYZ[0] + SHOULDER_PAN_XYZ[0] + reach * math.cos(pan)
    py = reach * math.sin(pan)
    return [x + math.cos(psi) * px - math.sin(psi) * py,
            y + math.sin(psi) * px + math.cos(psi) * py, z]
