"""Benchmark: the adaptive compensator's cost, two versions of the code side by side.

For the baseline version and for this working tree, alternately (baseline, this tree,
baseline, ...: a slow spell of the shared machine then spreads over both), each in its
own process with the version's package first on ``PYTHONPATH``:

- the compensator of the trajectory-tracking scenario (the C++ block, as
  ``closed_loop.py``'s table of C++ blocks measures it): us per call of its outputs and
  of its time derivatives, from Python, a new time before each call (nothing cached is
  reused), the median of 7 blocks of calls; and the number of systems it is made of;
- the trajectory-tracking scenario simulated for ``--duration`` s: us of wall time per
  simulated ms.

The baseline is a git revision (exported with ``git archive`` into a temporary folder)
or the path of a checkout.  Prints the medians of each version and the speed-ups (the
median of the paired ratios), and writes them as JSON (default: beside this script).

    python benchmarks/compensator_cost.py --baseline REV [--duration 20] [--repeats 3]
        [--json benchmarks/compensator_cost_results.json]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

from baseline import baseline_tree, interleaved, this_tree  # beside this script

HERE = Path(__file__).resolve().parent


def measure(duration: float, calls: int) -> dict:
    """One version's figures (run with that version's package on the path)."""
    import time

    import numpy as np

    from drake_mm.common.law_blocks import default_context
    from drake_mm.control.systems.dynamic_compensator import (
        make_dynamic_compensator,
        robot_terms,
    )
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.simulation import prepare_run, simulate
    from drake_mm.robot.subsystem import make_robot
    from drake_mm.scenarios import SCENARIOS_DIR

    def scenario():
        sc = load_scenario(SCENARIOS_DIR / "trajectory_tracking.yaml")
        sc.duration = duration
        return sc

    sc = scenario()
    robot = make_robot(sc.robot)
    comp = make_dynamic_compensator(sc.compensator,
                                    sc.compensator.initial_chi_hat(sc.chi_true), robot.na,
                                    **robot_terms(sc.robot, robot.kinematics,
                                                  sc.controller.theta_d))
    ctx = default_context(comp)
    rng = np.random.default_rng(0)
    for i in range(comp.num_input_ports()):
        port = comp.get_input_port(i)
        port.FixValue(ctx, rng.uniform(-0.5, 0.5, port.size()))
    output, derivatives = comp.AllocateOutput(), comp.AllocateTimeDerivatives()
    blocks = {"output": [], "derivatives": []}
    for _ in range(7):
        for what, call in (("output", lambda: comp.CalcOutput(ctx, output)),
                           ("derivatives", lambda: comp.CalcTimeDerivatives(ctx, derivatives))):
            start = time.perf_counter()
            for _ in range(calls):
                ctx.SetTime(ctx.get_time() + 1e-6)  # a new time: nothing cached is reused
                call()
            blocks[what].append(1e6 * (time.perf_counter() - start) / calls)
    _, wall, error = simulate(prepare_run(scenario()), progress=False)
    if error:
        raise RuntimeError(error)
    return {"output_us": statistics.median(blocks["output"]),
            "derivatives_us": statistics.median(blocks["derivatives"]),
            "systems": len(comp.GetSystems()),
            "loop_us_per_simulated_ms": 1e3 * wall / duration}


def one_run(tree: Path, duration: float, calls: int) -> dict:
    """:func:`measure` in a process of its own with ``tree``'s package."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, __file__, "--worker", "--duration", str(duration),
                          "--calls", str(calls)], check=True, env=env, capture_output=True,
                         text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="git revision (or path of a checkout)")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--calls", type=int, default=10000)
    parser.add_argument("--json", default=str(HERE / "compensator_cost_results.json"))
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(measure(args.duration, args.calls)))
        return None
    if not args.baseline:
        parser.error("--baseline is required")
    with baseline_tree(args.baseline) as (baseline, label):
        runs = interleaved(baseline, args.repeats,
                           lambda tree: one_run(tree, args.duration, args.calls))
    keys = ("output_us", "derivatives_us", "loop_us_per_simulated_ms")
    rows = {}
    for key in keys:
        before = [r[key] for r in runs["baseline"]]
        after = [r[key] for r in runs["this tree"]]
        rows[key] = {"baseline": statistics.median(before), "this_tree": statistics.median(after),
                     "speed_up": statistics.median(b / a for b, a in zip(before, after))}
    head, dirty = this_tree()
    systems = (runs["baseline"][0]["systems"], runs["this tree"][0]["systems"])
    print(f"\nbaseline {label} against this tree ({head}{' + changes' if dirty else ''}), "
          f"trajectory_tracking, {args.duration:g} s simulated, median of {args.repeats}")
    print(f"compensator systems: {systems[0]} -> {systems[1]}")
    print(f"{'':38s} {'baseline':>9s} {'this tree':>9s} {'speed-up':>8s}")
    labels = {"output_us": "compensator output, us per call",
              "derivatives_us": "compensator derivatives, us per call",
              "loop_us_per_simulated_ms": "closed loop, us per simulated ms"}
    for key in keys:
        r = rows[key]
        print(f"{labels[key]:38s} {r['baseline']:9.1f} {r['this_tree']:9.1f} "
              f"{r['speed_up']:8.2f}")
    result = {"baseline": label, "this_tree": head, "uncommitted_changes": dirty,
              "scenario": "trajectory_tracking", "duration_s": args.duration,
              "repeats": args.repeats, "calls": args.calls, "systems": list(systems),
              "figures": rows, "runs": runs,
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
