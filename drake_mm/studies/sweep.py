"""Sweeps: many runs of one study on Dask ``distributed``, on one machine or a cluster.

``drake-mm sweep SWEEP.yaml --out DIR [--workers N] [--scheduler ADDRESS]`` expands
the sweep file (:mod:`drake_mm.studies.sweep_spec`) into runs and runs them on Dask:

- without ``--scheduler``: an embedded ``LocalCluster`` on this machine, one
  single-threaded worker process per core (N = ``--workers``, default the core
  count): a simulation holds the GIL, so processes, not threads, run side by side;
- with ``--scheduler tcp://HOST:PORT``: an existing cluster started with Dask's own
  ``dask scheduler`` and ``dask worker ... --nthreads 1`` commands.  The code path is
  the same; the workers need this package installed (the same version: checked).

Each run is sent as its scenario's YAML text (pydrake systems are not picklable).
The worker runs it in a process of its own (:func:`execute_isolated`), forked from a
fork server that has imported pydrake and read the model once
(:mod:`drake_mm.studies.run_process`): pydrake keeps every diagram built in a process
alive, and that memory goes with the run's process, so the worker stays flat.  The run
(:func:`drake_mm.pipeline.run.run_scenario`, in a temporary folder) sends its files
back and this process writes them to ``DIR/runs/RUN_ID/`` (so the workers need no
shared file system).  At most as many runs are in flight as the cluster has threads,
so that a worker holds only the run it is running.

Nothing is lost: a run that raises is recorded with the exception ("error"); one that
diverges or is stopped by a guard with its ``stopped_because`` ("stopped"); one that
kills its own process (a pydrake abort) is tried once more, then recorded with the
signal ("crashed"); a run whose worker process dies (killed, its machine lost) is
retried once on another worker (Dask's ``allowed-failures`` = 1, set on the
scheduler), then recorded ("worker_lost"); a scenario the validation refuses is
recorded ("invalid") and never sent.  Each finished run writes ``result.json`` in its
folder with the hash of its scenario: running the same command again skips the runs
already finished, so a sweep interrupted by Ctrl-C, SIGTERM or SIGHUP resumes where
it stopped.

A sweep holds the lock of ``DIR`` (``.DIR.lock`` beside it): a second sweep into it is
refused at once, or waits with ``--wait``; each run's folder is stored staged and put in
place of the old one in one rename (:mod:`drake_mm.common.atomic`), so a sweep killed
while storing a run leaves that run's old folder whole.

Outputs in ``DIR``: ``runs/RUN_ID/`` (``scenario.yaml``: ``drake-mm run
DIR/runs/RUN_ID/scenario.yaml`` re-runs that run; the run's ``summary.json``,
``log.npz``...; ``result.json``), ``results.csv`` (one row per run), ``summary.json``
and the figures ``sweep_*.png`` (:mod:`drake_mm.studies.sweep_figures`).

Exit status of the command: 0 every run complete, 1 some run stopped early or failed,
or the sweep was interrupted (run it again to resume), 2 bad input (nothing was run).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections import deque
from pathlib import Path

from drake_mm.common.atomic import (
    FolderBusy,
    StagedFolder,
    clean_stale_in,
    describe_holder,
    folder_lock,
    write_bytes,
    write_json,
    write_text,
)
from drake_mm.studies.sweep_options import default_workers
from drake_mm.studies.sweep_spec import (
    RunRequest,
    SweepError,
    expand_sweep,
    load_sweep,
    scenario_key,
)

__all__ = [
    "RECORD",
    "RUNS_DIR",
    "STATUSES",
    "BatchResult",
    "SweepInterrupted",
    "execute_isolated",
    "execute_run",
    "format_table",
    "main",
    "main_from_args",
    "read_csv",
    "requests_from_scenarios",
    "run_batch",
    "run_metrics",
    "run_scenarios",
    "run_sweep",
    "run_table",
    "write_csv",
]

#: Sub-folder of a sweep's output holding one folder per run.
RUNS_DIR = "runs"
#: Per-run record of a finished run (its key, status and results.csv row).
RECORD = "result.json"
#: The sweep a folder belongs to (its file and the hash of its runs), written when the
#: sweep starts: a different sweep into the folder is refused (``--force``: the old
#: files are moved aside first), so the runs of two sweeps never mix.
BINDING = "sweep.json"
#: Status of a run in results.csv: ran to the end; stopped early (a guard, a
#: divergence); raised an exception; its process died on both tries (e.g. a pydrake
#: abort); refused by the validation; the Dask worker running it died on both tries.
STATUSES = ("complete", "stopped", "blocked", "error", "crashed", "invalid",
            "worker_lost")
FAILED = ("error", "crashed", "invalid", "worker_lost")
#: Times a run is retried after its worker died (Dask's allowed-failures), and after
#: its own process died.
WORKER_DEATH_RETRIES = 1


class SweepInterrupted(BaseException):
    """SIGTERM / SIGHUP while a sweep runs (Ctrl-C is KeyboardInterrupt)."""


# ----------------------------------------------------------------------------
# on the worker
# ----------------------------------------------------------------------------
def run_metrics(log: dict, scenario) -> dict:
    """Metrics a sweep adds to the run's summary metrics, from its log.

    Keys
    ----
    true_rms_error_m, true_rms_error_second_half_m : RMS of |h_d - h| (the true
        end-effector error, h from the plant) over the run and its second half.
    rms_v_tilde_second_half : RMS of |v_c - v| of the platform over the second half.
    """
    import numpy as np

    t = np.asarray(log["t"])
    if len(t) < 2:
        return {}
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    e = np.linalg.norm(log["h_d"] - log["h"], axis=1)
    v_tilde = np.linalg.norm(log["v_c"][:, :2] - log["v"][:, :2], axis=1)

    def rms(x):
        return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")

    return {"true_rms_error_m": rms(e), "true_rms_error_second_half_m": rms(e[half]),
            "rms_v_tilde_second_half": rms(v_tilde[half])}


def _worker_identity() -> tuple[str, int]:
    try:
        from distributed import get_worker

        address = get_worker().address
    except (ImportError, ValueError):  # called outside a worker (tests, benchmarks)
        address = "local"
    return address, os.getpid()


def _rss_mb() -> float:
    import psutil

    return round(psutil.Process().memory_info().rss / 1e6, 1)


def execute_run(scenario_yaml: str, figures: bool = False, html: bool = False) -> dict:
    """Run one scenario given as YAML text in this process; what goes back.

    Builds the scenario, runs it with :func:`drake_mm.pipeline.run.run_scenario` in
    a temporary folder and returns its files.  Never raises for a run that fails:
    the exception is returned.

    Returns
    -------
    dict with ``outcome`` ("ran" or "error"), ``summary`` (the run's summary),
    ``run_metrics`` (:func:`run_metrics`), ``files`` (name -> bytes of the run's
    folder), ``reason`` and ``traceback`` (errors), ``run_wall_s`` (the whole call),
    ``run_pid`` and ``run_rss_mb`` (resident memory of this process after the run).
    """
    start = time.perf_counter()
    out = {"run_pid": os.getpid()}
    try:
        import numpy as np
        from pydrake.common.yaml import yaml_load_typed

        from drake_mm.pipeline.run import run_scenario
        from drake_mm.schema import Scenario

        scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml, defaults=Scenario())
        with tempfile.TemporaryDirectory(prefix="drake_mm_run_") as tmp:
            summary = run_scenario(scenario, tmp, figures=figures, html=html,
                                   progress=False)
            run_dir = Path(tmp) / scenario.name
            with np.load(run_dir / "log.npz") as data:
                extra = run_metrics(dict(data), scenario)
            files = {str(p.relative_to(run_dir)): p.read_bytes()
                     for p in sorted(run_dir.rglob("*")) if p.is_file()}
        out.update(outcome="ran", summary=summary, run_metrics=extra, files=files)
    except Exception as err:  # noqa: BLE001 - any failure of the run is its result
        out.update(outcome="error", reason=f"{type(err).__name__}: {err}",
                   traceback=traceback.format_exc())
    out["run_wall_s"] = round(time.perf_counter() - start, 3)
    out["run_rss_mb"] = _rss_mb()
    return out


_CONTEXT = None


def _run_context():
    """The multiprocessing context the runs are forked from: a fork server that
    preloads :mod:`drake_mm.studies.run_process` (spawn where there is no fork
    server)."""
    global _CONTEXT
    if _CONTEXT is None:
        import multiprocessing

        if "forkserver" in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(["drake_mm.studies.run_process"])
        else:  # pragma: no cover - not on Linux / macOS
            ctx = multiprocessing.get_context("spawn")
        _CONTEXT = ctx
    return _CONTEXT


def _allow_children() -> None:
    """Dask starts worker processes as daemonic (``distributed.worker.daemon``), which
    multiprocessing forbids to have children.  The run processes are cleaned up by
    us (they die with the fork server, which dies with this worker): lift the flag."""
    import multiprocessing

    proc = multiprocessing.current_process()
    if proc.daemon:
        proc.daemon = False


def _die_with_parent() -> None:
    """Linux: this process gets SIGKILL when its parent (the fork server) dies."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the server died before prctl: do not run orphaned
            os._exit(1)
    except (OSError, AttributeError):  # pragma: no cover - no prctl: the run still runs
        pass


def _run_process_main(conn, runner, args) -> None:
    """Body of a run's own process: ``conn.send(runner(*args))``.

    SIGINT is ignored, as by the worker (:class:`IgnoreInterrupts`): a terminal's
    Ctrl-C reaches the whole process group, and the sweep's own process handles it.
    A worker gone before the answer (stopped by the sweep, killed) is nobody left to
    tell: the process ends without a word."""
    with contextlib.suppress(ValueError, OSError):  # not the main thread: as it is
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    try:
        result = runner(*args)
    except BaseException as err:  # noqa: BLE001 - reported to the worker, not lost
        result = {"outcome": "error", "reason": f"{type(err).__name__}: {err}",
                  "traceback": traceback.format_exc()}
    try:
        conn.send(result)
        conn.close()
    except (OSError, EOFError):  # BrokenPipeError: the worker went meanwhile
        os._exit(1)


def _in_own_process(runner, args):
    """``runner(*args)`` in a process forked for it: (result, None), or (None, why
    the process died)."""
    ctx = _run_context()
    _allow_children()
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_run_process_main, args=(send, runner, args), daemon=True,
                       name="drake_mm-run")
    proc.start()
    send.close()
    result = None
    try:
        result = recv.recv()
    except EOFError:  # the process died without an answer
        pass
    finally:
        recv.close()
        proc.join()
    if result is not None:
        return result, None
    code = proc.exitcode
    if code is not None and code < 0:
        why = f"killed by signal {signal.Signals(-code).name}"
    else:
        why = f"exit code {code}"
    return None, why


