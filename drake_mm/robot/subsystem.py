"""The robot subsystem: MultibodyPlant + SceneGraph + the low-level velocity loops.

:func:`make_robot` builds one Diagram with

- input port ``v_ref`` = [u_ref, omega_ref, theta_dot_1_ref ... theta_dot_na_ref];
- output ports ``q`` = [x, y, psi, theta_1 ...], ``v`` = [u, omega, theta_dot ...],
  ``h`` (end-effector position in the world), ``slip`` (lateral speed of the
  platform's reference point), ``plant_state`` and ``query`` (the scene graph's
  query port).

Sizes come from the model: na is the number of revolute joints of the URDF.
"""


import dataclasses

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Saturation

from drake_mm.robot.kinematics import MobileManipulatorKinematics
from drake_mm.robot.low_level_loops import (
    LowLevelGains,
    LowLevelVelocityLoops,
    make_low_level_loops_symbolic,
)
from drake_mm.robot.model import add_mobile_manipulator, finalize_indices
from drake_mm.robot.obstacles import register_obstacles
from drake_mm.robot.sensors import OdometryAndEncoders, make_velocity_encoder_symbolic
from drake_mm.schema import RobotConfig


@dataclasses.dataclass
class Robot:
    """What :func:`make_robot` returns.

    Attributes
    ----------
    diagram : the robot subsystem (a Diagram named ``mobile_manipulator``).
    plant, scene_graph : inside ``diagram``.
    kinematics : :class:`MobileManipulatorKinematics` of the same model.
    indices : where q and v live in the plant.
    gains : the low-level loops' gains, computed from the model.
    obstacle_ids : GeometryIds of the obstacles.
    """

    diagram: object
    plant: object
    scene_graph: object
    kinematics: MobileManipulatorKinematics
    indices: object
    gains: LowLevelGains
    obstacle_ids: list

    @property
    def na(self) -> int:
        return self.indices.na

    def set_initial_state(self, context, q0, v0=None) -> None:
        """Set the plant's positions to q0 = [x, y, psi, theta...] (velocities v0 or 0).

        ``context`` is the robot diagram's context or a root context containing it.
        """
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (self.indices.nq,):
            raise ValueError(f"q0 must have shape ({self.indices.nq},), got {q0.shape}")
        plant_ctx = self.plant.GetMyMutableContextFromRoot(context)
        q_full = self.plant.GetPositions(plant_ctx).copy()
        q_full[self.indices.q_index] = q0
        self.plant.SetPositions(plant_ctx, q_full)
        qd = np.zeros(self.plant.num_velocities())
        if v0 is not None:
            v0 = np.asarray(v0, dtype=float)
            qd[self.indices.qd_index[0]] = v0[0] * np.cos(q0[2])
            qd[self.indices.qd_index[1]] = v0[0] * np.sin(q0[2])
            qd[self.indices.qd_index[2:]] = v0[1:]
        self.plant.SetVelocities(plant_ctx, qd)
        loops = self.diagram.GetSubsystemByName("low_level_velocity_loops")
        loops_ctx = loops.GetMyMutableContextFromRoot(context)
        if isinstance(loops, LowLevelVelocityLoops):
            # The servos are already holding the arm against gravity at t = 0.
            loops_ctx.SetDiscreteState(loops.integral_group, np.zeros(self.indices.nv))
            loops_ctx.SetDiscreteState(loops.gravity_group,
                                       self.kinematics.arm_gravity_torque(q0[3:]))
        else:
            loops_ctx.SetContinuousState(np.zeros(self.indices.nv))


def compute_low_level_gains(plant, plant_context, indices, config: RobotConfig,
                            q_nominal=None) -> LowLevelGains:
    """PI gains giving each loop the configured time constant on this model.

    The platform loops cancel the viscous pole (ki = kp * b / m), which makes the
    closed loop u_ref -> u exactly first order with time constant tau_u on a
    straight run; the arm loops use the joint's inertia (reflected rotor inertia
    included) at ``q_nominal`` from the plant's mass matrix.
    """
    q_full = plant.GetPositions(plant_context).copy()
    if q_nominal is not None:
        q_full[indices.q_index] = q_nominal
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q_full)
    M = plant.CalcMassMatrix(ctx)
    qd = indices.qd_index
    mass = M[qd[0], qd[0]]
    izz = M[qd[2], qd[2]]
    arm_inertia = np.array([M[i, i] for i in qd[3:]])
    kp = np.concatenate(([mass / config.tau_u, izz / config.tau_omega],
                         arm_inertia / config.tau_arm))
    ki = np.concatenate(([config.rolling_resistance / config.tau_u,
                          config.yaw_friction / config.tau_omega],
                         kp[2:] / config.arm_integral_time))
    lateral = config.lateral_grip * mass / config.time_step
    return LowLevelGains(kp=kp, ki=ki, lateral_damping=lateral)


