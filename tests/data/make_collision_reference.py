"""Writes tests/data/collision_reference.json: what the collision monitor reports in
runs with and without contacts (episodes, smallest signed distance, checks made, where
the simulation ended), for tests/test_collision_reference.py to compare against.

    python tests/data/make_collision_reference.py [--out tests/data/collision_reference.json]

The file in the repository was made with the monitor that checked at every plant step
(a Python publish event every ``guards.collision_check_period``); the test asserts
that the monitor as it is now reports the same.
"""

import argparse
import copy
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from collision_cases import CASES, scenario  # noqa: E402  tests/collision_cases.py

from drake_mm.pipeline.simulation import prepare_run, run_events, simulate  # noqa: E402


def outcome(sc) -> dict:
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    monitor = run.collision_monitor
    return {"collisions": run_events(run)["collisions"],
            "min_distance": float(monitor.min_distance), "checks": int(monitor.checks),
            "simulated_s": float(context.get_time()), "stopped": error is not None}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "collision_reference.json"))
    args = parser.parse_args(argv)
    out = {}
    for name in CASES:
        out[name] = outcome(scenario(name))
        print(name, json.dumps(out[name])[:200], flush=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
