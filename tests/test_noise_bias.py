"""Velocity noise biases eq. (30)'s theta_1, theta_2 updates; the bound of the paper
files holds them.

With encoder noise n on v, v_tilde = v_c - v carries -n and sigma (eq. 28) carries
L_v tanh(K_v v_tilde / L_v), so the theta_1 update gamma_1^-1 H_1 sigma_1 u_tilde has the
mean gamma_1^-1 H_1 L_v E[n tanh(K_v n / L_v)] > 0 whatever the parameters: a drift.
For n ~ N(0, s^2): E[n tanh(K_v n / L_v)] = (L_v / K_v) E[x tanh x], x ~ N(0, (K_v s /
L_v)^2); E[x tanh x] = 0.0830 for std 0.3 (u: s = 0.01 m/s, K_v = 30, L_v = 1) and 0.2796
for std 0.6 (omega: s = 0.02 rad/s), by Monte Carlo (2e6 draws).  Open loop that is
2 * 33.4 * 0.0830 / 30 = 0.185 /s on theta_1 and 2 * 16.7 * 0.2796 / 30 = 0.311 /s on
theta_2 (gamma^-1 = 2): an upper estimate, since the robot partly follows the noise that
reaches v_ref.  theta_3, theta_4, theta_6 see no n^2 term.
"""

import numpy as np
import pytest

from drake_mm.common.law_blocks import default_context
from drake_mm.control.systems.dynamic_compensator import make_dynamic_compensator
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.schema import AdaptationBound, CompensatorParams

OPEN_LOOP_DRIFT = {1: 2 * 33.4 * 0.0830 / 30, 2: 2 * 16.7 * 0.2796 / 30}   # 1/s, docstring
CHI_HAT0 = np.array([0.33, 0.31, -0.02, 0.75, 0.01, 0.8])


def test_a_bound_on_some_parameters_leaves_the_others_to_eq_30():
    lower, upper = AdaptationBound(mode="projection", relative=0.5,
                                   parameters=[1, 2]).box(CHI_HAT0)
    np.testing.assert_allclose(lower, [0.165, 0.155, -np.inf, -np.inf, -np.inf, -np.inf])
    np.testing.assert_allclose(upper, [0.495, 0.465, np.inf, np.inf, np.inf, np.inf])
    # On theta_1's upper face with eq. 30 > 0 (held); theta_4 far beyond CHI_HAT0 (free).
    chi = np.array([0.495, 0.3, -0.02, 5.0, 0.01, 0.8])
    params = CompensatorParams(bound=AdaptationBound(mode="projection", relative=0.5,
                                                     parameters=[1, 2], physical=False))
    free = CompensatorParams(bound=AdaptationBound(physical=False))
    for impl in ("python", "symbolic"):
        out = {}
        for name, p in (("bound", params), ("free", free)):
            comp = make_dynamic_compensator(p, CHI_HAT0, 3, impl)
            ctx = default_context(comp)
            for port, value in (("v_c", [0.1, 0, 0, 0, 0]), ("v_c_dot", np.zeros(5)),
                                ("v", np.zeros(5)), ("q", np.zeros(6))):
                comp.GetInputPort(port).FixValue(ctx, value)
            comp.GetMyMutableContextFromRoot(ctx).SetContinuousState(chi)
            out[name] = comp.EvalTimeDerivatives(ctx).CopyToVector()
        # eq. 30 by hand (default gains: gamma 2, Gamma 1e-3, H [33.4, 16.7], K_v 10, L_v 1):
        # sigma_1 = tanh(1), u_c = 0.1, u~ = 0.1: theta_1: (3.34 tanh 1 - 1e-3 chi_1) / 2.
        assert out["free"][0] == pytest.approx((3.34 * np.tanh(1.0) - 1e-3 * 0.495) / 2)
        assert out["bound"][0] == 0.0
        np.testing.assert_allclose(out["bound"][1:], out["free"][1:], rtol=1e-12)
        assert out["free"][3] == pytest.approx((0.334 - 1e-3 * 5.0) / 2)


def test_bound_parameters_are_checked():
    for bad in ([0, 1], [1, 7], [2, 2], []):
        with pytest.raises(ValueError, match=r"compensator.bound.parameters = .*1 \.\. 6"):
            CompensatorParams(bound=AdaptationBound(mode="projection",
                                                    parameters=bad)).validate()


