"""The layout study's success rule and the layouts' room rule, on hand-made cases."""

import math

import numpy as np
import pytest

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.studies.avoidance_study import judge
from drake_mm.studies.layouts import ObstacleLayout, obstacle_layout

GOOD = {"run_id": "run0000", "status": "complete", "stopped_because": "",
        "collisions": 0, "min_clearance_m": 0.12, "rms_error_last_15pct_m": 0.004}


def test_a_complete_clear_accurate_run_succeeds():
    assert judge(GOOD) == []


@pytest.mark.parametrize("change, why", [
    ({"status": "stopped", "stopped_because": "collision"}, "stopped"),
    ({"collisions": 1}, "contact"),
    ({"min_clearance_m": -0.0001}, "contact"),
    ({"min_clearance_m": 0.0}, "contact"),
    ({"min_clearance_m": None}, "contact"),          # not measured: not a success
    ({"rms_error_last_15pct_m": 0.0101}, "RMS"),
    ({"rms_error_last_15pct_m": None}, "RMS"),
])
def test_each_broken_condition_fails(change, why):
    reasons = judge({**GOOD, **change})
    assert len(reasons) == 1 and why in reasons[0]


def test_the_limit_itself_succeeds():
    assert judge({**GOOD, "rms_error_last_15pct_m": 0.010}) == []


def test_layouts_leave_room_for_the_platform_between_obstacles():
    sc = load_scenario(experiment_path("trajectory_tracking"))
    params = ObstacleLayout(count=[4, 4], shapes=["cylinder"], sides="alternate")
    width = 0.497                                  # the platform box's smaller side
    gaps = []
    for seed in range(15):
        obs = obstacle_layout(sc, params, np.random.default_rng(seed))
        for i, a in enumerate(obs):
            for b in obs[i + 1:]:
                gaps.append(math.dist(a.position, b.position) - a.radius - b.radius)
    assert min(gaps) >= width + 2 * params.margin - 1e-9
    # Without the rule, closer pairs are drawn.
    params.room = False
    gaps = []
    for seed in range(15):
        obs = obstacle_layout(sc, params, np.random.default_rng(seed))
        gaps += [math.dist(a.position, b.position) - a.radius - b.radius
                 for i, a in enumerate(obs) for b in obs[i + 1:]]
    assert min(gaps) < width + 2 * params.margin


def test_the_report_and_its_table_on_hand_made_rows(tmp_path):
    """Four rows written as results.csv: the rates per reference and per obstacle count,
    the contacts, the stops and the firmware line, counted by hand."""
    from drake_mm.docs.tables import layout_numbers, layout_table
    from drake_mm.studies.avoidance_study import main
    from drake_mm.studies.sweep.results import write_csv

    rows = [
        {**GOOD, "index": 0, "case": "line", "obstacles": 2, "v_ref_over_firmware_samples": 0,
         "v_ref_firmware_peak_ratio": 0.9},
        {**GOOD, "index": 1, "run_id": "run0001", "case": "line", "obstacles": 3,
         "rms_error_last_15pct_m": 0.02, "v_ref_firmware_peak_ratio": 1.0},
        {**GOOD, "index": 2, "run_id": "run0002", "case": "path", "obstacles": 2,
         "status": "blocked", "stopped_because": "safety layer: blocked",
         "min_clearance_m": 0.05},
        {**GOOD, "index": 3, "run_id": "run0003", "case": "path", "obstacles": 3,
         "min_clearance_m": 0.3, "v_ref_limit_events": 7},
    ]
    write_csv(tmp_path / "results.csv", rows, ["case", "obstacles"])
    (tmp_path / "runs").mkdir()
    from drake_mm.studies.avoidance_study import study_report

    report = study_report(tmp_path, figures=False)
    assert report["overall"] == {"runs": 4, "successes": 2, "rate": 0.5}
    assert report["per_obstacle_count"]["2"]["successes"] == 1
    assert report["per_obstacle_count"]["3"] == {"runs": 2, "successes": 1, "rate": 0.5}
    assert report["stopped"] == {"blocked": 1, "complete": 3}
    assert report["contacts"] == 0 and report["v_ref_firmware_peak_ratio"] == 1.0
    assert report["rms_last_15pct_of_failed_complete_m"] == [0.02]
    table = layout_table(layout_numbers(tmp_path))
    assert "| line | 2 | 1 | 50.0 % |" in table and "| all | 4 | 2 | **50.0 %** |" in table
    assert "| success | 1 / 2 (50.0 %) | 1 / 2 (50.0 %) |" in table
    assert "Stopped before the end: 1 (1 blocked)" in table
    assert "minimum 50 mm" in table and "maximum 300 mm" in table
    assert "limit event, in 1 runs" in table
    # the rate is the study's result: exit 0, unless a gate is asked for
    assert main([str(tmp_path), "--no-figures"]) == 0
    assert main([str(tmp_path), "--no-figures", "--min-rate", "0.95"]) == 1
