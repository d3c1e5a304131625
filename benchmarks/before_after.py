"""Benchmark: the closed loop of two versions of the code, side by side in one run.

Runs :mod:`closed_loop` (this folder's, ``--no-profile``: wall times only) on the
baseline version and on this working tree, alternately (baseline, this tree, baseline,
...: a slow spell of the shared machine then spreads over both), each in its own
process with the version's package first on ``PYTHONPATH``.  The baseline is a git
revision, exported into a temporary folder that is removed afterwards, or the path of
a checkout (``baseline.py``).

Prints per case the median wall time of each version, their ratio to the bare plant
(measured in the same process) and the speed-up (the median of the paired ratios), and
writes them as JSON.

    python benchmarks/before_after.py --baseline REV [--duration 60] [--repeats 3]
        [--json benchmarks/before_after_results.json]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from baseline import baseline_tree, interleaved, this_tree  # beside this script

HERE = Path(__file__).resolve().parent


def closed_loop_once(tree: Path, duration: float) -> dict:
    """One repetition of every closed_loop case with ``tree``'s package."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "closed_loop.json"
        env = dict(os.environ, PYTHONPATH=str(tree))
        subprocess.run([sys.executable, str(HERE / "closed_loop.py"), "--no-profile",
                        "--repeats", "1", "--duration", str(duration), "--json", str(out)],
                       check=True, env=env, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def compare(baseline: Path, duration: float, repeats: int) -> dict:
    runs = interleaved(baseline, repeats, lambda tree: closed_loop_once(tree, duration))
    cases = [c["case"] for c in runs["baseline"][0]["cases"]]
    rows = []
    for case in cases:
        walls = {v: [next(c for c in r["cases"] if c["case"] == case)["wall_s"]
                     for r in runs[v]] for v in runs}
        to_bare = {v: statistics.median(next(c for c in r["cases"] if c["case"] == case)
                                        ["ratio_to_bare"] for r in runs[v]) for v in runs}
        rows.append({"case": case,
                     "baseline_wall_s": statistics.median(walls["baseline"]),
                     "wall_s": statistics.median(walls["this tree"]),
                     "baseline_ratio_to_bare": to_bare["baseline"],
                     "ratio_to_bare": to_bare["this tree"],
                     "speed_up": statistics.median(
                         b / a for b, a in zip(walls["baseline"], walls["this tree"]))})
    return {"rows": rows, "runs": runs}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True,
                        help="git revision (or path of a checkout) to compare against")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    with baseline_tree(args.baseline) as (baseline, label):
        result = compare(baseline, args.duration, args.repeats)
    head, dirty = this_tree()
    print(f"\nbaseline {label} against this tree ({head}{' + changes' if dirty else ''}), "
          f"{args.duration:g} s simulated, median of {args.repeats}")
    print(f"{'case':42s} {'before s':>9s} {'after s':>8s} {'x bare':>7s} {'x bare':>7s} "
          f"{'speed-up':>8s}")
    print(f"{'':42s} {'':>9s} {'':>8s} {'before':>7s} {'after':>7s}")
    for r in result["rows"]:
        print(f"{r['case']:42s} {r['baseline_wall_s']:9.2f} {r['wall_s']:8.2f} "
              f"{r['baseline_ratio_to_bare']:7.2f} {r['ratio_to_bare']:7.2f} "
              f"{r['speed_up']:8.2f}")
    result.update({"baseline": label, "this_tree": head, "uncommitted_changes": dirty,
                   "duration_s": args.duration, "repeats": args.repeats,
                   "date": datetime.now(timezone.utc).isoformat(timespec="seconds")})
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
