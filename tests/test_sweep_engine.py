"""The sweep engine without a cluster: a run in its own process, the metrics a sweep
adds, results.csv, the final table, the progress lines, the fault table's format.

Numbers are worked out by hand or with numpy from the definitions in the docstrings.
"""

import io
import math
import os

import numpy as np
import pytest

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import dump_scenario, load_scenario
from drake_mm.studies.fault_table import markdown
from drake_mm.analysis.metrics import true_error_metrics
from drake_mm.studies.sweep.progress import Progress
from drake_mm.studies.sweep.report import format_table
from drake_mm.studies.sweep.results import read_csv, write_csv
from drake_mm.studies.sweep.worker import execute_isolated, execute_run


def abort_if_marked(scenario_yaml, figures=False, html=False):
    """A runner that aborts its process (like a failed C++ assertion in pydrake) for a
    scenario named ``abort_me``; used here and by tests/test_sweep_cluster.py."""
    if "name: abort_me\n" in scenario_yaml:
        os.abort()
    return execute_run(scenario_yaml, figures, html)


def _scenario_text(name, duration=1.0):
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.name, sc.duration = name, duration
    return dump_scenario(sc)


def test_true_error_metrics_against_hand_numbers():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    h_d = np.zeros((4, 3))
    h = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.0], [0.0, 2.0, 0.0], [1.0, 0.0, 0.0]])
    v_c = np.array([[1.0, 0.0, 9.0], [0.0, 0.0, 9.0], [0.0, 3.0, 9.0], [4.0, 0.0, 9.0]])
    v = np.zeros((4, 3))
    m = true_error_metrics({"t": t, "h_d": h_d, "h": h, "v_c": v_c, "v": v})
    # |h_d - h| = 5, 1, 2, 1; second half: t >= 1.5 -> samples 2, 3
    assert m["true_rms_error_m"] == pytest.approx(math.sqrt((25 + 1 + 4 + 1) / 4))
    assert m["true_rms_error_second_half_m"] == pytest.approx(math.sqrt((4 + 1) / 2))
    # platform |v_c - v| (first two channels only) = 1, 0, 3, 4; second half: 3, 4
    assert m["rms_v_tilde_second_half"] == pytest.approx(math.sqrt((9 + 16) / 2))
    assert true_error_metrics({"t": t[:1], "h_d": h_d[:1], "h": h[:1], "v_c": v_c[:1],
                               "v": v[:1]}) == {}


def test_a_run_in_its_own_process_and_a_crashing_one():
    ok = execute_isolated(_scenario_text("one_second"))
    assert ok["outcome"] == "ran", ok.get("reason")
    assert ok["tries"] == 1 and ok["run_pid"] != os.getpid()
    assert ok["summary"]["complete"] and ok["summary"]["simulated_s"] == pytest.approx(1.0)
    assert {"log.npz", "summary.json", "scenario.yaml"} <= set(ok["files"])
    log = np.load(io.BytesIO(ok["files"]["log.npz"]))
    e = np.linalg.norm(log["h_d"] - log["h"], axis=1)
    assert ok["run_metrics"]["true_rms_error_m"] == pytest.approx(np.sqrt(np.mean(e ** 2)))
    crashed = execute_isolated(_scenario_text("abort_me"), runner=abort_if_marked)
    assert crashed["outcome"] == "crashed" and crashed["tries"] == 2
    assert "SIGABRT" in crashed["reason"] and "2 tries" in crashed["reason"]
    # The worker process itself is untouched and runs the next one.
    again = execute_isolated(_scenario_text("after"), runner=abort_if_marked)
    assert again["outcome"] == "ran" and again["worker_pid"] == os.getpid()


def test_a_run_that_raises_is_reported_not_raised():
    text = _scenario_text("bad").replace("duration: 1.0", "duration: -1.0")
    result = execute_isolated(text)
    assert result["outcome"] == "error" and result["tries"] == 1
    assert "duration" in result["reason"]


def test_a_resolved_run_is_not_checked_again_in_the_worker(monkeypatch):
    """What a batch submits is resolved (resolved=True): the worker rebuilds the facts
    and runs it without the checks; unresolved text is checked there."""
    import drake_mm.pipeline.resolve as resolve_module

    def refuse(*args, **kwargs):
        raise AssertionError("checked again")

    monkeypatch.setattr(resolve_module, "check_scenario", refuse)
    ran = execute_run(_scenario_text("trusted", duration=0.05), resolved=True)
    assert ran["outcome"] == "ran", ran.get("reason")
    checked = execute_run(_scenario_text("checked", duration=0.05))
    assert checked["outcome"] == "error" and "checked again" in checked["reason"]


def test_a_batch_resolves_a_request_before_submitting_it(tmp_path):
    """An unresolved request (built by hand) is resolved in the batch's process: one its
    model refuses is an invalid row, never submitted."""
    from drake_mm.studies.sweep.batch import run_batch
    from drake_mm.studies.sweep_spec import RunRequest, scenario_key

    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.name, sc.duration = "run0000", 1.0
    sc.initial_q = [0.0, 0.0, 0.0, 0.0, 5.0, 0.0]       # theta_2 beyond its joint limit
    text = dump_scenario(sc)
    req = RunRequest(index=0, run_id="run0000", scenario=sc, scenario_yaml=text,
                     key=scenario_key(text), values={})
    result = run_batch([req], tmp_path / "runs", workers=1, progress=False,
                       runner=_never)
    (row,) = result.rows
    assert row["status"] == "invalid" and "initial_q" in row["stopped_because"]


def _never(*args):
    raise AssertionError("submitted")


