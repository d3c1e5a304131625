"""The diagram and the simulation of a run.

This module holds :class:`RunDiagram` (the station with the run's logger, watchdog,
collision monitor, command-limit loggers and Meshcat around it, made by
:func:`add_run_systems` and :func:`prepare_run`), :func:`simulate` (the simulation of a
run, with its progress shown by :class:`RunProgress`), and what is read from a run once
simulated: :func:`collect_log` (the logged signals as arrays), :func:`run_events` (what
its monitors recorded) and :func:`clearance_with_checks`.  The writing of a run's
outputs is :mod:`drake_mm.pipeline.run`'s.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_mm.analysis.log_schema import logged_signals
from drake_mm.common.checks import require
from drake_mm.common.progress import ProgressDisplay
from drake_mm.pipeline.collisions import (
    Collision,
    CollisionMonitor,
    add_sample_buffer,
    pair_prisms,
    platform_height,
    robot_collision_geometries,
)
from drake_mm.pipeline.guards import Watchdog, diagnose_nonfinite, fastest_channel
from drake_mm.pipeline.limit_events import LimitEvents, channel_names
from drake_mm.pipeline.resolve import resolve
from drake_mm.pipeline.station import Station, build_station
from drake_mm.pipeline.stop_signals import StopSignal


@dataclasses.dataclass
class RunDiagram:
    """The station with what a run adds around it: logger, watchdog, collision
    monitor, the command-limit loggers, Meshcat.

    Attributes
    ----------
    station : the :class:`~drake_mm.pipeline.station.Station` (the Fig. 4 loop).
    diagram : the Diagram that is simulated (the station is its subsystem).
    logger : the one VectorLogSink of the logged signals.
    log_columns : log name -> slice of the logger's rows.
    collision_monitor : the :class:`~drake_mm.pipeline.collisions.CollisionMonitor`, or
        None (no obstacles).
    limit_loggers : command name ("v_ref", "v_c") -> (VectorLogSink, limits, period)
        (see :mod:`drake_mm.pipeline.limit_events`).
    limit_events : command name -> its
        :class:`~drake_mm.pipeline.limit_events.LimitEvents`, filled by :func:`simulate`.
    """

    station: Station
    diagram: object
    logger: object
    log_columns: dict
    collision_monitor: object = None
    limit_loggers: dict = dataclasses.field(default_factory=dict)
    limit_events: dict = dataclasses.field(default_factory=dict)

    @property
    def scenario(self):
        return self.station.scenario


def add_run_systems(station: Station, *, meshcat=None,
                    collision_checks: str = "batched") -> RunDiagram:
    """Wrap the station in the run's diagram: the logger of its logged signals (one
    Multiplexer and one logger at ``scenario.log_period``), the watchdog on the plant's
    state, the collision monitor on the scene graph's query (with obstacles; its
    samples ``"batched"`` a controller period at a time, or ``"per_step"``: see
    :mod:`drake_mm.pipeline.collisions`), the loggers of v_ref (every plant step) and
    v_c (every controller sample) for their limit events and, if given, a Meshcat
    visualizer."""
    require(collision_checks in ("batched", "per_step"), collision_checks)
    scenario = station.scenario
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    names = [s.name for s in logged_signals(scenario.reference.problem,
                                            scenario.safety.enabled)]
    ports = [st.GetOutputPort(name) for name in names]
    sizes = [p.size() for p in ports]
    # One logger for all signals (each logger costs the simulator a little at every
    # step): the signals are stacked by a Multiplexer; ``log_columns`` says where.
    mux = builder.AddNamedSystem("logged_signals", Multiplexer(sizes))
    for k, port in enumerate(ports):
        builder.Connect(port, mux.get_input_port(k))
    logger = LogVectorOutput(mux.get_output_port(), builder, scenario.log_period)
    logger.set_name("logger")
    starts = np.cumsum([0] + sizes)
    log_columns = {name: slice(int(starts[k]), int(starts[k + 1]))
                   for k, name in enumerate(names)}
    plant = station.robot.plant
    watchdog = builder.AddNamedSystem(
        "watchdog", Watchdog(station.robot.indices, plant.num_positions(),
                             plant.num_velocities(), scenario.guards,
                             scenario.guards.check_period))
    builder.Connect(st.GetOutputPort("plant_state"), watchdog.GetInputPort("plant_state"))
    collision_monitor = buffer = None
    if scenario.obstacles:
        collision_monitor, batched = _collision_monitor(station, builder, collision_checks)
        if not batched:   # batched, it reads the sample buffer instead
            builder.Connect(st.GetOutputPort("query"), collision_monitor.GetInputPort("query"))
            builder.Connect(st.GetOutputPort("plant_state"),
                            collision_monitor.GetInputPort("plant_state"))
        else:
            buffer = add_sample_buffer(builder, st.GetOutputPort("plant_state"),
                                       scenario.guards.collision_check_period,
                                       collision_monitor.batch + 1)
    # v_ref and v_c sampled for their limit events (C++ sinks, drained by simulate);
    # for v_ref its demand, before the compensator's saturation at the same limits.
    limit_loggers = {}
    for name, port, limits, period in (
            ("v_ref", "v_ref_demand",
             station.resolved.firmware_limits,
             scenario.robot.time_step),
            ("v_c", "v_c", np.asarray(scenario.controller.limits, dtype=float),
             scenario.controller.period)):
        sink = LogVectorOutput(st.GetOutputPort(port), builder, period)
        sink.set_name(f"{name}_limit_events")
        limit_loggers[name] = (sink, limits, period)
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        MeshcatVisualizer.AddToBuilder(
            builder, st.GetOutputPort("query"), meshcat,
            MeshcatVisualizerParams(publish_period=max(scenario.log_period, 0.04)))
    diagram = builder.Build()
    diagram.set_name(f"run_{scenario.name}")
    if buffer is not None:
        collision_monitor.attach(plant, *buffer)
    return RunDiagram(station=station, diagram=diagram, logger=logger,
                      log_columns=log_columns, collision_monitor=collision_monitor,
                      limit_loggers=limit_loggers)


def _collision_monitor(station: Station, builder, collision_checks: str):
    """The run's CollisionMonitor, added to ``builder``, and whether it is batched:
    asked for, and every robot-obstacle pair a pair of vertical prisms on a platform
    whose pose is x, y, psi = q[:3] (else a check at every sample)."""
    scenario, robot = station.scenario, station.robot
    plant, body = robot.plant, robot.indices.platform_body
    geometries = robot_collision_geometries(plant, robot.indices.model_instance)
    z = platform_height(plant, body)
    prisms = pair_prisms(robot.scene_graph.model_inspector(), geometries,
                         robot.obstacle_ids, plant.GetBodyFrameIdOrThrow(body.index()))
    if z is None:
        prisms = [None] * len(prisms)
    batch = 0
    if collision_checks == "batched" and all(p is not None for p in prisms):
        batch = max(1, round(scenario.controller.period
                             / scenario.guards.collision_check_period))
    monitor = builder.AddNamedSystem("collision_monitor", CollisionMonitor(
        geometries, robot.obstacle_ids, scenario.guards,
        num_states=plant.num_multibody_states(), prisms=prisms,
        platform_z=0.0 if z is None else z, batch=batch))
    return monitor, batch > 0


def prepare_run(scenario, *, meshcat=None, reference=None,
                collision_checks: str = "batched") -> RunDiagram:
    """The station of ``scenario`` (a :class:`~drake_mm.schema.Scenario`, resolved here,
    or a :class:`~drake_mm.pipeline.resolve.ResolvedScenario`) with the run's systems
    around it; ``reference`` as for :func:`~drake_mm.pipeline.station.build_station`,
    ``collision_checks`` as for :func:`add_run_systems`."""
    return add_run_systems(build_station(resolve(scenario), reference=reference),
                           meshcat=meshcat, collision_checks=collision_checks)


def collect_log(run: RunDiagram, context) -> dict:
    """The logged signals as arrays of shape (N, ...) (scalars as (N,))."""
    log = run.logger.FindLog(context)
    data = log.data().T
    out = {"t": log.sample_times().copy()}
    for name, cols in run.log_columns.items():
        block = data[:, cols]
        out[name] = block[:, 0].copy() if block.shape[1] == 1 else block.copy()
    kin = run.station.kinematics
    out["firmware_limits"] = np.array(run.station.resolved.firmware_limits)
    out["arm_points"] = np.array([kin.arm_points(q) for q in out["q"]]).reshape(
        len(out["t"]), kin.na + 1, 3)
    return out


class RunProgress:
    """A run's progress on stderr: a tqdm bar with the ETA when stderr is a terminal,
    plain lines (``[NAME] t = ... / ... s   wall ... s``) otherwise; nothing when off."""

    def __init__(self, name: str, duration: float, enabled: bool):
        self._name, self._duration, self._enabled = name, duration, enabled
        self._display = ProgressDisplay(
            duration, bar=None if enabled else False, stream=sys.stderr, desc=f"  {name}",
            unit="s sim", bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                                     "simulated [{elapsed}<{remaining}]")

    def note(self, t: float, what: str) -> None:
        """Say ``what`` happened at simulated time ``t`` (s): a line of its own."""
        if self._enabled:
            self._display.write(f"  [{self._name}] t = {t:6.1f} s: {what}")

    def update(self, t: float) -> None:
        """The simulation has reached ``t`` (s): the bar moves on, or a progress line."""
        if not self._enabled:
            return
        if self._display.has_bar:
            self._display.advance_to(t)
            return
        self._display.write(f"  [{self._name}] t = {t:6.1f} / {self._duration:.1f} s   "
                            f"wall {self._display.elapsed():6.1f} s")

    def close(self) -> None:
        """End the bar (nothing without one)."""
        self._display.close()


def simulate(run: RunDiagram, *, progress: bool = True, chunk: float = 5.0, advance=None,
             on_end=None):
    """Simulate the run's scenario; returns (context, wall seconds, error or None).

    With ``progress``, a progress bar with the ETA on stderr when it is a terminal, plain
    progress lines otherwise (every ``chunk`` simulated seconds).  ``advance``, if given,
    runs the simulation after its initialisation instead of the chunks to the duration:
    ``advance(simulator, events, progress, drain_limit_loggers)`` (a live run's loop;
    ``events`` the station's timed events, ``progress`` with ``note(t, what)`` and
    ``update(t)``).  ``on_end``, if given, is called as the last step of the
    simulation that reached its end (a stop signal from its return on is the final
    write's; one before it interrupts the simulation)."""
    station, scenario = run.station, run.scenario
    simulator = Simulator(run.diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    context = simulator.get_mutable_context()
    station.set_initial_state(context)
    start = time.perf_counter()
    error = None
    t = 0.0
    events = sorted(station.events, key=lambda e: e[0])
    channels = channel_names(station.robot.na)
    run.limit_events = {name: LimitEvents(limits, channels, period)
                        for name, (_, limits, period) in run.limit_loggers.items()}

    def drain_limit_loggers():
        """Hand the sampled commands to their LimitEvents; clear the sinks."""
        for name, (sink, _, _) in run.limit_loggers.items():
            log = sink.FindMutableLog(context)
            if log.num_samples():
                run.limit_events[name].add(log.sample_times(), log.data().T)
            log.Clear()

    monitor = run.collision_monitor
    batched = monitor is not None and monitor.batch > 0

    def advance_to(t_end):
        if batched:   # the collision checks of the samples on the way (C++ buffer)
            monitor.advance_to(simulator, t_end)
        else:
            simulator.AdvanceTo(t_end)

    shown = RunProgress(scenario.name, scenario.duration, progress)
    try:
        simulator.Initialize()  # the first samples are taken here: it may stop the run too
        if batched:
            monitor.catch_up(context)
        if advance is not None:
            advance(simulator, events, shown, drain_limit_loggers)
        while advance is None and t < scenario.duration - 1e-12:
            t = min(t + chunk, scenario.duration)
            while events and events[0][0] <= t:
                t_event, apply, what = events.pop(0)
                advance_to(t_event)
                apply(context)
                shown.note(t_event, what)
            advance_to(t)
            drain_limit_loggers()
            shown.update(t)
        if on_end is not None:
            on_end()
    except KeyboardInterrupt as err:
        name = err.name if isinstance(err, StopSignal) else "Ctrl-C"
        error = f"interrupted by {name} at t = {context.get_time():.3f} s"
    except Exception as err:  # reported in summary.json; the log so far is kept
        error = (f"simulation stopped at t = {context.get_time():.3f} s: {err}"
                 f"{fastest_channel(station, context)}")
        if "NaN" in str(err) or "nan" in str(err):
            source = diagnose_nonfinite(station, context)
            if source:
                error += f" (first non-finite signal: {source})"
    finally:
        shown.close()
    if batched and error is not None:   # the samples up to where it stopped
        _catch_up_quietly(monitor, context)
    drain_limit_loggers()
    return context, time.perf_counter() - start, error


def _catch_up_quietly(monitor, context) -> None:
    """The collision checks of the samples a stopped simulation took since its last
    batch (their contacts recorded; a contact found here does not replace the reason
    it stopped, and a state that cannot be checked, e.g. not finite, ends them)."""
    try:
        monitor.catch_up(context)
    except Collision:
        pass
    except Exception:   # noqa: BLE001 - the run already stopped for its own reason
        pass


def clearance_with_checks(metrics: dict, monitor) -> None:
    """``min_clearance_m``: the smallest over the logged poses and the collision
    monitor's checks (the same signed distance, every ``guards.collision_check_period``:
    a contact shorter than the log period, or the stop at a contact, is in it too)."""
    if monitor is None or not monitor.checks or "min_clearance_m" not in metrics:
        return
    logged = metrics["min_clearance_m"]
    metrics["min_clearance_m"] = float(monitor.min_distance if np.isnan(logged)
                                       else min(monitor.min_distance, logged))


def run_events(run: RunDiagram) -> dict:
    """What the run's monitors recorded, for summary.json (after :func:`simulate`).

    ``collisions``: the contact episodes of the robot with obstacles
    (:mod:`drake_mm.pipeline.collisions`; [] without obstacles);
    ``blocked``: where the safety layer stopped the robot (None: it did not; see
    :mod:`drake_mm.control.systems.safety_layer`), ``safety_layer``: its corrected
    samples and QP solves;
    ``v_ref_limit_events``, ``v_c_limit_events``: the samples of v_ref beyond the
    firmware limits and of v_c beyond the controller's limits
    (:mod:`drake_mm.pipeline.limit_events`).
    """
    monitor = run.collision_monitor
    out = {"collisions": monitor.episodes() if monitor is not None else []}
    safety = run.station.safety_filter
    # The safety layer's stop (ours): time, reason, the closest obstacle point.
    out["blocked"] = None if safety is None else safety.blocked
    if safety is not None:
        out["safety_layer"] = {"corrected_samples": int(sum(safety.counts.values())),
                               "qp_solves": int(safety.counts["qp"]),
                               "steered_samples": int(safety.steered),
                               "recoveries": int(safety.recoveries)}
    for name, events in run.limit_events.items():
        out[f"{name}_limit_events"] = events.summary()
    return out
