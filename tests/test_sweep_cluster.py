"""Sweeps on real Dask processes: a scheduler and two workers started with Dask's own
command line on localhost, and the embedded cluster of ``drake-mm sweep``.

- a 6-run sweep of 3 s runs through ``--scheduler``: the table against the grid and
  against metrics recomputed here from each run's log; a run re-run on its own from
  its folder gives the same numbers;
- a worker process killed (SIGKILL) while it runs a run: the run is retried once,
  on a fresh worker, and completes; killed twice: recorded as worker_lost, and
  ``--retry-failed`` runs it again;
- a run whose own process aborts (like a failed pydrake assertion): retried once,
  then recorded as crashed with the signal, the workers untouched;
- a sweep on the embedded cluster stopped by Ctrl-C (SIGINT to the whole process
  group, as a terminal sends it) and by SIGTERM, then resumed: the finished runs are
  not run again, the table ends complete.

About 40 s in all (real processes: Dask's startup, pydrake's imports).
"""

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
from oracles import default_signals

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.studies.sweep.batch import requests_from_scenarios, run_batch
from drake_mm.studies.sweep.results import read_csv

TESTS = Path(__file__).resolve().parent
SIX_RUNS = textwrap.dedent("""\
    base: trajectory_tracking
    set:
      - {field: duration, value: 3.0}
    grid:
      - {field: compensator.mode, values: [adaptive, none]}
      - {field: compensator.initial_error, values: [0.0, 0.3, 0.6]}
    """)


def _dask_command(*args):
    exe = Path(sys.executable).with_name("dask")
    return [str(exe), *args] if exe.exists() else [sys.executable, "-m", "dask", *args]