def execute_isolated(scenario_yaml: str, figures: bool = False, html: bool = False,
                     runner=None) -> dict:
    """The task a Dask worker runs for each run: ``runner`` (default
    :func:`execute_run`) in a process of its own, tried again once if that process
    dies (a pydrake abort), then reported as "crashed" with why it died.

    The run's process is forked from a fork server that preloaded
    :mod:`drake_mm.studies.run_process`: the run starts from a clean process with
    pydrake imported and the model read, and what it leaves in memory goes with it.

    Returns
    -------
    The runner's result (see :func:`execute_run`), with ``worker``, ``worker_pid``
    (the Dask worker's process), ``run_pid``, ``worker_rss_mb`` (the worker's
    resident memory after the run), ``tries`` (1 or 2) and ``wall_s`` of the task.
    """
    start = time.perf_counter()
    worker, pid = _worker_identity()
    runner = runner or execute_run
    deaths = []
    result = None
    for _ in range(1 + WORKER_DEATH_RETRIES):
        result, why = _in_own_process(runner, (scenario_yaml, figures, html))
        if result is not None:
            break
        deaths.append(why)
    if result is None:
        result = {"outcome": "crashed",
                  "reason": f"the run's process died on {len(deaths)} tries ("
                            + "; ".join(deaths) + "), e.g. a pydrake abort"}
    result.update(worker=worker, worker_pid=pid, worker_rss_mb=_rss_mb(),
                  tries=len(deaths) + (result["outcome"] != "crashed"),
                  wall_s=round(time.perf_counter() - start, 3))
    return result


