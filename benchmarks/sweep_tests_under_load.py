"""Run the two event-driven sweep tests repeatedly with every core kept busy.

The sweep's resume and retry tests wait on events, not sleeps; this script
checks that claim by running them ``--rounds`` times in a row while one
``while True: pass`` process per core competes for the CPU. It prints one line
per round and writes ``sweep_tests_under_load_results.json`` beside itself.

Usage::

    python benchmarks/sweep_tests_under_load.py --rounds 20
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

TESTS = [
    "tests/test_sweep_cluster.py::test_interrupted_sweep_resumes_where_it_stopped",
    "tests/test_sweep_cluster.py::test_a_killed_worker_run_is_retried_once",
]
ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    """Run the rounds and write the JSON record; exit 1 when any round failed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--busy", type=int, default=os.cpu_count() or 2,
                        help="busy-loop processes to start (default: one per core)")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("sweep_tests_under_load_results.json"))
    args = parser.parse_args()
    if args.rounds < 1 or args.busy < 0:
        parser.error("--rounds must be >= 1 and --busy >= 0")
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.busy)]
    rounds = []
    try:
        for k in range(1, args.rounds + 1):
            start = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *TESTS],
                cwd=ROOT, capture_output=True, text=True)
            wall = time.perf_counter() - start
            tail = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
            rounds.append({"round": k, "passed": proc.returncode == 0,
                           "wall_s": round(wall, 1), "pytest": tail})
            print(f"round {k:2d}/{args.rounds}: {'pass' if proc.returncode == 0 else 'FAIL'}"
                  f"  {wall:6.1f} s  {tail}", flush=True)
            if proc.returncode != 0:
                print(proc.stdout[-4000:], file=sys.stderr)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    record = {
        "tests": TESTS,
        "busy_processes": args.busy,
        "cores": os.cpu_count(),
        "rounds": rounds,
        "passed_in_a_row": next((r["round"] - 1 for r in rounds if not r["passed"]),
                                len(rounds)),
        "all_passed": all(r["passed"] for r in rounds),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                 capture_output=True, text=True).stdout.strip(),
    }
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"{sum(r['passed'] for r in rounds)}/{len(rounds)} rounds passed; wrote {args.out}")
    return 0 if record["all_passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
