"""Command line: ``drake-mm run SCENARIO.yaml --out DIR`` and ``drake-mm run-paper --out DIR``.

Exit status: see :data:`drake_mm.common.exit_status.EXIT_STATUSES` (the table that
``--help`` prints).
"""

from __future__ import annotations

import argparse
import contextlib
import platform
import sys
import time
from pathlib import Path

from drake_mm.common.exit_status import help_text as exit_status_help
from drake_mm.scenarios import (
    SCENARIOS_DIR,
    PAPER_EXPERIMENTS,
    ROBOT_FOLDERS,
    experiment_path,
)


def _scenario_file(arg: str) -> Path:
    """A scenario argument as a file: an existing path as it is; a bare name (no
    suffix, no folder: ``trajectory_tracking``, or a shipped robot's folder and a name:
    ``cyton7/trajectory_tracking``) is a packaged experiment
    (FileNotFoundError naming the packaged ones if there is none); any other path as
    given (loading it reports the missing file)."""
    path = Path(arg)
    packaged_robot = len(path.parts) == 2 and path.parts[0] in ROBOT_FOLDERS  # cyton7/NAME
    if path.exists() or path.suffix or (path.name != arg and not packaged_robot):
        return path
    return experiment_path(arg)


def _print_summary(summary: dict) -> None:
    m = summary["metrics"]
    if "final_error_m" not in m:  # stopped before two samples were logged
        line = f"{summary['name']:>20}: no metrics ({m.get('error', 'no samples')})"
    else:
        line = (f"{summary['name']:>20}: |h~| final {1e3 * m['final_error_m']:7.2f} mm, "
                f"RMS 2nd half {1e3 * m['rms_error_second_half_m']:7.2f} mm")
        if "rms_rho_second_half_m" in m:
            line += f", RMS rho 2nd half {1e3 * m['rms_rho_second_half_m']:6.2f} mm"
        line += (f", peak |v_c|/limit {m['command_peak_ratio']:.2f}, scaled "
                 f"{m['scaling_count']}, RTF {summary['real_time_factor']}")
    collisions = summary.get("collisions") or []
    if collisions:
        first = collisions[0]
        deepest = max(c["max_penetration_m"] for c in collisions)
        line += (f"  COLLISION: {len(collisions)} contact(s), first {first['body']} with "
                 f"{first['obstacle_name']} at t = {first['t_start']:.3f} s, max "
                 f"penetration {1e3 * deepest:.2f} mm")
    from drake_mm.pipeline.limit_events import describe_events

    for name in ("v_ref", "v_c"):
        text = describe_events(name, summary.get(f"{name}_limit_events"))
        if text:
            line += f"  LIMITS: {text}"
    if not summary["complete"]:
        line += f"  INCOMPLETE: {summary['stopped_because']}"
    print(line, flush=True)


def _error(text: str) -> None:
    """One line on stderr (the messages of bad input are one line)."""
    print("drake-mm: " + " ".join(str(text).split()), file=sys.stderr, flush=True)


def _version_text() -> str:
    """``drake-mm X (drake Y, Python Z)``: the installed versions."""
    from importlib.metadata import PackageNotFoundError, version

    def installed(name, fallback="not installed"):
        try:
            return version(name)
        except PackageNotFoundError:
            return fallback

    from drake_mm import __version__

    return (f"drake-mm {installed('drake_mm', __version__)} (drake {installed('drake')}, "
            f"Python {platform.python_version()})")


def _run_files(files, out: Path, html: bool, figures: bool, duration=None, *,
               quiet: bool = False, force: bool = False, check: bool = False,
               wait: bool = False) -> int:
    """Check every file and the output folder, lock the run folders, then run them one
    after the other.

    Stop signals (SIGINT, SIGTERM, SIGHUP) stop the run under way like Ctrl-C (see
    :func:`drake_mm.pipeline.stop_signals.stop_signals`); the remaining runs are not
    started.
    """
    from drake_mm.pipeline.stop_signals import StopSignal, stop_signals

    with stop_signals():
        try:
            return _check_and_run(files, out, html, figures, duration, quiet=quiet,
                                  force=force, check=check, wait=wait)
        except StopSignal as err:
            _error(f"interrupted by {err.name}: the remaining runs are not started")
            return 1


