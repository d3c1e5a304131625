"""The paper's experiment obstacle_avoidance: runs the packaged scenario
``drake_mm/experiments/obstacle_avoidance.yaml``.

    python experiments/obstacle_avoidance.py --out out [--html] [--no-figures] [--duration S]

(the same as ``drake-mm run obstacle_avoidance ...``).
"""

import sys

from drake_mm.cli import experiment_main
from drake_mm.experiments import experiment_path

if __name__ == "__main__":
    sys.exit(experiment_main(experiment_path("obstacle_avoidance")))