def _noop() -> None:
    pass


def _worker_versions() -> dict:
    """Run on each worker at connection: the versions it runs; starts its fork server
    (which preloads pydrake and the model) so that the first run does not wait."""
    import multiprocessing.forkserver

    import drake_mm.pipeline.run as run_module

    ctx = _run_context()
    if ctx.get_start_method() == "forkserver":
        multiprocessing.forkserver.ensure_running()
    _allow_children()
    probe = ctx.Process(target=_noop, daemon=True)  # returns once the preload is done
    probe.start()
    probe.join()
    info = run_module.versions()
    info["pid"] = os.getpid()
    return info


try:  # the plugin is a Dask class; the module imports without Dask (e.g. tests of rows)
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPluginBase
except ImportError:  # pragma: no cover - distributed is a dependency
    _WorkerPluginBase = object


class IgnoreInterrupts(_WorkerPluginBase):
    """Worker plugin of the embedded cluster: its worker processes ignore SIGINT.

    A Ctrl-C in the terminal reaches the whole process group; the sweep's own
    process handles it (cancels, records, shuts the cluster down) while the workers
    carry on until they are closed.  Registered again on every restarted worker.
    """

    idempotent = True
    name = "drake_mm_ignore_sigint"

    def setup(self, worker):
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def _scheduler_allowed_failures(dask_scheduler, value=None):
    old = dask_scheduler.allowed_failures
    if value is not None:
        dask_scheduler.allowed_failures = value
    return old


def _scheduler_task_deaths(dask_scheduler, key):
    ts = dask_scheduler.tasks.get(key)
    return None if ts is None else ts.suspicious


# ----------------------------------------------------------------------------
# the cluster
# ----------------------------------------------------------------------------
@dataclasses.dataclass
class ClusterInfo:
    """Where a batch ran: scheduler address, embedded or not, workers and threads."""

    address: str
    embedded: bool
    workers: int
    threads: int
    start_s: float


#: s a scheduler given by ``--scheduler`` has to answer (ours).
SCHEDULER_TIMEOUT = 20.0
#: s for a first worker to join the scheduler (ours).
WORKERS_TIMEOUT = 60.0