def _cli(*args):
    return [sys.executable, "-m", "drake_mm", *args]


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker --nthreads 1`` on localhost (defaults
    otherwise: daemonic workers, allowed-failures 3 on the scheduler)."""
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(TESTS)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))}
    procs = [subprocess.Popen(_dask_command("scheduler", "--host", "127.0.0.1", "--port",
                                            "0", "--no-dashboard", "--scheduler-file",
                                            str(info)),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                              cwd=folder)]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                _dask_command("worker", address, "--nthreads", "1", "--nworkers", "1",
                              "--no-dashboard", "--host", "127.0.0.1"),
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=folder))
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
        with Client(address, timeout=30) as client:   # scheduler, nannies and workers
            client.shutdown()
        for p in procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=10)
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def _sweep_file(tmp_path, text=SIX_RUNS):
    path = tmp_path / "sweep.yaml"
    path.write_text(text)
    return path


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.mark.slow
def test_six_runs_through_an_existing_scheduler(dask_cluster, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(_cli("sweep", str(_sweep_file(tmp_path)), "--out", str(out),
                               "--scheduler", dask_cluster),
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = read_csv(out / "results.csv")
    grid = [(m, e) for m in ("adaptive", "none") for e in (0.0, 0.3, 0.6)]
    assert [(r["compensator.mode"], r["compensator.initial_error"]) for r in rows] == grid
    assert [r["run_id"] for r in rows] == [f"run{i:04d}" for i in range(6)]
    assert all(r["status"] == "complete" and r["complete"] is True for r in rows)
    assert all(r["attempts"] == 1 and r["tries"] == 1 for r in rows)
    assert len({r["worker"] for r in rows}) == 2          # both workers ran runs
    for r in rows:
        d = out / "runs" / r["run_id"]
        log = np.load(d / "log.npz")
        assert log["t"][-1] == pytest.approx(3.0)
        sc = load_scenario(d / "scenario.yaml")
        assert sc.compensator.mode == r["compensator.mode"]
        assert sc.compensator.initial_error == r["compensator.initial_error"]
        np.testing.assert_allclose(log["chi_hat"][0], np.asarray(sc.chi_true) * (
            1 + r["compensator.initial_error"] * np.asarray(sc.compensator.error_signs)))
        half = log["t"] >= 1.5
        e = np.linalg.norm(log["h_d"] - log["h"], axis=1)
        assert r["true_rms_error_second_half_m"] == pytest.approx(_rms(e[half]), rel=1e-12)
        v = np.linalg.norm(log["v_c"][:, :2] - log["v"][:, :2], axis=1)
        assert r["rms_v_tilde"] == pytest.approx(_rms(v), rel=1e-12)
        assert r["final_error_m"] == pytest.approx(
            float(np.linalg.norm(log["h_tilde"][-1])), rel=1e-12)
        assert json.loads((d / "summary.json").read_text())["complete"]
    # Without compensation the initial error changes nothing (v_ref = v_c).
    none = [r["rms_v_tilde"] for r in rows if r["compensator.mode"] == "none"]
    assert max(none) - min(none) < 1e-12
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["complete"] == 6 and summary["cluster"]["embedded"] is False
    for name in summary["figures"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "compensator.mode" in proc.stdout and "6 complete" in proc.stdout
    # Any run re-runs on its own from its folder: the same numbers.
    again = subprocess.run(_cli("run", str(out / "runs" / "run0004" / "scenario.yaml"),
                                "--out", str(tmp_path / "again"), "--no-figures", "-q"),
                           capture_output=True, text=True, timeout=300, check=False)
    assert again.returncode == 0, again.stderr
    log = np.load(tmp_path / "again" / "run0004" / "log.npz")
    assert float(np.linalg.norm(log["h_tilde"][-1])) == pytest.approx(
        rows[4]["final_error_m"], rel=1e-9)


def _executing(dask_worker):
    """On a worker: its pid and the keys of the tasks it is executing (not only queued)."""
    return os.getpid(), [str(ts.key) for ts in dask_worker.state.executing]


def _kill_worker_running(client, run_id, killed_pids, deadline, proc):
    """SIGKILL the worker process executing ``run_id``; its pid."""
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            found = client.run(_executing, on_error="return")
        except Exception:  # noqa: BLE001, S112 - a worker went meanwhile: look again
            found = {}
        for result in found.values():
            if isinstance(result, BaseException):
                continue  # that worker is restarting
            pid, keys = result
            if pid not in killed_pids and any(
                    k.startswith(f"drake_mm-run-{run_id}-") for k in keys):
                os.kill(pid, signal.SIGKILL)
                killed_pids.append(pid)
                return pid
        time.sleep(0.01)
    raise AssertionError(f"{run_id} was never seen executing on a worker")


@pytest.mark.slow
def test_a_killed_worker_run_is_retried_once(dask_cluster, tmp_path):
    """run0001's worker is killed once: retried, complete.  run0003's worker is killed,
    then the worker of its retry: recorded as worker_lost after exactly two tries."""
    from distributed import Client

    out = tmp_path / "out"
    # Runs of 10 s simulated (~2 s of wall each, longer on a loaded machine): the event
    # waited on is the run seen executing on a worker (Dask's own state, polled every
    # 10 ms), then that worker is killed.
    sweep = _sweep_file(tmp_path, SIX_RUNS.replace("value: 3.0", "value: 10.0"))
    proc = subprocess.Popen(_cli("sweep", str(sweep), "--out", str(out),
                                 "--scheduler", dask_cluster),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = []
    with Client(dask_cluster, timeout=30) as client:
        deadline = time.monotonic() + 180
        _kill_worker_running(client, "run0001", killed, deadline, proc)
        _kill_worker_running(client, "run0003", killed, deadline, proc)
        _kill_worker_running(client, "run0003", killed, deadline, proc)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 1, stdout + stderr       # a run failed: status 1
    rows = read_csv(out / "results.csv")
    assert len(rows) == 6
    retried, lost = rows[1], rows[3]
    assert retried["status"] == "complete" and retried["attempts"] == 2
    assert retried["worker_pid"] != killed[0]            # not on the worker killed under it
    assert lost["status"] == "worker_lost" and lost["attempts"] == 2
    assert "died 2 times" in lost["stopped_because"]
    assert not (out / "runs" / "run0003" / "log.npz").exists()
    assert all(r["status"] == "complete" for k, r in enumerate(rows) if k != 3), rows
    _assert_gone(killed)
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr, stderr
    # Run again: the lost run is recorded as finished (failed); --retry-failed runs it.
    again = subprocess.run(_cli("sweep", str(sweep), "--out", str(out),
                                "--scheduler", dask_cluster, "--retry-failed"),
                           capture_output=True, text=True, timeout=300, check=False)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "5 run(s) already finished" in again.stderr
    assert read_csv(out / "results.csv")[3]["status"] == "complete"


@pytest.mark.slow
def test_a_crashing_run_is_tried_twice_then_recorded(dask_cluster, tmp_path):
    scenarios = []
    for name in ("first", "abort_me", "last"):
        sc = load_scenario(experiment_path("trajectory_tracking"))
        sc.name, sc.duration = name, 2.0
        scenarios.append(sc)
    from test_sweep_engine import abort_if_marked

    batch = run_batch(requests_from_scenarios(scenarios), tmp_path, scheduler=dask_cluster,
                      runner=abort_if_marked, resume=False, progress=False)
    rows = {r["run_id"]: r for r in batch.rows}
    assert rows["first"]["status"] == rows["last"]["status"] == "complete"
    crashed = rows["abort_me"]
    assert crashed["status"] == "crashed" and crashed["tries"] == 2
    assert crashed["attempts"] == 1          # the worker itself did not die
    assert "SIGABRT" in crashed["stopped_because"]
    assert not (tmp_path / "abort_me" / "log.npz").exists()


def _wait_for_records(out: Path, n: int, proc, timeout=300):
    """Until ``n`` runs have their record in ``out/runs`` (the event the sweep's own
    process makes when it stores a finished run), however long a loaded machine takes
    (at most ``timeout`` s, or until the sweep ends)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / "runs").glob("*/result.json"))) >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"fewer than {n} runs finished (exit {proc.poll()})")


