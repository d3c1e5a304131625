"""Contacts of the robot with obstacles are detected, stop (or not) the run, and are
reported: summary.json's ``collisions``, the one-line result, the exit status.

The runs: the platform (0.508 m long box, its centre on the reference point) starts at
x = 0, heading along +x, and tracks a straight line at 0.2 m/s; a cylinder of radius
0.1 m at x = 1.0 that the range sensor does not see (``appear_time`` after the run).
By hand: the box's front face (x + 0.254) meets the cylinder (x = 0.9) when the
reference point is at x = 0.646 m, at about 0.646 / 0.2 = 3.23 s.  Beside the line,
the cylinder at y = 0.3985 passes 0.3985 - 0.1 - 0.2485 = 0.050 m from the box's side.
"""

import contextlib
import io
import json

import numpy as np
import pytest
from collision_cases import line_text   # tests/collision_cases.py

from drake_mm import cli
from drake_mm.analysis.metrics import platform_clearance
from drake_mm.pipeline.collisions import EXIT_COLLISION
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.robot.kinematics import shared_kinematics
from drake_mm.schema import GuardConfig, Obstacle

FRONT = 0.508 / 2                        # the box's front face ahead of the reference point
HALF_WIDTH = 0.497 / 2
R_CYL, X_CYL = 0.1, 1.0
X_CONTACT = X_CYL - R_CYL - FRONT        # 0.646 m
Y_BESIDE = 0.3985
CLEARANCE_BESIDE = Y_BESIDE - R_CYL - HALF_WIDTH   # 0.050 m


def _scenario_text(name, y_obstacle, on_collision, far=False):
    return line_text(name, y_obstacle, on_collision, far)


RUNS = {"into_stop": (0.0, "stop"), "into_continue": (0.0, "continue"),
        "beside": (Y_BESIDE, "continue"), "into_continue_far": (0.0, "continue", True),
        "beside_far": (Y_BESIDE, "continue", True)}


def _cli(args):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli.main(args)
    return status, out.getvalue()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("collisions")
    files = []
    for name, (y, mode, *far) in RUNS.items():
        path = folder / f"{name}.yaml"
        path.write_text(_scenario_text(name, y, mode, *far))
        files.append(str(path))
    status, text = _cli(["run", *files, "--out", str(folder / "out"), "--no-figures", "-q"])
    summaries = {n: json.loads((folder / "out" / n / "summary.json").read_text())
                 for n in RUNS}
    logs = {n: dict(np.load(folder / "out" / n / "log.npz")) for n in RUNS}
    return {"status": status, "text": text, "summaries": summaries, "logs": logs,
            "folder": folder, "files": dict(zip(RUNS, files))}


def _contact_time_by_hand(log):
    """The time the reference point reaches x = X_CONTACT, extrapolated at the speed of
    the last two logged samples before it (free motion; at the contact the platform
    stops within milliseconds, so interpolating across it would be late)."""
    x, t = log["q"][:, 0], log["t"]
    k = int(np.argmax(x >= X_CONTACT)) if np.any(x >= X_CONTACT) else len(x)
    assert k >= 2
    speed = (x[k - 1] - x[k - 2]) / (t[k - 1] - t[k - 2])
    return t[k - 1] + (X_CONTACT - x[k - 1]) / speed


def test_stop_mode_stops_at_the_contact(runs):
    s = runs["summaries"]["into_stop"]
    assert s["complete"] is False
    (c,) = s["collisions"]
    assert (c["obstacle"], c["obstacle_name"], c["body"]) == (0, "obstacle_0", "platform")
    # The log (every 50 ms, up to the stop) gives the time the box's front face reaches
    # the cylinder: within one check (1 ms) and the extrapolation over < 50 ms (the
    # platform is straight on the line: |y|, |psi| tiny).
    t_hand = _contact_time_by_hand(runs["logs"]["into_stop"])
    assert abs(c["t_start"] - t_hand) <= 2e-3, (c["t_start"], t_hand)
    assert abs(c["t_start"] - X_CONTACT / 0.2) < 0.3      # the speed-and-gap estimate
    assert c["t_end"] == c["t_start"]
    assert s["simulated_s"] <= c["t_start"] + 1e-9
    # At the first check in contact the box has gone in at most u * 1 ms.
    u_max = np.max(np.abs(runs["logs"]["into_continue"]["v"][:, 0]))
    assert 0.0 <= c["max_penetration_m"] <= u_max * 1e-3 + 1e-6
    reason = s["stopped_because"]
    assert "obstacle_0" in reason and "platform" in reason
    assert f"t = {c['t_start']:.3f} s" in reason and "penetration" in reason
    assert s["metrics"]["min_clearance_m"] <= 0.0


