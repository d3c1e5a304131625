"""Theorem 2 on finished runs: V(t) of eq. (34) against the bound of eq. (43).

    python experiments/theorem2.py out [--docs docs]

For each of the paper's four runs found as ``OUT/NAME/log.npz`` (with its
``scenario.yaml``), writes ``theorem2_NAME.png`` in ``--docs`` (default: the run's
folder) and prints whether V stays under its bound and the constants used.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from drake_mm.analysis.lyapunov import theorem2_check, theorem2_figure
from drake_mm.scenarios import PAPER_EXPERIMENTS
from drake_mm.pipeline.scenario import load_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", help="folder of finished runs (OUT of run / run-paper)")
    parser.add_argument("--docs", default=None, help="where to write the figures")
    args = parser.parse_args(argv)
    status = 0
    for name in PAPER_EXPERIMENTS:
        run = Path(args.runs) / name
        if not (run / "log.npz").is_file():
            print(f"{name}: no log in {run}, skipped")
            continue
        check = theorem2_check(dict(np.load(run / "log.npz")), load_scenario(run / "scenario.yaml"))
        path = Path(args.docs or run) / f"theorem2_{name}.png"
        theorem2_figure(check, name, path)
        c = check["constants"]
        print(f"{name}: V <= bound at every sample: {check['holds']} (max V/bound "
              f"{check['max_ratio']:.3g}); Lambda = {c.Lambda:.3g} 1/s, delta = {c.delta:.3g}, "
              f"ultimate bound {c.ultimate_bound:.3g} -> {path}")
        status |= not check["holds"]
    return status


if __name__ == "__main__":
    sys.exit(main())
