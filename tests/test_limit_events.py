"""Samples of v_ref beyond the firmware limits (and of v_c beyond the controller's
limits) are counted and reported, nothing clamped by it."""

import contextlib
import io
import json

import numpy as np
import pytest

from drake_mm import cli
from drake_mm.pipeline.collisions import EXIT_COLLISION
from drake_mm.pipeline.limit_events import LimitEvents, channel_names, describe_events
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import collect_log, prepare_run, run_events, simulate


def test_counts_by_hand():
    ev = LimitEvents([1.0, 2.0], ["u", "omega"], 0.1)
    # t = 0 twice (a forced publish and the periodic one): counted once.
    ev.add([0.0, 0.0, 0.1, 0.2], [[0.5, 0.0], [0.5, 0.0], [1.5, 1.0], [0.2, -5.0]])
    ev.add([0.3, 0.4], [[-0.9, 1.9], [1.0, 2.0]])     # on the limits: not beyond
    s = ev.summary()
    assert s["samples"] == 5 and s["count"] == 2
    assert s["first_time"] == pytest.approx(0.1)
    assert s["peak_ratio"] == pytest.approx(2.5)      # |-5| / 2
    assert (s["channel"], s["peak_time"]) == ("omega", pytest.approx(0.2))
    assert s["sample_period_s"] == 0.1
    text = describe_events("v_ref", s)
    assert text == ("v_ref beyond the limits in 2 of 5 samples from t = 0.10 s, peak "
                    "2.50 x (omega)")
    quiet = LimitEvents([1.0, 2.0], ["u", "omega"], 0.1)
    quiet.add([0.0], [[0.1, 0.1]])
    assert quiet.summary()["first_time"] is None and describe_events("v_ref",
                                                                      quiet.summary()) == ""
    assert channel_names(3) == ["u", "omega", "theta1_dot", "theta2_dot", "theta3_dot"]


PUSH = """
name: push
duration: 5.0
initial_q: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]
reference:
  problem: trajectory_tracking
  curve: waypoints
  waypoints: [[0.43026693, 0.0, 0.48932733], [0.93026693, 0.0, 0.48932733],
              [1.43026693, 0.0, 0.48932733]]
  waypoint_times: [0.0, 2.5, 5.0]
obstacles:
  - {shape: cylinder, position: [1.0, 0.0], radius: 0.1, height: 0.25, appear_time: 1000.0}
guards: {on_collision: continue}
"""


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    """The platform pushed into a cylinder it does not see from t = 3.1 s: the
    compensator's v_ref grows beyond the firmware limits."""
    folder = tmp_path_factory.mktemp("limits")
    path = folder / "push.yaml"
    path.write_text(PUSH)
    sc = load_scenario(path)
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    assert error is None
    return sc, run, collect_log(run, context), run_events(run), path, folder


def test_every_plant_step_is_sampled(pushed):
    sc, _, log, events, *_ = pushed
    ev = events["v_ref_limit_events"]
    assert ev["sample_period_s"] == sc.robot.time_step == 1e-3
    assert ev["samples"] == round(sc.duration / sc.robot.time_step) + 1   # 0 .. 5 s
    assert events["v_c_limit_events"]["samples"] == round(sc.duration / 0.01) + 1
    np.testing.assert_allclose(ev["limits"], log["firmware_limits"])


def test_v_ref_events_contain_the_logged_samples(pushed):
    """The logged samples (every 50 ms) are among the counted ones (every 1 ms): their
    count, first time and peak bound the events' from below / above.  What is counted
    is the compensator's demand; the v_ref it sends saturates at the same limits."""
    _, _, log, events, *_ = pushed
    ev = events["v_ref_limit_events"]
    assert np.all(np.abs(log["v_ref"]) <= log["firmware_limits"] * (1 + 1e-12))
    ratio = np.abs(log["v_ref_demand"]) / log["firmware_limits"]
    over = np.max(ratio, axis=1) > 1.0
    assert over.sum() >= 5                  # the pushed platform asks far beyond
    assert ev["count"] >= over.sum()
    assert ev["first_time"] <= log["t"][np.argmax(over)] + 1e-9
    assert ev["first_time"] > events["collisions"][0]["t_start"]   # after the contact
    assert ev["peak_ratio"] >= ratio.max() - 1e-12
    assert ev["channel"] == "u"
    # v_c is scaled to the controller's limits by the controller: never beyond.
    assert events["v_c_limit_events"]["count"] == 0
    assert events["v_c_limit_events"]["peak_ratio"] <= 1.0 + 1e-12


def test_summary_and_cli_line(pushed):
    *_, path, folder = pushed
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli.main(["run", str(path), "--out", str(folder / "out"), "--no-figures",
                           "-q"])
    assert status == EXIT_COLLISION
    s = json.loads((folder / "out" / "push" / "summary.json").read_text())
    ev = s["v_ref_limit_events"]
    assert set(ev) >= {"count", "samples", "first_time", "peak_ratio", "channel"}
    assert ev["count"] > 0
    assert f"LIMITS: v_ref beyond the limits in {ev['count']} of {ev['samples']} samples" \
        in out.getvalue()
