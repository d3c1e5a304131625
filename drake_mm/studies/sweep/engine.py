"""The commands' engines: a sweep file run into its folder, and given scenarios run.

This module holds :func:`run_sweep` (``drake-mm sweep``: the sweep file expanded, its
folder locked and bound to it, its runs run by
:func:`~drake_mm.studies.sweep.batch.run_batch`, then ``results.csv``,
``summary.json``, the figures and the final table), the folder's binding to one sweep
(:data:`BINDING`, :func:`sweep_key`, :func:`bind_folder`) and :func:`run_scenarios`
(``drake-mm run --jobs N``: given scenarios through the same batch engine).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
import time
from pathlib import Path

from drake_mm.common.atomic import (
    describe_holder,
    folder_lock,
    remove_partial_writes,
    write_json,
)
from drake_mm.studies.sweep.batch import requests_from_scenarios, run_batch
from drake_mm.studies.sweep.progress import ExpansionProgress
from drake_mm.studies.sweep.report import field_statistics, format_table, run_table
from drake_mm.studies.sweep.results import RUNS_DIR, STATUSES, read_record, write_csv
from drake_mm.pipeline.stop_signals import signals_interrupt
from drake_mm.studies.sweep_spec import SweepError, expand_sweep, load_sweep

__all__ = ["BINDING", "bind_folder", "run_scenarios", "run_sweep", "sweep_key"]

#: The sweep a folder belongs to (its file and the hash of its runs), written when the
#: sweep starts: a different sweep into the folder is refused (``--force``: the old
#: files are moved aside first), so the runs of two sweeps never mix.
BINDING = "sweep.json"


def _value_fields(spec) -> list[str]:
    fields = (["case"] if spec.cases else []) + [a.field for a in spec.grid] + \
        [r.field for r in spec.random]
    if spec.obstacle_layout is not None:
        fields.append("obstacles")
    if spec.samples > 1:
        fields.append("sample")
    return fields


def _design_fields(spec) -> list[str]:
    """The fields a run's group is named by in the table (not the random draws)."""
    fields = (["case"] if spec.cases else []) + [a.field for a in spec.grid]
    return fields or ["run_id"]


def run_sweep(sweep_file, out_dir, *, workers=None, scheduler=None, figures=False,
              duration=None, retry_failed=False, progress=None, make_plots=True,
              runner=None, stream=None, wait=False, force=False) -> tuple[int, dict]:
    """Expand and run a sweep file; write results.csv, summary.json and figures.

    The sweep holds the lock of its folder (``.DIR.lock`` beside it,
    :func:`~drake_mm.common.atomic.folder_lock`) from the expansion to the last file.

    Parameters
    ----------
    sweep_file : the sweep YAML file.
    out_dir : output folder (runs in ``out_dir/runs/``).
    workers, scheduler : see :func:`~drake_mm.studies.sweep.cluster.connect`.
    figures : per-run figures (off by default).
    duration : override every run's duration (s).
    retry_failed : run again the runs recorded as failed.
    progress : see :class:`~drake_mm.studies.sweep.progress.Progress`.
    make_plots : write the sweep's figures.
    runner : see :func:`~drake_mm.studies.sweep.batch.run_batch`.
    stream : where the table and messages go (default stdout).
    wait : if another process holds the folder's lock, wait for it (default: refuse).
    force : a folder holding another sweep's files: move them aside (default: refuse,
        :func:`bind_folder`).

    Returns
    -------
    (exit status, the sweep summary dict).  Raises
    :class:`~drake_mm.studies.sweep_spec.SweepError` / ``FileNotFoundError`` for a bad
    sweep file (nothing run), :class:`~drake_mm.common.atomic.FolderBusy` for a folder
    in use (nothing run).
    """
    stream = stream if stream is not None else sys.stdout

    def waiting(holder):
        print(f"drake-mm sweep: waiting for {out_dir}: in use by "
              f"{describe_holder(holder)}", file=sys.stderr, flush=True)

    with folder_lock(out_dir, wait=wait, on_wait=waiting):
        remove_partial_writes(out_dir)
        return _run_sweep_locked(sweep_file, out_dir, workers=workers,
                                 scheduler=scheduler, figures=figures, duration=duration,
                                 retry_failed=retry_failed, progress=progress,
                                 make_plots=make_plots, runner=runner, stream=stream,
                                 force=force)


