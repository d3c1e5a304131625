"""The mobile manipulator's model: package, URDF and the MultibodyPlant it becomes.

The URDF (``drake_mm/models/urdf/mobile_manipulator.urdf``, in the ROS-style package
``drake_mm`` whose ``package.xml`` is ``drake_mm/models/package.xml``) has the
platform as its root link.  The model package is package data: it is found through
:mod:`importlib.resources`, in the source tree and in a regular install alike, and
``package://drake_mm/...`` URLs resolve to it.  :func:`add_mobile_manipulator`
parses it (or any user's model) into a ``MultibodyPlant`` and adds the planar base joint
(x, y, psi) between the world and the platform, so that the generalized coordinates are
the paper's ``q = [x, y, psi, theta_1 ... theta_na]``.  What the model is comes from the
``robot`` options (:class:`drake_mm.schema.RobotConfig`): the platform's link, the
end-effector frame (any frame, with an offset) and the arm joints, by default the
actuated 1-DOF joints on the chain from the platform to the end effector (never a wheel
or another joint off that chain: :func:`finalize_indices`).
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    ModelInstanceIndex,
    PlanarJoint,
    RevoluteJoint,
)

#: The default robot, as a ``package://`` URL.
from drake_mm.schema import DEFAULT_MODEL_URL

#: Number of platform velocities in v = [u, omega, theta_dot ...].
N_P = 2


def models_dir() -> Path:
    """The folder of the ``drake_mm`` model package (holds ``package.xml``).

    It is the package data folder ``drake_mm/models``, found through
    :mod:`importlib.resources` (the source tree of an editable install, the installed
    copy otherwise).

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


