"""Benchmark: what each part of the closed loop costs, by switching it off.

One paper scenario (default trajectory tracking), simulated in one process for the same
time in each variant: as shipped; the compensator off (``compensator.mode: none``, v_ref =
v_c); the safety layer off; both off.  The variants' repetitions are interleaved
(every variant once, then again ...) and each wall time is the median.  Prints the
wall time per simulated millisecond of each and the difference to the shipped loop, and
writes them as JSON.

    python benchmarks/loop_parts.py [--scenario trajectory_tracking] [--duration 20]
        [--repeats 3] [--json benchmarks/loop_parts_results.json]
"""

import argparse
import json
from pathlib import Path

from closed_loop import closed_loop, interleaved_us_per_ms, load  # benchmarks/closed_loop.py


def _none(sc):
    sc.compensator.mode = "none"


def _no_safety(sc):
    sc.safety.enabled = False


VARIANTS = {"as shipped": (), "compensator off": (_none,), "safety layer off": (_no_safety,),
            "both off": (_none, _no_safety)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="trajectory_tracking")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    def wall_of(name):
        sc = load(args.scenario, args.duration)
        for change in VARIANTS[name]:
            change(sc)
        return closed_loop(sc)

    walls, per_ms = interleaved_us_per_ms(VARIANTS, wall_of, args.repeats, args.duration)
    print(f"{args.scenario}, {args.duration:g} s simulated, median of {args.repeats}")
    for name, us in per_ms.items():
        print(f"{name:20s} {us:7.1f} us per simulated ms  "
              f"({us - per_ms['as shipped']:+7.1f} against as shipped)")
    result = {"scenario": args.scenario, "duration_s": args.duration,
              "repeats": args.repeats, "walls_s": walls, "us_per_ms": per_ms}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
