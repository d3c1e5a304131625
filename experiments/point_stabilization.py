"""The paper's experiment point_stabilization: runs the packaged scenario
``drake_mm/experiments/point_stabilization.yaml``.

    python experiments/point_stabilization.py --out out [--html] [--no-figures] [--duration S]

(the same as ``drake-mm run point_stabilization ...``).
"""

import sys

from drake_mm.cli import experiment_main
from drake_mm.experiments import experiment_path

if __name__ == "__main__":
    sys.exit(experiment_main(experiment_path("point_stabilization")))
