"""Running one of the paper's experiments from its script in ``experiments/``."""

import argparse
import sys
from pathlib import Path


def main(scenario_file, argv=None) -> int:
    """``python experiments/NAME.py [--out DIR] [--html] [--duration S]``: run that scenario."""
    from drake_mm.cli import _run_files

    parser = argparse.ArgumentParser(description=f"Run {Path(scenario_file).stem}")
    parser.add_argument("--out", default="out")
    parser.add_argument("--html", action="store_true", help="also write meshcat.html")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    return _run_files([Path(scenario_file)], Path(args.out), args.html, not args.no_figures,
                      args.duration)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1]))
