"""Runs are transactions: a rerun killed at any moment leaves the old run whole, two
processes never write one folder at once, a second stop signal during the final write
never loses a finished simulation, and the JSON files are standard JSON.

The subprocesses are synchronised on what they print (a progress line, a marker line of
a patched function) or on files, never on sleeps: the tests hold under load.
"""

import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
from functools import partial

import numpy as np
import pytest
from oracles import default_signals, wait_for_stderr  # test-only: child processes

from drake_mm.common import atomic
from drake_mm.scenarios import SCENARIOS_DIR

TRAJECTORY = SCENARIOS_DIR / "trajectory_tracking.yaml"


def _scenario(tmp_path, duration, name="tracking"):
    """trajectory_tracking renamed ``name``, ``duration`` s long, as a file."""
    f = tmp_path / f"{name}_{duration:g}.yaml"
    text = TRAJECTORY.read_text().replace("name: trajectory_tracking", f"name: {name}")
    f.write_text(text.replace("duration: 60.0", f"duration: {duration}"))
    return f


#: A child ``drake-mm`` whose function named by PATCH (a module attribute) first prints
#: MARK on stderr, then waits until the file GO exists (or returns at once without GO).
_HELD_RUN = """
    import os, sys, time
    import drake_mm.pipeline.run as run
    import drake_mm.pipeline.simulation as simulation
    module, name, mark, go = sys.argv[1:5]
    target = {"run": run, "np": run.np, "progress": simulation.RunProgress}[module]
    original = getattr(target, name)
    def held(*args, **kwargs):
        print(mark, file=sys.stderr, flush=True)
        while go != "-" and not os.path.exists(go):
            time.sleep(0.01)
        return original(*args, **kwargs)
    setattr(target, name, held)
    sys.argv = ["drake-mm", *sys.argv[5:]]
    from drake_mm.cli import console_main
    sys.exit(console_main())
"""


#: Reads a child's stderr until a line holds the text (at most 180 s).
_wait_for = partial(wait_for_stderr, timeout=180)


def _start(*args, held=None):
    """``drake-mm ARGS`` in a child process; ``held=(module, name, mark, go)`` patches
    a function as in :data:`_HELD_RUN`."""
    if held is None:
        cmd = [sys.executable, "-m", "drake_mm", *map(str, args)]
    else:
        cmd = [sys.executable, "-c", textwrap.dedent(_HELD_RUN), *map(str, held),
               *map(str, args)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_signals)


def _stopped_by_sigterm(proc, run_dir):
    """``(stdout, summary)`` of a run stopped by SIGTERM before its simulation: exit 1,
    no traceback, the stop said on stderr, a summary saying it is incomplete."""
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stdout + stderr
    assert "Traceback" not in stderr
    assert "interrupted by SIGTERM: the remaining runs are not started" in stderr
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is False and summary["signal"] == "SIGTERM"
    return stdout, summary


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()}


def _run(*args):
    return subprocess.run([sys.executable, "-m", "drake_mm", *map(str, args)],
                          capture_output=True, text=True, timeout=300,
                          preexec_fn=default_signals)


# ----------------------------------------------------------------------------
# the staging folder
# ----------------------------------------------------------------------------
def test_a_staged_folder_replaces_the_old_one_at_commit_only(tmp_path):
    dest = tmp_path / "run"
    dest.mkdir()
    (dest / "summary.json").write_text("old")
    (dest / "notes.txt").write_text("mine")
    stage = atomic.StagedFolder(dest, owned=lambda name: name.endswith(".json"))
    assert stage.path == tmp_path / f".run.staging-{os.getpid()}"
    atomic.write_text(stage.path / "summary.json", "new")
    (stage.path / "figure.png.tmp").write_text("half")
    assert (dest / "summary.json").read_text() == "old"  # untouched until the commit
    stage.commit()
    assert sorted(p.name for p in dest.iterdir()) == ["notes.txt", "summary.json"]
    assert (dest / "summary.json").read_text() == "new"
    assert (dest / "notes.txt").read_text() == "mine"  # not a run's output: carried over
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_abandoned_staging_leaves_the_old_folder(tmp_path):
    dest = tmp_path / "run"
    dest.mkdir()
    (dest / "log.npz").write_text("old")
    stage = atomic.StagedFolder(dest)
    atomic.write_text(stage.path / "log.npz", "new")
    stage.abandon()
    assert (dest / "log.npz").read_text() == "old" and not stage.path.exists()


