"""The mobile manipulator's model: package, URDF and the MultibodyPlant it becomes.

The URDF (``drake_mm/models/urdf/mobile_manipulator.urdf``, in the ROS-style package
``drake_mm`` whose ``package.xml`` is ``drake_mm/models/package.xml``) has the
platform as its root link.  The model package is package data: it is found through
:mod:`importlib.resources`, in the source tree and in a regular install alike, and
``package://drake_mm/...`` URLs resolve to it.  :func:`add_mobile_manipulator`
parses it into a ``MultibodyPlant`` and adds the planar base joint (x, y, psi)
between the world and the platform, so that the generalized coordinates are the paper's
``q = [x, y, psi, theta_1 ... theta_na]``.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    JointIndex,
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
    end_effector_frame : the body frame whose origin is the point h.
    """

    model_instance: ModelInstanceIndex
    base_joint: PlanarJoint
    arm_joints: tuple
    q_index: np.ndarray
    qd_index: np.ndarray
    end_effector_frame: object
    platform_body: object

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
) -> MobileManipulatorIndices:
    """Parse the robot into ``plant`` and add its planar base joint.

    Parameters
    ----------
    plant : a MultibodyPlant not yet finalized.
    model_url : ``package://`` URL or file path of the URDF. Its root link must be
        named ``platform`` and it must have a link ``end_effector``.
    base_damping : viscous damping of the planar joint (N s/m, N s/m, N m s):
        rolling resistance and the yaw friction of a skid-steer platform.

    Returns
    -------
    (base_joint, model_instance)
        Pass both to :func:`finalize_indices` once the plant is finalized.
    """
    parser = make_parser(plant)
    if model_url.startswith("package://"):
        (instance,) = parser.AddModels(url=model_url)
    else:
        (instance,) = parser.AddModels(file_name=str(model_url))
    try:
        platform = plant.GetBodyByName("platform", instance)
    except RuntimeError as err:
        raise ValueError(
            f"model {model_url!r} has no link named 'platform' (its root link)"
        ) from err
    base = plant.AddJoint(
        PlanarJoint(
            "base",
            plant.world_frame(),
            platform.body_frame(),
            np.asarray(base_damping, dtype=float),
        )
    )
    return base, instance


def finalize_indices(plant: MultibodyPlant, base: PlanarJoint, instance) -> MobileManipulatorIndices:
    """Collect the index maps of a finalized plant (see :func:`add_mobile_manipulator`)."""
    arm = []
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.model_instance() == instance and joint.num_velocities() == 1:
            if not isinstance(joint, RevoluteJoint):
                raise ValueError(
                    f"arm joint {joint.name()!r} is {type(joint).__name__}; only "
                    "revolute arm joints are supported"
                )
            arm.append(joint)
    arm.sort(key=lambda j: j.velocity_start())
    q_index = np.array(
        [base.position_start() + k for k in range(3)] + [j.position_start() for j in arm]
    )
    qd_index = np.array(
        [base.velocity_start() + k for k in range(3)] + [j.velocity_start() for j in arm]
    )
    try:
        ee = plant.GetFrameByName("end_effector", instance)
    except RuntimeError as err:
        raise ValueError("the robot model has no link named 'end_effector'") from err
    return MobileManipulatorIndices(
        model_instance=instance,
        base_joint=base,
        arm_joints=tuple(arm),
        q_index=q_index,
        qd_index=qd_index,
        end_effector_frame=ee,
        platform_body=plant.GetBodyByName("platform", instance),
    )


def platform_qdot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """q_dot = T(q) v for the non-holonomic platform (paper eq. 1).

    ``x_dot = u cos psi``, ``y_dot = u sin psi``, ``psi_dot = omega``, joint rates as they are.
    """
    psi = q[2]
    out = np.empty(len(v) + 1)
    out[0] = v[0] * np.cos(psi)
    out[1] = v[0] * np.sin(psi)
    out[2:] = v[1:]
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
