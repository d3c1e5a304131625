"""The options of ``drake-mm sweep`` (imports nothing heavy: ``drake-mm --help``
stays fast).  Used by the command line and by ``python -m drake_mm.studies.sweep``."""

import os

__all__ = ["add_folder_arguments", "add_sweep_arguments", "default_workers"]


def default_workers() -> int:
    """The default number of worker processes of an embedded cluster: the cores this
    process may run on (its CPU affinity where the system has one, else the core
    count)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def add_sweep_arguments(parser) -> None:
    """Add the sweep command's arguments to an ``argparse`` parser."""
    parser.add_argument("sweep", help="sweep YAML file (see drake_mm/studies/sweep_spec.py)")
    parser.add_argument("--out", required=True,
                        help="output folder (runs/, results.csv, summary.json, figures)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="worker processes of the embedded cluster (default: the "
                             "core count)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on an existing Dask cluster (tcp://HOST:PORT)")
    parser.add_argument("--figures", action="store_true",
                        help="also each run's own figures (off by default)")
    parser.add_argument("--duration", type=float, default=None,
                        help="override every run's duration (s)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the runs recorded as failed")
    parser.add_argument("--no-progress-bar", action="store_true",
                        help="plain progress lines even on a terminal")
    add_folder_arguments(parser)


def add_folder_arguments(parser) -> None:
    """``--force``, ``--check`` and ``--wait``: what a sweep (``drake-mm sweep`` and
    ``drake-mm fault-table``) does with its output folder and its runs."""
    parser.add_argument("--force", action="store_true",
                        help="--out holds another sweep's files (another file, --duration "
                             "or base): move them aside into --out/replaced-DATE/ "
                             "(default: refuse, exit 2)")
    parser.add_argument("--check", action="store_true",
                        help="only expand and validate the sweep's runs (exit 2 if any "
                             "is refused); nothing is run or written")
    parser.add_argument("--wait", action="store_true",
                        help="if another drake-mm process is writing --out, wait for it "
                             "to end (default: refuse at once, exit 2)")
