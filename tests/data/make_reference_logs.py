"""Write the logs of every packaged scenario, for tests/test_reference_logs.py.

Each packaged scenario (the paper's four, the others shipped, the Cyton7 ones) is run for
its first ``--duration`` seconds (0: its whole duration) with the package found on
``PYTHONPATH``, and every logged array is saved as ``NAME/SIGNAL`` in one ``.npz``.  The
file the tests read, ``reference_logs.npz``, was written by the package as it was
before its modules moved into their present folders (commit d98b496):

    git worktree add /tmp/before d98b496
    PYTHONPATH=/tmp/before python tests/data/make_reference_logs.py --duration 5 \\
        --out tests/data/reference_logs.npz

The script finds the scenario files wherever that package kept them, and uses only
``load_scenario``, ``prepare_run``, ``simulate`` and ``collect_log``, which both layouts
have.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

#: The packaged scenarios, by the name their log is saved under.
NAMES = ["point_stabilization", "trajectory_tracking", "path_following",
         "obstacle_avoidance", "excited_tracking", "obstacle_slalom",
         "path_following_obstacles", "fast_line", "narrow_gap", "blocked_platform",
         "joint_limits", "cyton7/point_stabilization", "cyton7/trajectory_tracking",
         "cyton7/path_following", "cyton7/obstacle_avoidance", "cyton7/tool_down",
         "cyton7/orientation_full"]


def scenario_file(name: str) -> Path:
    """The file of the packaged scenario ``name`` in the package being run."""
    import drake_mm

    package = Path(drake_mm.__file__).parent
    for folder in (package / "scenarios", package / "experiments", package.parent / "experiments"):
        path = folder / f"{name}.yaml"
        if path.exists():
            return path
    raise FileNotFoundError(f"no packaged scenario {name!r} under {package}")


def run_log(name: str, duration: float) -> dict:
    """The log of the first ``duration`` s of ``name`` (0: all of it), without figures."""
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate

    sc = load_scenario(scenario_file(name))
    if duration > 0:
        sc.duration = min(sc.duration, duration)
    run = prepare_run(sc)
    context, _, _ = simulate(run, progress=False)
    return collect_log(run, context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--names", nargs="*", default=NAMES)
    args = parser.parse_args(argv)
    arrays = {}
    for name in args.names:
        start = time.perf_counter()
        log = run_log(name, args.duration)
        for key, value in log.items():
            arrays[f"{name}/{key}"] = np.asarray(value)
        print(f"{name}: {len(log['t'])} samples to t = {log['t'][-1]:.2f} s, "
              f"{time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    np.savez_compressed(args.out, **arrays)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
