"""Run-time guards: NaN/inf and divergence stop a run cleanly; nothing is lost."""

import json
import re
import signal
import subprocess
import sys
import textwrap
import time
from functools import partial

import numpy as np
import pytest
from oracles import CallableTrajectory  # test-only trajectory
from oracles import default_signals, wait_for_stderr

from drake_mm.common.errors import NonFiniteSignal
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.references import TrajectoryReference
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.schema import KinematicControllerParams

EXPERIMENTS = SCENARIOS_DIR  # the packaged scenario files


def test_nan_input_of_the_controller_names_block_and_port(kinematics):
    ctrl = KinematicController(kinematics, KinematicControllerParams())
    ctrl.set_name("kinematic_controller")
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("q").FixValue(ctx, [0, 0, 0, 0, 0.6, -1.2])
    ctrl.GetInputPort("h_d").FixValue(ctx, [0.5, np.nan, 0.47])
    ctrl.GetInputPort("v_hd").FixValue(ctx, [0, 0, 0])
    ctrl.GetInputPort("v_obs").FixValue(ctx, [0, 0])
    with pytest.raises(NonFiniteSignal, match=r"kinematic_controller: input port 'h_d'"):
        ctrl.EvalUniquePeriodicDiscreteUpdate(ctx)


def test_trajectory_turning_nan_names_the_reference():
    traj = CallableTrajectory(lambda t: np.array([t, 0.0 if t < 1 else np.nan, 0.47]),
                              lambda t: np.array([1.0, 0.0, 0.0]))
    ref = TrajectoryReference(traj)
    ref.set_name("reference")
    ctx = ref.CreateDefaultContext()
    ctx.SetTime(0.5)
    ref.GetOutputPort("h_d").Eval(ctx)
    ctx.SetTime(2.0)
    with pytest.raises(NonFiniteSignal, match=r"reference: output 'h_d' at t = 2.000 s"):
        ref.GetOutputPort("h_d").Eval(ctx)


def _run(script, timeout=300):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script)],
                          capture_output=True, text=True, timeout=timeout)


def test_nan_reaching_the_plant_stops_the_run_without_an_abort(tmp_path):
    """A NaN in the compensator's state: Drake refuses the force, we name the block."""
    res = _run(f"""
        import numpy as np
        from drake_mm.pipeline.scenario import load_scenario
        from drake_mm.pipeline import simulation
        sc = load_scenario("{EXPERIMENTS / 'trajectory_tracking.yaml'}"); sc.duration = 1
        prepared = simulation.prepare_run(sc)
        st = prepared.station
        orig = st.set_initial_state
        def poisoned(context):
            orig(context)
            comp = st.system("dynamic_compensator")
            sub = comp.GetMyMutableContextFromRoot(context)
            sub.SetContinuousState(np.full(sub.num_continuous_states(), np.nan))
        st.set_initial_state = poisoned
        ctx, wall, err = simulation.simulate(prepared, progress=False)
        print("ERROR:", err)
    """)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "dynamic_compensator.chi_hat" in res.stdout


def test_divergence_stops_the_run_and_keeps_the_log(tmp_path):
    scenario = tmp_path / "tight.yaml"
    text = (EXPERIMENTS / "trajectory_tracking.yaml").read_text()
    # Start on the trajectory (|h~(0)| = 19 mm) with chi_hat held 30 % wrong (fixed
    # compensation: u_ref = 0.7 u_c in steady motion): the error grows to 31.5 mm at 1 s
    # and 36.6 mm at 4 s, beyond the 35 mm allowed here (at about 3 s).
    text = text.replace("name: trajectory_tracking", "name: tight")
    assert "  mode: adaptive" in text
    text = text.replace("  mode: adaptive", "  mode: fixed")
    text = "\n".join(line for line in text.splitlines() if not line.startswith("initial_q:"))
    scenario.write_text(text + "\ninitial_q: [-0.43, 0.0, 0.0, 0.0, 0.6065, -1.2346]\n"
                        "guards:\n  max_error: 0.035\n")
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run", str(scenario), "--out",
                          str(tmp_path / "out"), "--no-figures"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 1, res.stdout + res.stderr
    run_dir = tmp_path / "out" / "tight"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is False
    assert "guards.max_error" in summary["stopped_because"]
    log = np.load(run_dir / "log.npz")
    assert 1.0 < log["t"][-1] < 10.0 and len(log["t"]) > 20
    assert not list(run_dir.glob("*.tmp"))