def test_a_commit_cut_between_its_two_renames_is_completed(tmp_path):
    """On a file system without an exchange a commit is two renames: a crash between
    them leaves the folder missing, which the next writer repairs with the staged run
    (whole by then)."""
    dest = tmp_path / "run"
    (tmp_path / ".run.replaced-77").mkdir()
    (tmp_path / ".run.replaced-77" / "summary.json").write_text("old")
    (tmp_path / ".run.staging-77").mkdir()
    (tmp_path / ".run.staging-77" / "summary.json").write_text("new")
    said = []
    atomic.clean_stale(dest, log=said.append)
    assert (dest / "summary.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert "process 77" in said[0]


def test_only_the_stale_staging_of_the_given_folders_is_removed(tmp_path):
    """A batch cleans what was left beside its own (locked) run folders; a staging
    folder of another name may be a live process's and stays."""
    for name in ("run0001", "other"):
        (tmp_path / f".{name}.staging-99").mkdir()
    said = []
    atomic.clean_stale_in(tmp_path, ["run0001", "run0002"], log=said.append)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.staging-99"]
    assert len(said) == 1 and "run0001" in said[0]


def test_error_messages_name_the_destination_not_the_staging(tmp_path):
    stage = atomic.StagedFolder(tmp_path / "run")

    def full(tmp):
        raise OSError(28, "No space left on device")
    with pytest.raises(atomic.OutputError,
                       match=f"cannot write {tmp_path / 'run' / 'log.npz'}: No space"):
        atomic.atomic_write(stage.path / "log.npz", full)
    stage.abandon()


# ----------------------------------------------------------------------------
# a rerun killed
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("when", ["simulating", "writing"])
def test_a_rerun_killed_leaves_the_old_run_whole(tmp_path, when):
    """SIGKILL (nothing can be written any more) during a rerun's simulation, or after
    its log was written: the old run is untouched; the next run removes the stale
    staging folder, says so, and replaces the old run."""
    out = tmp_path / "out"
    first = _run("run", _scenario(tmp_path, 0.3), "--out", out, "--no-figures", "-q")
    assert first.returncode == 0, first.stderr
    run_dir = out / "tracking"
    before = _digests(run_dir)
    assert {"log.npz", "summary.json", "scenario.yaml"} <= set(before)
    rerun = _scenario(tmp_path, 30.0)
    if when == "simulating":
        proc = _start("run", rerun, "--out", out, "--no-figures")
        _wait_for(proc, "t =")  # a progress line: the simulation is under way
    else:  # compute_metrics runs after log.npz is in the staging folder
        proc = _start("run", rerun, "--out", out, "--no-figures", "--duration", "0.5",
                      held=("run", "compute_metrics", "HELD", tmp_path / "never"))
        _wait_for(proc, "HELD")
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert _digests(run_dir) == before
    staged = list(out.glob(".tracking.staging-*"))
    assert len(staged) == 1
    if when == "writing":
        assert (staged[0] / "log.npz").exists()
    again = _run("run", _scenario(tmp_path, 0.2), "--out", out, "--no-figures", "-q")
    assert again.returncode == 0, again.stderr
    assert f"removed {staged[0]}" in again.stderr and "did not end" in again.stderr
    assert not list(out.glob(".tracking.staging-*"))
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] and math.isclose(summary["simulated_s"], 0.2)
    assert np.load(run_dir / "log.npz")["t"][-1] == pytest.approx(0.2)


# ----------------------------------------------------------------------------
# two processes, one folder
# ----------------------------------------------------------------------------
def test_a_second_run_on_a_folder_in_use_is_refused_at_once(tmp_path):
    """The first run is held after its log is staged; a second run of the same
    scenario into the same folder is refused (status 2, the holder's PID, nothing
    written); the first then ends whole."""
    out, go = tmp_path / "out", tmp_path / "go"
    first = _start("run", _scenario(tmp_path, 0.5), "--out", out, "--no-figures", "-q",
                   held=("run", "compute_metrics", "HELD", go))
    _wait_for(first, "HELD")
    second = _run("run", _scenario(tmp_path, 0.3), "--out", out, "--no-figures", "-q")
    assert second.returncode == 2, second.stdout + second.stderr
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in second.stderr
    assert f"{out / 'tracking'} is in use by process {first.pid}" in lines[0]
    assert "--wait" in lines[0]
    go.touch()
    stdout, stderr = first.communicate(timeout=120)
    assert first.returncode == 0, stdout + stderr
    run_dir = out / "tracking"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] and math.isclose(summary["simulated_s"], 0.5)
    assert np.load(run_dir / "log.npz")["t"][-1] == pytest.approx(0.5)
    assert "duration: 0.5" in (run_dir / "scenario.yaml").read_text()
    assert not list(out.glob(".tracking.staging-*"))