def robot_velocity_limits(config: RobotConfig, kinematics) -> np.ndarray:
    """The firmware's limits of v_ref: [u_max, omega_max, the joints' URDF limits]."""
    return np.concatenate([np.asarray(config.firmware_limits, dtype=float),
                           kinematics.joint_velocity_limits()])


def make_robot(config: RobotConfig | None = None, obstacles=(), *,
               implementation: str = "symbolic") -> Robot:
    """Build the robot subsystem Diagram (see the module docstring for its ports).

    Parameters
    ----------
    config : :class:`RobotConfig`; defaults if None.
    obstacles : :class:`drake_mm.schema.Obstacle` list, registered as collision
        and visual geometry on the world.
    implementation : "symbolic" (C++ blocks generated from the laws) or "python"
        (LeafSystems running the same laws) for the loops and the encoders.
    """
    config = config or RobotConfig()
    config.validate()
    builder = DiagramBuilder()
    plant_config = MultibodyPlantConfig(
        time_step=config.time_step,
        discrete_contact_approximation=config.discrete_contact_approximation,
    )
    plant, scene_graph = AddMultibodyPlant(plant_config, builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    base, instance = add_mobile_manipulator(
        plant, config.model_url,
        base_damping=(config.rolling_resistance, config.rolling_resistance,
                      config.yaw_friction),
    )
    obstacle_ids = register_obstacles(plant, obstacles)
    plant.Finalize()
    indices = finalize_indices(plant, base, instance)
    # Actuators must drive the arm joints in order.
    if plant.num_actuators() != indices.na:
        raise ValueError(
            f"the model has {plant.num_actuators()} actuators for {indices.na} arm joints; "
            "give every arm joint one <transmission>"
        )
    for k, joint in enumerate(indices.arm_joints):
        act = plant.get_joint_actuator(plant.GetJointActuatorIndices()[k])
        if act.joint().index() != joint.index():
            raise ValueError(f"actuator {k} drives {act.joint().name()}, expected {joint.name()}")

    kinematics = MobileManipulatorKinematics(config.model_url)
    q_nominal = np.zeros(indices.nq)
    if indices.na >= 3:
        q_nominal[4:6] = [0.6065, -1.2346]
    gains = compute_low_level_gains(
        plant, plant.CreateDefaultContext(), indices, config, q_nominal)

    nq_p, nv_p = plant.num_positions(), plant.num_velocities()
    if implementation == "python":
        loops = builder.AddNamedSystem(
            "low_level_velocity_loops",
            LowLevelVelocityLoops(gains, indices, nq_p, nv_p, config.time_step,
                                  gravity=kinematics.arm_gravity_torque))
    else:
        loops = builder.AddSystem(make_low_level_loops_symbolic(
            gains, indices, nq_p, nv_p, gravity_plant=kinematics.plant))
    sensors = builder.AddNamedSystem(
        "odometry_and_encoders", OdometryAndEncoders(kinematics, nq_p, nv_p))
    builder.Connect(plant.get_state_output_port(), loops.GetInputPort("plant_state"))
    builder.Connect(plant.get_state_output_port(), sensors.GetInputPort("plant_state"))
    builder.Connect(loops.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    # The firmware's clamp of the velocity references (a C++ Saturation).
    limits = robot_velocity_limits(config, kinematics)
    firmware = builder.AddNamedSystem("firmware_limits", Saturation(-limits, limits))
    builder.Connect(firmware.get_output_port(), loops.GetInputPort("v_ref"))
    builder.ExportInput(firmware.get_input_port(), "v_ref")
    if implementation == "python":
        v_port = sensors.GetOutputPort("v")
    else:
        encoders = builder.AddSystem(make_velocity_encoder_symbolic(indices, nq_p, nv_p))
        builder.Connect(plant.get_state_output_port(), encoders.get_input_port())
        v_port = encoders.get_output_port()
    builder.ExportOutput(sensors.GetOutputPort("q"), "q")
    builder.ExportOutput(v_port, "v")
    for name in ("h", "slip"):
        builder.ExportOutput(sensors.GetOutputPort(name), name)
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query")
    diagram = builder.Build()
    diagram.set_name("mobile_manipulator")
    return Robot(diagram=diagram, plant=plant, scene_graph=scene_graph,
                 kinematics=kinematics, indices=indices, gains=gains,
                 obstacle_ids=obstacle_ids)
