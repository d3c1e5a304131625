"""The platform blocked by a wall (drake_mm/scenarios/blocked_platform.yaml): chi_hat under the
paper's law (eq. 30) runs away; the projection of ours keeps it in its box; the
projection's switching law by hand, in both implementations of the compensator."""

from pathlib import Path

import numpy as np
import pytest

from drake_mm.common.law_blocks import default_context
from drake_mm.control.laws.adaptation_bounds import projected_chi_hat_dot
from drake_mm.control.laws.compensation import PlatformCompensationLaw
from drake_mm.control.systems.dynamic_compensator import make_dynamic_compensator
from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.schema import AdaptationBound, CompensatorParams

SCENARIO = Path(__file__).resolve().parents[1] / "drake_mm" / "scenarios" / "blocked_platform.yaml"
DURATION = 12.0
WALL_X = 1.0 - 0.05            # the wall's near face
FRONT = 0.508 / 2              # the platform box's front face ahead of q's x, y

CHI_HAT0 = np.array([0.33, 0.31, -0.02, 0.75, 0.01, 0.8])


# -- the switching law, by hand ------------------------------------------------------------
def _blocked_case():
    """v = 0 (blocked), v_c = [0.1, 0, ...], v_c_dot = 0, the default gains: by hand
    u~ = 0.1, w~ = 0, sigma = [tanh(10 * 0.1 / 1), 0] = [tanh 1, 0], Phi = [[tanh 1, 0,
    0, 0.1, 0, 0], [0] * 6], Phi^T H v~ = [3.34 tanh 1, 0, 0, 0.334, 0, 0]; eq. (30):
    chi_hat_dot = (Phi^T H v~ - 0.001 chi_hat) / 2.
    Box (relative 0.5 around CHI_HAT0): upper = [0.495, 0.465, -0.01, 1.125, 0.015, 1.2],
    lower = [0.165, 0.155, -0.03, 0.375, 0.005, 0.4]."""
    chi = np.array([0.495, 0.155, -0.02, 0.375, 0.015, 1.2])   # faces: up, lo, -, lo, up, up
    eq30 = (np.array([3.34 * np.tanh(1.0), 0, 0, 0.334, 0, 0]) - 0.001 * chi) / 2
    projected = np.array([0.0,          # on the upper face, eq. 30 > 0: held
                          0.0,          # on the lower face, eq. 30 = -7.75e-5 < 0: held
                          1e-5,         # inside: eq. 30
                          eq30[3],      # on the lower face, going up: eq. 30
                          -7.5e-6,      # on the upper face, going down: eq. 30
                          -6e-4])       # on the upper face, going down: eq. 30
    return chi, eq30, projected


def test_switching_law_by_hand():
    chi, eq30, projected = _blocked_case()
    lower, upper = AdaptationBound(mode="projection", relative=0.5).box(CHI_HAT0)
    np.testing.assert_allclose(upper, [0.495, 0.465, -0.01, 1.125, 0.015, 1.2])
    np.testing.assert_allclose(lower, [0.165, 0.155, -0.03, 0.375, 0.005, 0.4])
    np.testing.assert_allclose(projected_chi_hat_dot(eq30, chi, lower, upper), projected,
                               atol=1e-15)
    law = PlatformCompensationLaw([33.4, 16.7], [10, 10], [1, 2], [2] * 6, [1e-3] * 6,
                                  box=(lower, upper))
    v_c, v = np.array([0.1, 0.0, 0, 0, 0]), np.zeros(5)
    Phi, v_tilde = law.regressor(v_c, np.zeros(5), v)
    np.testing.assert_allclose(law.chi_hat_dot(Phi, v_tilde, chi), projected, atol=1e-15)
    with pytest.raises(ValueError, match="lower must be <= upper"):
        projected_chi_hat_dot(eq30, chi, upper, lower)


@pytest.mark.parametrize("impl", ["python", "symbolic"])
@pytest.mark.parametrize("mode", ["off", "projection"])
def test_compensator_block_derivatives(impl, mode):
    chi, eq30, projected = _blocked_case()
    p = CompensatorParams(bound=AdaptationBound(mode=mode, relative=0.5, physical=False))
    comp = make_dynamic_compensator(p, CHI_HAT0, 3, impl)
    ctx = default_context(comp)
    for name, value in (("v_c", [0.1, 0, 0, 0, 0]), ("v_c_dot", np.zeros(5)),
                        ("v", np.zeros(5)), ("q", np.zeros(6))):
        comp.GetInputPort(name).FixValue(ctx, value)
    comp.GetMyMutableContextFromRoot(ctx).SetContinuousState(chi)
    expected = projected if mode == "projection" else eq30    # off: the paper's eq. 30
    np.testing.assert_allclose(comp.EvalTimeDerivatives(ctx).CopyToVector(), expected,
                               rtol=1e-12, atol=1e-15)