def test_wait_runs_after_the_holder(tmp_path):
    """``--wait``: the second run says whom it waits for, starts when the first has
    ended, and its whole run replaces the first's."""
    out, go = tmp_path / "out", tmp_path / "go"
    first = _start("run", _scenario(tmp_path, 0.5), "--out", out, "--no-figures", "-q",
                   held=("run", "compute_metrics", "HELD", go))
    _wait_for(first, "HELD")
    second = _start("run", _scenario(tmp_path, 0.2), "--out", out, "--no-figures", "-q",
                    "--wait")
    _wait_for(second, f"in use by process {first.pid}")
    go.touch()
    assert first.wait(timeout=120) == 0
    stdout, stderr = second.communicate(timeout=120)
    assert second.returncode == 0, stdout + stderr
    summary = json.loads((out / "tracking" / "summary.json").read_text())
    assert summary["complete"] and math.isclose(summary["simulated_s"], 0.2)
    assert "duration: 0.2" in (out / "tracking" / "scenario.yaml").read_text()


def test_a_sweep_folder_in_use_is_refused(tmp_path):
    """A sweep holds its folder's lock: a second sweep on it is refused at once."""
    out = tmp_path / "sweep"
    with atomic.folder_lock(out):
        res = subprocess.run(
            [sys.executable, "-m", "drake_mm", "sweep",
             str(SCENARIOS_DIR / "sweeps" / "fault_table.yaml"), "--out", str(out)],
            capture_output=True, text=True, timeout=300)
    assert res.returncode == 2, res.stdout + res.stderr
    assert f"{out} is in use by process {os.getpid()}" in res.stderr
    assert "Traceback" not in res.stderr and not out.exists()


def test_the_lock_is_reentrant_in_a_process_and_names_its_holder(tmp_path):
    folder = tmp_path / "run"
    with atomic.folder_lock(folder):
        with atomic.folder_lock(folder):  # a batch's lock, then the run's own
            assert atomic.read_holder(folder)["pid"] == os.getpid()
        child = subprocess.run(
            [sys.executable, "-c", "import sys; from drake_mm.common import atomic\n"
             "try:\n    atomic.folder_lock(sys.argv[1]).__enter__()\n"
             "except atomic.FolderBusy as err:\n    print(err.holder['pid'])",
             str(folder)], capture_output=True, text=True, timeout=60)
        assert child.stdout.strip() == str(os.getpid()), child.stderr
    with atomic.folder_lock(folder):  # released
        pass


# ----------------------------------------------------------------------------
# stop signals during the final write and during the build
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT],
                         ids=["SIGTERM", "SIGINT"])
def test_a_double_signal_during_the_write_keeps_the_log_and_the_summary(tmp_path, signum):
    """A finished simulation's write is held (after log.npz is staged); a first signal
    waits for the log and the summary, a second for the whole run to be in place: then
    the process exits (128 + N) with the log and the summary whole, replacing the old
    run."""
    out, go = tmp_path / "out", tmp_path / "go"
    old = _run("run", _scenario(tmp_path, 0.2), "--out", out, "--no-figures", "-q")
    assert old.returncode == 0, old.stderr
    proc = _start("run", _scenario(tmp_path, 0.5), "--out", out, "--no-figures", "-q",
                  held=("run", "compute_metrics", "HELD", go))
    _wait_for(proc, "HELD")
    proc.send_signal(signum)
    _wait_for(proc, "writing the log and the summary first")
    proc.send_signal(signum)
    _wait_for(proc, "again: exiting once the run's files are written")
    go.touch()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, stdout + stderr
    assert "Traceback" not in stderr and "the run's files are written; exiting" in stderr
    run_dir = out / "tracking"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert math.isclose(summary["simulated_s"], 0.5)  # the whole simulation
    assert summary["signal"] == signal.Signals(signum).name
    assert "while writing the log (the simulation had ended" in summary["stopped_because"]
    assert "final_error_m" in summary["metrics"]
    assert np.load(run_dir / "log.npz")["t"][-1] == pytest.approx(0.5)
    assert not list(out.glob(".tracking.staging-*")) and not list(run_dir.glob("*.tmp"))


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT],
                         ids=["SIGTERM", "SIGINT"])