def make_parser(plant: MultibodyPlant) -> Parser:
    """A Parser of ``plant`` that knows the ``drake_mm`` package."""
    parser = Parser(plant)
    package_map = parser.package_map()
    if not package_map.Contains("drake_mm"):
        package_map.AddPackageXml(str(models_dir() / "package.xml"))
    return parser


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
    """

    model_instance: ModelInstanceIndex
    base_joint: PlanarJoint
    arm_joints: tuple
    q_index: np.ndarray
    qd_index: np.ndarray
    end_effector_frame: object
    platform_body: object
    chain_joints: tuple = ()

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


def add_mobile_manipulator(
    plant: MultibodyPlant,
    model_url: str = DEFAULT_MODEL_URL,
    *,
    base_damping=(0.0, 0.0, 0.0),
    platform_body: str = "platform",
):
    """Parse the robot into ``plant`` and add its planar base joint.

    Parameters
    ----------
    plant : a MultibodyPlant not yet finalized.
    model_url : ``package://`` URL or file path of the URDF (or SDFormat) model.
    base_damping : viscous damping of the planar joint (N s/m, N s/m, N m s):
        rolling resistance and the yaw friction of a skid-steer platform.
    platform_body : name of the platform's link, the root of the model (its origin is
        the reference point whose velocity is u).

    Returns
    -------
    (base_joint, model_instance)
        Pass both to :func:`finalize_indices` once the plant is finalized.

    Raises
    ------
    ValueError
        Naming ``robot.platform_body`` and the model's links, if there is no such link.
    """
    parser = make_parser(plant)
    if model_url.startswith("package://"):
        (instance,) = parser.AddModels(url=model_url)
    else:
        (instance,) = parser.AddModels(file_name=str(model_url))
    if not plant.HasBodyNamed(platform_body, instance):
        names = [plant.get_body(i).name() for i in plant.GetBodyIndices(instance)]
        raise ValueError(
            f"robot.platform_body = {platform_body!r}: model {model_url!r} has no link of "
            f"that name (its links: {', '.join(names)})")
    platform = plant.GetBodyByName(platform_body, instance)
    base = plant.AddJoint(
        PlanarJoint(
            "base",
            plant.world_frame(),
            platform.body_frame(),
            np.asarray(base_damping, dtype=float),
        )
    )
    return base, instance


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


def finalize_indices(plant: MultibodyPlant, base: PlanarJoint, instance, *,
                     end_effector_frame: str = "end_effector",
                     platform_body: str = "platform",
                     arm_joints=()) -> MobileManipulatorIndices:
    """Collect the index maps of a finalized plant (see :func:`add_mobile_manipulator`).

    Parameters
    ----------
    end_effector_frame : name of the frame carrying the end effector (a link's body
        frame or a ``<frame>`` of the model).
    platform_body : the platform's link (as given to :func:`add_mobile_manipulator`).
    arm_joints : names of the arm joints, base to tip; empty: every actuated 1-DOF joint
        on the chain from the platform to the end-effector frame.

    Raises
    ------
    ValueError
        Naming the ``robot`` option and what the model has instead: no such frame, no
        such joint, a joint off the chain, a joint that is not revolute.
    """
    if not plant.HasFrameNamed(end_effector_frame, instance):
        raise ValueError(
            f"robot.end_effector_frame = {end_effector_frame!r}: the model has no frame of "
            f"that name (its frames: {', '.join(_frame_names(plant, instance))})")
    ee = plant.GetFrameByName(end_effector_frame, instance)
    platform = plant.GetBodyByName(platform_body, instance)
    chain = chain_joints(plant, ee.body(), platform)
    if chain is None:
        raise ValueError(
            f"robot.end_effector_frame = {end_effector_frame!r} (on link "
            f"{ee.body().name()!r}) is not on a chain of joints below the platform "
            f"{platform_body!r}")
    actuated = {plant.get_joint_actuator(a).joint().index()
                for a in plant.GetJointActuatorIndices(instance)}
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
                    f"{', '.join(j.name() for j in chain if j.num_velocities())})")
            arm.append(joint)
        position = {j.index(): k for k, j in enumerate(chain)}
        base_to_tip = sorted(arm, key=lambda j: position[j.index()])
        if base_to_tip != arm:
            raise ValueError(f"robot.arm_joints = {list(arm_joints)}: give them base to tip "
                             f"({', '.join(j.name() for j in base_to_tip)})")
    else:
        arm = [j for j in chain if j.num_velocities() == 1 and j.index() in actuated]
        if not arm:
            raise ValueError(
                f"the chain from {platform_body!r} to {end_effector_frame!r} has no actuated "
                "1-DOF joint (an arm joint needs a <transmission>); name the arm joints in "
                "robot.arm_joints")
    for joint in arm:
        if not isinstance(joint, RevoluteJoint):
            raise ValueError(
                f"arm joint {joint.name()!r} is {type(joint).__name__}; only "
                "revolute arm joints are supported"
            )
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
    )


def check_drivable(plant, indices: MobileManipulatorIndices, model_url: str) -> None:
    """Check that the low-level loops can drive the model: every arm joint has its
    actuator (its servo: the reflected rotor inertia) and every moving joint on the chain
    from the platform to the end effector is an arm joint.  Actuated joints off that
    chain (e.g. wheels) are left free: the planar base joint stands for the drive.

    Raises
    ------
    ValueError
        Naming the joints and what to do.
    """
    arm_ids = {j.index() for j in indices.arm_joints}
    loose = [j.name() for j in indices.chain_joints
             if j.num_velocities() and j.index() not in arm_ids]
    if loose:
        raise ValueError(
            f"robot.arm_joints = {[j.name() for j in indices.arm_joints]}: joint(s) "
            f"{', '.join(loose)} on the chain from the platform to the end effector of "
            f"{model_url!r} are not arm joints, so nothing would drive them (they would "
            "swing freely); list them in robot.arm_joints (with an actuator) or make "
            "them fixed in the model")
    actuated = {plant.get_joint_actuator(a).joint().index()
                for a in plant.GetJointActuatorIndices()}
    missing = [j.name() for j in indices.arm_joints if j.index() not in actuated]
    if missing:
        raise ValueError(
            f"robot.model_url = {model_url!r}: arm joint(s) {', '.join(missing)} have no "
            "actuator; give every arm joint one <transmission>")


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
