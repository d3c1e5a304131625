"""The paper's experiment: trajectory_tracking (scenario: trajectory_tracking.yaml next to this file).

    python experiments/trajectory_tracking.py --out out [--html] [--duration S]
"""

import sys
from pathlib import Path

from drake_mm.cli import experiment_main

if __name__ == "__main__":
    sys.exit(experiment_main(Path(__file__).with_suffix(".yaml")))
