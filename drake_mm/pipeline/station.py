"""One function builds the closed loop of the paper's Fig. 4 from a scenario.

::

    reference ──h_d, v_hd──► kinematic_controller ──v_c, v_c_dot──► dynamic_compensator
        ▲                          ▲       ▲                               │ v_ref
        │ h (path following)       │ q     │ v_obs                         ▼
        └──────────────────── mobile_manipulator ◄─────────────────────────┘
                                   │ query, q
                                   ▼
                             range_sensor ──d, alpha──► impedance_filter ──v_obs──┘
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_mm.control.laws.paths import PaperPath, SplinePath
from drake_mm.control.laws.trajectories import (
    ConstantPoint,
    PaperTrajectory,
    PiecewisePolynomialTrajectory,
)
from drake_mm.control.systems.dynamic_compensator import (
    AdaptiveDynamicCompensator,
    make_dynamic_compensator_symbolic,
)
from drake_mm.control.systems.impedance_filter import (
    ImpedanceFilter,
    make_impedance_filter_fast,
)
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.range_sensor import RangeSensor
from drake_mm.control.systems.references import PathReference, TrajectoryReference
from drake_mm.pipeline.faults import add_noise, payload_events, seed_noise
from drake_mm.pipeline.guards import Watchdog
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import Scenario

#: Signals logged at the scenario's log period: name -> (system, output port).
LOGGED = {
    "q": ("mobile_manipulator", "q"),
    "v": ("mobile_manipulator", "v"),
    "h": ("mobile_manipulator", "h"),
    "slip": ("mobile_manipulator", "slip"),
    "h_d": ("reference", "h_d"),
    "v_hd": ("reference", "v_hd"),
    "h_tilde": ("kinematic_controller", "h_tilde"),
    "v_c": ("kinematic_controller", "v_c"),
    "w": ("kinematic_controller", "w"),
    "scaling_count": ("kinematic_controller", "scaling_count"),
    "damped_count": ("kinematic_controller", "damped_count"),
    "v_ref": ("dynamic_compensator", "v_ref"),
    "chi_hat": ("dynamic_compensator", "chi_hat"),
    "v_obs": ("impedance_filter", "v_obs"),
    "d": ("range_sensor", "d"),
}


@dataclasses.dataclass
class Station:
    """The built closed loop and handles to its parts."""

    diagram: object
    robot: object
    systems: dict
    logger: object
    log_columns: dict
    scenario: Scenario
    chi_hat0: np.ndarray
    events: list = dataclasses.field(default_factory=list)
    noise_sources: list = dataclasses.field(default_factory=list)

    def set_initial_state(self, context) -> None:
        """Put the robot at ``scenario.initial_q``, chi_hat at its initial value, seed noise."""
        self.robot.set_initial_state(context, self.scenario.initial_q)
        if self.noise_sources:
            seed_noise(self.noise_sources, context, self.scenario.faults.noise.seed)
        comp = self.systems["dynamic_compensator"]
        if not isinstance(comp, AdaptiveDynamicCompensator):
            law = comp.GetSubsystemByName("adaptive_law")
            law.GetMyMutableContextFromRoot(context).SetContinuousState(self.chi_hat0)


def make_trajectory(ref):
    """The desired trajectory h_d(t) of a ReferenceConfig (point or trajectory)."""
    if ref.problem == "point_stabilization":
        return ConstantPoint(ref.target)                                      # sec. 3.1
    if ref.curve == "paper":
        p = ref.paper
        return PaperTrajectory(p.a, p.b, p.period_factor, p.z)               # sec. 5, exp. 2
    return PiecewisePolynomialTrajectory.from_waypoints(
        ref.waypoint_times, np.asarray(ref.waypoints, dtype=float))


def make_path(ref):
    """The path P(s) of a path-following ReferenceConfig."""
    if ref.curve == "paper":
        p = ref.paper
        return PaperPath(p.a, p.b, p.period_factor, p.z, s_range=tuple(ref.s_range))
    return SplinePath(np.asarray(ref.waypoints, dtype=float))


def make_reference(scenario: Scenario, period: float):
    """The reference block of the scenario's motion problem (section 3)."""
    ref = scenario.reference
    if ref.problem in ("point_stabilization", "trajectory_tracking"):
        return TrajectoryReference(make_trajectory(ref))                      # sec. 3.1, 3.2
    windows = dict(window_back=1.0, window_fwd=2.0) if ref.curve == "paper" else {}
    return PathReference(make_path(ref), ref.v_P, ref.k1, period, **windows)  # sec. 3.3


