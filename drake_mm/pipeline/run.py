"""Running a scenario: simulate, log, measure, write the outputs of a run.

This module holds :func:`run_scenario` (one run and its outputs), :func:`run_variants`
(changed copies of a scenario, run one after the other), :func:`versions` (what produced
a run, for its summary) and :data:`RUN_OUTPUTS`.  The diagram and the simulation of a
run are :mod:`drake_mm.pipeline.simulation`'s; its stop signals
:mod:`drake_mm.pipeline.stop_signals`'s.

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

A stop signal (SIGINT, SIGTERM, SIGHUP) inside
:func:`~drake_mm.pipeline.stop_signals.stop_signals` stops a run with its log and a
summary saying so (see :mod:`drake_mm.pipeline.stop_signals`).
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import fnmatch
import importlib.metadata
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from drake_mm import __version__
from drake_mm.analysis.diagrams import write_diagram
from drake_mm.analysis.metrics import compute_metrics, platform_clearance
from drake_mm.common import atomic
from drake_mm.common.atomic import StagedFolder, clean_stale, folder_lock, os_reason
from drake_mm.common.errors import OutputError
from drake_mm.pipeline.robot_notes import model_summary
from drake_mm.pipeline.resolve import ResolvedScenario, resolve
from drake_mm.pipeline.scenario import dump_scenario
from drake_mm.pipeline.simulation import (
    clearance_with_checks,
    collect_log,
    prepare_run,
    run_events,
    simulate,
)
from drake_mm.pipeline.stop_signals import (
    FinalWrite,
    StopSignal,
    exit_if_deferred,
    received_signal,
    signal_name,
)
from drake_mm.schema import Scenario


#: The names of a run's outputs in its folder (``NAME`` the run's name): a new run
#: replaces them all; any other file of the folder is carried over.
RUN_OUTPUTS = ("summary.json", "log.npz", "scenario.yaml", "meshcat.html", "diagram.*",
               "diagram_full.*", "NAME_*.png", "interactions.yaml", "*.tmp")


def is_run_output(filename: str, name: str) -> bool:
    """Whether ``filename`` in a run's folder is one of the run ``name``'s outputs."""
    return any(fnmatch.fnmatchcase(filename, pattern.replace("NAME", name))
               for pattern in RUN_OUTPUTS)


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


def run_scenario(scenario, out_dir, *, figures: bool = True, html: bool = False,
                 progress: bool = True, live=None, announce=None) -> dict:
    """Run one scenario (a :class:`~drake_mm.schema.Scenario`, resolved in the build,
    or a :class:`~drake_mm.pipeline.resolve.ResolvedScenario`) and write its outputs in
    ``out_dir / scenario.name``; ``scenario.yaml`` is the resolved scenario.

    The run holds the lock of its folder and writes in a staging folder, put in place
    of the old run in one rename once the last summary is written (see the module's
    docstring).  The log and the summary are written as soon as the simulation ends
    (also when it stopped early or was interrupted), then the figures and the summary
    again.  A stop signal (see :func:`~drake_mm.pipeline.stop_signals.stop_signals`)
    or Ctrl-C during the simulation stops it: the log so far and the summary are still
    written, with ``"complete": false``, ``"stopped_because"`` and ``"signal"`` naming
    it, and no figures are made; during the build, a summary says what was being built,
    unless the folder holds a complete earlier run: that run is kept and the returned
    summary says so.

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
    given = scenario
    if isinstance(scenario, ResolvedScenario):
        scenario = scenario.scenario
    run_dir = Path(out_dir) / scenario.name
    written = _Written()
    with FinalWrite() as final:
        final.starting()
        with folder_lock(run_dir):
            if announce is not None:
                announce()
            clean_stale(run_dir)
            stage = StagedFolder(run_dir,
                                 owned=lambda entry: is_run_output(entry, scenario.name))
            try:
                summary = _write_run(given, stage.path, run_dir, final, written,
                                     figures=figures, html=html, progress=progress,
                                     live=live)
                if written.whole and (written.simulated or not _finished_run(run_dir)):
                    stage.commit()
                elif written.whole:  # stopped before simulating: the finished run stays
                    summary["stopped_because"] += (f"; the earlier complete run in "
                                                   f"{run_dir} is kept")
            finally:
                stage.abandon()  # nothing once committed
    exit_if_deferred()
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


def _write_run(given, stage: Path, run_dir: Path, final: FinalWrite,
               written: _Written, *, figures: bool, html: bool, progress: bool,
               live=None) -> dict:
    """Build, simulate and write the run's files in ``stage`` (``run_dir`` is where
    they will be, for the messages); returns the summary.  ``given``: a Scenario or a
    ResolvedScenario; from the build on, the resolved scenario is the run's."""
    scenario = given.scenario if isinstance(given, ResolvedScenario) else given
    doing = "starting the run"
    try:
        final.started()  # a signal noted while the folder was taken stops the run here
        doing = "building the diagram"
        meshcat = None
        if html:  # recorded into meshcat.html; its server goes with the process
            from drake_mm.analysis.viewer import recording_meshcat

            meshcat = recording_meshcat(run_dir / "meshcat.html", announce=progress)
        run = prepare_run(given, meshcat=meshcat) if live is None else live.prepare()
        scenario = run.scenario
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
    clearance_with_checks(summary["metrics"], run.collision_monitor)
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
    ``{key: (scenario, summary, log)}``: the resolved scenario that ran, its summary, and
    its log as a dict of arrays (``log.npz``).
    """
    out = Path(out_dir)
    results = {}
    for key, (name, change) in variants.items():
        sc = copy.deepcopy(base)
        change(sc)
        sc.name = name
        if duration is not None:
            sc.duration = duration
        resolved = resolve(sc)
        summary = run_scenario(resolved, out, figures=figures, progress=progress)
        results[key] = (resolved.scenario, summary,
                        dict(np.load(out / sc.name / "log.npz")))
    return results
