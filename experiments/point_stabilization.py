"""The paper's experiment: point_stabilization (scenario: point_stabilization.yaml next to this file).

    python experiments/point_stabilization.py --out out [--html] [--duration S]
"""

import sys
from pathlib import Path

from drake_mm.cli import experiment_main

if __name__ == "__main__":
    sys.exit(experiment_main(Path(__file__).with_suffix(".yaml")))
