"""Running a scenario: simulate, log, measure, write the outputs of a run.

For a run named NAME, :func:`run_scenario` writes in ``OUT/NAME/``: ``log.npz``,
``scenario.yaml`` (as run, defaults filled in), ``summary.json`` (metrics, wall
time, real-time factor, versions), ``diagram.dot`` (+ ``diagram.svg``), the
figures (PNG) and, on request, ``meshcat.html``.  Files are written atomically.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from drake_mm import __version__
from drake_mm.analysis.diagrams import write_diagram
from drake_mm.analysis.metrics import compute_metrics
from drake_mm.pipeline.guards import diagnose_nonfinite
from drake_mm.pipeline.scenario import dump_scenario
from drake_mm.pipeline.station import build_station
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


def collect_log(station, context) -> dict:
    """The logged signals as arrays of shape (N, ...) (scalars as (N,))."""
    log = station.logger.FindLog(context)
    data = log.data().T
    out = {"t": log.sample_times().copy()}
    for name, cols in station.log_columns.items():
        block = data[:, cols]
        out[name] = block[:, 0].copy() if block.shape[1] == 1 else block.copy()
    kin = station.robot.kinematics
    out["firmware_limits"] = robot_velocity_limits(station.scenario.robot, kin)
    out["arm_points"] = np.array([kin.arm_points(q) for q in out["q"]]).reshape(
        len(out["t"]), kin.na + 1, 3)
    return out


def simulate(station, *, progress: bool = True, chunk: float = 5.0):
    """Simulate the station's scenario; returns (context, wall seconds, error or None)."""
    scenario = station.scenario
    simulator = Simulator(station.diagram)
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
    station = build_station(scenario, meshcat=meshcat)
    save_text(run_dir / "scenario.yaml", dump_scenario(scenario))
    # The block diagram of Fig. 4 (without the logger), and the whole diagram as run.
    write_diagram(build_station(scenario, log=False).diagram, run_dir / "diagram",
                  max_depth=1)
    write_diagram(station.diagram, run_dir / "diagram_full", max_depth=1, quiet=True)
    if meshcat is not None:
        meshcat.StartRecording()
    context, wall, error = simulate(station, progress=progress)
    log = collect_log(station, context)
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
            make_figures(
                log, run_dir, scenario.name,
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
