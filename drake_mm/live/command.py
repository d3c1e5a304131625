"""``drake-mm live SCENARIO [--port P] [--duration S] [--script FILE] [--rate R]``.

The scenario's closed loop in real time with a Meshcat page on localhost (its URL
printed), driven by the page's sliders and buttons (:mod:`drake_mm.live.controls`), or
by a script (``--script``; ``--headless``: no page, as fast as it goes unless
``--rate``).  The run is written in ``OUT/NAME_live`` like any run when it ends.

Exit status as ``drake-mm run``: 0 the run ended (its duration, the stop button,
Ctrl-C), 1 it stopped early (a guard) or could not write its files, 2 bad input (the
scenario, the script, the port in use, the run's folder in use), 4 a contact with an
obstacle, 5 the safety layer blocked the robot.
"""

from __future__ import annotations

import sys
from pathlib import Path

#: Simulated seconds of a live run without --duration (ours: an hour).
LIVE_DURATION = 3600.0
#: Ports Meshcat tries when none is given.
DEFAULT_PORTS = "7000-7099"


def _error(text: str) -> None:
    print("drake-mm: " + " ".join(str(text).split()), file=sys.stderr, flush=True)


def add_live_parser(sub, epilog: str) -> None:
    """The ``live`` subcommand's arguments."""
    import argparse

    p = sub.add_parser("live", help="run a scenario in real time, driven from the browser "
                       "(Meshcat sliders and buttons) or by a script",
                       epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help="scenario YAML file or packaged experiment name")
    p.add_argument("--port", type=int, default=None,
                   help=f"the page's port on localhost (default: a free one in "
                        f"{DEFAULT_PORTS})")
    p.add_argument("--duration", type=float, default=None,
                   help=f"simulated seconds before the run ends (default: with the page "
                        f"{LIVE_DURATION:.0f}, with --script the scenario's duration; the "
                        "page's stop button or Ctrl-C end it earlier)")
    p.add_argument("--script", default=None, metavar="FILE",
                   help="replay the timed interactions of FILE instead of reading the "
                        "page (a live run's interactions.yaml replays it)")
    p.add_argument("--headless", action="store_true",
                   help="no page (with --script)")
    p.add_argument("--rate", type=float, default=None,
                   help="target real-time rate (default 1; with --headless 0: as fast as "
                        "possible)")
    p.add_argument("--no-wait", action="store_true",
                   help="start at once instead of waiting for a browser to connect")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def _open_meshcat(port):
    """Meshcat on localhost (``port``, or a free one); None and a one-line error if the
    port cannot be taken."""
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams(host="localhost")
    if port is not None:
        params.port = port
    try:
        return Meshcat(params)
    except RuntimeError as err:
        where = (f"--port {port}: the port is in use (or may not be opened)"
                 if port is not None else f"no free port in {DEFAULT_PORTS}")
        _error(f"error: {where}: {err} Give another one with --port.")
        return None


def _check_args(args) -> bool:
    if args.port is not None and not 1 <= args.port <= 65535:
        _error(f"--port = {args.port}: must be in 1-65535")
        return False
    if args.duration is not None and not args.duration > 0:
        _error(f"--duration = {args.duration}: must be > 0")
        return False
    if args.rate is not None and not args.rate >= 0:
        _error(f"--rate = {args.rate}: must be >= 0 (0: as fast as possible)")
        return False
    if args.headless and args.script is None:
        _error("--headless needs --script FILE (without a page the interactions come "
               "from a script)")
        return False
    return True


def live_scenario(scenario, duration):
    """The scenario of a live run: named NAME_live (a live run does not replace the
    batch run's folder), its duration, the safety layer on (reading the scans: the
    dropped obstacles are seen by the range sensor).  ValueError naming the field for a
    scenario a live run cannot take."""
    if not scenario.safety.enabled:
        raise ValueError("safety.enabled = false: a live run keeps the safety layer on "
                         "(remove the setting or set it to true)")
    if scenario.safety.source != "scan":
        raise ValueError(f"safety.source = {scenario.safety.source!r}: a live run needs "
                         "'scan' (the scene-graph source reads the obstacles' outlines "
                         "once, before the run, and would not see a dropped obstacle)")
    scenario.name = f"{scenario.name}_live"
    scenario.duration = float(duration)
    return scenario


def main(scenario_file, args, print_summary=None) -> int:
    """Run ``drake-mm live``; the exit status.  ``print_summary(summary)`` prints the
    run's result line (the command line's)."""
    from drake_mm.common.atomic import FolderBusy
    from drake_mm.common.errors import OutputError
    from drake_mm.live.controls import ScriptError, load_script
    from drake_mm.live.driver import LiveRun
    from drake_mm.live.interactions import (
        BUTTON_OF_PROBLEM,
        MeshcatInteractions,
        ScriptedInteractions,
    )
    from drake_mm.live.reference import initial_sliders, live_reference_for
    from drake_mm.pipeline.batch_checks import check_output_dir, load_checked
    from drake_mm.pipeline.collisions import batch_exit_status
    from drake_mm.pipeline.run import run_scenario
    from drake_mm.pipeline.stop_signals import stop_signals
    from drake_mm.pipeline.validation import ScenarioError, kinematics_for

    if not _check_args(args):
        return 2
    script = None
    try:
        if args.script is not None:
            script = load_script(args.script)
        # With the page the run lasts until it is stopped (at most LIVE_DURATION); a
        # script runs for the scenario's duration.
        duration = args.duration or (None if args.script else LIVE_DURATION)
        checked = load_checked(scenario_file, duration=duration)
        scenario = live_scenario(checked.scenario, checked.scenario.duration)
        out = Path(args.out)
        check_output_dir(out, [checked])
    except (ScriptError, ScenarioError) as err:
        _error(f"error in {err}")
        return 2
    except ValueError as err:
        _error(f"error in {scenario_file}: {err}")
        return 2
    except OutputError as err:
        _error(f"error: {err}")
        return 2
    if checked.warning:
        _error(f"warning: {scenario_file}: {checked.warning}")
    page = not args.headless
    meshcat = _open_meshcat(args.port) if page else None
    if page and meshcat is None:
        return 2
    initial = initial_sliders(scenario, kinematics_for(scenario.robot))
    problem = BUTTON_OF_PROBLEM[scenario.reference.problem]
    if script is not None:
        source = ScriptedInteractions(script, initial, problem)
    else:
        source = MeshcatInteractions(meshcat, initial, problem)
    rate = args.rate if args.rate is not None else (1.0 if page else 0.0)
    reference = live_reference_for(scenario, source, on_refused=lambda m: _error(m))
    live = LiveRun(scenario, source, reference, meshcat=meshcat, rate=rate,
                   wait_for_page=page and not args.no_wait)
    if page:
        print(f"drake-mm: live at {meshcat.web_url()}  (the page's stop button or Ctrl-C "
              f"ends the run and writes {out / scenario.name})", flush=True)
    with stop_signals():
        try:
            summary = run_scenario(scenario, out, figures=not args.no_figures,
                                   progress=not args.quiet, live=live)
        except FolderBusy as err:
            _error(f"error: {err}")
            return 2
        except OutputError as err:
            _error(f"error: {err}")
            return 1
    if print_summary is not None:
        print_summary(summary)
    ended = summary.get("live_run", {}).get("ended_by") or summary.get("stopped_because")
    print(f"drake-mm: ended by {ended}; the run is in {out / scenario.name}", flush=True)
    return batch_exit_status([summary], all_complete=bool(summary["complete"]),
                             interrupted=bool(summary.get("signal")))