def build_station(scenario: Scenario, *, meshcat=None, log: bool = True) -> Station:
    """Build the diagram of Fig. 4 for ``scenario`` (validated first).

    Parameters
    ----------
    scenario : the run.
    meshcat : a pydrake Meshcat to visualise in, or None.
    log : add the logger of the signals of :data:`LOGGED` (False: the bare block
        diagram, e.g. for its picture).
    """
    scenario.validate()
    builder = DiagramBuilder()
    robot = make_robot(scenario.robot, scenario.obstacles,
                       implementation=scenario.implementation)
    na = robot.na
    scenario.validate(na)
    robot_sys = builder.AddSystem(robot.diagram)
    ctrl_p = scenario.controller
    reference = builder.AddNamedSystem("reference", make_reference(scenario, ctrl_p.period))
    controller = builder.AddNamedSystem(
        "kinematic_controller",
        KinematicController(robot.kinematics, ctrl_p, max_error=scenario.guards.max_error))
    platform_ids = robot.plant.GetCollisionGeometriesForBody(robot.indices.platform_body)
    sensor = builder.AddNamedSystem(
        "range_sensor",
        RangeSensor(platform_ids, robot.obstacle_ids, scenario.sensor,
                    appear_times=[o.appear_time for o in scenario.obstacles], nq=3 + na))
    chi_hat0 = scenario.compensator.initial_chi_hat(scenario.chi_true)
    if scenario.implementation == "python":
        impedance = builder.AddNamedSystem(
            "impedance_filter", ImpedanceFilter(scenario.obstacle_avoidance))
        compensator = builder.AddNamedSystem(
            "dynamic_compensator",
            AdaptiveDynamicCompensator(scenario.compensator, chi_hat0, na))
    else:
        impedance = builder.AddSystem(
            make_impedance_filter_fast(scenario.obstacle_avoidance)[0])
        compensator_diagram, adaptive_law = make_dynamic_compensator_symbolic(
            scenario.compensator, chi_hat0, na)
        compensator = builder.AddSystem(compensator_diagram)

    # What the controller sees of the robot: odometry and encoders, noisy on request.
    noise = scenario.faults.noise
    q_meas, v_meas = robot_sys.GetOutputPort("q"), robot_sys.GetOutputPort("v")
    noise_sources = []
    if len(noise.q_sigma):
        q_meas, src = add_noise(builder, q_meas, noise.q_sigma, noise.period, "odometry")
        noise_sources.append(src)
    if len(noise.v_sigma):
        v_meas, src = add_noise(builder, v_meas, noise.v_sigma, noise.period, "encoders")
        noise_sources.append(src)

    c = builder.Connect
    c(reference.GetOutputPort("h_d"), controller.GetInputPort("h_d"))
    c(reference.GetOutputPort("v_hd"), controller.GetInputPort("v_hd"))
    if reference.num_input_ports():
        c(robot_sys.GetOutputPort("h"), reference.GetInputPort("h"))
    c(q_meas, controller.GetInputPort("q"))
    c(robot_sys.GetOutputPort("query"), sensor.GetInputPort("query"))
    c(q_meas, sensor.GetInputPort("q"))
    c(sensor.GetOutputPort("d"), impedance.GetInputPort("d"))
    c(sensor.GetOutputPort("alpha"), impedance.GetInputPort("alpha"))
    c(impedance.GetOutputPort("v_obs"), controller.GetInputPort("v_obs"))
    c(controller.GetOutputPort("v_c"), compensator.GetInputPort("v_c"))
    c(controller.GetOutputPort("v_c_dot"), compensator.GetInputPort("v_c_dot"))
    c(v_meas, compensator.GetInputPort("v"))
    c(q_meas, compensator.GetInputPort("q"))
    c(compensator.GetOutputPort("v_ref"), robot_sys.GetInputPort("v_ref"))

    plant = robot.plant
    watchdog = builder.AddNamedSystem(
        "watchdog", Watchdog(robot.indices, plant.num_positions(), plant.num_velocities(),
                             scenario.guards, scenario.guards.check_period))
    c(robot_sys.GetOutputPort("plant_state"), watchdog.GetInputPort("plant_state"))

    systems = {
        "mobile_manipulator": robot_sys, "reference": reference,
        "kinematic_controller": controller, "range_sensor": sensor,
        "impedance_filter": impedance, "dynamic_compensator": compensator,
    }
    logger, log_columns = None, {}
    if log:
        logged = dict(LOGGED)
        if scenario.reference.problem == "path_following":
            logged["s"] = ("reference", "s")
            logged["rho"] = ("reference", "rho")
        # One logger for all signals (each logger costs the simulator a little at every
        # step): the signals are stacked by a Multiplexer; ``log_columns`` says where.
        ports = [systems[sys_name].GetOutputPort(port) for sys_name, port in logged.values()]
        sizes = [p.size() for p in ports]
        mux = builder.AddNamedSystem("logged_signals", Multiplexer(sizes))
        for k, p in enumerate(ports):
            builder.Connect(p, mux.get_input_port(k))
        logger = LogVectorOutput(mux.get_output_port(), builder, scenario.log_period)
        logger.set_name("logger")
        starts = np.cumsum([0] + sizes)
        log_columns = {name: slice(int(starts[k]), int(starts[k + 1]))
                       for k, name in enumerate(logged)}
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        MeshcatVisualizer.AddToBuilder(
            builder, robot_sys.GetOutputPort("query"), meshcat,
            MeshcatVisualizerParams(publish_period=max(scenario.log_period, 0.04)))
    diagram = builder.Build()
    diagram.set_name(f"motion_control_{scenario.name}")
    events = payload_events(robot.plant, robot.indices.platform_body,
                            scenario.faults.payload, scenario.duration)
    return Station(diagram=diagram, robot=robot, systems=systems, logger=logger,
                   log_columns=log_columns, events=events, noise_sources=noise_sources,
                   scenario=scenario, chi_hat0=chi_hat0)