def _assert_gone(pids, timeout=60):
    """The processes ``pids`` end (or are zombies) within ``timeout`` s."""
    procs = []
    for pid in pids:
        with contextlib.suppress(psutil.NoSuchProcess):
            procs.append(psutil.Process(pid))
    _, alive = psutil.wait_procs(procs, timeout=timeout)
    alive = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    assert not alive, alive


@pytest.mark.slow
def test_interrupted_sweep_resumes_where_it_stopped(tmp_path):
    sweep = _sweep_file(tmp_path, SIX_RUNS.replace("[0.0, 0.3, 0.6]",
                                                   "[0.0, 0.2, 0.4, 0.6]"))  # 8 runs
    out = tmp_path / "out"
    args = _cli("sweep", str(sweep), "--out", str(out), "--workers", "2")
    finished = {}
    for sig, needed in ((signal.SIGINT, 2), (signal.SIGTERM, 4)):
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, start_new_session=True,
                                # a background job's child ignores SIGINT: restore it
                                preexec_fn=default_signals)  # noqa: PLW1509
        _wait_for_records(out, needed, proc)
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)       # as a terminal's Ctrl-C: the whole group
        else:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 1, stdout + stderr
        name = "Ctrl-C" if sig == signal.SIGINT else "SIGTERM"
        assert f"interrupted ({name})" in stderr
        rows = read_csv(out / "results.csv")
        done = [r for r in rows if r["status"] == "complete"]
        assert needed <= len(done) < 8, [r["status"] for r in rows]
        assert {r["status"] for r in rows} <= {"complete", "not_run"}
        for r in done:       # runs finished earlier keep their record: not run again
            if r["run_id"] in finished:
                assert r["worker_pid"] == finished[r["run_id"]]
            finished[r["run_id"]] = r["worker_pid"]
        _assert_gone({r["worker_pid"] for r in done})   # no worker outlives the sweep
        assert "Traceback" not in stderr and "BrokenPipeError" not in stderr, stderr
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"{len(finished)} run(s) already finished" in proc.stderr
    rows = read_csv(out / "results.csv")
    assert [r["status"] for r in rows] == ["complete"] * 8
    for r in rows:
        if r["run_id"] in finished:
            assert r["worker_pid"] == finished[r["run_id"]]
    assert len({r["key"] for r in rows}) == 8


@pytest.mark.slow
def test_a_hangup_of_the_whole_group_ends_the_sweep_with_one_line(tmp_path):
    """SIGHUP to the sweep's whole process group (a terminal or an ssh session that
    closes): the sweep stops with its one line and status 1; no process of the group
    (the resource tracker of the embedded cluster included) prints a traceback."""
    out = tmp_path / "out"
    proc = subprocess.Popen(_cli("sweep", str(_sweep_file(tmp_path)), "--out", str(out),
                                 "--workers", "2", "--no-progress-bar"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=default_signals)  # noqa: PLW1509
    _wait_for_records(out, 1, proc)
    os.killpg(proc.pid, signal.SIGHUP)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stdout + stderr
    assert "interrupted (SIGHUP)" in stderr
    assert "Traceback" not in stderr and "KeyError" not in stderr, stderr
    rows = read_csv(out / "results.csv")
    assert {r["status"] for r in rows} <= {"complete", "not_run"}
    assert sum(r["status"] == "complete" for r in rows) >= 1


@pytest.mark.slow
def test_run_with_jobs_goes_through_the_engine(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(_cli("run", "trajectory_tracking", "point_stabilization",
                               "--jobs", "2", "--duration", "2", "--no-figures",
                               "--out", str(out)),
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for name in ("trajectory_tracking", "point_stabilization"):
        s = json.loads((out / name / "summary.json").read_text())
        assert s["complete"] and s["simulated_s"] == pytest.approx(2.0)
        assert re.search(rf"^{name}\s+complete\s", proc.stdout, re.MULTILINE), proc.stdout
        assert not (out / name / "result.json").exists()
    assert len(json.loads((out / "summary_all.json").read_text())) == 2
    assert "2 of 2 complete" in proc.stdout
