"""The robot subsystem: MultibodyPlant + SceneGraph + the low-level velocity loops.

:func:`make_robot` builds one Diagram with

- input port ``v_ref`` = [u_ref, omega_ref, theta_dot_1_ref ... theta_dot_na_ref];
- output ports ``q`` = [x, y, psi, theta_1 ...], ``v`` = [u, omega, theta_dot ...],
  ``h`` (end-effector position in the world), ``slip`` (lateral speed of the
  platform's reference point), ``plant_state`` and ``query`` (the scene graph's
  query port).

Sizes come from the model: na is the number of arm joints (``RobotConfig.arm_joints``,
by default the actuated joints from the platform to the end effector).
"""


import dataclasses

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Saturation

from drake_mm.common.law_blocks import set_initial_state
from drake_mm.robot.kinematics import MobileManipulatorKinematics, load_options, model_key
from drake_mm.robot.loop_gains import arm_loop_report, compute_low_level_gains  # noqa: F401
from drake_mm.robot.low_level_loops import (
    GRAVITY_IN_LAW_MAX_JOINTS,
    LowLevelGains,
    make_arm_gravity_feedforward,
    make_low_level_loops,
)
from drake_mm.robot.model import add_mobile_manipulator, finalize_indices
from drake_mm.robot.obstacles import register_obstacles
from drake_mm.robot.sensors import make_odometry_and_encoders
from drake_mm.schema import RobotConfig
from drake_mm.common.checks import require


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
    loop_report : the arm loops' design and stability margin
        (:class:`drake_mm.robot.loop_gains.ArmLoopReport`).
    """

    diagram: object
    plant: object
    scene_graph: object
    kinematics: MobileManipulatorKinematics
    indices: object
    gains: LowLevelGains
    obstacle_ids: list
    loop_report: object = None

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
        # The loops' integrals start at zero (both implementations).
        set_initial_state(self.diagram.GetSubsystemByName("low_level_velocity_loops"), context)


def robot_velocity_limits(config: RobotConfig, kinematics) -> np.ndarray:
    """The firmware's limits of v_ref: [u_max, omega_max, the joints' URDF limits]."""
    return np.concatenate([np.asarray(config.firmware_limits, dtype=float),
                           kinematics.joint_velocity_limits()])


def robot_plant_config(config: RobotConfig) -> MultibodyPlantConfig:
    """The robot's ``MultibodyPlantConfig``: ``config``'s step and contact approximation,
    the outputs computed from the state (``use_sampled_output_ports = False``).

    Drake's default, sampled output ports, makes the plant's step an unrestricted update:
    a copy of the whole diagram's state and the invalidation of every cache at every
    step (``benchmarks/robot_alone.py`` measures the difference on the bare plant).  The
    loop's sampled blocks read the state just after the plant's step instead
    (:mod:`drake_mm.common.timing`).
    """
    return MultibodyPlantConfig(
        time_step=config.time_step,
        discrete_contact_approximation=config.discrete_contact_approximation,
        use_sampled_output_ports=False)


def make_robot(config: RobotConfig | None = None, obstacles=(), *,
               implementation: str = "symbolic",
               kinematics: MobileManipulatorKinematics | None = None) -> Robot:
    """Build the robot subsystem Diagram (see the module docstring for its ports).

    Parameters
    ----------
    config : :class:`RobotConfig` (valid: ``config.validate()``); defaults if None.
    obstacles : :class:`drake_mm.schema.Obstacle` list, registered as collision
        and visual geometry on the world.
    implementation : "symbolic" (C++ blocks generated from the laws) or "python"
        (LeafSystems running the same laws) for the loops and the encoders.
    kinematics : a :class:`MobileManipulatorKinematics` of ``config.model_url`` to use
        (and share, e.g. one per model per process); made here if None.  Its plant
        also computes the arm's gravity feed-forward and its optimal arm posture sets
        the arm loops' gains.
    """
    config = config or RobotConfig()
    # The values are checked once per run, with the scenario (RobotConfig.validate).
    require(config.time_step > 0 and 0 < config.lateral_grip <= 1.5, config)
    if kinematics is None:
        kinematics = MobileManipulatorKinematics(config.model_url, **config.model_options())
    elif kinematics.key != model_key(config.model_url, config.model_options()):
        raise ValueError(f"kinematics of {kinematics.key!r} given for a robot of "
                         f"{model_key(config.model_url, config.model_options())!r}")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(robot_plant_config(config), builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    options = kinematics.options
    base, instance, layout = add_mobile_manipulator(
        plant, config.model_url,
        base_damping=(config.rolling_resistance, config.rolling_resistance,
                      config.yaw_friction),
        **load_options(options))
    obstacle_ids = register_obstacles(plant, obstacles)
    plant.Finalize()
    indices = finalize_indices(plant, base, instance, layout,
                               end_effector_frame=options["end_effector_frame"],
                               platform_body=options["platform_body"])
    nq_p, nv_p = plant.num_positions(), plant.num_velocities()
    # The kinematics' plant stands for this one in h and the gravity feed-forward.
    kp = kinematics.plant
    if ((kp.num_positions(), kp.num_velocities()) != (nq_p, nv_p)
            or not np.array_equal(kinematics.indices.q_index, indices.q_index)
            or not np.array_equal(kinematics.indices.qd_index, indices.qd_index)):
        raise ValueError("the kinematics' plant does not have the robot plant's layout")

    # The arm loops are tuned at the posture the controller holds the arm in (theta_d),
    # bounded by what is stable over the whole workspace (checked: loop_gains).
    gains, loop_report = arm_loop_report(kinematics, config,
                                         kinematics.optimal_arm_configuration()[0])

    # The arm's gravity torque: inside the loops' law for a short arm, else Drake's
    # InverseDynamics block (see low_level_loops.GRAVITY_IN_LAW_MAX_JOINTS).
    gravity_in_law = gains.gravity_compensation and indices.na <= GRAVITY_IN_LAW_MAX_JOINTS
    loops = builder.AddSystem(make_low_level_loops(
        gains, indices, nq_p, nv_p, implementation,
        gravity=kinematics.arm_gravity_torque if gravity_in_law else None))
    sensors = builder.AddSystem(
        make_odometry_and_encoders(kinematics, nq_p, nv_p, implementation))
    state = plant.get_state_output_port()
    builder.Connect(state, loops.GetInputPort("plant_state"))
    builder.Connect(state, sensors.GetInputPort("plant_state"))
    if not gravity_in_law:
        gravity = builder.AddSystem(
            make_arm_gravity_feedforward(kinematics, enabled=gains.gravity_compensation))
        builder.Connect(state, gravity.GetInputPort("plant_state"))
        builder.Connect(gravity.GetOutputPort("tau_g"), loops.GetInputPort("tau_g"))
    builder.Connect(loops.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    # The firmware's clamp of the velocity references (a C++ Saturation).
    limits = robot_velocity_limits(config, kinematics)
    firmware = builder.AddNamedSystem("firmware_limits", Saturation(-limits, limits))
    builder.Connect(firmware.get_output_port(), loops.GetInputPort("v_ref"))
    builder.ExportInput(firmware.get_input_port(), "v_ref")
    for name in ("q", "v", "h", "slip"):
        builder.ExportOutput(sensors.GetOutputPort(name), name)
    builder.ExportOutput(state, "plant_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query")
    diagram = builder.Build()
    diagram.set_name("mobile_manipulator")
    return Robot(diagram=diagram, plant=plant, scene_graph=scene_graph,
                 kinematics=kinematics, indices=indices, gains=gains,
                 obstacle_ids=obstacle_ids, loop_report=loop_report)
