"""What a Dask worker of a sweep runs: each run in a process of its own.

This module holds :func:`execute_run` (one scenario, given as YAML text, run in this
process with :func:`drake_mm.pipeline.run.run_scenario` in a temporary folder; its
files go back as bytes), :func:`execute_isolated` (the task a worker runs: that run
in a process forked for it from a fork server that preloaded
:mod:`drake_mm.studies.run_process`, tried once more if the process dies) and
:func:`worker_versions`, run on each worker when a client connects.  The functions are
sent to the workers by name, so the workers import them from here.
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import sys
import tempfile
import time
import traceback
from pathlib import Path

__all__ = ["WORKER_DEATH_RETRIES", "execute_isolated", "execute_run", "worker_versions"]

#: Times a run is retried after its worker died (Dask's allowed-failures), and after
#: its own process died.
WORKER_DEATH_RETRIES = 1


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


def execute_run(scenario_yaml: str, figures: bool = False, html: bool = False,
                resolved: bool = False) -> dict:
    """Run one scenario given as YAML text in this process; what goes back.

    ``resolved``: the text is a resolved scenario's (a batch's requests are: see
    :class:`~drake_mm.studies.sweep_spec.RunRequest`), whose facts are rebuilt without
    a second check (:func:`~drake_mm.pipeline.resolve.trusted`); else it is resolved
    here.

    Builds the scenario, runs it with :func:`drake_mm.pipeline.run.run_scenario` in
    a temporary folder and returns its files.  Never raises for a run that fails:
    the exception is returned.

    Returns
    -------
    dict with ``outcome`` ("ran" or "error"), ``summary`` (the run's summary),
    ``run_metrics`` (:func:`~drake_mm.analysis.metrics.true_error_metrics`),
    ``files`` (name -> bytes of the run's folder), ``reason`` and ``traceback``
    (errors), ``run_wall_s`` (the whole call), ``run_pid`` and ``run_rss_mb``
    (resident memory of this process after the run).
    """
    start = time.perf_counter()
    out = {"run_pid": os.getpid()}
    try:
        import numpy as np
        from pydrake.common.yaml import yaml_load_typed

        from drake_mm.analysis.metrics import true_error_metrics
        from drake_mm.pipeline.resolve import resolve, trusted
        from drake_mm.pipeline.run import run_scenario
        from drake_mm.schema import Scenario

        scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml, defaults=Scenario())
        scenario = trusted(scenario) if resolved else resolve(scenario)
        with tempfile.TemporaryDirectory(prefix="drake_mm_run_") as tmp:
            summary = run_scenario(scenario, tmp, figures=figures, html=html,
                                   progress=False)
            run_dir = Path(tmp) / scenario.name
            with np.load(run_dir / "log.npz") as data:
                extra = true_error_metrics(dict(data))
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

    SIGINT is ignored, as by the worker
    (:class:`~drake_mm.studies.sweep.cluster.IgnoreInterrupts`): a terminal's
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
                     runner=None, resolved: bool = False) -> dict:
    """The task a Dask worker runs for each run: ``runner`` (default
    :func:`execute_run`, told whether the text is ``resolved``) in a process of its
    own, tried again once if that process dies (a pydrake abort), then reported as
    "crashed" with why it died.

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
    runner = runner or functools.partial(execute_run, resolved=resolved)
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


def worker_versions() -> dict:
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