#: Reads a child's stderr until a line holds the text (at most 120 s).
_wait_for = partial(wait_for_stderr, timeout=120)


def _start_run(out, *names, script=None):
    files = [str(EXPERIMENTS / f"{n}.yaml") for n in names]
    cmd = ([sys.executable, "-c", textwrap.dedent(script)] if script else
           [sys.executable, "-m", "drake_mm"]) + ["run", *files, "--out", str(out),
                                                  "--no-figures"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_signals)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM],
                         ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_keeps_the_log_and_says_why(tmp_path, signum):
    """Ctrl-C (SIGINT) and SIGTERM (timeout, batch schedulers, containers) alike: the log
    so far, a summary naming the signal, the remaining runs not started, status 1."""
    out = tmp_path / "out"
    proc = _start_run(out, "trajectory_tracking", "path_following")
    _wait_for(proc, "t =")  # the simulation is under way (a progress line)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stdout + stderr
    run_dir = out / "trajectory_tracking"
    summary = json.loads((run_dir / "summary.json").read_text())
    name = signal.Signals(signum).name
    assert summary["complete"] is False and summary["signal"] == name
    assert summary["stopped_because"].startswith(f"interrupted by {name}")
    log = np.load(run_dir / "log.npz")
    assert len(log["t"]) > 10
    # The log ends where the run was stopped (within one log period of 0.05 s).
    t_stop = float(re.search(r"at t = ([0-9.]+) s", summary["stopped_because"]).group(1))
    assert t_stop < 60.0 and 0 <= t_stop - log["t"][-1] <= 0.05 + 1e-3
    assert not list(run_dir.glob("*.tmp"))
    assert not (out / "path_following").exists()  # the second run is not started
    assert f"interrupted by {name}: the remaining runs are not started" in stderr
    assert "Traceback" not in stderr


@pytest.mark.parametrize("during", ["the log", "the summary"])
def test_a_write_that_hangs_still_lets_the_signals_end_the_process(tmp_path, during):
    """The first SIGTERM stops the simulation; the write-out hangs here (60 s).  A second
    SIGTERM waits for it at most DEFER_LIMIT_S (2 s here), a third exits at once; either
    way status 128 + 15, no half-written file and nothing of the run put in place (it
    stays in its staging folder, which the next run removes)."""
    target = "np.savez" if during == "the log" else "compute_metrics"
    script = f"""
        import sys, time
        import drake_mm.pipeline.run as run
        import drake_mm.pipeline.stop_signals as stop_signals
        stop_signals.DEFER_LIMIT_S = 2.0
        def slow(*args, **kwargs):
            if {target!r} == "np.savez":
                args[0].write(b"partial")
            print("WRITING", file=sys.stderr, flush=True)
            time.sleep(60)
        if {target!r} == "np.savez":
            run.np.savez = slow
        else:
            run.compute_metrics = slow
        sys.argv = ["drake-mm", *sys.argv[1:]]
        from drake_mm.cli import console_main
        sys.exit(console_main())
    """
    out = tmp_path / "out"
    proc = _start_run(out, "trajectory_tracking", script=script)
    _wait_for(proc, "t =")
    proc.send_signal(signal.SIGTERM)
    _wait_for(proc, "WRITING")
    sent = time.time()
    proc.send_signal(signal.SIGTERM)
    if during == "the summary":
        _wait_for(proc, "exiting once the run's files are written")
        proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=30)
    assert time.time() - sent < 20  # not the 60 s of the write-out
    assert proc.returncode == 128 + signal.SIGTERM, stdout + stderr
    assert "Traceback" not in stderr
    if during == "the log":
        assert "still being written after 2 s" in stderr
    else:
        assert "SIGTERM again: exiting at once" in stderr
    assert not (out / "trajectory_tracking").exists()
    staged = list(out.glob(".trajectory_tracking.staging-*"))
    assert len(staged) == 1 and not list(staged[0].glob("*.tmp"))


