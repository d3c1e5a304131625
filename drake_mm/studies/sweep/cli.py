"""The command line of ``drake-mm sweep``.

This module holds :func:`main_from_args` (the command from parsed arguments: their
numbers checked, then the sweep run with its stop signals handled and its errors turned
into exit statuses), :func:`check_sweep` (``--check``: every run expanded and
validated, nothing run) and :func:`main` (``python -m drake_mm.studies.sweep``, the
arguments of :mod:`drake_mm.studies.sweep_options`).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from drake_mm.common.atomic import FolderBusy
from drake_mm.studies.sweep.engine import run_sweep
from drake_mm.studies.sweep.progress import ExpansionProgress
from drake_mm.pipeline.stop_signals import (
    SweepInterrupted,
    interrupt_reason,
    signals_interrupt,
)
from drake_mm.studies.sweep_spec import SweepError, expand_sweep, load_sweep

__all__ = ["check_sweep", "main", "main_from_args"]


def check_sweep(sweep_file, *, duration=None, prog: str = "drake-mm sweep",
                stream=None) -> int:
    """``--check``: expand the sweep and validate every run as ``run`` would (the
    scenario checks of the expansion), print the count and each refusal; nothing is
    run or written.  0 when every run is valid, 2 otherwise.  Raises
    :class:`~drake_mm.studies.sweep_spec.SweepError` / ``FileNotFoundError`` for a bad
    sweep file."""
    stream = stream if stream is not None else sys.stdout
    sweep_file = Path(sweep_file)
    requests = expand_sweep(load_sweep(sweep_file), sweep_file.parent, duration=duration,
                            progress=ExpansionProgress(prog))
    refused = [r for r in requests if r.invalid is not None]
    print(f"{prog} --check {sweep_file}: {len(requests)} run(s), "
          f"{len(requests) - len(refused)} valid, {len(refused)} refused", file=stream)
    for r in refused:
        print(f"  {r.run_id}: " + " ".join(str(r.invalid).split()), file=stream)
    return 2 if refused else 0


def main_from_args(args) -> int:
    """Run ``drake-mm sweep`` from parsed arguments; returns the exit status."""
    if args.workers is not None and args.workers < 1:
        print(f"drake-mm sweep: --workers = {args.workers}: must be >= 1", file=sys.stderr)
        return 2
    if args.workers is not None and args.scheduler:
        print("drake-mm sweep: --workers is for the embedded cluster; with --scheduler "
              "the cluster's workers run the sweep", file=sys.stderr)
        return 2
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        print(f"drake-mm sweep: --duration = {args.duration}: must be > 0", file=sys.stderr)
        return 2
    if getattr(args, "check", False):
        try:
            return check_sweep(args.sweep, duration=args.duration)
        except (SweepError, FileNotFoundError) as err:
            print(f"drake-mm sweep: error: {err}", file=sys.stderr)
            return 2
    try:
        with signals_interrupt():
            status, _ = run_sweep(args.sweep, args.out, workers=args.workers,
                                  scheduler=args.scheduler, figures=args.figures,
                                  duration=args.duration, retry_failed=args.retry_failed,
                                  progress=False if args.no_progress_bar else None,
                                  wait=args.wait, force=getattr(args, "force", False))
    except (SweepError, FileNotFoundError, FolderBusy) as err:
        print(f"drake-mm sweep: error: {err}", file=sys.stderr)
        return 2
    except SweepInterrupted as err:  # outside the runs: expanding, binding, the table
        print(f"drake-mm sweep: interrupted ({interrupt_reason(err)}) outside the runs; "
              "run the same command again to resume",
              file=sys.stderr, flush=True)
        return 1
    return status


def main(argv=None) -> int:
    """``python -m drake_mm.studies.sweep SWEEP.yaml --out DIR ...``."""
    import argparse

    from drake_mm.studies import sweep as package
    from drake_mm.studies.sweep_options import add_sweep_arguments

    parser = argparse.ArgumentParser(prog="drake-mm sweep",
                                     description=package.__doc__.splitlines()[0])
    add_sweep_arguments(parser)
    return main_from_args(parser.parse_args(argv))