def test_bound_is_checked():
    with pytest.raises(ValueError, match=r"compensator.bound.mode = 'clamp': allowed"):
        CompensatorParams(bound=AdaptationBound(mode="clamp")).validate()
    with pytest.raises(ValueError, match=r"compensator.bound.relative = 0.0: must be > 0"):
        CompensatorParams(bound=AdaptationBound(mode="projection", relative=0.0)).validate()


# -- the blocked run -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def blocked(tmp_path_factory):
    """``{mode: (scenario, log, summary)}``; the summary holds the run's ``collisions``
    and limit events.  "off": the paper's eq. (30) and v_ref (no physical set, no
    saturation in the compensator); "projection": the box, with the defaults (the
    physical set, v_ref saturated with anti-windup)."""
    def variant(sc, mode):
        sc.compensator.bound.mode = mode
        if mode == "off":
            sc.compensator.bound.physical = False
            sc.compensator.anti_windup = False

    runs = run_variants(load_scenario(SCENARIO), {mode: (f"blocked_{mode}", lambda sc, m=mode:
                        variant(sc, m)) for mode in ("off", "projection")},
                        tmp_path_factory.mktemp("blocked"), duration=DURATION, progress=False)
    for _, summary, _ in runs.values():
        assert summary["complete"], summary["stopped_because"]
    return {mode: (sc, log, summary) for mode, (sc, summary, log) in runs.items()}


def _contact(events):
    (c,) = events["collisions"]
    return c


def test_the_platform_is_blocked_at_the_wall(blocked):
    for _sc, log, events in blocked.values():
        c = _contact(events)
        assert c["t_end"] == pytest.approx(DURATION)
        after = log["t"] > c["t_start"] + 0.5
        # Held at the wall: x within millimetres of WALL_X - FRONT, u ~ 0.
        np.testing.assert_allclose(log["q"][after, 0], WALL_X - FRONT, atol=0.01)
        assert np.max(np.abs(log["v"][after, 0])) < 0.01
        assert np.min(log["v_c"][after, 0]) > 0.1      # while the controller asks forward


def test_paper_law_runs_away_and_is_eq30(blocked):
    sc, log, events = blocked["off"]
    chi, t = log["chi_hat"], log["t"]
    c = _contact(events)
    # theta1 grows at ~ tanh(10 u~) H1 u~ / gamma (v = 0, u~ = u_c ~ 0.12): ~1.6 per s.
    assert chi[-1, 0] > 10 * chi[0, 0]
    assert events["v_ref_limit_events"]["count"] > 0
    assert events["v_ref_limit_events"]["peak_ratio"] > 3
    # The logged rate of theta1 and theta4 is eq. (30) of the logged signals (the blocked
    # stretch, where v_c is nearly constant: v_c_dot ~ 0 in sigma).
    p = sc.compensator
    window = (t > c["t_start"] + 1.0) & (t < DURATION - 0.5)
    u_t = log["v_c"][:, 0] - log["v"][:, 0]
    sigma1 = p.L_v[0] * np.tanh(p.K_v[0] * u_t / p.L_v[0])
    rate1 = (sigma1 * p.H[0] * u_t - p.Gamma[0] * chi[:, 0]) / p.gamma[0]
    rate4 = (log["v_c"][:, 0] * p.H[0] * u_t - p.Gamma[3] * chi[:, 3]) / p.gamma[3]
    dchi = np.gradient(chi, t, axis=0)
    np.testing.assert_allclose(dchi[window, 0], rate1[window], rtol=0.03)
    np.testing.assert_allclose(dchi[window, 3], rate4[window], rtol=0.03)


def test_projection_keeps_chi_hat_in_its_box(blocked):
    sc, log, events = blocked["projection"]
    chi = log["chi_hat"]
    lower, upper = sc.compensator.bound.box(chi[0])
    width = upper - lower
    # In the box to within one integration step past a face (< 0.5 % of its width).
    assert np.all(chi <= upper + 0.005 * width)
    assert np.all(chi >= lower - 0.005 * width)
    assert np.max(chi[:, 0]) >= upper[0] - 1e-3 * width[0]   # theta1 reached its face
    ev = events["v_ref_limit_events"]
    assert ev["count"] == 0 and ev["peak_ratio"] < 1.0
