"""The mobile manipulator's model: package, URDF and the MultibodyPlant it becomes.

The URDF (``models/urdf/mobile_manipulator.urdf``, in the ROS-style package
``drake_mm`` whose ``package.xml`` is ``models/package.xml``) has the
platform as its root link.  The model package is package data: it is found through
:mod:`importlib.resources`, in the source tree and in a regular install alike, and
``package://drake_mm/...`` URLs resolve to it.  :func:`add_mobile_manipulator`
parses it (or any user's model) into a ``MultibodyPlant`` and adds the planar base joint
(x, y, psi) between the world and the platform, so that the generalized coordinates are
the paper's ``q = [x, y, psi, theta_1 ... theta_na]``.  What the model is comes from the
``robot`` options (:class:`drake_mm.schema.RobotConfig`): the platform's link, the
end-effector frame (any frame, with an offset) and the arm joints, by default the
1-DOF joints (revolute, continuous, prismatic) on the chain from the platform to the end
effector.  Every other moving joint that is not a wheel (a head, a gripper, a torso the
user locks) is welded at its value when the model is loaded, and an arm joint without an
actuator gets one (:class:`ModelLayout` says what was decided).  ``package://`` URLs
resolve as ROS users expect (:mod:`drake_mm.robot.packages`); collision meshes Drake
cannot read are named, or replaced by their bounding boxes (:mod:`drake_mm.robot.meshes`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform
from pydrake.multibody.tree import (
    ModelInstanceIndex,
    PlanarJoint,
    PrismaticJoint,
    RevoluteJoint,
    WeldJoint,
)

from drake_mm.robot.meshes import (
    replace_unreadable_meshes,
    unreadable_collision_meshes,
    unreadable_mesh_message,
)
from drake_mm.robot.packages import fill_package_map, model_file_of

#: The default robot, as a ``package://`` URL.
from drake_mm.schema import DEFAULT_MODEL_URL

#: Number of platform velocities in v = [u, omega, theta_dot ...].
N_P = 2


def models_dir() -> Path:
    """The folder of the ``drake_mm`` model package (holds ``package.xml``).

    It is the package data folder ``drake_mm/models``, found through
    :mod:`importlib.resources`: in the source tree a link to the top-level ``models/``
    (an editable install), in a wheel the copy it carries.

    Raises
    ------
    FileNotFoundError
        Naming the folder looked in, if it holds no ``package.xml``.
    """
    folder = resources.files("drake_mm") / "models"
    if not isinstance(folder, Path) or not (folder / "package.xml").is_file():
        raise FileNotFoundError(
            f"drake_mm model package not found: no package.xml in {folder} (the package "
            "data of drake_mm; reinstall drake_mm)")
    return folder


def make_parser(plant: MultibodyPlant, model_url: str = DEFAULT_MODEL_URL,
                packages=None) -> Parser:
    """A Parser of ``plant`` that finds the ``package://`` URLs of ``model_url``: the
    ``drake_mm`` package, ``packages`` ({name: folder}), the ``package.xml`` files beside
    and above the model file and ``ROS_PACKAGE_PATH``
    (:func:`drake_mm.robot.packages.fill_package_map`)."""
    parser = Parser(plant)
    fill_package_map(parser.package_map(), model_url, packages,
                     drake_mm_package_xml=models_dir() / "package.xml")
    return parser


@dataclasses.dataclass(frozen=True)
class ModelLayout:
    """What was decided about the model's joints when it was loaded.

    Attributes
    ----------
    arm_joints : names of the arm joints, base to tip.
    locked : {name: value} of the joints welded at their value (rad or m): every moving
        joint that is neither an arm joint nor a wheel.
    wheels : names of the wheel joints, left free (the planar base joint stands for the
        drive).
    added_actuators : arm joints that had no actuator in the model (one was added).
    replaced_meshes : ``(link, file, box size)`` of the collision meshes replaced by
        their bounding boxes (``robot.unreadable_meshes: bounding_box``).
    """

    arm_joints: tuple = ()
    locked: tuple = ()          # ((name, value), ...) in the model's joint order
    wheels: tuple = ()
    added_actuators: tuple = ()
    replaced_meshes: tuple = ()

    @property
    def locked_joints(self) -> dict:
        """{name: value} of the locked joints."""
        return dict(self.locked)

    def notes(self) -> list:
        """One line per decision a user should know of (empty: none)."""
        out = []
        if self.locked:
            out.append("locked joints (held at their value): " + ", ".join(
                f"{name} = {value:.6g}" for name, value in self.locked))
        if self.added_actuators:
            out.append("arm joints without an actuator in the model, one added: "
                       + ", ".join(self.added_actuators))
        for link, filename, size in self.replaced_meshes:
            out.append(f"collision mesh {filename} of link {link} replaced by its "
                       f"bounding box {' x '.join(f'{v:.3g}' for v in size)} m")
        return out


@dataclasses.dataclass(frozen=True)
class MobileManipulatorIndices:
    """Where the paper's coordinates live in the plant's state.

    Attributes
    ----------
    model_instance : the robot's model instance.
    base_joint : the planar joint (x, y, psi) added between world and platform.
    arm_joints : the arm's revolute joints, base to tip (theta_1 ... theta_na).
    q_index : indices into the plant's positions giving q = [x, y, psi, theta...].
    qd_index : indices into the plant's velocities giving
        [x_dot, y_dot, psi_dot, theta_dot ...] (world-frame platform velocities).
    end_effector_frame : the frame carrying the point h (at the kinematics' offset).
    platform_body : the platform's link.
    chain_joints : every joint from the platform to the end effector, base to tip
        (welds included; for drawing the fixed links).
    layout : the :class:`ModelLayout` decided at load (locked joints, wheels ...).
    """

    model_instance: ModelInstanceIndex
    base_joint: PlanarJoint
    arm_joints: tuple
    q_index: np.ndarray
    qd_index: np.ndarray
    end_effector_frame: object
    platform_body: object
    chain_joints: tuple = ()
    layout: object = None

    @property
    def na(self) -> int:
        """Number of arm joints."""
        return len(self.arm_joints)

    @property
    def nq(self) -> int:
        """Size of q = [x, y, psi, theta...]."""
        return 3 + self.na

    @property
    def nv(self) -> int:
        """Size of v = [u, omega, theta_dot...]."""
        return N_P + self.na


#: Words in a joint's or its child link's name that make it a wheel (left free).
WHEEL_WORDS = ("wheel", "caster", "castor")


def _is_wheel(joint) -> bool:
    names = (joint.name().lower(), joint.child_body().name().lower())
    return isinstance(joint, RevoluteJoint) and any(w in n for n in names for w in WHEEL_WORDS)


def _joint_kind(joint) -> str:
    return {RevoluteJoint: "revolute", PrismaticJoint: "prismatic"}.get(type(joint),
                                                                        type(joint).__name__)


def _default_value(joint) -> float:
    """0 (the URDF's zero position) moved into the joint's limits."""
    lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
    return float(min(max(0.0, lo), hi))


def _weld(plant, joint, value: float) -> None:
    """Replace the 1-DOF ``joint`` by a weld at ``value`` (before Finalize)."""
    if isinstance(joint, RevoluteJoint):
        X_FM = RigidTransform(AngleAxis(value, np.asarray(joint.revolute_axis(), float)),
                              np.zeros(3))
    else:
        X_FM = RigidTransform(value * np.asarray(joint.translation_axis(), float))
    parent, child = joint.frame_on_parent(), joint.frame_on_child()
    X_PC = (parent.GetFixedPoseInBodyFrame() @ X_FM
            @ child.GetFixedPoseInBodyFrame().inverse())
    name, P, C = joint.name(), parent.body(), child.body()
    for a in list(plant.GetJointActuatorIndices()):  # (per instance only once finalized)
        if plant.get_joint_actuator(a).joint().index() == joint.index():
            plant.RemoveJointActuator(plant.get_joint_actuator(a))
    plant.RemoveJoint(joint)
    plant.AddJoint(WeldJoint(name, P.body_frame(), C.body_frame(), X_PC))


def _mimic_joints(urdf_text) -> dict:
    """{follower: (leader, multiplier, offset)} of a URDF's ``<mimic>`` elements
    (follower = multiplier * leader + offset)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(urdf_text)
    except ET.ParseError:
        return {}
    out = {}
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and mimic.get("joint"):
            out[joint.get("name")] = (mimic.get("joint"), float(mimic.get("multiplier", 1)),
                                      float(mimic.get("offset", 0)))
    return out


def _parse(parser, plant, model_url: str, unreadable_meshes: str):
    """Parse the model; (instance, replaced meshes, mimic joints).  Unreadable collision
    meshes are an error naming them, or replaced by their bounding boxes."""
    path = model_file_of(model_url)
    if path is None:  # package://: the file through the package map
        name, _, rest = model_url[len("package://"):].partition("/")
        if parser.package_map().Contains(name):
            path = Path(parser.package_map().GetPath(name)) / rest
    replaced = []
    text = None
    mimic = {}
    if path is not None and path.suffix.lower() == ".urdf" and path.is_file():
        text = path.read_text(encoding="utf-8", errors="replace")
        mimic = _mimic_joints(text)
        try:
            bad = unreadable_collision_meshes(text)
        except Exception:  # noqa: BLE001 - malformed XML: Drake's parser reports it
            bad = []
        if bad and unreadable_meshes != "bounding_box":
            raise ValueError(unreadable_mesh_message(model_url, bad))
        if bad:
            try:
                text, replaced = replace_unreadable_meshes(text, path.parent,
                                                           parser.package_map())
            except ValueError as err:
                raise ValueError(f"robot.unreadable_meshes = 'bounding_box': {err}") from None
        else:
            text = None
    try:
        if text is not None:
            (instance,) = parser.AddModelsFromString(text, "urdf")
        elif model_url.startswith("package://"):
            (instance,) = parser.AddModels(url=model_url)
        else:
            (instance,) = parser.AddModels(file_name=str(path))
    except RuntimeError as err:
        found = re.search(r"unknown package '([^']+)'", str(err))
        if found:
            raise ValueError(
                f"robot.model_url = {model_url!r}: package://{found.group(1)}/... not "
                f"found: no package {found.group(1)!r} in robot.packages, in a package.xml "
                "beside or above the model file, or in ROS_PACKAGE_PATH (give "
                f"robot.packages: {{{found.group(1)}: FOLDER}})") from None
        raise
    return instance, tuple(replaced), mimic


def _lock_values(joints, to_lock_names, locked_joints, mimic):
    """{name: value} of the joints to lock: the user's value, else a ``<mimic>`` follower
    at multiplier * its leader's locked value + offset, else 0 moved into the limits."""
    values = {}
    for joint in joints:
        name = joint.name()
        if name not in to_lock_names:
            continue
        if name in locked_joints:
            values[name] = float(locked_joints[name])
        elif name in mimic and mimic[name][0] in to_lock_names:
            leader, multiplier, offset = mimic[name]
            lead = next(j for j in joints if j.name() == leader)
            base = float(locked_joints.get(leader, _default_value(lead)))
            values[name] = multiplier * base + offset
        else:
            values[name] = _default_value(joint)
    return values


def add_mobile_manipulator(
    plant: MultibodyPlant,
    model_url: str = DEFAULT_MODEL_URL,
    *,
    base_damping=(0.0, 0.0, 0.0),
    platform_body: str = "platform",
    end_effector_frame: str = "end_effector",
    arm_joints=(),
    locked_joints=None,
    packages=None,
    unreadable_meshes: str = "error",
):
    """Parse the robot into ``plant``, lock the joints off the arm, add its planar base.

    Parameters
    ----------
    plant : a MultibodyPlant not yet finalized.
    model_url : ``package://`` URL or file path of the URDF (or SDFormat) model.
    base_damping : viscous damping of the planar joint (N s/m, N s/m, N m s):
        rolling resistance and the yaw friction of a skid-steer platform.
    platform_body : name of the platform's link, the root of the model (its origin is
        the reference point whose velocity is u).
    end_effector_frame : the frame carrying the end effector.
    arm_joints : names of the arm joints, base to tip; empty: every 1-DOF joint
        (revolute, continuous or prismatic) on the chain from the platform to the end
        effector that ``locked_joints`` does not name.
    locked_joints : {name: value} (rad or m) of joints to lock at a chosen value; every
        other moving joint that is neither an arm joint nor a wheel (:data:`WHEEL_WORDS`)
        is locked at 0 (or its limit nearest 0; a ``<mimic>`` follower where its leader's
        value puts it).  A locked joint is welded at load.
    packages : {name: folder} of ``package://`` packages (see :func:`make_parser`).
    unreadable_meshes : "error" or "bounding_box" (see :mod:`drake_mm.robot.meshes`).

    Returns
    -------
    (base_joint, model_instance, layout)
        Pass them to :func:`finalize_indices` once the plant is finalized; ``layout`` is
        the :class:`ModelLayout`.

    Raises
    ------
    ValueError
        Naming the ``robot`` option and what the model has instead.
    """
    locked_joints = dict(locked_joints or {})
    parser = make_parser(plant, model_url, packages)
    instance, replaced, mimic = _parse(parser, plant, model_url, unreadable_meshes)
    if not plant.HasBodyNamed(platform_body, instance):
        names = [plant.get_body(i).name() for i in plant.GetBodyIndices(instance)]
        raise ValueError(
            f"robot.platform_body = {platform_body!r}: model {model_url!r} has no link of "
            f"that name (its links: {', '.join(names)})")
    platform = plant.GetBodyByName(platform_body, instance)
    if not plant.HasFrameNamed(end_effector_frame, instance):
        raise ValueError(
            f"robot.end_effector_frame = {end_effector_frame!r}: the model has no frame of "
            f"that name (its frames: {', '.join(_frame_names(plant, instance))})")
    ee = plant.GetFrameByName(end_effector_frame, instance)
    chain = chain_joints(plant, ee.body(), platform)
    if chain is None:
        raise ValueError(
            f"robot.end_effector_frame = {end_effector_frame!r} (on link "
            f"{ee.body().name()!r}) is not on a chain of joints below the platform "
            f"{platform_body!r}")
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    by_name = {j.name(): j for j in joints}
    for name in locked_joints:
        if name not in by_name or not by_name[name].num_velocities():
            moving = [j.name() for j in joints if j.num_velocities()]
            raise ValueError(f"robot.locked_joints: the model has no moving joint {name!r} "
                             f"(its moving joints: {', '.join(moving)})")
    arm = _arm_joints(plant, instance, chain, arm_joints, locked_joints, platform_body,
                      end_effector_frame)
    arm_ids = {j.index() for j in arm}
    wheels, lock = [], []
    for joint in joints:
        if not joint.num_velocities() or joint.index() in arm_ids:
            continue
        if joint.name() not in locked_joints and _is_wheel(joint) and \
                all(joint.index() != c.index() for c in chain):
            wheels.append(joint.name())
            continue
        if not isinstance(joint, (RevoluteJoint, PrismaticJoint)):
            raise ValueError(
                f"joint {joint.name()!r} of {model_url!r} is a {type(joint).__name__}: only "
                "1-DOF joints (revolute, continuous, prismatic) can be arm joints or locked")
        lock.append(joint.name())
    values = _lock_values(joints, set(lock), locked_joints, mimic)
    to_lock = []
    for name in lock:
        joint, value = by_name[name], values[name]
        lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"robot.locked_joints.{name} = {value:.6g}: outside the "
                             f"joint's limits [{lo:.6g}, {hi:.6g}]")
        to_lock.append((name, value))
    arm_names = tuple(j.name() for j in arm)
    moving = set(arm_names) | set(wheels)
    for follower, (leader, _, _) in mimic.items():
        if (follower in moving) != (leader in moving):
            raise ValueError(
                f"joint {follower!r} mimics {leader!r} in {model_url!r}: lock both or "
                "neither (robot.locked_joints, robot.arm_joints)")
    couplers = []
    if to_lock and plant.num_constraints():
        # Drake removes a joint only from a plant without constraints: the couplers the
        # parser made of <mimic> (discrete SAP plants) are added back between the joints
        # that still move.
        if not mimic:
            raise ValueError(f"{model_url!r}: the model has constraints other than <mimic> "
                             "couplers; its joints off the arm cannot be locked")
        for cid in list(plant.GetConstraintIds()):
            plant.RemoveConstraint(cid)
        couplers = [(f, spec) for f, spec in mimic.items() if f in moving]
    for name, value in to_lock:
        _weld(plant, plant.GetJointByName(name, instance), value)
    for follower, (leader, multiplier, offset) in couplers:
        plant.AddCouplerConstraint(joint0=plant.GetJointByName(follower, instance),
                                   joint1=plant.GetJointByName(leader, instance),
                                   gear_ratio=multiplier, offset=offset)
    actuated = {plant.get_joint_actuator(a).joint().name()
                for a in plant.GetJointActuatorIndices()
                if plant.get_joint_actuator(a).joint().model_instance() == instance}
    added = []
    for name in arm_names:
        if name not in actuated:
            plant.AddJointActuator(f"{name}_actuator", plant.GetJointByName(name, instance))
            added.append(name)
    base = plant.AddJoint(
        PlanarJoint(
            "base",
            plant.world_frame(),
            platform.body_frame(),
            np.asarray(base_damping, dtype=float),
        )
    )
    layout = ModelLayout(arm_joints=arm_names, locked=tuple(to_lock), wheels=tuple(wheels),
                         added_actuators=tuple(added), replaced_meshes=replaced)
    return base, instance, layout


def _arm_joints(plant, instance, chain, arm_joints, locked_joints, platform_body,
                end_effector_frame) -> list:
    """The arm joints (Joint objects, base to tip), checked against the chain."""
    moving_chain = [j for j in chain if j.num_velocities()]
    for joint in moving_chain:
        if joint.num_velocities() != 1:
            raise ValueError(
                f"joint {joint.name()!r} on the chain from {platform_body!r} to "
                f"{end_effector_frame!r} is a {type(joint).__name__}: the chain may hold "
                "1-DOF joints (revolute, continuous, prismatic) and fixed ones only")
    if arm_joints:
        arm = []
        for name in arm_joints:
            if not plant.HasJointNamed(name, instance):
                names = [plant.get_joint(j).name() for j in plant.GetJointIndices(instance)]
                raise ValueError(f"robot.arm_joints: the model has no joint {name!r} (its "
                                 f"joints: {', '.join(names)})")
            joint = plant.GetJointByName(name, instance)
            if all(j.index() != joint.index() for j in chain):
                raise ValueError(
                    f"robot.arm_joints: joint {name!r} is not on the chain from "
                    f"{platform_body!r} to {end_effector_frame!r} (that chain: "
                    f"{', '.join(j.name() for j in moving_chain)})")
            if name in locked_joints:
                raise ValueError(f"robot.locked_joints: joint {name!r} is also in "
                                 "robot.arm_joints (an arm joint moves; choose one)")
            arm.append(joint)
        position = {j.index(): k for k, j in enumerate(chain)}
        base_to_tip = sorted(arm, key=lambda j: position[j.index()])
        if base_to_tip != arm:
            raise ValueError(f"robot.arm_joints = {list(arm_joints)}: give them base to tip "
                             f"({', '.join(j.name() for j in base_to_tip)})")
    else:
        arm = [j for j in moving_chain if j.name() not in locked_joints]
        if not arm:
            raise ValueError(
                f"the chain from {platform_body!r} to {end_effector_frame!r} has no moving "
                "1-DOF joint left for the arm; name the arm joints in robot.arm_joints")
    return arm


def _frame_names(plant, instance) -> list:
    return [plant.get_frame(i).name() for i in plant.GetFrameIndices(instance)
            if plant.get_frame(i).name()]


def chain_joints(plant, body, platform) -> list:
    """The joints on the kinematic chain from ``platform`` down to ``body``, base to tip
    (welds included), or None if ``body`` does not hang below ``platform``."""
    chain = []
    while body.index() != platform.index():
        joint = next((plant.get_joint(j) for j in plant.GetJointIndices(body.model_instance())
                      if plant.get_joint(j).child_body().index() == body.index()), None)
        if joint is None:
            return None
        chain.append(joint)
        body = joint.parent_body()
    return chain[::-1]


def finalize_indices(plant: MultibodyPlant, base: PlanarJoint, instance,
                     layout: ModelLayout, *, end_effector_frame: str = "end_effector",
                     platform_body: str = "platform") -> MobileManipulatorIndices:
    """Collect the index maps of a finalized plant (see :func:`add_mobile_manipulator`,
    which chose and checked the arm joints: ``layout.arm_joints``)."""
    ee = plant.GetFrameByName(end_effector_frame, instance)
    platform = plant.GetBodyByName(platform_body, instance)
    chain = chain_joints(plant, ee.body(), platform)
    arm = [plant.GetJointByName(name, instance) for name in layout.arm_joints]
    q_index = np.array(
        [base.position_start() + k for k in range(3)] + [j.position_start() for j in arm]
    )
    qd_index = np.array(
        [base.velocity_start() + k for k in range(3)] + [j.velocity_start() for j in arm]
    )
    return MobileManipulatorIndices(
        model_instance=instance,
        base_joint=base,
        arm_joints=tuple(arm),
        q_index=q_index,
        qd_index=qd_index,
        end_effector_frame=ee,
        platform_body=platform,
        chain_joints=tuple(chain),
        layout=layout,
    )


def platform_qdot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """q_dot = T(q) v for the non-holonomic platform (paper eq. 1).

    ``x_dot = u cos psi``, ``y_dot = u sin psi``, ``psi_dot = omega``, joint rates as they are.
    """
    psi = float(q[2])
    out = np.empty(len(v) + 1)
    out[0] = v[0] * math.cos(psi)
    out[1] = v[0] * math.sin(psi)
    out[2:] = v[1:]
    return out


def jacobian_wrt_v(J_qdot: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``J_qdot T(q)`` without forming T (paper eq. 1): a Jacobian with respect to
    q_dot = [x_dot, y_dot, psi_dot, theta_dot...] turned into one with respect to
    v = [u, omega, theta_dot...]; shape (m, 2 + na) from (m, 3 + na)."""
    psi = q[2]
    out = np.empty((J_qdot.shape[0], J_qdot.shape[1] - 1))
    out[:, 0] = J_qdot[:, 0] * math.cos(psi) + J_qdot[:, 1] * math.sin(psi)
    out[:, 1:] = J_qdot[:, 2:]
    return out


def transformation_matrix(q: np.ndarray, na: int) -> np.ndarray:
    """T(q) of q_dot = T(q) v, shape (3 + na, 2 + na) (paper eq. 1)."""
    psi = q[2]
    T = np.zeros((3 + na, N_P + na))
    T[0, 0] = np.cos(psi)
    T[1, 0] = np.sin(psi)
    T[2, 1] = 1.0
    T[3:, 2:] = np.eye(na)
    return T
