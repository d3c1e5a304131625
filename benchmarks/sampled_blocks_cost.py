"""Benchmark: the Python blocks sampled at the controller's rate, two versions side by side.

For the baseline version and for this working tree, alternately (baseline, this tree,
baseline, ...: a slow spell of the shared machine then spreads over both), each in its
own process with the version's package first on ``PYTHONPATH``, and for each scenario
(default: trajectory tracking, obstacle avoidance, path following):

- the scenario simulated for ``--duration`` s: us of wall time per simulated ms;
- the scenario simulated again for ``--profile-duration`` s inside
  :class:`~drake_mm.analysis.profiling.SystemProfiler`: us per call of each Python
  block's callbacks (the kinematic controller's sample, the safety layer's sample and
  status, the range sensor's scan and outputs, the path reference's ports).  A
  callback's time includes the upstream outputs it evaluates (another Python block's
  among them), and the profiler's own wrapping.

The baseline is a git revision (exported with ``git archive`` into a temporary folder)
or the path of a checkout.  Prints the medians of each version and the speed-ups (the
median of the paired ratios), and writes them as JSON (default: beside this script).

    python benchmarks/sampled_blocks_cost.py --baseline REV [--duration 20]
        [--profile-duration 5] [--repeats 3] [--scenarios a b ...]
        [--json benchmarks/sampled_blocks_cost_results.json]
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
SCENARIOS = ("trajectory_tracking", "obstacle_avoidance", "path_following")


def measure(names, duration: float, profile_duration: float) -> dict:
    """One version's figures (run with that version's package on the path)."""
    import collections
    import functools
    import time

    from drake_mm.analysis.profiling import SystemProfiler, _label
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.simulation import prepare_run, simulate
    from drake_mm.scenarios import SCENARIOS_DIR

    class CallbackProfiler(SystemProfiler):
        """SystemProfiler that also adds up the time of each (block, callback)."""

        def __init__(self):
            super().__init__()
            self.callback_seconds = collections.Counter()

        def _timed(self, label, fn):
            inner = super()._timed(label, fn)
            name = getattr(fn, "__name__", "calc")
            seconds, clock = self.callback_seconds, time.perf_counter

            @functools.wraps(fn)
            def wrapper(*args, **kwargs):
                start = clock()
                try:
                    return inner(*args, **kwargs)
                finally:
                    key = label if label is not None else _label(args[0])
                    seconds[key, name] += clock() - start
            return wrapper

    def scenario(name, seconds):
        sc = load_scenario(SCENARIOS_DIR / f"{name}.yaml")
        sc.duration = seconds
        return sc

    out = {}
    for name in names:
        _, wall, error = simulate(prepare_run(scenario(name, duration)), progress=False)
        if error:
            raise RuntimeError(f"{name}: {error}")
        prof = CallbackProfiler()
        prof.__enter__()
        try:
            _, _, error = simulate(prepare_run(scenario(name, profile_duration)),
                                   progress=False)
        finally:
            prof.__exit__(None, None, None)
        if error:
            raise RuntimeError(f"{name}: {error}")
        # us per call of each block's callbacks (the outer wrapper's time: the block's
        # own profiler wrapper included)
        per_callback = {f"{label}.{callback}": {
            "calls": calls, "us_per_call": round(
                1e6 * prof.callback_seconds[label, callback] / calls, 1)}
            for (label, callback), calls in prof.callback_calls.items()}
        out[name] = {"loop_us_per_simulated_ms": 1e3 * wall / duration,
                     "blocks": {label: {"calls": row["calls"], "us_per_call": row["us_per_call"],
                                        "us_per_simulated_ms": round(
                                            1e3 * row["seconds"] / profile_duration, 2)}
                                for label, row in prof.table().items()},
                     "callback_calls": per_callback}
    return out


def one_run(tree: Path, names, duration: float, profile_duration: float) -> dict:
    """:func:`measure` in a process of its own with ``tree``'s package."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, __file__, "--worker", "--duration", str(duration),
                          "--profile-duration", str(profile_duration), "--scenarios", *names],
                         check=True, env=env, capture_output=True, text=True,
                         cwd=tempfile.gettempdir()).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="git revision (or path of a checkout)")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--profile-duration", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    parser.add_argument("--json", default=str(HERE / "sampled_blocks_cost_results.json"))
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(measure(args.scenarios, args.duration, args.profile_duration)))
        return None
    if not args.baseline:
        parser.error("--baseline is required")
    with baseline_tree(args.baseline) as (baseline, label):
        runs = interleaved(baseline, args.repeats, lambda tree: one_run(
            tree, args.scenarios, args.duration, args.profile_duration))
    head, dirty = this_tree()
    print(f"\nbaseline {label} against this tree ({head}{' + changes' if dirty else ''}), "
          f"{args.duration:g} s simulated (profiles: {args.profile_duration:g} s), "
          f"median of {args.repeats}")
    figures = {}
    for name in args.scenarios:
        before = [r[name]["loop_us_per_simulated_ms"] for r in runs["baseline"]]
        after = [r[name]["loop_us_per_simulated_ms"] for r in runs["this tree"]]
        row = {"loop_us_per_simulated_ms": {
            "baseline": statistics.median(before), "this_tree": statistics.median(after),
            "speed_up": statistics.median(b / a for b, a in zip(before, after))},
            "callbacks_us_per_call": {}}
        keys = sorted(set().union(*(r[name]["callback_calls"]
                                     for r in runs["baseline"] + runs["this tree"])))
        for key in keys:
            b = [r[name]["callback_calls"][key]["us_per_call"] for r in runs["baseline"]
                 if key in r[name]["callback_calls"]]
            a = [r[name]["callback_calls"][key]["us_per_call"] for r in runs["this tree"]
                 if key in r[name]["callback_calls"]]
            calls = [r[name]["callback_calls"][key]["calls"] for r in runs["this tree"]
                     if key in r[name]["callback_calls"]]
            row["callbacks_us_per_call"][key] = {
                "baseline": statistics.median(b) if b else None,
                "this_tree": statistics.median(a) if a else None,
                "calls": calls[0] if calls else None}
        figures[name] = row
        loop = row["loop_us_per_simulated_ms"]
        print(f"\n{name}")
        print(f"  {'':44s} {'baseline':>9s} {'this tree':>9s}")
        print(f"  {'closed loop, us per simulated ms':44s} {loop['baseline']:9.1f} "
              f"{loop['this_tree']:9.1f}  speed-up {loop['speed_up']:.3f}")
        for key, r in row["callbacks_us_per_call"].items():
            fmt = lambda v: f"{v:9.1f}" if v is not None else f"{'-':>9s}"  # noqa: E731
            print(f"  {key + ', us per call':44s} {fmt(r['baseline'])} {fmt(r['this_tree'])}"
                  f"  ({r['calls']} calls)")
    result = {"baseline": label, "this_tree": head, "uncommitted_changes": dirty,
              "duration_s": args.duration, "profile_duration_s": args.profile_duration,
              "repeats": args.repeats, "scenarios": args.scenarios, "figures": figures,
              "runs": runs, "date": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
