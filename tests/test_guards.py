"""Run-time guards: NaN/inf and divergence stop a run cleanly; nothing is lost."""

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from oracles import CallableTrajectory  # test-only trajectory

from drake_mm.common.errors import NonFiniteSignal
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.references import TrajectoryReference
from drake_mm.schema import KinematicControllerParams

EXPERIMENTS = Path(__file__).resolve().parent.parent / "experiments"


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
        from drake_mm.pipeline import run
        sc = load_scenario("{EXPERIMENTS / 'trajectory_tracking.yaml'}"); sc.duration = 1
        prepared = run.prepare_run(sc)
        st = prepared.station
        orig = st.set_initial_state
        def poisoned(context):
            orig(context)
            comp = st.system("dynamic_compensator")
            comp.GetMyMutableContextFromRoot(context).SetContinuousState(np.full(6, np.nan))
        st.set_initial_state = poisoned
        ctx, wall, err = run.simulate(prepared, progress=False)
        print("ERROR:", err)
    """)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "dynamic_compensator.chi_hat" in res.stdout


def test_divergence_stops_the_run_and_keeps_the_log(tmp_path):
    scenario = tmp_path / "tight.yaml"
    text = (EXPERIMENTS / "trajectory_tracking.yaml").read_text()
    # Start on the trajectory (|h~(0)| = 19 mm); the error grows to ~36 mm at 6 s as the
    # platform picks up speed, beyond the 30 mm allowed here.
    text = text.replace("name: trajectory_tracking", "name: tight")
    text = "\n".join(line for line in text.splitlines() if not line.startswith("initial_q:"))
    scenario.write_text(text + "\ninitial_q: [-0.43, 0.0, 0.0, 0.0, 0.6065, -1.2346]\n"
                        "guards:\n  max_error: 0.03\n")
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


def test_ctrl_c_keeps_the_log_and_says_why(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "drake_mm", "run",
                             str(EXPERIMENTS / "trajectory_tracking.yaml"), "--out", str(out),
                             "--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    # Wait until the simulation is under way (the progress line), then interrupt.
    deadline = time.time() + 120
    line = ""
    while time.time() < deadline and "t =" not in line:
        line = proc.stderr.readline()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stdout + stderr
    run_dir = out / "trajectory_tracking"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is False and "interrupted" in summary["stopped_because"]
    log = np.load(run_dir / "log.npz")
    assert len(log["t"]) > 10
    assert not list(run_dir.glob("*.tmp"))
    assert "Traceback" not in stderr


def test_watchdog_stops_a_run_beyond_its_bounds():
    from drake_mm.pipeline.run import prepare_run, simulate
    from drake_mm.pipeline.scenario import load_scenario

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
