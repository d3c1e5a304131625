"""The Dask cluster a sweep runs on: connecting to it and checking it.

This module holds :func:`connect` (a client to an embedded ``LocalCluster`` of
single-threaded worker processes, or to an existing scheduler given by
``--scheduler``, with the workers' versions checked), :func:`probe_scheduler` (a
scheduler's identity, asked with a deadline), the deadlines
:data:`SCHEDULER_TIMEOUT` and :data:`WORKERS_TIMEOUT`, :class:`ClusterInfo` (where a
batch ran), the worker plugin :class:`IgnoreInterrupts` and the functions run on the
scheduler (its allowed failures, a task's worker deaths).
"""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading
import time

from drake_mm.studies.sweep.worker import WORKER_DEATH_RETRIES, worker_versions
from drake_mm.studies.sweep_options import default_workers
from drake_mm.studies.sweep_spec import SweepError

__all__ = [
    "SCHEDULER_TIMEOUT",
    "WORKERS_TIMEOUT",
    "ClusterInfo",
    "IgnoreInterrupts",
    "connect",
    "probe_scheduler",
    "scheduler_task_deaths",
]

try:  # the plugin is a Dask class; the module imports without Dask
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


def scheduler_task_deaths(dask_scheduler, key):
    """Run on the scheduler: how many workers died running the task ``key`` (None:
    the scheduler has forgotten it)."""
    ts = dask_scheduler.tasks.get(key)
    return None if ts is None else ts.suspicious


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
    """A Dask client and its :class:`ClusterInfo`, as :func:`_connect` makes them, with
    ``distributed``'s logger at WARNING at least until it is closed: the sweep speaks
    in its own lines, and distributed's INFO lines in this process (the scheduler's and
    the client's, once LocalCluster's silencing of its start is over) include
    tracebacks of comms closed while the workers stop, e.g. after a hang-up."""
    quiet = _QuietDistributed()
    try:
        with _connect(workers, scheduler, log=log) as connected:
            yield connected
    finally:
        quiet.restore()


@contextlib.contextmanager
def _connect(workers=None, scheduler=None, *, log=print):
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


class _QuietDistributed:
    """``distributed``'s logger at WARNING at least while a sweep's client lives (its
    level before, restored by :meth:`restore`)."""

    def __init__(self):
        import logging

        self._logger = logging.getLogger("distributed")
        self._level = self._logger.level
        if self._logger.getEffectiveLevel() < logging.WARNING:
            self._logger.setLevel(logging.WARNING)

    def restore(self) -> None:
        self._logger.setLevel(self._level)


def _check_workers(client, log) -> None:
    from drake_mm.pipeline.run import versions

    mine = versions()
    theirs = client.run(worker_versions)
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