@contextlib.contextmanager
def _locked_runs(out: Path, runs, wait: bool):
    """Hold the lock of every run folder ``out/NAME`` of the batch (taken up front, in
    name order, so that two batches sharing runs never wait for each other in a
    circle); :class:`~drake_mm.common.atomic.FolderBusy` if one is in use (``wait``:
    wait for it, saying so once)."""
    from drake_mm.common.atomic import describe_holder, folder_lock

    def waiting(folder):
        return lambda holder: _error(f"waiting for {folder}: in use by "
                                     f"{describe_holder(holder)}")

    with contextlib.ExitStack() as stack:
        for name in sorted({r.scenario.name for r in runs}):
            stack.enter_context(folder_lock(out / name, wait=wait,
                                            on_wait=waiting(out / name)))
        yield


def _checked_batch(files, out, duration, force):
    """Every bad input of a batch, before anything runs: the checked runs, or None after
    printing the one-line error (exit status 2)."""
    from drake_mm.common.errors import OutputError
    from drake_mm.pipeline.batch_checks import check_batch
    from drake_mm.pipeline.scenario import ScenarioError

    try:
        return check_batch(files, out, duration=duration, force=force)
    except ScenarioError as err:
        _error(f"error in {err}")
    except OutputError as err:
        _error(f"error: {err}")
    return None


def _check_and_run(files, out, html, figures, duration, *, quiet, force, check,
                   wait=False) -> int:
    from drake_mm.common.atomic import FolderBusy

    runs = _checked_batch(files, None if check else out, duration, force)
    if runs is None:
        return 2
    for r in runs:
        if r.warning:
            _error(f"warning: {r.source}: {r.warning}")
    if check:
        for r in runs:
            print(f"{r.source}: {r.scenario.name}: ok; {r.estimate.describe()}"
                  f"{_robot_notes(r.scenario)}", flush=True)
        return 0
    try:
        with _locked_runs(out, runs, wait):
            return _run_checked(runs, out, html, figures, quiet=quiet)
    except FolderBusy as err:
        _error(f"error: {err}")
        return 2


def _add_init_robot_parser(sub) -> None:
    p = sub.add_parser(
        "init-robot", help="write the paper's four scenarios for your robot's URDF",
        description="Write point_stabilization, trajectory_tracking, path_following and "
                    "obstacle_avoidance scenarios for a robot, every value written out and "
                    "marked where it came from, and print what was decided.")
    p.add_argument("model", help="the robot's URDF (a file, or package://...)")
    p.add_argument("--platform", required=True, metavar="LINK",
                   help="the platform's link (the root of the model)")
    p.add_argument("--end-effector", required=True, metavar="FRAME",
                   help="the frame carrying the end effector")
    p.add_argument("--end-effector-offset", type=float, nargs=3, default=[0.0, 0.0, 0.0],
                   metavar=("X", "Y", "Z"), help="the point h in that frame (m)")
    p.add_argument("--arm-joints", nargs="+", default=[], metavar="JOINT",
                   help="the arm joints, base to tip (default: every 1-DOF joint on the "
                        "chain from the platform to the end effector)")
    p.add_argument("--lock", action="append", default=[], metavar="JOINT=VALUE",
                   help="hold a joint at a value (rad or m); repeatable")
    p.add_argument("--package", action="append", default=[], metavar="NAME=FOLDER",
                   help="where package://NAME is; repeatable")
    p.add_argument("--unreadable-meshes", choices=("error", "bounding_box"), default="error",
                   help="collision meshes Drake cannot read: refuse (default) or use their "
                        "bounding boxes")
    p.add_argument("--out", default="my_robot", metavar="FOLDER",
                   help="folder to write the scenarios in (default: my_robot)")
    p.add_argument("--prefix", default="", help="prefix of the scenario names")


def _pairs_arg(values, option, convert):
    out = {}
    for text in values:
        name, sep, value = text.partition("=")
        if not sep or not name:
            raise ValueError(f"{option} {text!r}: give NAME=VALUE")
        try:
            out[name] = convert(value)
        except ValueError:
            raise ValueError(f"{option} {text!r}: {value!r} is not a value") from None
    return out


def _init_robot(args) -> int:
    """``drake-mm init-robot``: write the four scenarios, print the decisions."""
    from drake_mm.pipeline.init_robot import init_robot
    from drake_mm.pipeline.scenario import ScenarioError

    try:
        result = init_robot(
            args.model, args.out, platform_body=args.platform,
            end_effector_frame=args.end_effector, arm_joints=args.arm_joints,
            end_effector_offset=args.end_effector_offset,
            locked_joints=_pairs_arg(args.lock, "--lock", float),
            packages=_pairs_arg(args.package, "--package", str),
            unreadable_meshes=args.unreadable_meshes, prefix=args.prefix)
    except (ScenarioError, ValueError) as err:
        _error(f"error: {err}")
        return 2
    for line in result.decisions:
        print(f"  {line}", flush=True)
    for path in result.files:
        print(f"wrote {path}", flush=True)
    print(f"run them: drake-mm run {' '.join(str(p) for p in result.files)}", flush=True)
    return 0


