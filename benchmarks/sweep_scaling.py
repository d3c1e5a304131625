"""Benchmark: the sweep engine's scaling, overhead and memory, in one process and one run.

1. Speed-up: ``--runs`` runs (default 8) of ``--duration`` s (default 20) of the
   paper's trajectory tracking (initial poses drawn, figures off) through the engine
   (:func:`drake_mm.studies.sweep.batch.run_batch` on an embedded LocalCluster) with 1 worker
   and with 2 workers; the speed-up is the ratio of the wall times of the runs (from
   the first submission to the last result; the cluster's start is printed apart).
2. Overhead: the same runs called directly, one after the other in this process
   (:func:`drake_mm.pipeline.run.run_scenario`, what each run's process calls), against
   the engine with 1 worker: overhead per run = (engine - direct) / runs, relative to
   the direct time per run.
3. Memory: a long sweep (``--long`` runs, default 50, of ``--long-duration`` s,
   default 2) on 1 worker: the resident memory (RSS) of the worker process and of the
   run's own process after run 1 and after the last; and, for contrast, of this process
   after its first and last direct run of step 2 (pydrake keeps each diagram built in a
   process alive, which is why each run has a process of its own).

The three measurements are repeated ``--repeats`` times (default 2), interleaved
(direct, 1 worker, 2 workers, ...) because the machine is shared; the medians are
printed.  The targets: speed-up >= 1.8 with 2 workers on 2 cores, overhead <= 5 % per
run, memory flat within 10 %.

    python benchmarks/sweep_scaling.py [--runs 8] [--duration 20] [--repeats 2]
        [--long 50] [--json benchmarks/sweep_scaling_results.json]
"""

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from drake_mm.pipeline.run import run_scenario, versions
from drake_mm.studies.sweep.batch import run_batch
from drake_mm.studies.sweep_spec import Assignment, RandomDraw, SweepSpec, expand_sweep


def requests(n: int, duration: float, seed: int):
    """n distinct runs: trajectory tracking from initial poses drawn around the paper's."""
    spec = SweepSpec(base="trajectory_tracking", samples=n, seed=seed,
                     set=[Assignment("duration", duration)],
                     random=[RandomDraw("initial_q[0]", "normal", std=0.05,
                                        add_to_base=True),
                             RandomDraw("initial_q[1]", "normal", std=0.05,
                                        add_to_base=True)])
    return expand_sweep(spec)


def direct(reqs, out) -> dict:
    """The runs called directly here, one after the other."""
    import psutil

    walls, rss = [], []
    start = time.perf_counter()
    for r in reqs:
        t = time.perf_counter()
        summary = run_scenario(r.scenario, out, figures=False, progress=False)
        assert summary["complete"], summary["stopped_because"]
        walls.append(time.perf_counter() - t)
        rss.append(psutil.Process().memory_info().rss / 1e6)
    return {"wall_s": time.perf_counter() - start, "run_walls_s": walls, "rss_mb": rss}


