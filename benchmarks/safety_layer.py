"""Benchmark: the cost of the safety layer (ours) in the loop, as a ratio in one process.

Each scenario is simulated with ``safety.enabled`` on and off, the two interleaved over
``--repeats`` rounds (so a busy spell of the machine hits both alike); the wall time of
each is the median.  The target: the layer costs at most 15 % of the paper's obstacle
scenario's wall time (``ratio_on_off <= 1.15``).  It also prints the layer's own share
of the run's wall time (``layer_share_of_wall``: the time inside its ``safety_qp``
samples, clocked in one more run; a share, so a busy machine slows both alike) and how
many samples it corrected, by the exact projection and by the QP, and how many the
look-ahead steered.

    python benchmarks/safety_layer.py [--duration 60] [--repeats 3] [--json out.json]
"""

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import prepare_run, simulate

#: The paper's obstacle run (the target's case), an obstacle-free one, and the slalom
#: (four obstacles beside a straight line: the look-ahead and the dampers at work).
SCENARIOS = ("obstacle_avoidance", "trajectory_tracking", "obstacle_slalom")


def once(name: str, duration: float, on: bool, timed: bool = False):
    """(wall s, the safety filter or None, s spent in the layer's samples) of one run;
    the last only with ``timed`` (each sample wrapped in a clock), else None."""
    sc = load_scenario(experiment_path(name))
    sc.duration, sc.safety.enabled = duration, on
    run = prepare_run(sc)
    filt = run.station.safety_filter
    spent = None
    if timed and filt is not None:
        spent = [0.0]
        sample = filt._sample

        def clocked(*args):
            start = time.perf_counter()
            try:
                return sample(*args)
            finally:
                spent[0] += time.perf_counter() - start
        filt._sample = clocked
    _, wall, error = simulate(run, progress=False)
    if error is not None:
        raise RuntimeError(f"{name}: {error}")
    return wall, filt, None if spent is None else spent[0]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path,
                    default=Path(__file__).with_name("safety_layer_results.json"))
    args = ap.parse_args(argv)
    out = {"machine": platform.platform(), "duration_s": args.duration,
           "repeats": args.repeats, "date": time.strftime("%Y-%m-%d"), "cases": {}}
    for name in SCENARIOS:
        walls = {True: [], False: []}
        counts = None
        for _ in range(args.repeats):
            for on in (False, True):
                wall, filt, _ = once(name, args.duration, on)
                walls[on].append(wall)
                if filt is not None:
                    counts = dict(filt.counts, steered=filt.steered)
        on, off = statistics.median(walls[True]), statistics.median(walls[False])
        wall_t, _, spent = once(name, args.duration, True, timed=True)
        case = {"wall_on_s": round(on, 3), "wall_off_s": round(off, 3),
                "ratio_on_off": round(on / off, 3), "corrected": counts,
                "layer_share_of_wall": round(spent / wall_t, 4)}
        out["cases"][name] = case
        print(f"{name:22s} on {on:6.2f} s  off {off:6.2f} s  ratio {on / off:5.3f}  "
              f"layer's samples {100 * spent / wall_t:4.1f} % of the run's wall  "
              f"corrected {counts}", flush=True)
    args.json.write_text(json.dumps(out, indent=2) + "\n")
    print(f"-> {args.json}")
    return out


if __name__ == "__main__":
    main()
