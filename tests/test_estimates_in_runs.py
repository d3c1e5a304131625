"""chi_hat in closed-loop runs: the physical set's sign invariants under sensor noise, and
convergence under the persistently exciting reference (drake_mm/scenarios/
excited_tracking.yaml)."""

import numpy as np
import pytest

from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario

# The paper files' identified chi and their 30 % error pattern [+, +, +, -, +, -]:
# chi_hat(0) = chi (1 + 0.3 s).
CHI = np.array([0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848])
CHI0 = CHI * np.array([1.3, 1.3, 1.3, 0.7, 1.3, 0.7])
# The physical set (factor 4) intersected with the files' box on theta_1, theta_2,
# [-chi_hat(0), 3 chi_hat(0)].
LOWER = CHI0 / 4
UPPER = CHI0 * np.array([3, 3, 4, 4, 4, 4])


@pytest.mark.slow
def test_signs_and_the_physical_set_hold_on_a_noisy_run(tmp_path):
    """The fault table's sensor noise on trajectory tracking, 15 s, with the shipped
    file's compensator and with eq. (30) alone (gamma [0.5, 0.5, 0.1, 0.1, 0.1, 0.1],
    composite off, whose noisy updates push estimates onto the faces): every logged
    chi_hat in [chi_hat(0) / 4, 4 chi_hat(0)] (the physical set, factor 4; b > 0 for
    the shipped robot, so theta_3, theta_5 > 0 too), intersected with the file's box on
    theta_1, theta_2: at most 3 chi_hat(0) there."""
    base = load_scenario(SCENARIOS_DIR / "trajectory_tracking.yaml")
    np.testing.assert_allclose(base.compensator.initial_chi_hat(base.chi_true), CHI0)
    base.faults.noise.q_sigma = [0.002] * 6
    base.faults.noise.v_sigma = [0.01, 0.02, 0.01, 0.01, 0.01]
    base.faults.noise.seed = 1

    def paper_law(sc):
        sc.compensator.gamma = [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]
        sc.compensator.composite.enabled = False

    runs = run_variants(base, {"shipped": ("noisy", lambda sc: None),
                               "paper": ("noisy_paper_law", paper_law)}, tmp_path,
                        duration=15.0, progress=False)
    for name, (_, summary, log) in runs.items():
        assert summary["complete"], (name, summary["stopped_because"])
        chi = log["chi_hat"]
        assert np.all(chi > 0), name                                   # no sign crossed
        assert np.all(chi >= LOWER * (1 - 1e-12)) and np.all(chi <= UPPER * (1 + 1e-12))
        assert summary["v_ref_limit_events"]["count"] == 0, name
    # The set is not idle under eq. (30): some estimate reaches a face.
    chi = runs["paper"][2]["chi_hat"]
    assert np.any(np.isclose(chi, LOWER, rtol=1e-9) | np.isclose(chi, UPPER, rtol=1e-9))


@pytest.mark.slow
def test_excited_run_drives_the_well_excited_estimates_to_chi(tmp_path):
    """30 s of the excited reference with the paper's law: theta_1, theta_2, theta_4,
    theta_6 (the time constants and the dampings, whose regressor entries sigma, u_c,
    omega_c are large) within 10 % of the identified chi from 30 % off, and still
    within the physical set; theta_3, theta_5 (which multiply omega omega_c and omega u_c,
    below the model's residual of eq. 3 here) only within the set."""
    base = load_scenario(SCENARIOS_DIR / "excited_tracking.yaml")
    assert not base.compensator.composite.enabled
    ((_, summary, log),) = run_variants(base, {"e": ("excited", lambda sc: None)}, tmp_path,
                                        duration=30.0, progress=False).values()
    assert summary["complete"], summary["stopped_because"]
    ratio = log["chi_hat"][-1] / CHI
    np.testing.assert_allclose(ratio[[0, 1, 3, 5]], 1.0, atol=0.10)
    # From 30 % off: each of them closer to chi than it started.
    start = np.abs(CHI0 / CHI - 1.0)
    assert np.all(np.abs(ratio[[0, 1, 3, 5]] - 1.0) < start[[0, 1, 3, 5]])
    chi = log["chi_hat"]
    assert np.all(chi >= LOWER * (1 - 1e-12)) and np.all(chi <= UPPER * (1 + 1e-12))


@pytest.mark.slow
def test_a_short_excited_run_settles_with_the_paper_files_least_squares_gain(tmp_path):
    """The excited reference for 20 s with the paper files' compensator (composite
    adaptation with the least-squares gain, trajectory_tracking.yaml's gamma and K_e):
    over the last 10 % every estimate moves by at most 1 % of its magnitude (range over
    the samples of 18-20 s, computed here from the log), none changes sign, and theta_1,
    theta_2, theta_4, theta_6 end within 10 % of the identified chi from 30 % off."""
    paper = load_scenario(SCENARIOS_DIR / "trajectory_tracking.yaml").compensator
    assert paper.composite.enabled and paper.composite.gain == "least_squares"
    base = load_scenario(SCENARIOS_DIR / "excited_tracking.yaml")
    base.compensator.gamma = list(paper.gamma)
    base.compensator.composite = paper.composite
    ((_, summary, log),) = run_variants(base, {"e": ("excited", lambda sc: None)}, tmp_path,
                                        duration=20.0, progress=False).values()
    assert summary["complete"], summary["stopped_because"]
    t, chi = log["t"], log["chi_hat"]
    last = chi[t >= 18.0]
    ranges = (last.max(axis=0) - last.min(axis=0)) / np.abs(last[-1])
    assert np.all(ranges <= 0.01), ranges
    assert np.all(np.sign(chi) == np.sign(CHI))
    np.testing.assert_allclose((chi[-1] / CHI)[[0, 1, 3, 5]], 1.0, atol=0.10)
