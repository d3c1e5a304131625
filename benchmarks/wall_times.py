"""Benchmark: the wall time of ``run-paper`` and of the test suite, against their targets.

Runs, in this checkout, the README's commands as a user does:

- ``drake-mm run-paper --out TMP`` (the paper's four experiments, figures included)
  into a temporary folder, ``--repeats`` times (median);
- ``python -m pytest -q -n auto`` once (``--skip-tests``: not at all), its last line
  (the count of passed tests and pytest's own time) kept.

Prints each wall time with its target (run-paper 20 s, the suite 150 s, both on an idle
2-core machine; a loaded machine only gives an upper bound) and writes them as JSON.

    python benchmarks/wall_times.py [--repeats 1] [--skip-tests]
        [--json benchmarks/wall_times_results.json]
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGETS_S = {"run-paper": 20.0, "test suite": 150.0}


def _timed(argv) -> tuple[float, subprocess.CompletedProcess]:
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    return time.perf_counter() - start, done


def run_paper(repeats: int) -> dict:
    walls = []
    drake_mm = [sys.executable, "-m", "drake_mm"]
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            wall, done = _timed([*drake_mm, "run-paper", "--out", out])
        if done.returncode != 0:
            raise SystemExit(f"run-paper failed (exit {done.returncode}):\n{done.stderr}")
        walls.append(wall)
    return {"command": "drake-mm run-paper --out OUT", "walls_s": walls,
            "wall_s": statistics.median(walls), "target_s": TARGETS_S["run-paper"]}


def test_suite() -> dict:
    wall, done = _timed([sys.executable, "-m", "pytest", "-q", "-n", "auto"])
    last = (done.stdout.strip().splitlines() or [""])[-1]
    return {"command": "python -m pytest -q -n auto", "wall_s": wall,
            "exit_status": done.returncode, "summary": last.strip("= "),
            "target_s": TARGETS_S["test suite"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="run-paper repetitions (1)")
    parser.add_argument("--skip-tests", action="store_true", help="run-paper only")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    result = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "platform": platform.platform()},
              "load_average_at_start": os.getloadavg(),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    result["run-paper"] = run_paper(args.repeats)
    print(f"run-paper: {result['run-paper']['wall_s']:.1f} s "
          f"(target {TARGETS_S['run-paper']:g} s)", flush=True)
    if not args.skip_tests:
        result["test suite"] = suite = test_suite()
        print(f"test suite: {suite['wall_s']:.0f} s, {suite['summary']} "
              f"(target {TARGETS_S['test suite']:g} s)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    failed = result.get("test suite", {}).get("exit_status", 0) != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