def test_sighup_stops_a_run_in_this_process(tmp_path, monkeypatch):
    import os
    import threading
    import time

    from drake_mm.pipeline import run, stop_signals
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.station import Station

    sc = load_scenario(EXPERIMENTS / "trajectory_tracking.yaml")
    sc.duration = 30.0
    original = Station.set_initial_state

    def set_initial_state(self, context):  # SIGHUP once the run is 0.2 s in, however slow
        original(self, context)

        def hang_up():
            deadline = time.monotonic() + 120.0
            while context.get_time() < 0.2 and time.monotonic() < deadline:
                time.sleep(0.01)
            os.kill(os.getpid(), signal.SIGHUP)
        threading.Thread(target=hang_up, daemon=True).start()
    monkeypatch.setattr(Station, "set_initial_state", set_initial_state)
    with stop_signals.stop_signals():  # SIGHUP's default would end the test's process
        assert signal.getsignal(signal.SIGHUP) is stop_signals.on_stop_signal
        summary = run.run_scenario(sc, tmp_path, figures=False, progress=False)
    assert signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
    assert summary["complete"] is False and summary["signal"] == "SIGHUP"
    assert summary["stopped_because"].startswith("interrupted by SIGHUP at t = ")
    t = np.load(tmp_path / "trajectory_tracking" / "log.npz")["t"]
    assert 0 < t[-1] < 30.0


def test_an_ignored_signal_stays_ignored():
    from drake_mm.pipeline import stop_signals

    before = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # like nohup
    try:
        with stop_signals.stop_signals():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is stop_signals.on_stop_signal
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, before)


def test_a_run_from_a_worker_thread_installs_nothing(tmp_path):
    """Like a Dask worker thread: signal.signal would raise there; nothing is installed
    and the run completes."""
    import threading

    from drake_mm.pipeline import run, stop_signals
    from drake_mm.pipeline.scenario import load_scenario

    sc = load_scenario(EXPERIMENTS / "trajectory_tracking.yaml")
    sc.duration = 0.5
    results, handlers = [], []

    def work():
        try:
            with stop_signals.stop_signals():
                handlers.append(signal.getsignal(signal.SIGTERM))
                results.append(run.run_scenario(sc, tmp_path, figures=False,
                                                progress=False))
        except BaseException as err:  # noqa: BLE001 - reported below
            results.append(err)
    thread = threading.Thread(target=work)
    thread.start()
    thread.join(120)
    assert handlers == [signal.SIG_DFL]
    assert isinstance(results[0], dict) and results[0]["complete"], results


def test_watchdog_stops_a_run_beyond_its_bounds():
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.simulation import prepare_run, simulate

    sc = load_scenario(EXPERIMENTS / "trajectory_tracking.yaml")
    sc.duration = 5.0
    sc.guards.max_platform_speed = 0.1      # the run needs about 0.2 m/s
    context, wall, error = simulate(prepare_run(sc), progress=False)
    assert error is not None and "guards.max_platform_speed" in error
    assert 0.0 < context.get_time() < 5.0


def test_watchdog_flags_a_non_finite_state():
    from drake_mm.pipeline.guards import plant_state_problem
    from drake_mm.schema import GuardConfig

    layout = (0, 1, 2, 6, 7, 8, np.array([9, 10, 11]), ["x", "y", "psi", "a", "b", "c"])
    x = np.zeros(12)
    assert plant_state_problem(x, layout, GuardConfig(), 0.0) is None
    x[7] = np.inf
    assert "not finite" in plant_state_problem(x, layout, GuardConfig(), 1.0)
    x[7] = 0.0
    x[10] = 7.0
    assert "b rate" in plant_state_problem(x, layout, GuardConfig(), 1.0)
