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