def _eq30_alone(sc):
    """The paper's update law, eq. (30), with the gains it was tuned with."""
    sc.compensator.gamma = [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]
    sc.compensator.composite.enabled = False


def _noisy(sc):
    sc.faults.noise.v_sigma = [0.01, 0.02, 0.0, 0.0, 0.0]
    sc.faults.noise.seed = 1


@pytest.fixture(scope="module")
def noisy_runs(tmp_path_factory):
    """5 s of trajectory tracking, bound off, with and without encoder noise on u, omega."""
    base = load_scenario(SCENARIOS_DIR / "trajectory_tracking.yaml")
    _eq30_alone(base)   # the drift is eq. (30)'s (the shipped files add composite adaptation)
    base.compensator.bound.mode = "off"
    base.compensator.bound.physical = False     # eq. (30) as it is
    runs = run_variants(base, {False: ("quiet", lambda sc: None), True: ("noisy", _noisy)},
                        tmp_path_factory.mktemp("noise"), duration=5.0, progress=False)
    for _, summary, _ in runs.values():
        assert summary["complete"], summary["stopped_because"]
    return {noisy: log for noisy, (_, _, log) in runs.items()}


def test_noise_makes_theta_1_and_theta_2_drift_up(noisy_runs):
    t = noisy_runs[True]["t"]
    excess = noisy_runs[True]["chi_hat"] - noisy_runs[False]["chi_hat"]
    k = (t >= 1.0) & (t <= 5.0)
    slope = {i: np.polyfit(t[k], excess[k, i - 1], 1)[0] for i in range(1, 7)}
    for i in (1, 2):   # a drift of the sign and the order of the open-loop estimate
        assert 0.3 * OPEN_LOOP_DRIFT[i] < slope[i] < OPEN_LOOP_DRIFT[i], (i, slope[i])
    for i in (3, 4, 6):  # no n^2 term: 10 x slower at least (only through the loop)
        assert abs(slope[i]) < 0.1 * min(OPEN_LOOP_DRIFT.values()), (i, slope[i])


@pytest.mark.slow
def test_the_paper_files_bound_keeps_v_ref_within_the_firmware_limits_under_noise(tmp_path):
    """The fault table's sensor-noise case for 20 s: eq. (30) alone asks v_ref beyond the
    firmware limits from about 6.5 s (theta_1_hat, theta_2_hat at 5 x their true values);
    with the file's bound (theta_1, theta_2 in [-chi_hat(0), 3 chi_hat(0)]) never."""
    base = load_scenario(SCENARIOS_DIR / "trajectory_tracking.yaml")
    _eq30_alone(base)   # the drift is eq. (30)'s (the shipped files add composite adaptation)
    assert base.compensator.bound.mode == "projection"
    assert base.compensator.bound.parameters == [1, 2]
    base.faults.noise.q_sigma = [0.002] * 6
    base.faults.noise.v_sigma = [0.01, 0.02, 0.01, 0.01, 0.01]
    base.faults.noise.seed = 1
    def variant(sc, mode):
        sc.compensator.bound.mode = mode
        if mode == "off":   # eq. (30) and the paper's v_ref as they are
            sc.compensator.bound.physical = False
            sc.compensator.anti_windup = False

    runs = run_variants(base, {mode: (f"bound_{mode}", lambda sc, m=mode: variant(sc, m))
                               for mode in ("off", "projection")},
        tmp_path, duration=20.0, progress=False)
    out = {}
    for mode, (_, summary, log) in runs.items():
        assert summary["complete"], summary["stopped_because"]
        out[mode] = (log, summary["v_ref_limit_events"])
    chi0 = base.compensator.initial_chi_hat(base.chi_true)
    log, events = out["projection"]
    assert events["count"] == 0, events
    # The face can be overshot by one integration step's change (explicit Euler, 1 ms).
    assert np.all(log["chi_hat"][:, :2] <= 3 * chi0[:2] * 1.01)
    assert np.max(log["chi_hat"][:, :2], axis=0) == pytest.approx(3 * chi0[:2], rel=0.01)
    log, events = out["off"]
    assert events["count"] > 0, events
    assert log["chi_hat"][-1, 0] > 3 * chi0[0] and log["chi_hat"][-1, 1] > 3 * chi0[1]
