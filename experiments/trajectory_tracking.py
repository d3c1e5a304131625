"""The paper's experiment trajectory_tracking: runs the packaged scenario
``drake_mm/experiments/trajectory_tracking.yaml``.

    python experiments/trajectory_tracking.py --out out [--html] [--no-figures] [--duration S]

(the same as ``drake-mm run trajectory_tracking ...``).
"""

import sys

from drake_mm.cli import experiment_main
from drake_mm.experiments import experiment_path

if __name__ == "__main__":
    sys.exit(experiment_main(experiment_path("trajectory_tracking")))