def _robot_notes(scenario) -> str:
    """``"; locked joints (...): ...; ..."``: what loading the model decided (the locked
    joints, added actuators, replaced meshes, bounded loop gains), or ""."""
    from drake_mm.pipeline.robot_notes import model_notes

    notes = model_notes(scenario)
    return "".join(f"; {n}" for n in notes)


def _run_checked(runs, out, html, figures, *, quiet) -> int:
    """Run checked runs one after the other (their folders locked); the exit status."""
    from drake_mm.common.atomic import json_text, write_text
    from drake_mm.common.errors import OutputError
    from drake_mm.pipeline.run import run_scenario

    status = 0
    start = time.perf_counter()
    results = []
    for i, r in enumerate(runs, 1):
        sc = r.scenario

        def announce(i=i, sc=sc):
            """The run's first line, once a stop signal is the run's to handle."""
            if not quiet:
                print(f"[{i}/{len(runs)}] {sc.name}: {sc.duration:.0f} s simulated -> "
                      f"{out / sc.name}{_robot_notes(sc)}", flush=True)
            elif _robot_notes(sc):
                print(f"{sc.name}{_robot_notes(sc)}", flush=True)
        try:
            summary = run_scenario(r.resolved, out, html=html, figures=figures,
                                   progress=not quiet, announce=announce)
        except OutputError as err:
            _error(f"error: {err} (the files written before are whole; the remaining "
                   "runs are not started)")
            return 1
        except ValueError as err:
            _error(f"error in {sc.name}: {err}")
            return 2
        _print_summary(summary)
        results.append(summary)
        status = _run_status(results)
        if not summary["complete"] and summary.get("signal"):
            _error(f"interrupted by {summary['signal']}: the remaining runs are not "
                   "started")
            break
    print(f"done in {time.perf_counter() - start:.1f} s wall", flush=True)
    if len(results) > 1:
        _print_final_table(results)
    if len(results) > 1:
        try:
            write_text(out / "summary_all.json", json_text(results))
        except OutputError as err:
            _error(f"error: {err}")
            return 1
    return status


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="drake-mm", description="Adaptive unified motion control of mobile manipulators",
        epilog=EXIT_STATUS_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=_version_text(),
                        help="print the versions of drake-mm, Drake and Python")
    sub = parser.add_subparsers(dest="command", required=True)
    p_run = sub.add_parser("run", help="run one or more scenario YAML files",
                           epilog=EXIT_STATUS_HELP,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    p_run.add_argument("scenario", nargs="+",
                       help="scenario YAML file(s) or packaged experiment name(s)")
    p_paper = sub.add_parser("run-paper", help="run the paper's four experiments",
                             epilog=EXIT_STATUS_HELP,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
    for p in (p_run, p_paper):
        p.add_argument("--out", default="out", help="output folder (default: out)")
        p.add_argument("--html", action="store_true", help="also write meshcat.html")
        p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
        p.add_argument("--duration", type=float, default=None,
                       help="override the simulated duration (s)")
        _add_run_options(p)
        p.add_argument("--jobs", type=int, default=None, metavar="N",
                       help="run the scenarios N at a time, each in a worker process of "
                            "the sweep engine (Dask); 0: one after the other in this "
                            "process. Default: 0 for run; for run-paper the core count "
                            "(at most 4; 0 on one core)")
    p_id = sub.add_parser("identify", help="identify chi of the simulated robot")
    p_id.add_argument("--duration", type=float, default=40.0)
    p_id.add_argument("--seed", type=int, default=0)
    p_id.add_argument("--payload-mass", type=float, default=0.0)
    p_id.add_argument("--scenario", default=None, metavar="FILE_OR_NAME",
                      help="identify the robot of this scenario (default: the shipped "
                           "3-DOF robot)")
    p_faults = sub.add_parser("fault-table", help="faults x compensator modes table "
                              "(the packaged sweep drake_mm/scenarios/sweeps/fault_table.yaml)",
                              epilog=EXIT_STATUS_HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p_faults.add_argument("--out", default="out/fault_table")
    p_faults.add_argument("--workers", "--jobs", type=int, default=None, dest="workers",
                          help="worker processes (default: the core count)")
    p_faults.add_argument("--scheduler", default=None, metavar="ADDRESS",
                          help="run on an existing Dask cluster (tcp://HOST:PORT)")
    p_faults.add_argument("--duration", type=float, default=None)
    p_faults.add_argument("--sweep", default=None, metavar="FILE",
                          help="another fault-table sweep file (default: the packaged one)")
    p_faults.add_argument("-q", "--quiet", action="store_true",
                          help="no progress per run (errors and the table still printed)")
    from drake_mm.studies.sweep_options import add_folder_arguments

    add_folder_arguments(p_faults)
    p_budget = sub.add_parser("error-budget", help="error budget of trajectory tracking "
                              "and path following (drake_mm.studies.error_budget)")
    p_budget.add_argument("--out", default="out/error_budget")
    p_budget.add_argument("--duration", type=float, default=None)
    _add_init_robot_parser(sub)
    _add_sweep_parser(sub)
    from drake_mm.live.command import add_live_parser

    add_live_parser(sub, EXIT_STATUS_HELP)
    args = parser.parse_args(argv)
    if args.command == "init-robot":
        return _init_robot(args)
    if args.command == "live":
        from drake_mm.live.command import main as live_main

        try:
            scenario_file = _scenario_file(args.scenario)
        except FileNotFoundError as err:
            _error(f"error: {err}")
            return 2
        return live_main(scenario_file, args, _print_summary)
    from drake_mm.common.arguments import (
        ArgumentError,
        at_most,
        check_arguments,
        non_negative,
        positive,
    )

    duration = positive
    if args.command in ("identify", "error-budget"):  # their samples held in memory
        duration = at_most(STUDY_MAX_DURATION_S, "s for identify and error-budget (ours: "
                           "their samples are held in memory)")
    try:  # every command's numbers, before anything runs or is written
        check_arguments(args, [("duration", duration), ("seed", non_negative),
                               ("payload_mass", non_negative)])
    except ArgumentError as err:
        _error(err)
        return 2
    if args.command in ("error-budget", "fault-table", "sweep") and not getattr(
            args, "check", False):
        from drake_mm.common.atomic import NewFolder

        new = NewFolder(args.out)
        status = _study(args)
        if status == 2:  # bad input, or no cluster: a new --out is not left behind
            new.remove(own=("sweep.json", "runs"))
        return status
    return _command(args)


def _study(args) -> int:
    """error-budget, fault-table or sweep, its ``--out`` checked first."""
    from drake_mm.common.errors import OutputError
    from drake_mm.pipeline.batch_checks import check_output_dir

    try:  # a file, an unwritable folder: refused before anything runs
        check_output_dir(args.out)
    except OutputError as err:
        _error(f"error: {err}")
        return 2
    return _command(args)


def _command(args) -> int:
    """The command of the parsed ``args`` (identify, run, run-paper and the studies),
    its numbers checked."""
    if args.command == "error-budget":
        from drake_mm.studies.error_budget import main as budget_main

        return budget_main(args.out, args.duration)
    if args.command == "fault-table":
        from drake_mm.studies.fault_table import main as fault_main

        forwarded = ["--out", args.out]
        for flag, value in (("--workers", args.workers), ("--scheduler", args.scheduler),
                            ("--duration", args.duration), ("--sweep", args.sweep)):
            if value is not None:
                forwarded += [flag, str(value)]
        return fault_main(forwarded + (["--quiet"] if args.quiet else [])
                          + (["--wait"] if args.wait else [])
                          + (["--check"] if args.check else [])
                          + (["--force"] if args.force else []))
    if args.command == "sweep":
        from drake_mm.studies.sweep.cli import main_from_args

        return main_from_args(args)
    if args.command == "identify":
        from drake_mm.studies.identify import main as identify_main

        return identify_main(["--duration", str(args.duration), "--seed", str(args.seed),
                              "--payload-mass", str(args.payload_mass)]
                             + (["--scenario", args.scenario] if args.scenario else []))
    if args.duration is not None and not args.duration > 0:
        print(f"drake-mm: --duration = {args.duration}: must be > 0", file=sys.stderr)
        return 2
    out = Path(args.out)
    if args.command == "run":
        try:
            files = [_scenario_file(f) for f in args.scenario]
        except FileNotFoundError as err:
            print(f"drake-mm: error: {err}", file=sys.stderr)
            return 2
    else:
        files = [SCENARIOS_DIR / f"{name}.yaml" for name in PAPER_EXPERIMENTS]
    if args.jobs is None:
        args.jobs = default_paper_jobs() if args.command == "run-paper" else 0
    if args.jobs < 0:
        _error(f"--jobs = {args.jobs}: must be >= 0 (0: one after the other here)")
        return 2
    if args.jobs and not args.check:
        return _run_jobs(files, out, args)
    return _run_files(files, out, args.html, not args.no_figures, args.duration,
                      quiet=args.quiet, force=args.force, check=args.check, wait=args.wait)




#: The longest ``--duration`` of identify and error-budget (s, ours): their samples
#: (1 ms and 10 ms apart) are arrays in memory, 1e9 s asked for terabytes.
STUDY_MAX_DURATION_S = 3600.0


def default_paper_jobs() -> int:
    """run-paper's default ``--jobs``: the four experiments side by side on up to four
    cores (each run is one single-threaded process); 0 (one after the other, in this
    process) on a single core."""
    from drake_mm.studies.sweep_options import default_workers

    n = min(len(PAPER_EXPERIMENTS), default_workers())
    return n if n > 1 else 0


def _run_status(summaries) -> int:
    """The exit status of the runs one after the other
    (:func:`~drake_mm.pipeline.collisions.batch_exit_status`)."""
    from drake_mm.pipeline.collisions import batch_exit_status

    return batch_exit_status(summaries, all_complete=all(s["complete"] for s in summaries),
                             interrupted=any(s.get("signal") for s in summaries))

#: The exit statuses, shown by --help (generated from drake_mm.common.exit_status).
EXIT_STATUS_HELP = exit_status_help()


def _add_sweep_parser(sub) -> None:
    """``drake-mm sweep SWEEP.yaml --out DIR [--workers N] [--scheduler ADDRESS]``."""
    from drake_mm.studies.sweep_options import add_sweep_arguments

    p = sub.add_parser("sweep", help="run a sweep file (grids, random draws, obstacle "
                       "layouts) on Dask: embedded, or an existing cluster",
                       epilog=EXIT_STATUS_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_sweep_arguments(p)


def _print_final_table(summaries) -> None:
    """The final table of a multi-run command: one line per run."""
    from drake_mm.studies.sweep.report import run_table

    rows = []
    for s in summaries:
        row = {"run_id": s["name"], "status": "complete" if s["complete"] else "stopped",
               "wall_s": s.get("wall_s"), "real_time_factor": s.get("real_time_factor")}
        row.update(s.get("metrics", {}))
        rows.append(row)
    print(run_table(rows), flush=True)


def _run_jobs(files, out: Path, args) -> int:
    """``--jobs N``: check every file as the one-after-the-other path does, then run
    them through the sweep engine, N worker processes (exit status as above)."""
    from drake_mm.common.atomic import FolderBusy
    from drake_mm.studies.sweep.engine import run_scenarios
    from drake_mm.studies.sweep_spec import SweepError

    runs = _checked_batch(files, out, args.duration, args.force)
    if runs is None:
        return 2
    try:
        with _locked_runs(out, runs, args.wait):
            return run_scenarios([r.resolved for r in runs], out, workers=args.jobs,
                                 figures=not args.no_figures, html=args.html,
                                 progress="off" if args.quiet else None)
    except (SweepError, FolderBusy) as err:
        _error(f"error: {err}")
        return 2


def _add_run_options(p) -> None:
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress lines (errors, warnings and results still printed)")
    p.add_argument("--force", action="store_true",
                   help="run even a scenario estimated to take longer than a day")
    p.add_argument("--check", action="store_true",
                   help="only check the scenario(s) and print what each run would take")
    p.add_argument("--wait", action="store_true",
                   help="if another drake-mm process is writing a run folder of these "
                        "runs, wait for it to end (default: refuse at once, exit 2)")


def experiment_main(scenario_file, argv=None) -> int:
    """``python experiments/NAME.py [--out DIR] [--html] [--duration S]``: run that scenario."""
    parser = argparse.ArgumentParser(description=f"Run {Path(scenario_file).stem}")
    parser.add_argument("--out", default="out")
    parser.add_argument("--html", action="store_true", help="also write meshcat.html")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--duration", type=float, default=None)
    _add_run_options(parser)
    args = parser.parse_args(argv)
    return _run_files([Path(scenario_file)], Path(args.out), args.html, not args.no_figures,
                      args.duration, quiet=args.quiet, force=args.force, check=args.check,
                      wait=args.wait)


def console_main() -> int:
    """Entry point: :func:`main` with Ctrl-C outside a run ending quietly (status 130)."""
    try:
        return main()
    except KeyboardInterrupt:
        print("drake-mm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(console_main())