def test_csv_round_trip(tmp_path):
    rows = [{"index": 0, "run_id": "run0000", "compensator.mode": "adaptive",
             "initial_q": [0.1, -0.2], "status": "complete", "complete": True,
             "stopped_because": "", "rms_v_tilde": 0.0123, "min_obstacle_distance_m":
             math.inf, "key": "abc"},
            {"index": 1, "run_id": "run0001", "compensator.mode": "none",
             "initial_q": [0.3, 0.4], "status": "stopped", "complete": False,
             "stopped_because": "watchdog: diverged, at t = 3 s", "key": "def",
             "extra": 7}]
    write_csv(tmp_path / "r.csv", rows, ["compensator.mode", "initial_q"])
    header = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["index", "run_id", "compensator.mode", "initial_q"]
    assert header[-1] == "key"
    back = read_csv(tmp_path / "r.csv")
    assert back[0]["initial_q"] == [0.1, -0.2] and back[0]["complete"] is True
    assert back[0]["rms_v_tilde"] == 0.0123 and back[0]["min_obstacle_distance_m"] == math.inf
    assert back[1]["stopped_because"] == "watchdog: diverged, at t = 3 s"
    assert back[1]["rms_v_tilde"] is None and back[1]["extra"] == 7
    assert back[0]["extra"] is None


def _row(mode, err, status="complete", **kw):
    return {"run_id": "r", "compensator.mode": mode, "compensator.initial_error": err,
            "status": status, "rms_v_tilde": kw.get("v"), "sample": kw.get("k", 0)}


def test_final_table_medians_over_complete_runs():
    rows = [_row("adaptive", 0.3, v=0.001), _row("adaptive", 0.3, v=0.003),
            _row("adaptive", 0.3, v=0.010, status="stopped"),
            _row("adaptive", 0.3, v=0.002), _row("none", 0.3, v=0.020),
            _row("none", 0.3, status="crashed")]
    text = format_table(rows, ["compensator.mode", "compensator.initial_error"],
                        ["rms_v_tilde"])
    lines = text.splitlines()
    assert "runs" in lines[0] and "RMS ‖ṽ‖ (mm/s)" in lines[0]
    # adaptive: 4 runs, 3 complete, 0 failed, median of 1, 3, 2 mm/s = 2
    assert lines[1].split() == ["adaptive", "0.3", "4", "3", "0", "2"]
    # none: 2 runs, 1 complete, 1 failed (crashed), median 20 mm/s
    assert lines[2].split() == ["none", "0.3", "2", "1", "1", "20"]
    many = [_row("adaptive", e, v=0.001) for e in range(50)]
    assert format_table(many, ["compensator.initial_error"], ["rms_v_tilde"],
                        max_rows=10).splitlines()[-1] == "... 40 more line(s) in results.csv"


def test_progress_lines_off_a_terminal():
    stream = io.StringIO()
    p = Progress(3, stream=stream)
    p.update({"run_id": "run0000", "status": "complete", "wall_s": 2.0, "attempts": 1})
    p.update({"run_id": "run0001", "status": "crashed", "stopped_because": "SIGABRT",
              "wall_s": 1.0, "attempts": 1, "tries": 2})
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("[1/3] run0000 complete, 2.0 s | done 1, failed 0, ETA ")
    assert lines[1].startswith("[2/3] run0001 crashed: SIGABRT, 1.0 s, tried 2x | done 2, "
                               "failed 1, ETA ")


def test_progress_bar_on_a_terminal():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    p = Progress(2, stream=stream)
    for status in ("complete", "error"):
        p.update({"run_id": "r", "status": status})
    p.close()
    text = stream.getvalue()
    assert "2/2" in text and "failed 1" in text and "\r" in text   # a tqdm bar, redrawn
    assert "[1/2]" not in text                                     # not the plain lines


def test_fault_table_markdown():
    rows = []
    for mode, k in (("adaptive", 1), ("fixed", 2), ("none", 3)):
        rows.append({"case": "payload", "compensator.mode": mode,
                     "status": "complete" if mode != "fixed" else "stopped",
                     "true_rms_error_second_half_m": 0.001 * k, "rms_v_tilde": 0.01 * k,
                     "rms_v_tilde_second_half": 0.002 * k, "v_ref_peak_ratio": 0.1 * k})
    rows.append({"case": "noise", "compensator.mode": "adaptive", "status": "error"})
    text = markdown(rows, ["payload", "noise"])
    lines = text.splitlines()
    assert lines[0].startswith("| case | RMS ‖h̃‖, 2nd half (mm) |")
    assert lines[2] == ("| payload | 1.0 / 2.0† / 3.0 | 10.0 / 20.0† / 30.0 | "
                        "2.0 / 4.0† / 6.0 | 0.10 / 0.20† / 0.30 |")
    assert lines[3] == "| noise | – / – / – | – / – / – | – / – / – | – / – / – |"


@pytest.mark.parametrize("text, args, words", [
    ("base: trajectory_tracking\ngrid:\n  - {field: compensator.intial_error, values: [0.1]}\n",
     [], ["grid[0]", "'intial_error'"]),
    ("base: trajectory_tracking\nsampels: 3\n", [], ["sampels"]),
    ("base: no_such_experiment\n", [], ["no_such_experiment"]),
    ("base: trajectory_tracking\n", ["--workers", "0"], ["--workers = 0"]),
    ("base: trajectory_tracking\n", ["--duration", "-1"], ["--duration = -1"]),
])
def test_bad_sweep_input_exits_2_before_anything_runs(tmp_path, capsys, text, args, words):
    from drake_mm.cli import main

    sweep = tmp_path / "s.yaml"
    sweep.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert not (out / "runs").exists()
