"""Running a scenario: simulate, log, measure, write the outputs of a run.

For a run named NAME, :func:`run_scenario` writes in ``OUT/NAME/``: ``log.npz``,
``scenario.yaml`` (as run, defaults filled in), ``summary.json`` (metrics, wall
time, real-time factor, versions), ``diagram.dot`` (+ ``diagram.svg``), the
figures (PNG) and, on request, ``meshcat.html``.

A run is a transaction (:mod:`drake_mm.common.atomic`).  It holds the lock of its
folder (``OUT/.NAME.lock``: a second process on the same folder is refused with
:class:`~drake_mm.common.atomic.FolderBusy`), writes everything in a staging folder
beside it (``OUT/.NAME.staging-PID``) and, once the last summary is written, puts it
in place of the old folder in one rename.  Until then the old run is untouched: a
process killed (SIGKILL, a power cut) leaves the old run whole, and the next run of
the folder removes the stale staging folder and says so on stderr.  The new run
replaces the old one whenever its log and its summary could be written, also when it
stopped early, was interrupted or could not write a figure or a page (the summary
says so); a run whose log or summary cannot be written is not kept: the old run stays
as it was and the staging folder is removed.  A file that cannot be written (a full
disk, a folder made read-only) is an :class:`OutputError` naming it.  Files of the old folder that are not a run's outputs (:data:`RUN_OUTPUTS`)
are carried over.

Stop signals.  Inside :func:`stop_signals` (the command line's main thread) SIGINT,
SIGTERM and SIGHUP stop a run the way Ctrl-C does: the simulation stops at once (the
handler raises :class:`StopSignal`, a KeyboardInterrupt, in the next Python callback
of the loop), the log up to that moment and a summary with ``"complete": false`` and
``"stopped_because"`` naming the signal are written, and the summary's ``"signal"``
tells the caller not to start further runs.  A signal during the build (before the
simulation) writes a summary saying what was being built; one while the run takes its
folder (from the command line's ``[i/n] NAME`` line: the lock, the stale staging
folders, the new staging folder) is noted and stops the run the same way as soon as
it can write its summary.  From the end of the
simulation until the run's folder is in place (the final write) a first signal is
held until the log and the summary are written (during the figures it stops the
figures); a second one is deferred until the final write ends, at most
:data:`DEFER_LIMIT_S`, then exits the process (status 128 + the signal's number) with
the run in place; a third signal, or the limit passed, exits at once with the old run
left as it was.  Outside it (a library call, e.g. from a worker thread) nothing is
installed and Ctrl-C in the main thread stops a simulation as before.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import datetime
import fnmatch
import importlib.metadata
import json
import os
import platform
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_mm import __version__
from drake_mm.analysis.diagrams import write_diagram
from drake_mm.analysis.log_schema import logged_signals
from drake_mm.analysis.metrics import compute_metrics, platform_clearance
from drake_mm.common import atomic
from drake_mm.common.atomic import StagedFolder, clean_stale, folder_lock, os_reason
from drake_mm.common.checks import require
from drake_mm.common.errors import OutputError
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
from drake_mm.pipeline.robot_notes import model_summary
from drake_mm.pipeline.scenario import dump_scenario
from drake_mm.pipeline.station import Station, build_station
from drake_mm.robot.subsystem import robot_velocity_limits
from drake_mm.schema import Scenario

#: The signals :func:`stop_signals` turns into a controlled stop.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))


class StopSignal(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM, SIGHUP) received inside :func:`stop_signals`.

    Attributes
    ----------
    signum : the signal's number.
    name : its name ("SIGTERM").
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
        self.name = signal_name(signum)


def signal_name(signum: int) -> str:
    """'SIGTERM' for 15; SIGINT is 'SIGINT (Ctrl-C)'."""
    try:
        name = signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"
    return "SIGINT (Ctrl-C)" if name == "SIGINT" else name


#: Seconds a second stop signal during a run's final write waits for the write to end.
DEFER_LIMIT_S = 30.0


class _StopState:
    """What the handler of :func:`stop_signals` knows: the first signal received,
    whether a final write is under way (``hold``) and whether a first signal stops
    what is being written (``interruptible``: the figures), whether a run is taking
    its folder (``starting``: a first signal is noted, and stops the run once it can
    write a summary), the deferred second signal and the timer that bounds its
    wait."""

    def __init__(self):
        self.installed = False
        self.received: int | None = None
        self.hold = 0
        self.interruptible = False
        self.starting = False
        self.deferred: int | None = None
        self.timer = None

    def reset(self, installed: bool) -> None:
        if self.timer is not None:
            self.timer.cancel()
        self.installed, self.received, self.hold = installed, None, 0
        self.interruptible, self.starting = False, False
        self.deferred, self.timer = None, None


_STOP = _StopState()


def _exit_now(signum: int, why: str) -> None:
    """Leave the process at once (status 128 + signum), removing the temporary files
    being written; a staging folder not yet in place is left for the next run."""
    for tmp in list(atomic.WRITING):
        try:
            os.unlink(tmp)
        except OSError:
            pass
    try:
        os.write(2, f"drake-mm: {why}\n".encode())
    finally:
        os._exit(128 + signum)


def _deferred_too_long(signum: int) -> None:
    """The bound of a deferred signal (run by a timer thread)."""
    if _STOP.hold:
        _exit_now(signum, f"{signal_name(signum)}: the run's files were still being "
                          f"written after {DEFER_LIMIT_S:.0f} s: exiting (the run's folder "
                          "is left as it was before this run)")


def _on_stop_signal(signum, frame):
    state = _STOP
    if state.received is None:
        state.received = signum
        if state.hold and state.starting:  # raised once the run can write its summary
            return
        if state.hold and not state.interruptible:  # once the log and summary are written
            os.write(2, f"drake-mm: {signal_name(signum)}: writing the log and the "
                        "summary first (a second signal exits once they are)\n".encode())
            return
        raise StopSignal(signum)
    if state.hold and state.deferred is None:  # the final write: finish it, then exit
        state.deferred = signum
        state.timer = threading.Timer(DEFER_LIMIT_S, _deferred_too_long, (signum,))
        state.timer.daemon = True
        state.timer.start()
        os.write(2, f"drake-mm: {signal_name(signum)} again: exiting once the run's files "
                    f"are written (at most {DEFER_LIMIT_S:.0f} s; a third signal exits at "
                    "once)\n".encode())
        return
    _exit_now(signum, f"{signal_name(signum)} again: exiting at once (the files already "
                      "in place are whole; a run not yet in place is left as it was "
                      "before it)")


@contextlib.contextmanager
def stop_signals():
    """Handle SIGINT, SIGTERM and SIGHUP as a controlled stop of the runs inside.

    Installed only in the main thread (signal handlers cannot be set elsewhere; a
    call from another thread leaves everything as it is).  A signal whose handling is
    ignored when this starts (``nohup``; SIGINT of a background job) stays ignored.
    """
    if threading.current_thread() is not threading.main_thread() or _STOP.installed:
        yield
        return
    previous = {}
    for signum in STOP_SIGNALS:
        handler = signal.getsignal(signum)
        if handler is signal.SIG_IGN:
            continue
        previous[signum] = handler
        signal.signal(signum, _on_stop_signal)
    _STOP.reset(True)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        _STOP.reset(False)


class _FinalWrite:
    """A run inside its transaction, from the build to the end of the ``with`` block
    (the run's folder in place).  Until :meth:`begin` (the build and the simulation) a
    first stop signal stops the run; from :meth:`begin` (the simulation has ended) it
    is held until the log and the summary are written.  A second signal, from the
    build on, is deferred until the run is in place (see :func:`stop_signals`): a
    first signal always ends in a written run, however soon the second follows it, and
    no moment between the simulation's end and the final write lets a signal through
    unhandled."""

    def __init__(self):
        self._held = False
        self._before = False

    def begin(self) -> None:
        """The simulation has ended: a first stop signal from here is held."""
        _STOP.interruptible = False

    def starting(self) -> None:
        """The run is taking its folder (lock, stale staging, the new staging folder): a
        first stop signal from here is noted and stops the run at :meth:`started`."""
        _STOP.starting = True

    def started(self) -> None:
        """The run can write its summary: a first stop signal noted since
        :meth:`starting` stops it now (raises :class:`StopSignal`), as one during the
        build does."""
        _STOP.starting = False
        if self._held and _STOP.received is not None:
            raise StopSignal(_STOP.received)

    @contextlib.contextmanager
    def interruptible(self):
        """A first stop signal inside stops it (the figures: they can be dropped)."""
        before = _STOP.interruptible
        _STOP.interruptible = True
        try:
            yield
        finally:
            _STOP.interruptible = before

    def __enter__(self):
        self._held, self._before = True, _STOP.interruptible
        _STOP.hold += 1
        _STOP.interruptible = True
        return self

    def __exit__(self, *exc):
        if self._held:
            self._held = False
            _STOP.hold -= 1
            _STOP.interruptible = self._before
            _STOP.starting = False
        return False


def _exit_if_deferred() -> None:
    """A second signal deferred until the run's folder was in place: exit now."""
    signum = _STOP.deferred
    if signum is None or _STOP.hold:
        return
    if _STOP.timer is not None:
        _STOP.timer.cancel()
    sys.stdout.flush()
    print(f"drake-mm: {signal_name(signum)} again: the run's files are written; exiting",
          file=sys.stderr, flush=True)
    raise SystemExit(128 + signum)


def received_signal() -> int | None:
    """The stop signal received inside :func:`stop_signals`, or None."""
    return _STOP.received


def consume_stop_signal() -> None:
    """Take the stop signal received as the normal end of a run (a live run's Ctrl-C):
    its files, the figures too, are then written as at the end of its duration, and a
    next signal is a first one again."""
    _STOP.received = None


#: The names of a run's outputs in its folder (``NAME`` the run's name): a new run
#: replaces them all; any other file of the folder is carried over.
RUN_OUTPUTS = ("summary.json", "log.npz", "scenario.yaml", "meshcat.html", "diagram.*",
               "diagram_full.*", "NAME_*.png", "interactions.yaml", "*.tmp")


def is_run_output(filename: str, name: str) -> bool:
    """Whether ``filename`` in a run's folder is one of the run ``name``'s outputs."""
    return any(fnmatch.fnmatchcase(filename, pattern.replace("NAME", name))
               for pattern in RUN_OUTPUTS)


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
        builder.Connect(st.GetOutputPort("query"), collision_monitor.GetInputPort("query"))
        builder.Connect(st.GetOutputPort("plant_state"),
                        collision_monitor.GetInputPort("plant_state"))
        if batched:
            buffer = add_sample_buffer(builder, st.GetOutputPort("plant_state"),
                                       scenario.guards.collision_check_period,
                                       collision_monitor.batch + 1)
    # v_ref and v_c sampled for their limit events (C++ sinks, drained by simulate);
    # for v_ref its demand, before the compensator's saturation at the same limits.
    limit_loggers = {}
    for name, port, limits, period in (
            ("v_ref", "v_ref_demand",
             robot_velocity_limits(scenario.robot, station.kinematics),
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


def prepare_run(scenario: Scenario, *, meshcat=None, reference=None,
                collision_checks: str = "batched") -> RunDiagram:
    """The scenario's station (checked, built once) with the run's systems around it;
    ``reference`` as for :func:`~drake_mm.pipeline.station.build_station`,
    ``collision_checks`` as for :func:`add_run_systems`."""
    return add_run_systems(build_station(scenario, reference=reference), meshcat=meshcat,
                           collision_checks=collision_checks)


def collect_log(run: RunDiagram, context) -> dict:
    """The logged signals as arrays of shape (N, ...) (scalars as (N,))."""
    log = run.logger.FindLog(context)
    data = log.data().T
    out = {"t": log.sample_times().copy()}
    for name, cols in run.log_columns.items():
        block = data[:, cols]
        out[name] = block[:, 0].copy() if block.shape[1] == 1 else block.copy()
    kin = run.station.kinematics
    out["firmware_limits"] = robot_velocity_limits(run.scenario.robot, kin)
    out["arm_points"] = np.array([kin.arm_points(q) for q in out["q"]]).reshape(
        len(out["t"]), kin.na + 1, 3)
    return out


class _RunProgress:
    """A run's progress on stderr: a tqdm bar with the ETA when stderr is a terminal,
    plain lines (``[NAME] t = ... / ... s   wall ... s``) otherwise; nothing when off."""

    def __init__(self, name: str, duration: float, enabled: bool):
        self._name, self._duration, self._enabled = name, duration, enabled
        self._start = time.perf_counter()
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=duration, desc=f"  {name}", unit="s sim", file=sys.stderr,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                                        "simulated [{elapsed}<{remaining}]", dynamic_ncols=True)

    def note(self, t: float, what: str) -> None:
        if not self._enabled:
            return
        text = f"  [{self._name}] t = {t:6.1f} s: {what}"
        if self._bar is not None:
            self._bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    def update(self, t: float) -> None:
        if not self._enabled:
            return
        if self._bar is not None:
            self._bar.update(t - self._bar.n)
            return
        wall = time.perf_counter() - self._start
        print(f"  [{self._name}] t = {t:6.1f} / {self._duration:.1f} s   wall {wall:6.1f} s",
              file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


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

    shown = _RunProgress(scenario.name, scenario.duration, progress)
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


def _clearance_with_checks(metrics: dict, monitor) -> None:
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


#: Distributions whose installed versions a summary records.
DISTRIBUTIONS = ("drake_mm", "drake", "numpy", "scipy", "matplotlib")


def installed_version(distribution: str) -> str | None:
    """The installed version of ``distribution`` (``importlib.metadata``), or None."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def git_commit(folder=None) -> str | None:
    """The commit checked out where the package lives (``git rev-parse HEAD`` in its
    folder, if git tracks the package's ``__init__.py`` there), or None: not a
    checkout (an installed copy, even one inside another repository), git missing or
    failing."""
    folder = Path(__file__).resolve().parents[1] if folder is None else Path(folder)

    def git(*args):
        return subprocess.run(["git", *args], cwd=folder, capture_output=True, text=True,
                              check=False, timeout=10, stdin=subprocess.DEVNULL)

    try:
        if git("ls-files", "--error-unmatch", "__init__.py").returncode != 0:
            return None
        res = git("rev-parse", "HEAD")
    except (OSError, subprocess.SubprocessError):
        return None
    commit = res.stdout.strip()
    return commit if res.returncode == 0 and len(commit) >= 40 else None


def versions() -> dict:
    """What produced a run: installed versions, machine, time, command line, commit."""
    out = {name: installed_version(name) for name in DISTRIBUTIONS}
    if out["drake_mm"] is None:
        out["drake_mm"] = __version__
    out.update({"python": platform.python_version(), "machine": platform.machine(),
                "cpus": os.cpu_count(),
                "timestamp": datetime.datetime.now(datetime.timezone.utc).astimezone()
                .isoformat(timespec="seconds"),
                "command": list(sys.argv), "git_commit": git_commit()})
    return out


def _summary_text(summary: dict) -> str:
    return atomic.json_text(summary)  # standard JSON: no NaN / Infinity (log_schema)


def _stop_signal_of(error: str | None) -> str | None:
    """The name of the stop signal that ended or interrupted the run, or None."""
    signum = received_signal()
    if signum is not None:
        return signal.Signals(signum).name
    if error is not None and error.startswith("interrupted"):
        return "SIGINT"  # Ctrl-C without stop_signals: Python's KeyboardInterrupt
    return None


class _Written:
    """Whether the run's last summary.json write succeeded, whether its log could not
    be written (the run is put in place only with its summary and, once simulated, its
    log), and the run's first output error."""

    def __init__(self):
        self.summary = False
        self.log_failed = False
        self.error = None
        self.simulated = False   # the simulation ran (a log exists, whole or not)

    @property
    def whole(self) -> bool:
        """The run can replace the old one: its summary and its log are written."""
        return self.summary and not self.log_failed


def _write_summary(run_dir: Path, summary: dict, written: _Written) -> None:
    """Write summary.json; note whether it was written and the first output error."""
    try:
        atomic.write_text(run_dir / "summary.json", _summary_text(summary))
    except OutputError as err:
        written.summary = False
        written.error = written.error or err
        return
    written.summary = True


def run_scenario(scenario: Scenario, out_dir, *, figures: bool = True, html: bool = False,
                 progress: bool = True, live=None, announce=None) -> dict:
    """Run one scenario and write its outputs in ``out_dir / scenario.name``.

    The run holds the lock of its folder and writes in a staging folder, put in place
    of the old run in one rename once the last summary is written (see the module's
    docstring).  The log and the summary are written as soon as the simulation ends
    (also when it stopped early or was interrupted), then the figures and the summary
    again.  A stop signal (see :func:`stop_signals`) or Ctrl-C during the simulation
    stops it: the log so far and the summary are still written, with ``"complete":
    false``, ``"stopped_because"`` and ``"signal"`` naming it, and no figures are made;
    during the build, a summary says what was being built, unless the folder holds a
    complete earlier run: that run is kept and the returned summary says so.

    Returns
    -------
    The summary dictionary (also written as ``summary.json``).

    Raises
    ------
    FolderBusy
        Another process holds the folder's lock (nothing is written).
    OutputError
        A file of the run cannot be written (a full disk, a read-only folder), naming
        it.  If the log and the summary could be written (the summary says
        ``"output_error"``: a figure or a page) the run is put in place; else the old
        run is left as it was and the staging folder removed.
    SystemExit
        A second stop signal came during the final write: 128 + its number, once the
        run is in place.

    ``live``: a live run's :class:`~drake_mm.live.driver.LiveRun`, which builds the
    diagram, runs the simulation, and adds its obstacles, summary entries and
    ``interactions.yaml`` to the run's outputs.

    ``announce``: called once the folder's lock is taken, before the run starts (the
    command line's ``[i/n] NAME`` line).  A stop signal from the call of this function
    on is handled as one during the build: while the run takes its folder it is noted,
    and once the staging folder exists the run stops with a summary saying so.
    """
    run_dir = Path(out_dir) / scenario.name
    written = _Written()
    with _FinalWrite() as final:
        final.starting()
        with folder_lock(run_dir):
            if announce is not None:
                announce()
            clean_stale(run_dir)
            stage = StagedFolder(run_dir,
                                 owned=lambda entry: is_run_output(entry, scenario.name))
            try:
                summary = _write_run(scenario, stage.path, run_dir, final, written,
                                     figures=figures, html=html, progress=progress,
                                     live=live)
                if written.whole and (written.simulated or not _finished_run(run_dir)):
                    stage.commit()
                elif written.whole:  # stopped before simulating: the finished run stays
                    summary["stopped_because"] += (f"; the earlier complete run in "
                                                   f"{run_dir} is kept")
            finally:
                stage.abandon()  # nothing once committed
    _exit_if_deferred()
    if written.error is not None:
        if not written.whole:
            raise OutputError(f"{written.error}; the run is not kept ({run_dir} is left "
                              "as it was)") from written.error
        raise written.error
    return summary


def _finished_run(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a complete run (its summary says so, its log is there):
    one stopped before its simulation does not replace it."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(summary, dict) and summary.get("complete") is True
            and (run_dir / "log.npz").is_file())


def _build_stopped_summary(scenario: Scenario, err: KeyboardInterrupt, doing: str) -> dict:
    """The summary of a run stopped by a signal before its simulation started."""
    name = err.name if isinstance(err, StopSignal) else "SIGINT (Ctrl-C)"
    return {
        "name": scenario.name, "description": scenario.description, "complete": False,
        "stopped_because": f"interrupted by {name} while {doing}, before the simulation "
                           "started",
        "signal": _stop_signal_of("interrupted"), "simulated_s": 0.0, "wall_s": 0.0,
        "real_time_factor": None,
        "metrics": {"error": "no samples: the simulation did not start"},
        "collisions": [], "versions": versions()}


def _write_run(scenario: Scenario, stage: Path, run_dir: Path, final: _FinalWrite,
               written: _Written, *, figures: bool, html: bool, progress: bool,
               live=None) -> dict:
    """Build, simulate and write the run's files in ``stage`` (``run_dir`` is where
    they will be, for the messages); returns the summary."""
    doing = "starting the run"
    try:
        final.started()  # a signal noted while the folder was taken stops the run here
        doing = "building the diagram"
        meshcat = None
        if html:  # recorded into meshcat.html; its server goes with the process
            from drake_mm.analysis.recording import recording_meshcat

            meshcat = recording_meshcat(run_dir / "meshcat.html", announce=progress)
        run = prepare_run(scenario, meshcat=meshcat) if live is None else live.prepare()
        doing = "writing scenario.yaml"
        atomic.write_text(stage / "scenario.yaml", dump_scenario(scenario))
        # The block diagram of Fig. 4 (the station), and the whole diagram as run.
        doing = "writing the block diagrams"
        try:
            write_diagram(run.station.diagram, stage / "diagram", max_depth=1,
                          exported_ports=False)
            write_diagram(run.diagram, stage / "diagram_full", max_depth=2, quiet=True)
        except (OSError, subprocess.CalledProcessError) as err:
            dot_text = " ".join((getattr(err, "stderr", None) or b"").decode().split())
            reason = (os_reason(err) if isinstance(err, OSError) else
                      f"Graphviz dot failed: {dot_text}")
            raise OutputError(f"cannot write the block diagrams in {run_dir}: "
                              f"{reason}") from err
    except KeyboardInterrupt as err:  # a stop signal during the build: say where
        final.begin()
        summary = _build_stopped_summary(scenario, err, doing)
        if not (stage / "scenario.yaml").exists():
            with contextlib.suppress(OutputError):
                atomic.write_text(stage / "scenario.yaml", dump_scenario(scenario))
        _write_summary(stage, summary, written)
        return summary
    if meshcat is not None:
        meshcat.StartRecording()
    context, wall, error = simulate(run, progress=progress,
                                    advance=None if live is None else live.advance,
                                    on_end=final.begin)
    final.begin()  # (also after a stop) a first signal now waits for the log and summary
    written.simulated = True
    # A signal that came once the simulation had reached its end did not stop it: it is
    # the final write's (below), the simulation complete.
    stopped_by = _stop_signal_of(error) if error is not None else None
    # The log and the summary first; a stop signal meanwhile waits until they are written.
    log = collect_log(run, context)
    t_end = float(log["t"][-1]) if len(log["t"]) else 0.0
    summary = {
        "name": scenario.name,
        "description": scenario.description,
        "complete": error is None,
        "stopped_because": error,
        "signal": stopped_by,
        "simulated_s": t_end,
        "wall_s": round(wall, 3),
        "real_time_factor": round(t_end / wall, 2) if wall > 0 else None,
    }
    try:
        atomic.save_npz(stage / "log.npz", log)
        if live is not None:
            live.write_files(stage)
    except OutputError as err:  # the run is not put in place (the old one is kept)
        written.error = err
        written.log_failed = True
        summary["complete"] = False
        summary["output_error"] = str(err)
    # The clearance (platform collision geometry to obstacles): metrics and figure.
    shapes = run.station.kinematics.platform_collision_shapes()
    clearance = platform_clearance(log["q"], shapes, scenario.obstacles)
    if live is not None:  # and the obstacles dropped, while they stood
        clearance = np.minimum(clearance, live.clearance(log, shapes))
    summary["metrics"] = compute_metrics(log, scenario, clearance=clearance)
    _clearance_with_checks(summary["metrics"], run.collision_monitor)
    summary.update(run_events(run))
    summary["robot"] = model_summary(scenario)   # locked joints, added actuators, loops
    if live is not None:
        summary.update(live.summary())
    summary["versions"] = versions()
    _write_summary(stage, summary, written)
    if written.error is not None:
        return summary
    late = _stop_signal_of(error)
    if late is not None and stopped_by is None:  # came while writing the log
        summary.update(complete=False, signal=late, stopped_because=(
            f"interrupted by {late} while writing the log (the simulation had ended; "
            "no figures made)"))
    try:
        with final.interruptible():
            if summary["signal"] is None:
                if meshcat is not None:
                    meshcat.StopRecording()
                    meshcat.PublishRecording()
                    from drake_mm.analysis.viewer import static_html

                    atomic.write_text(stage / "meshcat.html", static_html(
                        meshcat, log, scenario.name, description=scenario.description,
                        problem=scenario.reference.problem))
                if figures and len(log["t"]) >= 2:
                    from drake_mm.analysis.figures import make_figures

                    fig_start = time.perf_counter()
                    box = run.station.kinematics.platform_box()
                    make_figures(
                        log, stage, scenario.name,
                        platform_size=None if box is None else box[:3],
                        platform_height_offset=0.0 if box is None else box[3],
                        obstacles=[o.drawing() for o in scenario.obstacles + (
                            [] if live is None else live.obstacles())],
                        clearance=clearance, limits=np.asarray(scenario.controller.limits),
                        problem=scenario.reference.problem,
                        chi_bounds=scenario.compensator.bound.projection_box(
                            run.station.chi_hat0),
                        chi_true=scenario.chi_true,
                        safety_distance=(scenario.safety.safety_distance
                                         if scenario.safety.enabled else None),
                        blocked=summary.get("blocked"))
                    summary["figures_wall_s"] = round(time.perf_counter() - fig_start, 3)
    except KeyboardInterrupt as err:
        name = signal.Signals(err.signum).name if isinstance(err, StopSignal) else "SIGINT"
        summary.update(complete=False, signal=name, stopped_because=(
            (error + "; " if error else "")
            + f"interrupted by {signal_name(signal.Signals[name])} while writing the "
            "figures"))
    except OutputError as err:
        written.error = err
        summary["output_error"] = str(err)
    except OSError as err:  # matplotlib writing a figure
        written.error = OutputError(f"cannot write the figures in {run_dir}: "
                                    f"{os_reason(err)}")
        summary["output_error"] = str(written.error)
    except ValueError as err:  # e.g. a log the figures cannot draw (NaN after a stop)
        summary["figures_error"] = str(err)
    _write_summary(stage, summary, written)
    return summary


def run_variants(base: Scenario, variants: dict, out_dir, *, duration=None,
                 figures: bool = False, progress: bool = True) -> dict:
    """Run copies of ``base`` side by side (one after the other) and load their logs.

    Parameters
    ----------
    base : the scenario the variants start from (not changed).
    variants : ``{key: (name, change)}``: each run is a copy of ``base`` named ``name``
        (its folder under ``out_dir``) on which ``change(scenario)`` makes its edits.
    duration : s, overrides every run's duration when given.
    figures, progress : as for :func:`run_scenario`.

    Returns
    -------
    ``{key: (scenario, summary, log)}`` with the log as a dict of arrays (``log.npz``).
    """
    out = Path(out_dir)
    results = {}
    for key, (name, change) in variants.items():
        sc = copy.deepcopy(base)
        change(sc)
        sc.name = name
        if duration is not None:
            sc.duration = duration
        summary = run_scenario(sc, out, figures=figures, progress=progress)
        results[key] = (sc, summary, dict(np.load(out / sc.name / "log.npz")))
    return results
