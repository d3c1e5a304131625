"""One function builds the closed loop of the paper's Fig. 4 from a scenario.

::

    reference ──h_d, v_hd──► kinematic_controller ──v_c──► safety_layer ──v_s──► dynamic_compensator
        ▲                          ▲       ▲    │ v_c_dot     (ours) ▲ scan            ▲  │ v_ref
        │ h (path following)       │ q     │    └──────────────────────────────────────┘  ▼
        └──────────────────── mobile_manipulator ◄────────────────────────────────────────┘
                                   │ query, q                        │
                                   ▼                                 │
                             range_sensor ──d, alpha──► impedance_filter ──v_obs──┘

The safety layer (ours, ``safety.enabled``, on by default) sits between eq. (8) and the
compensator: off, v_c goes straight to the compensator as in Fig. 4.

:func:`build_station` returns the bare loop as one Diagram (like ``manipulation``'s
``MakeHardwareStation``) whose output ports are the logged signals of
:mod:`drake_mm.analysis.log_schema` by name, plus ``plant_state`` and ``query``.  A
run (:mod:`drake_mm.pipeline.simulation`) adds the logger, the watchdog and Meshcat around
it, so the picture of the station (``diagram.svg``) is the diagram that runs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from drake_mm.analysis.log_schema import logged_signals
from drake_mm.common.law_blocks import set_initial_state
from drake_mm.control.systems.dynamic_compensator import (
    make_dynamic_compensator,
    platform_com_offset,
)
from drake_mm.control.systems.impedance_filter import make_impedance_filter
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.range_sensor import (
    RangeSensor,
    obstacle_prisms,
    platform_footprint_box,
    scanner_mount,
)
from drake_mm.control.systems.references import PathReference, make_trajectory_reference
from drake_mm.control.systems.safety_layer import (
    make_safety_layer,
    obstacle_outlines,
    sample_offset,
)
from drake_mm.pipeline.collisions import robot_collision_geometries
from drake_mm.control.laws.paths import closest_point_global
from drake_mm.pipeline.curves import make_path, make_trajectory
from drake_mm.pipeline.faults import add_noise, payload_events, seed_noise
from drake_mm.pipeline.resolve import ResolvedScenario
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import Scenario

#: The blocks of Fig. 4, by their names in the diagram.
BLOCKS = ("mobile_manipulator", "reference", "kinematic_controller", "range_sensor",
          "impedance_filter", "dynamic_compensator")
#: Ours, between the kinematic controller and the compensator (``safety.enabled``).
SAFETY_BLOCK = "safety_layer"


@dataclasses.dataclass
class Station:
    """The built closed loop and handles to its parts.

    Attributes
    ----------
    diagram : the Fig. 4 loop, a Diagram named ``motion_control_<scenario name>`` with
        the output ports of :func:`build_station`.
    robot : the :class:`~drake_mm.robot.subsystem.Robot` inside it.
    scenario : the (validated) scenario it was built from.
    chi_hat0 : the compensator's initial estimate.
    resolved : the :class:`~drake_mm.pipeline.resolve.ResolvedScenario` it was built
        from (the model's facts: kinematics, firmware limits, footprint).
    events : ``(time, apply(root_context), description)`` to apply during the run.
    noise_sources : random sources to seed (sensor-noise faults).
    safety_filter : the safety layer's :class:`~drake_mm.control.systems.safety_layer.SafetyFilter`
        (its ``blocked`` report), or None with the layer off.
    """

    diagram: object
    robot: object
    scenario: Scenario
    chi_hat0: np.ndarray
    resolved: ResolvedScenario
    events: list = dataclasses.field(default_factory=list)
    noise_sources: list = dataclasses.field(default_factory=list)
    safety_filter: object = None

    @property
    def kinematics(self):
        return self.robot.kinematics

    def system(self, name: str):
        """The station's block ``name`` (one of :data:`BLOCKS`)."""
        return self.diagram.GetSubsystemByName(name)

    def set_initial_state(self, context) -> None:
        """Put the robot at ``scenario.initial_q``, chi_hat at its initial value, seed noise.

        ``context`` is a root context containing the station.
        """
        self.robot.set_initial_state(context, self.scenario.initial_q)
        for name in ("dynamic_compensator",):
            set_initial_state(self.system(name), context)
        if self.noise_sources:
            seed_noise(self.noise_sources, context, self.scenario.faults.noise.seed)


def make_reference(scenario: Scenario, period: float):
    """The reference block of the scenario's motion problem (section 3), in the
    scenario's implementation where it has two (the time-parameterised ones)."""
    ref = scenario.reference
    if ref.problem in ("point_stabilization", "trajectory_tracking"):
        return make_trajectory_reference(make_trajectory(ref),
                                         scenario.implementation)            # sec. 3.1, 3.2
    windows = dict(window_back=1.0, window_fwd=2.0) if ref.curve == "paper" else {}
    return PathReference(make_path(ref), ref.v_P, ref.k1, period, **windows)  # sec. 3.3


def reference_ahead(scenario: Scenario):
    """(ours) The safety layer's look-ahead view of the scenario's reference:
    ``f(t, tau, h) -> (2,)``, the ground point of h_d ``tau`` s after ``t``
    (trajectories: h_d(t + tau) exactly; paths: the point v_P tau further along the path
    than the one closest to the end effector h, the speed it follows a path at with no
    error)."""
    ref = scenario.reference
    if ref.problem in ("point_stabilization", "trajectory_tracking"):
        trajectory = make_trajectory(ref)
        return lambda t, tau, h: np.asarray(trajectory.value(t + tau), dtype=float)[:2]
    path = make_path(ref)

    def ahead(t, tau, h):
        s = closest_point_global(path, np.asarray(h, dtype=float)[:path.dim])
        # arc length ~ v_P tau: P'(s) is not of unit length in general
        speed = max(float(np.linalg.norm(path.tangent(s))), 1e-9)
        return np.asarray(path.point(s + ref.v_P * tau / speed), dtype=float)[:2]
    return ahead


def build_station(resolved: ResolvedScenario, *, reference=None) -> Station:
    """Build the diagram of Fig. 4 for a resolved scenario
    (:func:`~drake_mm.pipeline.resolve.resolve`); nothing is checked here.

    ``reference``: a system to be the ``reference`` block instead of the scenario's
    (a live run's, :mod:`drake_mm.live.reference`): output ports ``h_d``, ``v_hd``,
    ``a_hd`` (and ``s``, ``rho`` for path following), an input port ``h`` if it reads
    the end effector.

    The implementation of the plant-rate blocks (compensator, impedance filter, the
    robot's loops and encoders) is ``scenario.implementation`` for all of them.

    Output ports of ``Station.diagram``: every signal of
    :func:`drake_mm.analysis.log_schema.logged_signals` for the scenario's problem,
    by its log name (``q``, ``v``, ``h``, ``h_d``, ``v_c``, ``v_ref``, ``chi_hat`` …),
    and ``plant_state`` and ``query`` of the robot.
    """
    if not isinstance(resolved, ResolvedScenario):
        raise TypeError(f"build_station takes a ResolvedScenario (resolve(scenario) "
                        f"first), not {type(resolved).__name__}")
    scenario, kinematics = resolved.scenario, resolved.kinematics
    impl = scenario.implementation
    builder = DiagramBuilder()
    robot = make_robot(scenario.robot, scenario.obstacles, implementation=impl,
                       kinematics=kinematics)
    na = robot.na
    robot_sys = builder.AddSystem(robot.diagram)
    ctrl_p = scenario.controller
    # (ours) the reference's future for the safety layer's look-ahead: the scenario's
    # own reference only (a live run's is not known ahead)
    ahead = reference_ahead(scenario) if reference is None else None
    reference = builder.AddNamedSystem("reference", make_reference(scenario, ctrl_p.period)
                                       if reference is None else reference)
    controller = builder.AddNamedSystem(
        "kinematic_controller",
        KinematicController(kinematics, ctrl_p, max_error=scenario.guards.max_error))
    platform_ids = robot.plant.GetCollisionGeometriesForBody(robot.indices.platform_body)
    sensor = builder.AddNamedSystem("range_sensor", RangeSensor(
        scenario.sensor, platform_geometry_ids=platform_ids, obstacle_ids=robot.obstacle_ids,
        platform_frame_id=robot.plant.GetBodyFrameIdOrThrow(robot.indices.platform_body.index()),
        prisms=obstacle_prisms(robot.scene_graph.model_inspector(), robot.obstacle_ids),
        mount=scanner_mount(scenario.sensor, kinematics),
        footprint=platform_footprint_box(kinematics),
        appear_times=[o.appear_time for o in scenario.obstacles], nq=3 + na))
    impedance = builder.AddSystem(make_impedance_filter(scenario.obstacle_avoidance, impl))
    safety = safety_filter = None
    if scenario.safety.enabled:                                   # ours, after eq. (8)
        safety, safety_filter = make_safety_layer_for(
            scenario, robot, kinematics, sensor,
            reference_ahead=ahead)
        safety = builder.AddSystem(safety)
    chi_hat0 = scenario.compensator.initial_chi_hat(scenario.chi_true)
    # The firmware limits of v_ref (its saturation) and the centre of mass's offset b
    # (the physical set's signs) from the robot's model, the arm at theta_d.
    compensator = builder.AddSystem(make_dynamic_compensator(
        scenario.compensator, chi_hat0, na, impl, limits=resolved.firmware_limits,
        b=platform_com_offset(kinematics, ctrl_p.theta_d)))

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
    c(reference.GetOutputPort("a_hd"), controller.GetInputPort("a_hd"))  # exact v_c_dot
    if reference.num_input_ports():
        c(robot_sys.GetOutputPort("h"), reference.GetInputPort("h"))
    c(q_meas, controller.GetInputPort("q"))
    c(robot_sys.GetOutputPort("query"), sensor.GetInputPort("query"))
    c(q_meas, sensor.GetInputPort("q"))
    c(sensor.GetOutputPort("d"), impedance.GetInputPort("d"))
    c(sensor.GetOutputPort("alpha"), impedance.GetInputPort("alpha"))
    c(impedance.GetOutputPort("v_obs"), controller.GetInputPort("v_obs"))
    # The command and its rate: through the safety layer (ours) when it is on.
    for command, safe in (("v_c", "v_s"), ("v_c_dot", "v_s_dot")):
        if safety is None:
            c(controller.GetOutputPort(command), compensator.GetInputPort(command))
        else:
            c(controller.GetOutputPort(command), safety.GetInputPort(command))
            c(safety.GetOutputPort(safe), compensator.GetInputPort(command))
    if safety is not None:
        c(q_meas, safety.GetInputPort("q"))
        if scenario.safety.source == "scan":
            c(sensor.GetOutputPort("scan"), safety.GetInputPort("scan"))
        else:
            c(robot_sys.GetOutputPort("query"), safety.GetInputPort("query"))
    c(v_meas, compensator.GetInputPort("v"))
    c(q_meas, compensator.GetInputPort("q"))
    c(compensator.GetOutputPort("v_ref"), robot_sys.GetInputPort("v_ref"))

    # The station's ports: the logged signals by name, and what a run adds around it.
    blocks = {"mobile_manipulator": robot_sys, "reference": reference,
              "kinematic_controller": controller, "range_sensor": sensor,
              "impedance_filter": impedance, "dynamic_compensator": compensator,
              "safety_layer": safety}
    for signal in logged_signals(scenario.reference.problem, scenario.safety.enabled):
        builder.ExportOutput(blocks[signal.system].GetOutputPort(signal.port), signal.name)
    for name in ("plant_state", "query"):
        builder.ExportOutput(robot_sys.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name(f"motion_control_{scenario.name}")
    events = payload_events(robot.plant, robot.indices.platform_body,
                            scenario.faults.payload, scenario.duration)
    return Station(diagram=diagram, robot=robot, scenario=scenario, resolved=resolved,
                   chi_hat0=chi_hat0,
                   events=events, noise_sources=noise_sources, safety_filter=safety_filter)


def make_safety_layer_for(scenario: Scenario, robot, kinematics, sensor, *,
                          reference_ahead=None):
    """The safety layer (ours) of ``scenario``: ``(diagram, filter)`` of
    :func:`~drake_mm.control.systems.safety_layer.make_safety_layer`, its obstacle points
    from the range sensor's scans ("scan") or from the scene graph ("scene_graph")."""
    params, ctrl = scenario.safety, scenario.controller
    footprint = platform_footprint_box(kinematics)
    if params.source == "scan":
        kw = dict(footprint=footprint, angles=sensor.angles,
                  mount=scanner_mount(scenario.sensor, kinematics))
    else:
        inspector = robot.scene_graph.model_inspector()
        box = kinematics.platform_box()             # (length, width, height, z_bottom)
        kw = dict(footprint=footprint, outlines=obstacle_outlines(
            obstacle_prisms(inspector, robot.obstacle_ids), params.cell,
            (box[3], box[3] + box[2])), robot_geometries=[
            (gid, name, inspector.GetPoseInFrame(gid))
            for gid, name in robot_collision_geometries(robot.plant,
                                                        robot.indices.model_instance)],
            obstacle_ids=robot.obstacle_ids,
            appear_times=[o.appear_time for o in scenario.obstacles])
    return make_safety_layer(params, kinematics, ctrl.W, ctrl.limits, ctrl.period,
                             offset=sample_offset(ctrl.period, scenario.robot.time_step),
                             reference_ahead=reference_ahead, **kw)
