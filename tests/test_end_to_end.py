"""End to end: the paper's four experiments through the CLI, metrics asserted.

Runs the four experiments of ``drake-mm run-paper`` through ``drake-mm run``, two
subprocesses side by side (one per core; about 25 s on a 2-core machine), and checks each run's summary.json and log.npz against what the paper's
experiments must show on our plant (30 % initial parameter error, adaptive
compensation).
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_mm.cli import SCENARIOS_DIR, PAPER_EXPERIMENTS

PAPER = ["point_stabilization", "trajectory_tracking", "path_following", "obstacle_avoidance"]


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert PAPER == list(PAPER_EXPERIMENTS)  # what run-paper runs
    halves = [PAPER[:2], PAPER[2:]]
    procs = [subprocess.Popen([sys.executable, "-m", "drake_mm", "run",
                               *[str(SCENARIOS_DIR / f"{n}.yaml") for n in half],
                               "--out", str(out)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for half in halves]
    for proc in procs:
        stdout, stderr = proc.communicate(timeout=1200)
        assert proc.returncode == 0, stdout + stderr
    runs = {}
    for name in PAPER:
        d = out / name
        runs[name] = {"dir": d, "summary": json.loads((d / "summary.json").read_text()),
                      "log": dict(np.load(d / "log.npz"))}
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("name", PAPER)
def test_common_requirements(paper_runs, name):
    run = paper_runs[name]
    s, m, log = run["summary"], run["summary"]["metrics"], run["log"]
    assert s["complete"]
    # Every command sample within the limits, no scaling needed.
    limits = np.array([1.0, 2.0, 1.5, 1.5, 1.5])
    assert np.all(np.abs(log["v_c"]) <= limits + 1e-12)
    assert m["scaling_count"] == 0 and m["damped_count"] == 0
    # chi_hat settles: relative change over the last 10 % < 5 %.  The plant is not
    # exactly model (3), so chi_hat keeps following it a little; the paper's Note 1
    # does not ask chi_hat to converge.
    t, chi = log["t"], log["chi_hat"]
    k = np.searchsorted(t, 0.9 * t[-1])
    assert np.linalg.norm(chi[-1] - chi[k]) / np.linalg.norm(chi[-1]) < 0.05
    # Slip within the robot's bound.
    assert np.all(np.abs(log["slip"]) <= 0.01 * np.abs(log["v"][:, 0]) + 0.002)
    # Outputs.
    for f in ("log.npz", "scenario.yaml", "summary.json", "diagram.dot"):
        assert (run["dir"] / f).exists()
    pngs = list(run["dir"].glob("*.png"))
    assert len(pngs) >= 5
    assert s["real_time_factor"] > 0 and "drake" in s["versions"]


@pytest.mark.slow
def test_point_stabilization(paper_runs):
    log = paper_runs["point_stabilization"]["log"]
    assert np.linalg.norm(log["h_d"][-1] - log["h"][-1]) <= 0.005
    assert np.linalg.norm(log["h_tilde"][-1]) <= 1e-4   # target: final <= 0.1 mm (0.071)
    np.testing.assert_allclose(log["h_d"][-1], [3.0, -2.0, 0.55])
    # theta_1 turns toward pi through the null space: more than halfway there.
    assert (log["q"][-1, 3] - 0.0) / np.pi > 0.5


@pytest.mark.slow
def test_trajectory_tracking(paper_runs):
    log = paper_runs["trajectory_tracking"]["log"]
    t = log["t"]
    e = np.linalg.norm(log["h_tilde"], axis=1)[t >= t[-1] / 2]
    assert np.sqrt(np.mean(e ** 2)) <= 0.002   # the control-quality target (1.71 mm)
    # The reference is the paper's: h_d = [0.15 t, sin(pi t / 17), 0.47].
    np.testing.assert_allclose(log["h_d"][-1], [0.15 * t[-1], np.sin(np.pi * t[-1] / 17), 0.47],
                               atol=1e-9)


@pytest.mark.slow
def test_path_following(paper_runs):
    log = paper_runs["path_following"]["log"]
    t = log["t"]
    half = t >= t[-1] / 2
    assert np.sqrt(np.mean(log["rho"][half] ** 2)) <= 0.002   # the 2 mm target
    # |h_dot| follows |v_hd| once on the path, and |v_hd| drops when the error is large.
    speed = np.linalg.norm(np.gradient(log["h"], t, axis=0), axis=1)
    v_hd = np.linalg.norm(log["v_hd"], axis=1)
    assert abs(np.mean(speed[half]) - np.mean(v_hd[half])) < 0.1 * np.mean(v_hd[half])
    big = log["rho"] > 0.05
    assert big.any()
    assert v_hd[big].max() < 0.2 / (1 + 5 * 0.05) + 1e-9


@pytest.mark.slow
def test_obstacle_avoidance(paper_runs):
    log = paper_runs["obstacle_avoidance"]["log"]
    t = log["t"]
    # The platform's collision geometry never touches the obstacle.
    assert np.min(log["d"]) > 0.0
    # The obstacle was seen and avoided through the null space.
    assert np.max(np.abs(log["v_obs"][:, 1])) > 0.1
    e = np.linalg.norm(log["h_tilde"], axis=1)
    # Bounded while going round it, back to the tracking level afterwards.
    seen = np.isfinite(log["d"]) & (log["d"] < 1.0)   # inside the interaction zone r
    first = np.nonzero(seen)[0][0]
    # No growth while avoiding: never more than 20 mm above the error at entry.
    assert e[seen].max() <= e[first] + 0.02
    after = t > t[np.nonzero(seen)[0][-1]] + 10.0
    assert np.sqrt(np.mean(e[after] ** 2)) <= 0.010
    half = t >= t[-1] / 2
    assert np.sqrt(np.mean(e[half] ** 2)) <= 0.003   # the 3 mm target


def test_run_paper_runs_the_four_experiments(tmp_path):
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run-paper", "--out",
                          str(tmp_path), "--duration", "0.2", "--no-figures"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    for name in PAPER:
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert summary["complete"] and summary["simulated_s"] == pytest.approx(0.2)
