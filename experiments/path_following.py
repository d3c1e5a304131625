"""The paper's experiment path_following: runs the packaged scenario
``drake_mm/experiments/path_following.yaml``.

    python experiments/path_following.py --out out [--html] [--no-figures] [--duration S]

(the same as ``drake-mm run path_following ...``).
"""

import sys

from drake_mm.cli import experiment_main
from drake_mm.experiments import experiment_path

if __name__ == "__main__":
    sys.exit(experiment_main(experiment_path("path_following")))