def probe_scheduler(address: str, timeout: float | None = None) -> dict:
    """The identity of the Dask scheduler at ``address``, asked with a deadline: a port
    that accepts but never answers, or nothing there, is a :class:`SweepError` after
    ``timeout`` s (default :data:`SCHEDULER_TIMEOUT`; Dask's own client would wait on
    such a port for ever)."""
    import asyncio

    timeout = SCHEDULER_TIMEOUT if timeout is None else timeout

    from distributed.core import rpc

    async def ask():
        remote = rpc(address)
        try:
            return await remote.identity()
        finally:
            await remote.close_rpc()

    try:
        identity = asyncio.run(asyncio.wait_for(ask(), timeout))
    except (OSError, TimeoutError, asyncio.TimeoutError, ValueError, TypeError) as err:
        why = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
        raise SweepError(f"--scheduler {address}: no Dask scheduler answered there within "
                         f"{timeout:g} s ({why})") from err
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        kind = identity.get("type") if isinstance(identity, dict) else repr(identity)
        raise SweepError(f"--scheduler {address}: answered, but is not a Dask scheduler "
                         f"({kind})")
    return identity


def _start_resource_tracker_ignoring_hangup() -> None:
    """Start multiprocessing's resource tracker (shared by the embedded cluster's
    processes) with SIGHUP ignored, as it ignores SIGINT and SIGTERM itself.

    A terminal's hang-up reaches the whole process group; a tracker killed by it is
    started again by the next process that needs one, which then prints a KeyError
    traceback for every semaphore registered with the old one.  An ignored signal
    stays ignored in the child, so the tracker started here outlives the hang-up and
    the sweep ends with its one line.  Nothing is done off the main thread or where
    a tracker already runs.
    """
    from multiprocessing import resource_tracker

    if not hasattr(signal, "SIGHUP") or \
            threading.current_thread() is not threading.main_thread():
        return
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        resource_tracker.ensure_running()
    finally:
        signal.signal(signal.SIGHUP, previous)


@contextlib.contextmanager
def connect(workers=None, scheduler=None, *, log=print):
    """A Dask client: to ``scheduler`` if given, else to an embedded LocalCluster of
    ``workers`` single-threaded worker processes (default: the core count).

    Yields ``(client, ClusterInfo)``.  Raises :class:`SweepError` when the scheduler
    cannot be reached, has no worker, or its workers run other versions.
    """
    import dask
    from distributed import Client, LocalCluster

    start = time.perf_counter()
    cluster = None
    config = {"distributed.scheduler.allowed-failures": WORKER_DEATH_RETRIES,
              "distributed.scheduler.worker-saturation": 1.0,
              "distributed.worker.daemon": False,   # the workers fork the runs' processes
              # a run at a time per worker: nothing to steal, nothing to profile
              "distributed.scheduler.work-stealing": False,
              "distributed.worker.profile.enabled": False}
    if scheduler is None:
        n = workers or default_workers()
        import logging

        _start_resource_tracker_ignoring_hangup()
        with dask.config.set(config):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", host="127.0.0.1",
                                   silence_logs=logging.CRITICAL)
        client = Client(cluster)
        client.register_plugin(IgnoreInterrupts())
    else:
        probe_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            raise SweepError(f"--scheduler {scheduler}: cannot reach a Dask scheduler "
                             f"there ({err})") from err
    try:
        try:
            client.wait_for_workers(1, timeout=WORKERS_TIMEOUT)
        except TimeoutError as err:
            raise SweepError(f"scheduler {client.scheduler.address}: no worker joined "
                             f"in {WORKERS_TIMEOUT:g} s (start some with `dask worker "
                             "ADDRESS --nthreads 1`)") from err
        if scheduler is not None:
            old = client.run_on_scheduler(_scheduler_allowed_failures,
                                         value=WORKER_DEATH_RETRIES)
            if old != WORKER_DEATH_RETRIES:
                log(f"scheduler {scheduler}: allowed-failures {old} -> "
                    f"{WORKER_DEATH_RETRIES} (a run whose worker dies is retried once)")
        _check_workers(client, log)
        threads = client.nthreads()
        info = ClusterInfo(address=client.scheduler.address, embedded=cluster is not None,
                           workers=len(threads), threads=sum(threads.values()),
                           start_s=round(time.perf_counter() - start, 3))
        yield client, info
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=20)


def _check_workers(client, log) -> None:
    from drake_mm.pipeline.run import versions

    mine = versions()
    theirs = client.run(_worker_versions)
    wrong = {addr: v for addr, v in theirs.items()
             if (v.get("drake_mm"), v.get("drake")) != (mine["drake_mm"], mine["drake"])}
    if wrong:
        raise SweepError(
            "workers run other versions than this process (drake_mm "
            f"{mine['drake_mm']}, drake {mine['drake']}): " + ", ".join(
                f"{a}: drake_mm {v.get('drake_mm')}, drake {v.get('drake')}"
                for a, v in wrong.items()))
    multi = {a: n for a, n in client.nthreads().items() if n > 1}
    if multi:
        log("note: workers with more than one thread (" + ", ".join(
            f"{a}: {n}" for a, n in multi.items()) + "): a simulation holds the GIL, "
            "start one worker per core with --nthreads 1")


# ----------------------------------------------------------------------------
# rows, records, files
# ----------------------------------------------------------------------------
def _flatten_metrics(metrics: dict) -> dict:
    out = {}
    for name, value in metrics.items():
        if isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                out[f"{name}[{i}]"] = v
        elif isinstance(value, (int, float, bool)) or value is None:
            out[name] = value
        else:
            out[name] = str(value)
    return out


