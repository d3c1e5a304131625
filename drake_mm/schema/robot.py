"""The simulated robot's section of a scenario (``robot``): its model, the plant step
and the low-level loops.

Values marked (ours) are not given by the paper or the robot's data sheets.
"""

import dataclasses
import math

import numpy as np

from drake_mm.common.checks import require_positive

#: Package URL of the shipped robot model.
DEFAULT_MODEL_URL = "package://drake_mm/urdf/mobile_manipulator.urdf"


@dataclasses.dataclass
class RobotConfig:
    """The simulated robot: model, plant step and its low-level loops.

    Values marked (ours) are not from the paper or the robot's data sheets.

    Attributes
    ----------
    model_url : URDF of the mobile manipulator.
    time_step : plant step (s) of the discrete MultibodyPlant (ours: 1 ms).
    discrete_contact_approximation : "sap" (default), "lagged", "similar" or "tamsi" (deprecated in Drake).
    tau_u, tau_omega : time constants (s) of the platform's forward-speed and yaw-rate
        loops (identified Pioneers: about 0.25 s).
    tau_arm : time constant (s) of the arm's joint-rate servo loops (ours).
    arm_integral_time : integral time (s) of the arm's PI loops (ours); removes the
        gravity droop.
    rolling_resistance : N s/m, viscous resistance to forward motion (ours).
    yaw_friction : N m s, viscous resistance to turning of a skid-steer (ours).
    lateral_grip : the tyre-grip damping as a fraction of m/h (m the robot's mass, h the
        plant step; explicit forces are stable below 2 m/h).  1.0 cancels a lateral
        velocity in one step.  Lower it to model poor grip (more slip).
    end_effector_frame : name of the model's frame (a link or a ``<frame>``) that carries
        the end effector.
    end_effector_offset : [x, y, z] (m) of the point h in that frame.
    platform_body : name of the platform's link (the root link of the model; its origin
        is the reference point whose velocity is u).
    arm_joints : names of the arm joints, base to tip; [] (default): every 1-DOF joint
        (revolute, continuous or prismatic) on the chain from the platform to the
        end-effector frame that ``locked_joints`` does not name.  An arm joint without an
        actuator in the model gets one (the run says so).
    locked_joints : {joint: value} (rad or m): joints held at a chosen value (a torso
        lift at 0.2 m, say).  Every moving joint that is neither an arm joint nor a wheel
        (a joint whose name or child link's name has "wheel" or "caster") is locked, at
        0 (or its limit nearest 0) unless given here; a locked joint is welded at load,
        and the run's first line lists them.
    packages : {name: folder} of the model's ``package://`` packages (a folder relative to
        the scenario file's); a ``package.xml`` beside or above the model file and
        ``ROS_PACKAGE_PATH`` are searched too.
    unreadable_meshes : "error" (default: a collision mesh Drake cannot read, e.g. .stl or
        .dae, is refused naming the file) or "bounding_box" (each such mesh collides as
        the box bounding its vertices).
    """

    model_url: str = DEFAULT_MODEL_URL
    time_step: float = 1e-3
    discrete_contact_approximation: str = "sap"
    tau_u: float = 0.25
    tau_omega: float = 0.20
    tau_arm: float = 0.03
    arm_integral_time: float = 0.15
    rolling_resistance: float = 10.0
    yaw_friction: float = 2.0
    lateral_grip: float = 0.9
    firmware_limits: list[float] = dataclasses.field(default_factory=lambda: [1.2, 5.236])
    end_effector_frame: str = "end_effector"
    end_effector_offset: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    platform_body: str = "platform"
    arm_joints: list[str] = dataclasses.field(default_factory=list)
    locked_joints: dict[str, float] = dataclasses.field(default_factory=dict)
    packages: dict[str, str] = dataclasses.field(default_factory=dict)
    unreadable_meshes: str = "error"

    def model_options(self) -> dict:
        """The options that say what the model is (keyword arguments of
        :class:`drake_mm.robot.kinematics.MobileManipulatorKinematics`)."""
        return dict(end_effector_frame=self.end_effector_frame,
                    end_effector_offset=tuple(float(x) for x in self.end_effector_offset),
                    platform_body=self.platform_body,
                    arm_joints=tuple(self.arm_joints),
                    locked_joints=tuple(sorted((k, float(v))
                                               for k, v in self.locked_joints.items())),
                    packages=tuple(sorted(self.packages.items())),
                    unreadable_meshes=self.unreadable_meshes)

    def validate(self, where: str = "robot") -> None:
        """Raise ValueError naming the field of a bad value."""
        for name in ("end_effector_frame", "platform_body"):
            if not getattr(self, name):
                raise ValueError(f"{where}.{name} = {getattr(self, name)!r}: needs a name "
                                 "of the model")
        if len(self.end_effector_offset) != 3 or not np.all(
                np.isfinite(np.asarray(self.end_effector_offset, dtype=float))):
            raise ValueError(f"{where}.end_effector_offset = {self.end_effector_offset}: "
                             "needs finite [x, y, z] (m)")
        if self.unreadable_meshes not in ("error", "bounding_box"):
            raise ValueError(f"{where}.unreadable_meshes = {self.unreadable_meshes!r}: "
                             "allowed 'error', 'bounding_box'")
        for name, value in self.locked_joints.items():
            if not math.isfinite(float(value)):
                raise ValueError(f"{where}.locked_joints.{name} = {value}: must be finite")
        if len(set(self.arm_joints)) != len(self.arm_joints):
            raise ValueError(f"{where}.arm_joints = {self.arm_joints}: a joint is named "
                             "twice")
        require_positive(
            self, ("time_step", "tau_u", "tau_omega", "tau_arm", "arm_integral_time"), where)
        require_positive(self, ("rolling_resistance", "yaw_friction"), where, allow_zero=True)
        if not (0 < self.lateral_grip <= 1.5):
            raise ValueError(
                f"{where}.lateral_grip = {self.lateral_grip}: allowed (0, 1.5] "
                "(fraction of m/h; above 2 the explicit grip force diverges)"
            )
        if len(self.firmware_limits) != 2 or not all(
                np.isfinite(x) and x > 0 for x in self.firmware_limits):
            raise ValueError(f"{where}.firmware_limits = {self.firmware_limits}: need "
                             "[u_max, omega_max], both > 0")
        allowed = ("tamsi", "sap", "lagged", "similar")
        if self.discrete_contact_approximation not in allowed:
            raise ValueError(
                f"{where}.discrete_contact_approximation = "
                f"{self.discrete_contact_approximation!r}: allowed {allowed}"
            )
