"""Running a batch of runs on Dask and storing each run's folder.

This module holds :func:`run_batch` (the engine under ``drake-mm sweep`` and
``drake-mm run --jobs``: it skips the runs already finished, sends the others to the
cluster, at most as many in flight as the cluster has threads, and stores each
finished run in ``RUNS_DIR/RUN_ID/`` in one rename, :func:`store_run`),
:class:`BatchResult` (what it returns) and :func:`requests_from_scenarios` (run requests
for given scenarios).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import time
from collections import deque
from pathlib import Path

from drake_mm.common.atomic import (
    StagedFolder,
    clean_stale_in,
    write_bytes,
    write_json,
    write_text,
)
from drake_mm.studies.sweep.cluster import ClusterInfo, connect, scheduler_task_deaths
from drake_mm.studies.sweep.progress import Progress
from drake_mm.studies.sweep.results import (
    FAILED,
    RECORD,
    base_row,
    failed_row,
    read_record,
    row_from_result,
)
from drake_mm.pipeline.stop_signals import SweepInterrupted, interrupt_reason
from drake_mm.studies.sweep.worker import WORKER_DEATH_RETRIES, execute_isolated
from drake_mm.studies.sweep_spec import RunRequest, SweepError, scenario_key

__all__ = ["BatchResult", "requests_from_scenarios", "run_batch", "store_run"]


@dataclasses.dataclass
class BatchResult:
    """The outcome of :func:`run_batch`.

    Attributes
    ----------
    rows : one results.csv row per request, in request order (a run not finished
        when the batch was interrupted has ``status`` "not_run").
    summaries : run_id -> the run's summary dict (runs that ran in this call or
        were found finished).
    skipped : runs found finished (not run again).
    interrupted : None, or what interrupted the batch ("Ctrl-C", "SIGTERM").
    wall_s : wall time of the batch, cluster start included.
    cluster : the :class:`~drake_mm.studies.sweep.cluster.ClusterInfo` (None if
        nothing was submitted).
    """

    rows: list
    summaries: dict
    skipped: int
    interrupted: str | None
    wall_s: float
    cluster: ClusterInfo | None


def requests_from_scenarios(scenarios) -> list[RunRequest]:
    """Requests for given scenarios (e.g. ``drake-mm run --jobs``): each run keeps the
    scenario's name as its id and folder.  Each scenario is resolved here
    (:func:`~drake_mm.pipeline.resolve.resolve`; a resolved one is taken as it is): a
    worker receives the resolved scenario and checks nothing again.

    Raises
    ------
    ScenarioError
        For a scenario that its model refuses (before any run starts).
    """
    from drake_mm.pipeline.resolve import ResolvedScenario

    names = [(sc.scenario if isinstance(sc, ResolvedScenario) else sc).name
             for sc in scenarios]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(f"two runs named {dup}: each run writes OUT/NAME/, give the "
                         "scenarios different names")
    return [_resolved_request(RunRequest(index=i, run_id=name, scenario=sc, scenario_yaml="",
                                         key="", values={}), rekey=True)
            for i, (name, sc) in enumerate(zip(names, scenarios))]


def _resolved_request(req, *, rekey: bool = False):
    """``req`` with its scenario resolved (its YAML text the resolved scenario's; with
    ``rekey``, its key that text's too)."""
    import dataclasses

    from drake_mm.pipeline.resolve import resolve
    from drake_mm.pipeline.scenario import dump_scenario

    sc = resolve(req.scenario).scenario
    text = dump_scenario(sc)
    return dataclasses.replace(req, scenario=sc, scenario_yaml=text, resolved=True,
                               key=scenario_key(text) if rekey else req.key)


def run_batch(requests, runs_dir, *, workers=None, scheduler=None, figures=False,
              html=False, resume=True, retry_failed=False, progress=None, log=None,
              runner=None, on_row=None) -> BatchResult:
    """Run requests on Dask and write each run to ``runs_dir / run_id``.

    Parameters
    ----------
    requests : :class:`~drake_mm.studies.sweep_spec.RunRequest` list.
    runs_dir : folder of the run folders.
    workers, scheduler : see :func:`~drake_mm.studies.sweep.cluster.connect`.
    figures, html : passed to ``run_scenario`` on the worker.
    resume : skip the runs whose folder holds a record (``result.json``) with the
        same key; write a record for each finished run.  False: run everything, write
        no record (``drake-mm run --jobs``).
    retry_failed : with ``resume``, run again the recorded runs that failed
        ("error", "crashed", "worker_lost").
    progress : see :class:`~drake_mm.studies.sweep.progress.Progress` (None: a bar on
        a terminal, plain lines otherwise; "off": no line per run).
    log : function for messages (default: the progress stream).
    runner : the function each run's own process calls (default
        :func:`~drake_mm.studies.sweep.worker.execute_run`; same signature and
        result), by :func:`~drake_mm.studies.sweep.worker.execute_isolated` on the
        worker.
    on_row : called with each finished row (e.g. to write results as they come).

    Returns
    -------
    :class:`BatchResult`.  Ctrl-C (KeyboardInterrupt) and
    :class:`~drake_mm.pipeline.stop_signals.SweepInterrupted` stop the batch: the runs
    in flight are cancelled, what finished is kept, and ``interrupted`` says why.
    """
    from distributed import wait
    from distributed.client import FIRST_COMPLETED

    runs_dir = Path(runs_dir)
    runs_dir.mkdir(parents=True, exist_ok=True)
    # What a batch killed while storing one of these runs left (their folders are
    # locked: the sweep's, or each run's by drake-mm run --jobs).
    clean_stale_in(runs_dir, [req.run_id for req in requests])
    start = time.perf_counter()
    batch_start = time.time()  # file times: the records this batch wrote
    rows: dict = {}
    summaries: dict = {}
    todo: list = []
    skipped = 0
    for req in requests:
        run_dir = runs_dir / req.run_id
        if req.invalid is not None:
            rows[req.index] = failed_row(req, "invalid", req.invalid, 0)
            continue
        if resume:
            rec = read_record(run_dir)
            if rec is not None and rec.get("key") == req.key and not (
                    retry_failed and rec["row"]["status"] in FAILED):
                rows[req.index] = {**rec["row"], **base_row(req)}
                with contextlib.suppress(OSError, ValueError):
                    summaries[req.run_id] = json.loads((run_dir / "summary.json").read_text())
                skipped += 1
                continue
        if not req.resolved:   # a worker checks nothing: resolved here, refused as invalid
            try:
                req = _resolved_request(req)
            except ValueError as err:
                rows[req.index] = failed_row(req, "invalid", str(err), 0)
                continue
        todo.append(req)
    prog = Progress(len(todo), bar=progress)
    say = log or prog.write
    if skipped:
        say(f"{skipped} run(s) already finished in {runs_dir} (not run again)")
    interrupted = None
    cluster = None
    if todo:
        try:
            with connect(workers, scheduler, log=say) as (client, cluster):
                say(f"{len(todo)} run(s) on {cluster.workers} worker(s) "
                    f"({cluster.threads} thread(s)) at {cluster.address}"
                    + (" (embedded)" if cluster.embedded else ""))
                interrupted = _submit_all(client, todo, runs_dir, rows, summaries, prog,
                                          runner, figures, html, resume, on_row, wait,
                                          FIRST_COMPLETED)
        except (KeyboardInterrupt, SweepInterrupted) as err:  # while connecting/closing
            interrupted = interrupted or interrupt_reason(err)
    prog.close()
    for req in requests:
        if req.index in rows:
            continue
        # A stop between storing a run's record and noting its row: the record on disk,
        # written by this batch, is the run's result.
        rec = read_record(runs_dir / req.run_id) if resume else None
        if rec is not None and rec.get("key") == req.key and \
                (runs_dir / req.run_id / RECORD).stat().st_mtime >= batch_start:
            rows[req.index] = {**rec["row"], **base_row(req)}
            with contextlib.suppress(OSError, ValueError):
                summaries[req.run_id] = json.loads(
                    (runs_dir / req.run_id / "summary.json").read_text())
            continue
        rows[req.index] = failed_row(req, "not_run", f"interrupted ({interrupted})"
                                      if interrupted else "not run", 0)
    return BatchResult(rows=[rows[r.index] for r in requests], summaries=summaries,
                       skipped=skipped, interrupted=interrupted,
                       wall_s=round(time.perf_counter() - start, 3), cluster=cluster)


def _submit_all(client, todo, runs_dir, rows, summaries, prog, runner, figures, html,
                resume, on_row, wait, first_completed):
    import uuid

    from distributed import KilledWorker

    pending = deque(todo)
    in_flight: dict = {}
    tag = uuid.uuid4().hex[:8]
    slots = sum(client.nthreads().values())
    try:
        while pending or in_flight:
            while pending and len(in_flight) < max(1, slots):
                req = pending.popleft()
                extra = () if runner is None else (runner,)
                fut = client.submit(execute_isolated, req.scenario_yaml, figures, html,
                                    *extra, resolved=True,   # (all of todo are)
                                    key=f"drake_mm-run-{req.run_id}-{tag}", pure=False)
                in_flight[fut] = req
            try:
                done = wait(list(in_flight), timeout=1.0, return_when=first_completed).done
            except TimeoutError:
                done = ()
            for fut in done:
                req = in_flight.pop(fut)
                deaths = None
                with contextlib.suppress(Exception):
                    deaths = client.run_on_scheduler(scheduler_task_deaths, key=fut.key)
                if fut.status == "finished":
                    result = fut.result()
                    row = row_from_result(req, result, 1 + (deaths or 0))
                    store_run(runs_dir / req.run_id, req, row, result, resume)
                    if result["outcome"] == "ran":
                        summaries[req.run_id] = result["summary"]
                else:
                    err = fut.exception()
                    if isinstance(err, KilledWorker):
                        reason = (f"the worker process running it died "
                                  f"{WORKER_DEATH_RETRIES + 1} times (e.g. a pydrake "
                                  f"abort; last on {err.last_worker.address}): {err}")
                        row = failed_row(req, "worker_lost", reason,
                                          WORKER_DEATH_RETRIES + 1)
                    else:
                        row = failed_row(req, "error", f"{type(err).__name__}: {err}",
                                          1 + (deaths or 0))
                    store_run(runs_dir / req.run_id, req, row, None, resume)
                fut.release()
                rows[req.index] = row
                prog.update(row)
                if on_row is not None:
                    on_row(row)
            if done:
                slots = sum(client.nthreads().values())
    except (KeyboardInterrupt, SweepInterrupted) as err:
        reason = interrupt_reason(err)
        prog.write(f"interrupted ({reason}): {len(in_flight)} run(s) in flight cancelled, "
                   f"{len(pending)} not started; run the same command again to resume")
        with contextlib.suppress(Exception):
            client.cancel(list(in_flight), force=True)
        return reason
    return None


def store_run(run_dir: Path, req: RunRequest, row: dict, result, resume: bool) -> None:
    """Write a finished run's folder: its scenario.yaml, its files, then its record.

    The folder is staged beside ``run_dir`` and put in place of the old run in one
    rename (:class:`~drake_mm.common.atomic.StagedFolder`): an interrupted store leaves
    the old run as it was.

    Parameters
    ----------
    run_dir : Path
        The run's folder, ``RUNS_DIR / RUN_ID``.
    req : :class:`~drake_mm.studies.sweep_spec.RunRequest`
        The run's request (its scenario text and key).
    row : dict
        The run's results.csv row.
    result : dict or None
        What the worker returned (``files``: name -> bytes, ``traceback``), or None
        for a run whose task failed on the cluster (its scenario.yaml and record only).
    resume : bool
        Write the record (``results.RECORD``: the key, the row and any traceback, as
        standard JSON) that lets a later batch skip this run.
    """
    from drake_mm.pipeline.run import is_run_output

    stage = StagedFolder(run_dir, owned=lambda name: name == RECORD
                         or is_run_output(name, req.run_id))
    try:
        write_text(stage.path / "scenario.yaml", req.scenario_yaml)
        if result is not None:
            for name, data in result.get("files", {}).items():
                path = stage.path / name
                path.parent.mkdir(parents=True, exist_ok=True)
                write_bytes(path, data)
        if resume:
            record = {"key": req.key, "row": row}
            if result is not None and result.get("traceback"):
                record["traceback"] = result["traceback"]
            write_json(stage.path / RECORD, record)
        stage.commit()
    finally:
        stage.abandon()  # nothing once committed
