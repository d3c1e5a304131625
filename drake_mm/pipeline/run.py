"""Running a scenario: simulate, log, measure, write the outputs of a run.

For a run named NAME, :func:`run_scenario` writes in ``OUT/NAME/``: ``log.npz``,
``scenario.yaml`` (as run, defaults filled in), ``summary.json`` (metrics, wall
time, real-time factor, versions), ``diagram.dot`` (+ ``diagram.svg``), the
figures (PNG) and, on request, ``meshcat.html``.  Files are written atomically.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_mm import __version__
from drake_mm.analysis.diagrams import write_diagram
from drake_mm.analysis.log_schema import logged_signals
from drake_mm.analysis.metrics import compute_metrics
from drake_mm.pipeline.guards import Watchdog, diagnose_nonfinite
from drake_mm.pipeline.scenario import dump_scenario
from drake_mm.pipeline.station import Station, build_station
from drake_mm.robot.subsystem import robot_velocity_limits
from drake_mm.schema import Scenario


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def save_npz(path: Path, arrays: dict) -> None:
    """np.savez to a temporary file, then rename (never a half-written log.npz)."""
    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    _atomic_write(path, write)


def save_text(path: Path, text: str) -> None:
    _atomic_write(path, lambda tmp: tmp.write_text(text))


@dataclasses.dataclass
class RunDiagram:
    """The station with what a run adds around it: logger, watchdog, Meshcat.

    Attributes
    ----------
    station : the :class:`~drake_mm.pipeline.station.Station` (the Fig. 4 loop).
    diagram : the Diagram that is simulated (the station is its subsystem).
    logger : the one VectorLogSink of the logged signals.
    log_columns : log name -> slice of the logger's rows.
    """

    station: Station
    diagram: object
    logger: object
    log_columns: dict

    @property
    def scenario(self):
        return self.station.scenario


def add_run_systems(station: Station, *, meshcat=None) -> RunDiagram:
    """Wrap the station in the run's diagram: the logger of its logged signals (one
    Multiplexer and one logger at ``scenario.log_period``), the watchdog on the plant's
    state and, if given, a Meshcat visualizer."""
    scenario = station.scenario
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    names = [s.name for s in logged_signals(scenario.reference.problem)]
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
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        MeshcatVisualizer.AddToBuilder(
            builder, st.GetOutputPort("query"), meshcat,
            MeshcatVisualizerParams(publish_period=max(scenario.log_period, 0.04)))
    diagram = builder.Build()
    diagram.set_name(f"run_{scenario.name}")
    return RunDiagram(station=station, diagram=diagram, logger=logger,
                      log_columns=log_columns)


def prepare_run(scenario: Scenario, *, meshcat=None) -> RunDiagram:
    """The scenario's station (checked, built once) with the run's systems around it."""
    return add_run_systems(build_station(scenario), meshcat=meshcat)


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


def simulate(run: RunDiagram, *, progress: bool = True, chunk: float = 5.0):
    """Simulate the run's scenario; returns (context, wall seconds, error or None)."""
    station, scenario = run.station, run.scenario
    simulator = Simulator(run.diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    context = simulator.get_mutable_context()
    station.set_initial_state(context)
    start = time.perf_counter()
    error = None
    t = 0.0
    events = sorted(station.events, key=lambda e: e[0])
    try:
        simulator.Initialize()  # the first samples are taken here: it may stop the run too
        while t < scenario.duration - 1e-12:
            t = min(t + chunk, scenario.duration)
            while events and events[0][0] <= t:
                t_event, apply, what = events.pop(0)
                simulator.AdvanceTo(t_event)
                apply(context)
                if progress:
                    print(f"  [{scenario.name}] t = {t_event:6.1f} s: {what}",
                          file=sys.stderr, flush=True)
            simulator.AdvanceTo(t)
            if progress:
                wall = time.perf_counter() - start
                print(f"  [{scenario.name}] t = {t:6.1f} / {scenario.duration:.1f} s   "
                      f"wall {wall:6.1f} s", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        error = "interrupted (Ctrl-C)"
    except Exception as err:  # reported in summary.json; the log so far is kept
        error = f"simulation stopped at t = {context.get_time():.3f} s: {err}"
        if "NaN" in str(err) or "nan" in str(err):
            source = diagnose_nonfinite(station, context)
            if source:
                error += f" (first non-finite signal: {source})"
    return context, time.perf_counter() - start, error


def versions() -> dict:
    import matplotlib
    import pydrake

    return {"drake_mm": __version__, "drake": getattr(pydrake, "__version__", "unknown"),
            "numpy": np.__version__, "matplotlib": matplotlib.__version__,
            "python": platform.python_version(), "machine": platform.machine(),
            "cpus": os.cpu_count()}


def run_scenario(scenario: Scenario, out_dir, *, figures: bool = True, html: bool = False,
                 progress: bool = True) -> dict:
    """Run one scenario and write its outputs in ``out_dir / scenario.name``.

    The log and the summary are written as soon as the simulation ends (also when it
    stopped early or was interrupted), then the figures and the summary again.

    Returns the summary dictionary (also written as ``summary.json``).
    """
    run_dir = Path(out_dir) / scenario.name
    run_dir.mkdir(parents=True, exist_ok=True)
    # Outputs of an earlier run in this folder must not pass for this run's.
    for stale in [run_dir / "summary.json", run_dir / "log.npz", run_dir / "meshcat.html",
                  *run_dir.glob(f"{scenario.name}_*.png"), *run_dir.glob("*.tmp")]:
        stale.unlink(missing_ok=True)
    meshcat = None
    if html:
        from pydrake.geometry import Meshcat, MeshcatParams

        meshcat = Meshcat(MeshcatParams(host="localhost"))
    run = prepare_run(scenario, meshcat=meshcat)
    save_text(run_dir / "scenario.yaml", dump_scenario(scenario))
    # The block diagram of Fig. 4 (the station), and the whole diagram as run.
    write_diagram(run.station.diagram, run_dir / "diagram", max_depth=1, exported_ports=False)
    write_diagram(run.diagram, run_dir / "diagram_full", max_depth=2, quiet=True)
    if meshcat is not None:
        meshcat.StartRecording()
    context, wall, error = simulate(run, progress=progress)
    log = collect_log(run, context)
    save_npz(run_dir / "log.npz", log)
    t_end = float(log["t"][-1]) if len(log["t"]) else 0.0
    summary = {
        "name": scenario.name,
        "description": scenario.description,
        "complete": error is None,
        "stopped_because": error,
        "simulated_s": t_end,
        "wall_s": round(wall, 3),
        "real_time_factor": round(t_end / wall, 2) if wall > 0 else None,
        "metrics": compute_metrics(log, scenario),
        "versions": versions(),
    }
    save_text(run_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    interrupted = error is not None and "interrupted" in error
    try:
        if meshcat is not None and not interrupted:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            save_text(run_dir / "meshcat.html", meshcat.StaticHtml())
        if figures and not interrupted and len(log["t"]) >= 2:
            from drake_mm.analysis.figures import make_figures

            fig_start = time.perf_counter()
            box = run.station.kinematics.platform_box()
            make_figures(
                log, run_dir, scenario.name,
                platform_size=None if box is None else box[:3],
                platform_height_offset=0.0 if box is None else box[3],
                obstacles=[o.drawing() for o in scenario.obstacles],
                limits=np.asarray(scenario.controller.limits),
                problem=scenario.reference.problem)
            summary["figures_wall_s"] = round(time.perf_counter() - fig_start, 3)
    except KeyboardInterrupt:
        summary["complete"] = False
        summary["stopped_because"] = (error or "") + " interrupted (Ctrl-C) while writing " \
            "the figures"
    except ValueError as err:  # e.g. a log the figures cannot draw (NaN after a stop)
        summary["figures_error"] = str(err)
    save_text(run_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
