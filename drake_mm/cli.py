"""Command line: ``drake-mm run SCENARIO.yaml --out DIR`` and ``drake-mm run-paper --out DIR``.

Exit status: 0 done, 1 a run stopped early, 2 bad input (nothing was run).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

EXPERIMENTS_DIR = Path(__file__).resolve().parent.parent / "experiments"
PAPER_EXPERIMENTS = ("point_stabilization", "trajectory_tracking", "path_following",
                     "obstacle_avoidance")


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
    if not summary["complete"]:
        line += f"  INCOMPLETE: {summary['stopped_because']}"
    print(line, flush=True)


def _run_files(files, out: Path, html: bool, figures: bool, duration=None) -> int:
    from drake_mm.pipeline.run import run_scenario
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.validation import check_scenario

    scenarios = []
    for f in files:
        try:
            sc = load_scenario(f)
            if duration is not None:
                sc.duration = duration
            check_scenario(sc)  # all of Scenario.validate, then against the robot model
        except (ValueError, RuntimeError, FileNotFoundError, TypeError) as err:
            print(f"drake-mm: error in {f}: {err}", file=sys.stderr)
            return 2
        scenarios.append(sc)
    status = 0
    start = time.perf_counter()
    results = []
    for i, sc in enumerate(scenarios, 1):
        print(f"[{i}/{len(scenarios)}] {sc.name}: {sc.duration:.0f} s simulated -> "
              f"{out / sc.name}", flush=True)
        try:
            summary = run_scenario(sc, out, html=html, figures=figures)
        except ValueError as err:
            print(f"drake-mm: error in {sc.name}: {err}", file=sys.stderr)
            return 2
        _print_summary(summary)
        results.append(summary)
        if not summary["complete"]:
            status = 1
            if "interrupted" in (summary["stopped_because"] or ""):
                print("interrupted: the remaining runs are not started", file=sys.stderr)
                break
    print(f"done in {time.perf_counter() - start:.1f} s wall", flush=True)
    if len(results) > 1:
        (out / "summary_all.json").write_text(json.dumps(results, indent=2) + "\n")
    return status


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="drake-mm", description="Adaptive unified motion control of mobile manipulators")
    sub = parser.add_subparsers(dest="command", required=True)
    p_run = sub.add_parser("run", help="run one or more scenario YAML files")
    p_run.add_argument("scenario", nargs="+", help="scenario YAML file(s)")
    p_paper = sub.add_parser("run-paper", help="run the paper's four experiments")
    for p in (p_run, p_paper):
        p.add_argument("--out", default="out", help="output folder (default: out)")
        p.add_argument("--html", action="store_true", help="also write meshcat.html")
        p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
        p.add_argument("--duration", type=float, default=None,
                       help="override the simulated duration (s)")
    p_id = sub.add_parser("identify", help="identify chi of the simulated robot")
    p_id.add_argument("--duration", type=float, default=40.0)
    p_id.add_argument("--seed", type=int, default=0)
    p_id.add_argument("--payload-mass", type=float, default=0.0)
    p_faults = sub.add_parser("fault-table", help="faults x compensator modes table")
    p_faults.add_argument("--out", default="out/fault_table")
    p_faults.add_argument("--jobs", type=int, default=2)
    p_faults.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    if args.command == "fault-table":
        from drake_mm.studies.fault_table import main as fault_main

        forwarded = ["--out", args.out, "--jobs", str(args.jobs)]
        if args.duration is not None:
            forwarded += ["--duration", str(args.duration)]
        return fault_main(forwarded)
    if args.command == "identify":
        from drake_mm.studies.identify import main as identify_main

        identify_main(["--duration", str(args.duration), "--seed", str(args.seed),
                       "--payload-mass", str(args.payload_mass)])
        return 0
    if args.duration is not None and not args.duration > 0:
        print(f"drake-mm: --duration = {args.duration}: must be > 0", file=sys.stderr)
        return 2
    out = Path(args.out)
    if args.command == "run":
        files = [Path(f) for f in args.scenario]
    else:
        files = [EXPERIMENTS_DIR / f"{name}.yaml" for name in PAPER_EXPERIMENTS]
    return _run_files(files, out, args.html, not args.no_figures, args.duration)


def experiment_main(scenario_file, argv=None) -> int:
    """``python experiments/NAME.py [--out DIR] [--html] [--duration S]``: run that scenario."""
    parser = argparse.ArgumentParser(description=f"Run {Path(scenario_file).stem}")
    parser.add_argument("--out", default="out")
    parser.add_argument("--html", action="store_true", help="also write meshcat.html")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    return _run_files([Path(scenario_file)], Path(args.out), args.html, not args.no_figures,
                      args.duration)


def console_main() -> int:
    """Entry point: :func:`main` with Ctrl-C outside a run ending quietly (status 130)."""
    try:
        return main()
    except KeyboardInterrupt:
        print("drake-mm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(console_main())