def _base_row(req: RunRequest) -> dict:
    return {"index": req.index, "run_id": req.run_id, **req.values}


def _row_from_result(req: RunRequest, result: dict, attempts: int) -> dict:
    row = _base_row(req)
    if result["outcome"] == "ran":
        s = result["summary"]
        status = ("complete" if s["complete"] else
                  "blocked" if s.get("blocked") else "stopped")
        row.update(status=status, complete=bool(s["complete"]),
                   stopped_because=s["stopped_because"] or "")
    else:
        row.update(status="error", complete=False, stopped_because=result["reason"])
    if result["outcome"] == "crashed":
        row.update(status="crashed")
    row.update(attempts=attempts, worker=result["worker"], worker_pid=result["worker_pid"],
               worker_rss_mb=result["worker_rss_mb"], run_rss_mb=result.get("run_rss_mb"),
               tries=result["tries"], wall_s=result["wall_s"])
    if result["outcome"] == "ran":
        s = result["summary"]
        row.update(simulated_s=s["simulated_s"], sim_wall_s=s["wall_s"],
                   real_time_factor=s["real_time_factor"])
        row.update(_flatten_metrics(s["metrics"]))
        row.update(result["run_metrics"])
        # Contacts with obstacles and commands beyond the limits (summary.json has the
        # details: drake_mm.pipeline.collisions, drake_mm.pipeline.limit_events).
        row["collisions"] = len(s.get("collisions") or [])
        # Stopped by the safety layer (drake_mm.control.systems.safety_layer): when.
        row["blocked_t"] = (s.get("blocked") or {}).get("t")
        for name in ("v_ref", "v_c"):
            row[f"{name}_limit_events"] = (s.get(f"{name}_limit_events") or {}).get("count")
    row["key"] = req.key
    return row


def _failed_row(req: RunRequest, status: str, reason: str, attempts: int) -> dict:
    return {**_base_row(req), "status": status, "complete": False,
            "stopped_because": reason, "attempts": attempts, "key": req.key}


def _read_record(run_dir: Path):
    try:
        return json.loads((run_dir / RECORD).read_text())
    except (OSError, ValueError):
        return None


# ----------------------------------------------------------------------------
# progress
# ----------------------------------------------------------------------------
def _fmt_duration(seconds) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "?"
    seconds = round(seconds)
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


#: Seconds of a sweep's expansion before its progress is shown, and between lines.
EXPANSION_QUIET_S, EXPANSION_EVERY_S = 5.0, 10.0


class ExpansionProgress:
    """The expansion of a large sweep on stderr: nothing for the first
    :data:`EXPANSION_QUIET_S` seconds, then a line every :data:`EXPANSION_EVERY_S`
    (``PROG: expanding and checking the runs: K of N, T s, about R left``) and one
    when it is done, so that a sweep of many runs is never silent for minutes.

    Parameters
    ----------
    prog : the command's name at the start of each line.
    stream : where the lines go (default stderr).
    clock : the time source (seconds).
    """

    def __init__(self, prog: str = "drake-mm sweep", stream=None, clock=time.monotonic):
        self._prog, self._stream, self._clock = prog, stream, clock
        self._start = clock()
        self._next = self._start + EXPANSION_QUIET_S
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        now = self._clock()
        if done < total and now < self._next:
            return
        if done >= total and not self.shown:
            return
        self._next = now + EXPANSION_EVERY_S
        self.shown = True
        elapsed = now - self._start
        left = elapsed / done * (total - done) if done else math.inf
        tail = "done" if done >= total else f"about {_fmt_duration(left)} left"
        print(f"{self._prog}: expanding and checking the runs: {done} of {total}, "
              f"{_fmt_duration(elapsed)}, {tail}",
              file=self._stream if self._stream is not None else sys.stderr, flush=True)