def engine(reqs, out, workers: int) -> dict:
    """The runs through the engine on an embedded cluster of ``workers`` processes."""
    first, last = [], []

    def on_row(row):
        last.append(time.perf_counter())

    start = time.perf_counter()
    batch = run_batch(reqs, out, workers=workers, resume=True, progress="off",
                      log=lambda text: first.append(time.perf_counter()) if
                      text.endswith("(embedded)") else None, on_row=on_row)
    total = time.perf_counter() - start
    bad = [r for r in batch.rows if r["status"] != "complete"]
    assert not bad, bad
    runs_wall = max(last) - first[0]
    return {"wall_s": total, "runs_wall_s": runs_wall,
            "cluster_start_s": batch.cluster.start_s,
            "worker_rss_mb": [r["worker_rss_mb"] for r in batch.rows],
            "run_rss_mb": [r["run_rss_mb"] for r in batch.rows],
            "run_walls_s": [r["wall_s"] for r in batch.rows]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--long", type=int, default=50)
    parser.add_argument("--long-duration", type=float, default=2.0)
    parser.add_argument("--json", default=str(Path(__file__).with_name(
        "sweep_scaling_results.json")))
    args = parser.parse_args(argv)
    print(f"{args.runs} runs of {args.duration:g} s (trajectory tracking), "
          f"{os.cpu_count()} cores, {args.repeats} repetitions, interleaved", flush=True)
    rounds = []
    with tempfile.TemporaryDirectory(prefix="sweep_scaling_") as tmp:
        for k in range(args.repeats):
            reqs = requests(args.runs, args.duration, seed=100 + k)
            d = direct(reqs, Path(tmp) / f"direct{k}")
            e1 = engine(reqs, Path(tmp) / f"one{k}", 1)
            e2 = engine(reqs, Path(tmp) / f"two{k}", 2)
            rounds.append({"direct": d, "one": e1, "two": e2})
            print(f"  round {k + 1}: direct {d['wall_s']:.2f} s, 1 worker "
                  f"{e1['runs_wall_s']:.2f} s (+{e1['cluster_start_s']:.2f} s start), "
                  f"2 workers {e2['runs_wall_s']:.2f} s (+{e2['cluster_start_s']:.2f} s "
                  "start)", flush=True)
        long_reqs = requests(args.long, args.long_duration, seed=7)
        long = engine(long_reqs, Path(tmp) / "long", 1)

    med = statistics.median
    speedup = med(r["one"]["runs_wall_s"] / r["two"]["runs_wall_s"] for r in rounds)
    speedup_total = med(r["one"]["wall_s"] / r["two"]["wall_s"] for r in rounds)
    direct_per_run = med(r["direct"]["wall_s"] / args.runs for r in rounds)
    overhead = med((r["one"]["runs_wall_s"] - r["direct"]["wall_s"]) / args.runs
                   for r in rounds)
    overhead_total = med((r["one"]["wall_s"] - r["direct"]["wall_s"]) / args.runs
                         for r in rounds)
    start = med(r["one"]["cluster_start_s"] for r in rounds)
    w1, wn = long["worker_rss_mb"][0], long["worker_rss_mb"][-1]
    p1, pn = long["run_rss_mb"][0], long["run_rss_mb"][-1]
    d1 = med(r["direct"]["rss_mb"][0] for r in rounds)
    dn = med(r["direct"]["rss_mb"][-1] for r in rounds)
    lines = [
        (f"speed-up, 2 workers vs 1: {speedup:.2f} x on the runs "
         f"({speedup_total:.2f} x with the cluster's start)   (target >= 1.8)"),
        (f"direct call: {direct_per_run:.3f} s per run; engine overhead per run: "
         f"{1e3 * overhead:+.0f} ms = {100 * overhead / direct_per_run:+.1f} %   "
         f"(target <= 5 %); with the cluster's start ({start:.2f} s) spread over the "
         f"{args.runs} runs: {100 * overhead_total / direct_per_run:+.1f} %"),
        (f"memory over {args.long} runs of {args.long_duration:g} s on 1 worker: worker "
         f"RSS {w1:.1f} -> {wn:.1f} MB ({100 * (wn / w1 - 1):+.1f} %), run process "
         f"{p1:.1f} -> {pn:.1f} MB ({100 * (pn / p1 - 1):+.1f} %)   (target: within 10 %)"),
        (f"  for contrast, {args.runs} runs in one process (direct): {d1:.1f} -> "
         f"{dn:.1f} MB ({100 * (dn / d1 - 1):+.1f} %)"),
    ]
    print("\n".join(lines))
    result = {"args": vars(args), "rounds": rounds, "long": long,
              "speedup": speedup, "speedup_with_start": speedup_total,
              "direct_per_run_s": direct_per_run, "overhead_per_run_s": overhead,
              "overhead_fraction": overhead / direct_per_run,
              "overhead_fraction_with_start": overhead_total / direct_per_run,
              "cluster_start_s": start,
              "worker_rss_mb_first_last": [w1, wn], "run_rss_mb_first_last": [p1, pn],
              "direct_rss_mb_first_last": [d1, dn], "summary": lines,
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "load_average": os.getloadavg()}, "versions": versions()}
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    print(f"-> {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