def test_two_signals_as_the_simulation_ends_keep_the_finished_run(tmp_path, signum):
    """The run is held where its simulation has just reached its end (the progress
    display closing, before the log is collected): two signals there, as a Ctrl-C
    pressed twice the moment a run finishes, wait for the whole run; the process exits
    (128 + N) with the finished simulation's log and summary in place."""
    out, go = tmp_path / "out", tmp_path / "go"
    old = _run("run", _scenario(tmp_path, 0.2), "--out", out, "--no-figures", "-q")
    assert old.returncode == 0, old.stderr
    proc = _start("run", _scenario(tmp_path, 0.5), "--out", out, "--no-figures", "-q",
                  held=("progress", "close", "ENDED", go))
    _wait_for(proc, "ENDED")
    proc.send_signal(signum)
    _wait_for(proc, "writing the log and the summary first")
    proc.send_signal(signum)
    _wait_for(proc, "again: exiting once the run's files are written")
    go.touch()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, stdout + stderr
    assert "Traceback" not in stderr
    run_dir = out / "tracking"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert math.isclose(summary["simulated_s"], 0.5) and summary["stopped_because"] == (
        f"interrupted by {signal.Signals(signum).name} while writing the log (the "
        "simulation had ended; no figures made)")
    assert np.load(run_dir / "log.npz")["t"][-1] == pytest.approx(0.5)
    assert not list(out.glob(".tracking.staging-*"))


def test_two_signals_during_the_simulation_still_write_the_run(tmp_path):
    """SIGTERM twice in a row while the simulation runs: the first stops it, the second
    waits until the run so far is in place (status 128 + 15); the log ends where the
    simulation stopped."""
    out, go = tmp_path / "out", tmp_path / "go"
    # held where the simulation, stopped by the first signal, has unwound (the progress
    # display closing): the second comes before the final write has begun
    proc = _start("run", _scenario(tmp_path, 30.0), "--out", out, "--no-figures",
                  held=("progress", "close", "UNWOUND", go))
    _wait_for(proc, "t =")  # a progress line: the simulation is under way
    proc.send_signal(signal.SIGTERM)
    _wait_for(proc, "UNWOUND")
    proc.send_signal(signal.SIGTERM)
    _wait_for(proc, "again: exiting once the run's files are written")
    go.touch()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, stdout + stderr
    assert "Traceback" not in stderr and "the run's files are written; exiting" in stderr
    summary = json.loads((out / "tracking" / "summary.json").read_text())
    assert summary["complete"] is False and summary["signal"] == "SIGTERM"
    t_stop = float(summary["stopped_because"].split("at t = ")[1].split(" s")[0])
    assert 0 < t_stop < 30.0
    t_log = np.load(out / "tracking" / "log.npz")["t"]
    assert 0 <= t_stop - t_log[-1] <= 0.05 + 1e-9   # one log period


def test_a_signal_during_the_build_writes_a_summary_saying_so(tmp_path):
    out = tmp_path / "out"
    proc = _start("run", _scenario(tmp_path, 0.5), "--out", out, "--no-figures",
                  held=("run", "prepare_run", "BUILDING", tmp_path / "never"))
    _wait_for(proc, "BUILDING")
    proc.send_signal(signal.SIGTERM)
    run_dir = out / "tracking"
    _, summary = _stopped_by_sigterm(proc, run_dir)
    assert summary["stopped_because"] == ("interrupted by SIGTERM while building the "
                                          "diagram, before the simulation started")
    assert summary["simulated_s"] == 0.0
    assert "duration: 0.5" in (run_dir / "scenario.yaml").read_text()
    assert not (run_dir / "log.npz").exists()


