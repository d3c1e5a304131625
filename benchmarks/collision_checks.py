"""Benchmark: what the collision monitor costs, batched (as shipped) against a Python
check at every sample (per step) and against almost no checks.

One scenario (default the paper's obstacle run), simulated in one process for the same
time in each variant, the repetitions interleaved, each wall time the median:

* ``batched``: as shipped (:mod:`drake_mm.pipeline.collisions`: the samples checked a
  controller period at a time from a C++ buffer, the distances in closed form);
* ``per step``: a Python publish event at every sample (as in live runs);
* ``almost none``: one check per run (``guards.collision_check_period`` = the
  duration, per step): the loop without the monitor's work.

Prints the wall time per simulated millisecond of each and the monitor's share;
writes them as JSON.

    python benchmarks/collision_checks.py [--scenario obstacle_avoidance] [--duration 20]
        [--repeats 3] [--ten-obstacles] [--json benchmarks/collision_checks_results.json]
"""

import argparse
import json
from pathlib import Path

from closed_loop import closed_loop, interleaved_us_per_ms, load, ten_obstacles  # beside



def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="obstacle_avoidance")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ten-obstacles", action="store_true",
                        help="nine obstacles more beside the path (closed_loop's case c)")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    variants = ("batched", "per step", "almost none")

    def wall_of(name):
        sc = load(args.scenario, args.duration)
        if args.ten_obstacles:
            sc = ten_obstacles(sc)
        if name == "almost none":
            sc.guards.collision_check_period = args.duration
        return closed_loop(sc, "batched" if name == "batched" else "per_step")

    walls, per_ms = interleaved_us_per_ms(variants, wall_of, args.repeats, args.duration)
    base = per_ms["almost none"]
    extra = ", ten obstacles" if args.ten_obstacles else ""
    print(f"{args.scenario}{extra}, {args.duration:g} s simulated, median of {args.repeats}")
    for name, us in per_ms.items():
        print(f"{name:12s} {us:7.1f} us per simulated ms  (monitor {us - base:+6.1f}, "
              f"{100 * (us - base) / us:5.1f} % of the loop)")
    result = {"scenario": args.scenario, "ten_obstacles": args.ten_obstacles,
              "duration_s": args.duration,
              "repeats": args.repeats, "walls_s": walls, "us_per_ms": per_ms}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
