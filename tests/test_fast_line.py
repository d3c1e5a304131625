"""The fast line (drake_mm/scenarios/fast_line.yaml): the start at 0.8 m/s asks for more than the
firmware's 1.2 m/s.  With the compensator's saturation and anti-windup (the default)
v_ref stays within the firmware limits, and every plant step whose demand was beyond
them is still a limit event of summary.json."""

from pathlib import Path

import numpy as np
import pytest

from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "drake_mm" / "scenarios" / "fast_line.yaml"
DURATION = 8.0                      # the start at t = 5 s and 3 s of the line


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``{"anti_windup": (log, summary), "paper": (log, summary)}``."""
    base = load_scenario(SCENARIO)
    assert base.compensator.anti_windup       # the default
    out = run_variants(base, {name: (f"fast_line_{name}", lambda sc, on=on: setattr(
        sc.compensator, "anti_windup", on)) for name, on in (("anti_windup", True),
                                                              ("paper", False))},
        tmp_path_factory.mktemp("fast_line"), duration=DURATION, progress=False)
    for _, summary, _ in out.values():
        assert summary["complete"], summary["stopped_because"]
    return {name: (log, summary) for name, (_, summary, log) in out.items()}


def test_v_ref_within_the_firmware_limits_and_the_events_counted(runs):
    log, summary = runs["anti_windup"]
    limits = log["firmware_limits"]
    np.testing.assert_allclose(limits, [1.2, 5.236, 1.5, 1.5, 1.5])   # RobotConfig, URDF
    assert np.all(np.abs(log["v_ref"]) <= limits * (1 + 1e-12))
    # The demand went beyond 1.2 m/s, and v_ref sat on the limit meanwhile.
    over = np.abs(log["v_ref_demand"][:, 0]) > limits[0]
    assert over.sum() >= 2
    np.testing.assert_allclose(log["v_ref"][over, 0], np.sign(log["v_ref_demand"][over, 0])
                               * 1.2, rtol=1e-12)
    np.testing.assert_array_equal(log["v_ref"][~over, 0], log["v_ref_demand"][~over, 0])
    ev = summary["v_ref_limit_events"]
    assert ev["samples"] == round(DURATION / 1e-3) + 1                 # every plant step
    assert ev["count"] >= over.sum() and ev["peak_ratio"] > 1.0 and ev["channel"] == "u"
    assert 4.5 < ev["first_time"] < 5.5                                # at the start


def test_anti_windup_keeps_the_u_row_from_winding_up(runs):
    """The paper's v_ref (no saturation; the firmware clamps it) asks far more, and its
    theta_1 (which multiplies the start's large sigma_1) winds up while the robot cannot
    follow; frozen on the saturated channel it stays at half of that."""
    log_aw, s_aw = runs["anti_windup"]
    log_p, s_p = runs["paper"]
    assert np.max(np.abs(log_p["v_ref"][:, 0])) > 1.2       # not saturated: beyond 1.2 m/s
    assert s_p["v_ref_limit_events"]["count"] > 0
    assert s_p["v_ref_limit_events"]["peak_ratio"] > s_aw["v_ref_limit_events"]["peak_ratio"]
    assert log_aw["chi_hat"][-1, 0] < 0.6 * log_p["chi_hat"][-1, 0]


def test_both_implementations_agree_through_the_saturation(tmp_path):
    """6 s, the saturated start at 5 s included: the C++ (symbolic) and the Python
    compensator give the same logs (the saturation and the freeze are piecewise laws
    written once for both)."""
    base = load_scenario(SCENARIO)
    out = run_variants(base, {impl: (f"fast_line_{impl}", lambda sc, i=impl: setattr(
        sc, "implementation", i)) for impl in ("symbolic", "python")}, tmp_path,
        duration=6.0, progress=False)
    (_, s_sym, log_sym), (_, s_py, log_py) = out["symbolic"], out["python"]
    assert s_sym["v_ref_limit_events"]["count"] == s_py["v_ref_limit_events"]["count"] > 0
    for name in ("v_ref", "v_ref_demand", "chi_hat", "q", "v"):
        np.testing.assert_allclose(log_py[name], log_sym[name], rtol=0, atol=1e-9,
                                   err_msg=name)