def test_continue_mode_records_the_episode(runs):
    s = runs["summaries"]["into_continue"]
    assert s["complete"] is True
    (c,) = s["collisions"]
    assert c["t_start"] == runs["summaries"]["into_stop"]["collisions"][0]["t_start"]
    assert c["t_end"] == pytest.approx(5.0)     # pushed against the cylinder to the end
    assert 0.0 < c["max_penetration_m"] < 0.01  # compliant contact: millimetres
    # The logged poses in the episode overlap the cylinder by the clearance's own
    # computation (a scene graph of its own, from q alone).
    log = runs["logs"]["into_continue"]
    inside = log["t"] > c["t_start"] + 0.1
    shapes = shared_kinematics().platform_collision_shapes()
    obstacle = Obstacle(shape="cylinder", position=[X_CYL, 0.0], radius=R_CYL, height=0.25)
    clearance = platform_clearance(log["q"][inside], shapes, [obstacle])
    assert np.all(clearance <= 0.0)
    assert -clearance.min() <= c["max_penetration_m"] + 1e-9
    assert s["metrics"]["min_clearance_m"] == pytest.approx(-c["max_penetration_m"])


def test_more_obstacles_far_away_change_nothing(runs):
    """With several robot-obstacle pairs the monitor asks the scene graph for all of them
    at once, culling those farther than the smallest distance seen: the same episode,
    to the last digit, and the same clearance as with the one obstacle."""
    for name in ("into_continue", "beside"):
        one, many = (runs["summaries"][n] for n in (name, f"{name}_far"))
        assert many["collisions"] == one["collisions"]
        assert many["metrics"]["min_clearance_m"] == one["metrics"]["min_clearance_m"]


def test_passing_at_a_known_clearance_reports_none(runs):
    s = runs["summaries"]["beside"]
    assert s["complete"] is True and s["collisions"] == []
    assert s["metrics"]["min_clearance_m"] == pytest.approx(CLEARANCE_BESIDE, abs=2e-3)


def test_clearance_positive_exactly_when_no_collision(runs):
    for name, s in runs["summaries"].items():
        assert (s["metrics"]["min_clearance_m"] > 0.0) == (not s["collisions"]), name


def test_cli_result_line_and_exit_status(runs):
    assert runs["status"] == EXIT_COLLISION == 4
    lines = {line.split(":")[0].strip(): line for line in runs["text"].splitlines()
             if ":" in line}
    assert "COLLISION: 1 contact(s), first platform with obstacle_0 at t = " \
        in lines["into_stop"]
    assert "COLLISION" in lines["into_continue"]
    assert "COLLISION" not in lines["beside"]
    assert "4    collision" in cli.EXIT_STATUS_HELP
    status, text = _cli(["run", runs["files"]["beside"], "--out",
                         str(runs["folder"] / "out2"), "--no-figures", "-q"])
    assert status == 0, text


def test_on_collision_is_checked():
    with pytest.raises(ValueError, match=r"guards.on_collision = 'ignore': allowed"):
        GuardConfig(on_collision="ignore").validate()
    with pytest.raises(ValueError, match=r"guards.collision_tolerance = -0.01: must be >= 0"):
        GuardConfig(collision_tolerance=-0.01).validate()
    with pytest.raises(ValueError, match=r"guards.collision_check_period = 0"):
        GuardConfig(collision_check_period=0).validate()


def test_scenario_file_option(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(_scenario_text("s", 0.0, "continue"))
    assert load_scenario(path).guards.on_collision == "continue"


def test_sweep_row_counts_the_contacts(runs):
    """results.csv (the sweep engine's row of a run) has the number of contacts and of
    v_ref samples beyond the firmware limits."""
    from drake_mm.studies.sweep.batch import requests_from_scenarios
    from drake_mm.studies.sweep.results import row_from_result
    from drake_mm.studies.sweep.worker import execute_run

    (req,) = requests_from_scenarios([load_scenario(runs["files"]["into_continue"])])
    result = execute_run(req.scenario_yaml)
    assert result["outcome"] == "ran", result.get("traceback")
    result.update(worker="here", worker_pid=0, worker_rss_mb=0.0, tries=1, wall_s=0.0)
    row = row_from_result(req, result, attempts=1)
    s = runs["summaries"]["into_continue"]
    assert row["status"] == "complete" and row["collisions"] == 1
    assert row["v_ref_limit_events"] == s["v_ref_limit_events"]["count"] > 0
    assert row["v_c_limit_events"] == 0


def test_run_with_jobs_exits_4_on_a_collision_in_continue_mode(tmp_path):
    """``drake-mm run --jobs 1`` (the sweep engine's path): a run that touched an obstacle
    and went on (``on_collision: continue``) is complete, yet the exit status is 4."""
    import subprocess
    import sys
    from pathlib import Path

    scenario = Path(__file__).resolve().parents[1] / "drake_mm" / "scenarios" / "blocked_platform.yaml"
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run", str(scenario), "--jobs",
                          "1", "--duration", "8", "--no-figures", "-q", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert res.returncode == EXIT_COLLISION, res.stdout[-1500:] + res.stderr[-1500:]
    summary = json.loads((tmp_path / "out" / "blocked_platform" / "summary.json").read_text())
    assert summary["complete"] is True and summary["collisions"]