class Progress:
    """Runs done / failed / ETA: a tqdm bar on a terminal, else one plain line per run.

    Parameters
    ----------
    total : runs to run in this call.
    bar : True (a bar), False (plain lines), None (a bar when ``stream`` is a
        terminal) or "off" (nothing per run; messages still written).
    stream : where to write (default stderr).
    """

    def __init__(self, total: int, *, bar=None, stream=None, label="runs"):
        self.stream = stream if stream is not None else sys.stderr
        self.total, self.done, self.failed = total, 0, 0
        self.start = time.perf_counter()
        self._bar = None
        self.quiet = bar == "off"
        if self.quiet:
            bar = False
        if bar is None:
            bar = bool(getattr(self.stream, "isatty", lambda: False)())
        if bar and total:
            from tqdm import tqdm

            self._bar = tqdm(total=total, file=self.stream, unit="run", desc=label,
                             dynamic_ncols=True)

    def eta(self):
        if not self.done:
            return None
        return (time.perf_counter() - self.start) / self.done * (self.total - self.done)

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row["status"] in FAILED
        if self._bar is not None:
            self._bar.set_postfix_str(f"failed {self.failed}", refresh=False)
            self._bar.update(1)
            return
        if self.quiet:
            return
        status = row["status"]
        if status != "complete":
            status += f": {row.get('stopped_because', '')}"
        wall = f", {row['wall_s']:.1f} s" if row.get("wall_s") is not None else ""
        retry = "".join(f", {label} {row[k]}x" for k, label in
                        (("attempts", "on workers"), ("tries", "tried"))
                        if (row.get(k) or 1) > 1)
        print(f"[{self.done}/{self.total}] {row['run_id']} {status}{wall}{retry} | done "
              f"{self.done}, failed {self.failed}, ETA {_fmt_duration(self.eta())}",
              file=self.stream, flush=True)

    def write(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


# ----------------------------------------------------------------------------
# running a batch of runs
# ----------------------------------------------------------------------------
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
    cluster : the :class:`ClusterInfo` (None if nothing was submitted).
    """

    rows: list
    summaries: dict
    skipped: int
    interrupted: str | None
    wall_s: float
    cluster: ClusterInfo | None


def requests_from_scenarios(scenarios) -> list[RunRequest]:
    """Requests for given scenarios (e.g. ``drake-mm run --jobs``): each run keeps the
    scenario's name as its id and folder."""
    from drake_mm.pipeline.scenario import dump_scenario

    names = [sc.name for sc in scenarios]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(f"two runs named {dup}: each run writes OUT/NAME/, give the "
                         "scenarios different names")
    out = []
    for i, sc in enumerate(scenarios):
        text = dump_scenario(sc)
        out.append(RunRequest(index=i, run_id=sc.name, scenario=sc, scenario_yaml=text,
                              key=scenario_key(text), values={}))
    return out


def run_batch(requests, runs_dir, *, workers=None, scheduler=None, figures=False,
              html=False, resume=True, retry_failed=False, progress=None, log=None,
              runner=None, on_row=None) -> BatchResult:
    """Run requests on Dask and write each run to ``runs_dir / run_id``.

    Parameters
    ----------
    requests : :class:`~drake_mm.studies.sweep_spec.RunRequest` list.
    runs_dir : folder of the run folders.
    workers, scheduler : see :func:`connect`.
    figures, html : passed to ``run_scenario`` on the worker.
    resume : skip the runs whose folder holds a record (``result.json``) with the
        same key; write a record for each finished run.  False: run everything, write
        no record (``drake-mm run --jobs``).
    retry_failed : with ``resume``, run again the recorded runs that failed
        ("error", "crashed", "worker_lost").
    progress : see :class:`Progress` (None: a bar on a terminal, plain lines
        otherwise; "off": no line per run).
    log : function for messages (default: the progress stream).
    runner : the function each run's own process calls (default
        :func:`execute_run`; same signature and result), by
        :func:`execute_isolated` on the worker.
    on_row : called with each finished row (e.g. to write results as they come).

    Returns
    -------
    :class:`BatchResult`.  Ctrl-C (KeyboardInterrupt) and :class:`SweepInterrupted`
    stop the batch: the runs in flight are cancelled, what finished is kept, and
    ``interrupted`` says why.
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
            rows[req.index] = _failed_row(req, "invalid", req.invalid, 0)
            continue
        if resume:
            rec = _read_record(run_dir)
            if rec is not None and rec.get("key") == req.key and not (
                    retry_failed and rec["row"]["status"] in FAILED):
                rows[req.index] = {**rec["row"], **_base_row(req)}
                with contextlib.suppress(OSError, ValueError):
                    summaries[req.run_id] = json.loads((run_dir / "summary.json").read_text())
                skipped += 1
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
            interrupted = interrupted or _interrupt_reason(err)
    prog.close()
    for req in requests:
        if req.index in rows:
            continue
        # A stop between storing a run's record and noting its row: the record on disk,
        # written by this batch, is the run's result.
        rec = _read_record(runs_dir / req.run_id) if resume else None
        if rec is not None and rec.get("key") == req.key and \
                (runs_dir / req.run_id / RECORD).stat().st_mtime >= batch_start:
            rows[req.index] = {**rec["row"], **_base_row(req)}
            with contextlib.suppress(OSError, ValueError):
                summaries[req.run_id] = json.loads(
                    (runs_dir / req.run_id / "summary.json").read_text())
            continue
        rows[req.index] = _failed_row(req, "not_run", f"interrupted ({interrupted})"
                                      if interrupted else "not run", 0)
    return BatchResult(rows=[rows[r.index] for r in requests], summaries=summaries,
                       skipped=skipped, interrupted=interrupted,
                       wall_s=round(time.perf_counter() - start, 3), cluster=cluster)


def _interrupt_reason(err) -> str:
    return "Ctrl-C" if isinstance(err, KeyboardInterrupt) else (str(err) or "signal")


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
                                    *extra, key=f"drake_mm-run-{req.run_id}-{tag}",
                                    pure=False)
                in_flight[fut] = req
            try:
                done = wait(list(in_flight), timeout=1.0, return_when=first_completed).done
            except TimeoutError:
                done = ()
            for fut in done:
                req = in_flight.pop(fut)
                deaths = None
                with contextlib.suppress(Exception):
                    deaths = client.run_on_scheduler(_scheduler_task_deaths, key=fut.key)
                if fut.status == "finished":
                    result = fut.result()
                    row = _row_from_result(req, result, 1 + (deaths or 0))
                    _store(runs_dir / req.run_id, req, row, result, resume)
                    if result["outcome"] == "ran":
                        summaries[req.run_id] = result["summary"]
                else:
                    err = fut.exception()
                    if isinstance(err, KilledWorker):
                        reason = (f"the worker process running it died "
                                  f"{WORKER_DEATH_RETRIES + 1} times (e.g. a pydrake "
                                  f"abort; last on {err.last_worker.address}): {err}")
                        row = _failed_row(req, "worker_lost", reason,
                                          WORKER_DEATH_RETRIES + 1)
                    else:
                        row = _failed_row(req, "error", f"{type(err).__name__}: {err}",
                                          1 + (deaths or 0))
                    _store(runs_dir / req.run_id, req, row, None, resume)
                fut.release()
                rows[req.index] = row
                prog.update(row)
                if on_row is not None:
                    on_row(row)
            if done:
                slots = sum(client.nthreads().values())
    except (KeyboardInterrupt, SweepInterrupted) as err:
        reason = _interrupt_reason(err)
        prog.write(f"interrupted ({reason}): {len(in_flight)} run(s) in flight cancelled, "
                   f"{len(pending)} not started; run the same command again to resume")
        with contextlib.suppress(Exception):
            client.cancel(list(in_flight), force=True)
        return reason
    return None


def _store(run_dir: Path, req: RunRequest, row: dict, result, resume: bool) -> None:
    """Write a finished run's folder: its scenario.yaml, its files (from the worker),
    then its record; staged beside the folder and put in place of the old run in one
    rename (:class:`~drake_mm.common.atomic.StagedFolder`): an interrupted store
    leaves the old run as it was."""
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


# ----------------------------------------------------------------------------
# results: csv, summary, table
# ----------------------------------------------------------------------------
_FIRST = ["index", "run_id"]
_STATUS = ["status", "complete", "stopped_because", "attempts", "tries", "worker",
           "worker_pid", "worker_rss_mb", "run_rss_mb", "wall_s", "simulated_s",
           "sim_wall_s", "real_time_factor"]


def csv_columns(rows, value_fields) -> list[str]:
    """Column order: index, run_id, the varied values, the status columns, the metrics
    (in the order first met), key."""
    cols = _FIRST + list(value_fields) + _STATUS
    for row in rows:
        for k in row:
            if k not in cols and k != "key":
                cols.append(k)
    return cols + ["key"]


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(path, rows, value_fields) -> None:
    """``results.csv``: one row per run (lists as JSON, missing values empty)."""
    cols = csv_columns(rows, value_fields)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in cols])
    write_text(Path(path), buf.getvalue())


def read_csv(path) -> list[dict]:
    """Rows of a results.csv, numbers as floats/ints, JSON lists decoded, '' as None."""
    def parse(text):
        if text == "":
            return None
        if text in ("True", "False"):
            return text == "True"
        if text[:1] in "[{":
            with contextlib.suppress(ValueError):
                return json.loads(text)
        for conv in (int, float):
            with contextlib.suppress(ValueError):
                return conv(text)
        return text

    with open(path, newline="") as f:
        return [{k: parse(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _value_text(v) -> str:
    from drake_mm.studies.sweep_figures import value_text

    return value_text(v, 4)


def _groups(rows, fields):
    groups: dict = {}
    for row in rows:
        key = tuple(json.dumps(row.get(f), sort_keys=True) for f in fields)
        groups.setdefault(key, []).append(row)
    return groups


def _median(values):
    vals = sorted(v for v in values if isinstance(v, (int, float)) and math.isfinite(v))
    if not vals:
        return None
    n = len(vals)
    return vals[n // 2] if n % 2 else 0.5 * (vals[n // 2 - 1] + vals[n // 2])


def format_table(rows, group_fields, metrics, *, max_rows=40, extra=(),
                 among=("complete",)) -> str:
    """The one-screen table: one line per combination of ``group_fields`` (the
    samples of it aggregated): runs, complete, failed, the median of each metric over
    its runs of status in ``among`` (and of the ``extra`` columns over all its runs);
    at most ``max_rows`` lines."""
    from drake_mm.studies.sweep_figures import metric_label

    groups = _groups(rows, group_fields)
    single = all(len(m) == 1 for m in groups.values())   # one run a line: its status
    heads = [f if f != "run_id" else "run" for f in group_fields]
    heads += ["status"] if single else ["runs", "ok", "failed"]
    heads += [metric_label(m) for m in metrics] + [metric_label(m) for m in extra]
    lines = []
    for members in groups.values():
        first = members[0]
        ok = [r for r in members if r["status"] == "complete"]
        measured = [r for r in members if r["status"] in among]
        failed = sum(r["status"] in FAILED for r in members)
        cells = [_value_text(first.get(f)) for f in group_fields]
        cells += [first["status"]] if single else [str(len(members)), str(len(ok)),
                                                    str(failed)]
        for m in metrics:
            med = _median([r.get(m) for r in measured])
            cells.append("–" if med is None else _metric_text(m, med))
        for m in extra:
            med = _median([r.get(m) for r in members])
            cells.append("–" if med is None else _metric_text(m, med))
        lines.append(cells)
    more = len(lines) - max_rows
    lines = lines[:max_rows]
    widths = [max(len(h), *(len(c[i]) for c in lines)) if lines else len(h)
              for i, h in enumerate(heads)]
    text = ["  ".join(h.ljust(w) for h, w in zip(heads, widths))]
    text += ["  ".join(c.ljust(w) for c, w in zip(cells, widths)) for cells in lines]
    if more > 0:
        text.append(f"... {more} more line(s) in results.csv")
    return "\n".join(text)


def _metric_text(metric: str, value: float) -> str:
    from drake_mm.studies.sweep_figures import metric_scale

    scale, _ = metric_scale(metric)
    return f"{value * scale:.3g}"


def field_statistics(rows, fields, metrics) -> dict:
    """Per varied field and value: runs, complete, success rate, medians of metrics."""
    out = {}
    for f in fields:
        per = {}
        for members in _groups(rows, [f]).values():
            ok = [r for r in members if r["status"] == "complete"]
            per[_value_text(members[0].get(f))] = {
                "runs": len(members), "complete": len(ok),
                "success_rate": round(len(ok) / len(members), 4),
                "median": {m: _median([r.get(m) for r in ok]) for m in metrics}}
        out[f] = per
    return out


# ----------------------------------------------------------------------------
# a sweep
# ----------------------------------------------------------------------------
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
    workers, scheduler : see :func:`connect`.
    figures : per-run figures (off by default).
    duration : override every run's duration (s).
    retry_failed : run again the runs recorded as failed.
    progress : see :class:`Progress`.
    make_plots : write the sweep's figures.
    runner : see :func:`run_batch`.
    stream : where the table and messages go (default stdout).
    wait : if another process holds the folder's lock, wait for it (default: refuse).
    force : a folder holding another sweep's files: move them aside (default: refuse,
        :func:`bind_folder`).

    Returns
    -------
    (exit status, the sweep summary dict).  Raises :class:`SweepError` /
    ``FileNotFoundError`` for a bad sweep file (nothing run),
    :class:`~drake_mm.common.atomic.FolderBusy` for a folder in use (nothing run).
    """
    stream = stream if stream is not None else sys.stdout

    def waiting(holder):
        print(f"drake-mm sweep: waiting for {out_dir}: in use by "
              f"{describe_holder(holder)}", file=sys.stderr, flush=True)

    with folder_lock(out_dir, wait=wait, on_wait=waiting):
        for stale in Path(out_dir).glob("*.tmp"):  # a write cut short by a kill
            stale.unlink(missing_ok=True)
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
            rec = _read_record(run_dir)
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


def run_table(rows, *, max_rows=40) -> str:
    """The final table of a multi-run command: one line per run (status, errors,
    peak command, wall time, real-time factor)."""
    metrics = ["final_error_m", "rms_error_second_half_m", "command_peak_ratio"]
    return format_table(rows, ["run_id"], metrics, max_rows=max_rows,
                        extra=("wall_s", "real_time_factor"), among=("complete", "stopped"))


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


@contextlib.contextmanager
def signals_interrupt():
    """SIGTERM and SIGHUP raise :class:`SweepInterrupted` in the main thread while
    inside (Ctrl-C raises KeyboardInterrupt as usual); nothing off the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise SweepInterrupted(signal.Signals(signum).name)

    old = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def check_sweep(sweep_file, *, duration=None, prog: str = "drake-mm sweep",
                stream=None) -> int:
    """``--check``: expand the sweep and validate every run as ``run`` would (the
    scenario checks of the expansion), print the count and each refusal; nothing is
    run or written.  0 when every run is valid, 2 otherwise.  Raises
    :class:`SweepError` / ``FileNotFoundError`` for a bad sweep file."""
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
        print(f"drake-mm sweep: interrupted ({_interrupt_reason(err)}) outside the runs; "
              "run the same command again to resume",
              file=sys.stderr, flush=True)
        return 1
    return status


def main(argv=None) -> int:
    """``python -m drake_mm.studies.sweep SWEEP.yaml --out DIR ...``."""
    import argparse

    from drake_mm.studies.sweep_options import add_sweep_arguments

    parser = argparse.ArgumentParser(prog="drake-mm sweep",
                                     description=__doc__.splitlines()[0])
    add_sweep_arguments(parser)
    return main_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    # Through the package's module (not __main__), so that the workers import the
    # functions they are sent by name.
    from drake_mm.studies.sweep import main as _main  # noqa: PLW0406 - see above

    sys.exit(_main())