@pytest.mark.parametrize("moment", ["folder_lock", "StagedFolder"])
def test_a_signal_as_the_run_takes_its_folder_writes_a_summary_saying_so(tmp_path,
                                                                         moment):
    """A signal after the ``[1/1] NAME`` line, while the run takes its folder's lock or
    makes its staging folder, stops the run as one during the build does: a summary
    saying where it stopped, no traceback."""
    out, go = tmp_path / "out", tmp_path / "go"
    proc = _start("run", _scenario(tmp_path, 0.5), "--out", out, "--no-figures",
                  held=("run", moment, "TAKING", go))
    _wait_for(proc, "TAKING")
    proc.send_signal(signal.SIGTERM)  # pending before GO exists: handled while held
    go.touch()
    run_dir = out / "tracking"
    stdout, summary = _stopped_by_sigterm(proc, run_dir)
    assert "[1/1] tracking" in stdout
    assert "INCOMPLETE: interrupted by SIGTERM while starting the run" in stdout
    assert summary["stopped_because"] == ("interrupted by SIGTERM while starting the "
                                          "run, before the simulation started")
    assert "duration: 0.5" in (run_dir / "scenario.yaml").read_text()
    assert not list(out.glob(".tracking.staging-*"))


# ----------------------------------------------------------------------------
# standard JSON
# ----------------------------------------------------------------------------
def _strict_loads(text):
    """json.loads refusing NaN, Infinity and -Infinity (what JSON.parse refuses)."""
    def refuse(name):
        raise ValueError(f"not standard JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_standard_json_replaces_what_json_cannot_hold():
    value = {"nan": float("nan"), "inf": math.inf, "list": [-math.inf, 1.5, np.float64(2)],
             "array": np.array([np.nan, 3.0]), "int": np.int64(4), "tuple": (1, "a")}
    text = atomic.json_text(value)
    assert _strict_loads(text) == {"nan": None, "inf": "inf", "list": ["-inf", 1.5, 2.0],
                                   "array": [None, 3.0], "int": 4, "tuple": [1, "a"]}
    assert float(_strict_loads(text)["inf"]) == math.inf  # read back


def test_summaries_and_sweep_records_are_standard_json(tmp_path, capsys):
    """A run without obstacles has infinite clearances: summary.json, summary_all.json
    and a sweep's result.json still parse as strict JSON."""
    from drake_mm import cli
    from drake_mm.pipeline.scenario import dump_scenario, load_scenario
    from drake_mm.studies.sweep import batch, results
    from drake_mm.studies.sweep_spec import RunRequest, scenario_key

    out = tmp_path / "out"
    files = [_scenario(tmp_path, 0.2, "one"), _scenario(tmp_path, 0.2, "two")]
    assert cli.main(["run", *map(str, files), "--out", str(out), "--no-figures", "-q"]) == 0
    written = _strict_loads((out / "one" / "summary.json").read_text())
    assert written["metrics"]["min_clearance_m"] == "inf"  # in memory: math.inf
    both = _strict_loads((out / "summary_all.json").read_text())
    assert [s["metrics"]["min_clearance_m"] for s in both] == ["inf", "inf"]
    sc = load_scenario(files[0])
    text = dump_scenario(sc)
    req = RunRequest(index=0, run_id="run0000", scenario=sc, scenario_yaml=text,
                     key=scenario_key(text), values={})
    row = {"index": 0, "run_id": "run0000", "status": "complete",
           "min_clearance_m": math.inf, "rms": math.nan}
    batch.store_run(tmp_path / "runs" / "run0000", req, row, {"files": {}}, True)
    record = _strict_loads((tmp_path / "runs" / "run0000" / results.RECORD).read_text())
    assert record["row"]["min_clearance_m"] == "inf" and record["row"]["rms"] is None


def test_a_signal_during_a_rerun_s_build_keeps_the_finished_run(tmp_path):
    """A rerun stopped during its build (no simulation, no log) does not replace the
    complete earlier run: its files stay byte for byte, the command says the earlier
    run is kept, no staging folder is left."""
    out = tmp_path / "out"
    scenario = _scenario(tmp_path, 0.5)
    first = _run("run", scenario, "--out", out, "--no-figures")
    assert first.returncode == 0, first.stdout + first.stderr
    run_dir = out / "tracking"
    before = _digests(run_dir)
    proc = _start("run", scenario, "--out", out, "--no-figures",
                  held=("run", "prepare_run", "BUILDING", tmp_path / "never"))
    _wait_for(proc, "BUILDING")
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stdout + stderr
    assert "Traceback" not in stderr
    assert f"the earlier complete run in {run_dir} is kept" in stdout
    assert _digests(run_dir) == before
    assert not list(out.glob(".tracking.staging-*"))
