"""Wall time of a run's figures (``make_figures``) on a real 60 s log.

    python benchmarks/figures_speed.py [--scenario path_following] [--repeats 3] [--json F]

Simulates the packaged scenario once (figures off), then draws its figures
``--repeats`` times and prints the median; the JSON has every repetition.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from drake_mm.analysis.figures import make_figures
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.run import run_scenario
from drake_mm.pipeline.scenario import load_scenario


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="path_following")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    sc = load_scenario(experiment_path(args.scenario))
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario(sc, tmp, figures=False, progress=False)
        log = dict(np.load(Path(tmp) / sc.name / "log.npz"))
        times = []
        for k in range(args.repeats):
            start = time.perf_counter()
            paths = make_figures(log, Path(tmp) / f"figs{k}", sc.name,
                                 obstacles=[o.drawing() for o in sc.obstacles],
                                 limits=np.asarray(sc.controller.limits),
                                 problem=sc.reference.problem)
            times.append(time.perf_counter() - start)
    result = {"scenario": sc.name, "samples": int(len(log["t"])), "figures": len(paths),
              "wall_s": [round(t, 3) for t in times],
              "median_s": round(float(np.median(times)), 3)}
    print(f"{sc.name}: {result['figures']} figures of {result['samples']} samples: "
          f"median {result['median_s']} s over {args.repeats} ({result['wall_s']})")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