def sweep_key(requests) -> str:
    """The hash of a sweep's runs: every run's name and content key, in order."""
    text = "\n".join(f"{r.run_id} {r.key}" for r in requests)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def bind_folder(out: Path, sweep_file, requests, *, force: bool = False,
                stream=None) -> None:
    """Bind ``out`` to this sweep (``sweep.json``), refusing a folder that holds
    another sweep's files: its binding names another sweep, or a run folder is not one
    of this sweep's runs (by name and content key).  With ``force`` those files are
    first moved into ``out/replaced-YYYYmmdd-HHMMSS/``, never deleted or mixed."""
    stream = stream if stream is not None else sys.stdout
    key = sweep_key(requests)
    try:
        bound = json.loads((out / BINDING).read_text())
    except (OSError, ValueError):
        bound = None
    keys = {r.run_id: r.key for r in requests}
    foreign = []
    if bound is not None and bound.get("key") != key:
        foreign.append(f"the sweep {bound.get('sweep')!r} (hash {bound.get('key')})")
    elif (out / RUNS_DIR).is_dir():
        for run_dir in sorted((out / RUNS_DIR).iterdir()):
            rec = read_record(run_dir)
            if run_dir.is_dir() and (run_dir.name not in keys or (
                    rec is not None and rec.get("key") != keys[run_dir.name])):
                foreign.append(run_dir.name)
        if foreign:
            foreign = [f"runs not of this sweep ({', '.join(foreign[:3])}"
                       + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "") + ")"]
    if foreign:
        if not force:
            raise SweepError(
                f"--out {out} holds {foreign[0]}, not {sweep_file} (hash {key}): use "
                "another --out, or --force to move the old files aside")
        aside = out / time.strftime("replaced-%Y%m%d-%H%M%S")
        aside.mkdir()
        for item in sorted(out.iterdir()):
            if item != aside and not item.name.startswith(("replaced-", ".")):
                item.rename(aside / item.name)
        print(f"--force: the files of {foreign[0]} moved to {aside}", file=stream,
              flush=True)
    write_json(out / BINDING, {"sweep": str(sweep_file), "key": key, "runs": len(requests)})


def _run_sweep_locked(sweep_file, out_dir, *, workers, scheduler, figures, duration,
                      retry_failed, progress, make_plots, runner, stream, force=False):
    """:func:`run_sweep`, its folder locked."""
    sweep_file = Path(sweep_file)
    spec = load_sweep(sweep_file)
    requests = expand_sweep(spec, sweep_file.parent, duration=duration,
                            progress=ExpansionProgress())
    refused = [r for r in requests if r.invalid is not None]
    if requests and len(refused) == len(requests):  # nothing to run: bad input
        raise SweepError(f"every run of {sweep_file} is refused by the validation "
                         f"({len(refused)} of {len(requests)}; {refused[0].run_id}: "
                         + " ".join(str(refused[0].invalid).split())
                         + "): nothing run or written; --check lists them")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bind_folder(out, sweep_file, requests, force=force, stream=stream)
    value_fields = _value_fields(spec)
    invalid = sum(r.invalid is not None for r in requests)
    print(f"sweep {sweep_file}: {len(requests)} run(s)"
          + (f", {invalid} refused by the validation" if invalid else "")
          + f" -> {out}", file=stream, flush=True)
    last_write = [0.0]
    finished: dict = {}

    def on_row(row):  # results.csv kept current while the sweep runs (every 5 s)
        finished[row["index"]] = row
        if time.perf_counter() - last_write[0] > 5.0:
            last_write[0] = time.perf_counter()
            write_csv(out / "results.csv", sorted(finished.values(),
                                                  key=lambda r: r["index"]), value_fields)

    batch = run_batch(requests, out / RUNS_DIR, workers=workers, scheduler=scheduler,
                      figures=figures, resume=True, retry_failed=retry_failed,
                      progress=progress, runner=runner, on_row=on_row)
    rows = batch.rows
    write_csv(out / "results.csv", rows, value_fields)
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES + ("not_run",)}
    metrics = list(spec.metrics)
    done_rows = [r for r in rows if r["status"] != "not_run"]
    summary = {
        "sweep": str(sweep_file), "description": spec.description, "base": spec.base,
        "runs": len(rows), "counts": counts,
        "complete": counts["complete"] == len(rows),
        "interrupted": batch.interrupted, "skipped_already_finished": batch.skipped,
        "wall_s": batch.wall_s, "varied": value_fields, "metrics": metrics,
        "cluster": None if batch.cluster is None else dataclasses.asdict(batch.cluster),
        "run_wall_s_mean": _mean([r.get("wall_s") for r in done_rows]),
        "by_field": field_statistics(done_rows, value_fields, metrics),
        "results": "results.csv", "figures": [],
    }
    if make_plots and done_rows:
        from drake_mm.studies.sweep_figures import sweep_figures

        try:
            summary["figures"] = [p.name for p in sweep_figures(
                done_rows, [f for f in value_fields if f != "sample"], metrics, out,
                group_by=spec.group_by or None)]
        except (ValueError, RuntimeError) as err:  # recorded, the results stay
            summary["figures_error"] = str(err)
    from drake_mm.pipeline.run import versions

    summary["versions"] = versions()
    write_json(out / "summary.json", summary)
    print(format_table(rows, _design_fields(spec), metrics), file=stream)
    print(f"{counts['complete']} complete, {counts['stopped']} stopped early, "
          f"{counts['error'] + counts['worker_lost'] + counts['invalid']} failed"
          + (f", {counts['not_run']} not run" if counts["not_run"] else "")
          + f"; {batch.wall_s:.1f} s wall -> {out / 'results.csv'}", file=stream,
          flush=True)
    if batch.interrupted:
        print(f"interrupted ({batch.interrupted}): run the same command again to resume",
              file=sys.stderr, flush=True)
    status = 0 if summary["complete"] else 1
    return status, summary


def run_scenarios(scenarios, out_dir, *, workers=None, scheduler=None, figures=True,
                  html=False, progress=None, stream=None) -> int:
    """``drake-mm run ... --jobs N``: given scenarios through the sweep engine.

    Each run writes ``out_dir/NAME/`` as the one-after-the-other path does (no
    record, nothing skipped); then ``summary_all.json`` and the final table.

    Returns
    -------
    Exit status: :func:`~drake_mm.pipeline.collisions.batch_exit_status` (1 interrupted;
    else 4 a run in which the robot touched an obstacle; else 0 all complete, 1 a run
    stopped early or failed).
    """
    from drake_mm.pipeline.collisions import batch_exit_status

    stream = stream if stream is not None else sys.stdout
    out = Path(out_dir)
    requests = requests_from_scenarios(scenarios)
    with signals_interrupt():
        batch = run_batch(requests, out, workers=workers, scheduler=scheduler,
                          figures=figures, html=html, resume=False, progress=progress)
    summaries = [batch.summaries[r.run_id] for r in requests if r.run_id in batch.summaries]
    if len(summaries) > 1:
        write_json(out / "summary_all.json", summaries)
    print(run_table(batch.rows), file=stream)
    done = sum(r["status"] == "complete" for r in batch.rows)
    print(f"{done} of {len(batch.rows)} complete; {batch.wall_s:.1f} s wall -> {out}",
          file=stream, flush=True)
    if batch.interrupted:
        print(f"drake-mm: interrupted by {batch.interrupted}: the remaining runs are not "
              "started", file=sys.stderr, flush=True)
    return batch_exit_status(summaries, all_complete=done == len(batch.rows),
                             interrupted=bool(batch.interrupted))


def _mean(values):
    vals = [v for v in values if isinstance(v, (int, float))]
    return round(sum(vals) / len(vals), 3) if vals else None
