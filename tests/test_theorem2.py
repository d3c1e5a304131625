"""Theorem 2 on a run: V(ṽ, χ̃) of eq. (34) stays under the bound of eqs. (41)-(43).

The constants are checked against values worked out by hand from the proof's
definitions for one set of gains; the run check uses the packaged trajectory-tracking
scenario for 30 s and V computed here from the log by eq. (34) written out.
"""

import numpy as np
import pytest

from drake_mm.analysis.lyapunov import comparison_bound, theorem2_check, theorem2_constants

CHI = np.array([0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848])
H = np.array([33.4, 16.7])


def test_constants_by_hand():
    c = theorem2_constants(CHI, H, [30.0, 30.0], [2, 2, 0.1, 0.1, 0.1, 0.1], [1e-3] * 6)
    # eps1 = min(H M K_v) + min(H diag(theta4, theta6))
    #      = min(33.4*0.25027*30, 16.7*0.20068*30) + min(33.4*1.00074, 16.7*0.99848)
    assert c.epsilon1 == pytest.approx(100.54068 + 16.674616, rel=1e-6)
    assert c.epsilon2 == pytest.approx(1e-3 - 1e-3 / 2)          # zeta = 1
    assert c.beta1 == pytest.approx(33.4 * 0.25027 / 2)
    assert c.beta2 == pytest.approx(1.0)                          # max(gamma) / 2
    chi2 = 0.25027**2 + 0.20068**2 + 0.00113**2 + 1.00074**2 + 0.0132**2 + 0.99848**2
    assert c.delta == pytest.approx(1e-3 / 2 * chi2)
    assert c.Lambda == pytest.approx(5e-4)                        # eps2 / beta2 < eps1 / beta1
    assert c.ultimate_bound == pytest.approx(chi2)                # beta2 |chi|^2
    t = np.array([0.0, 1000.0])
    np.testing.assert_allclose(comparison_bound(t, 0.2, c),
                               [0.2, 0.2 * np.exp(-0.5) + chi2 * (1 - np.exp(-0.5))])


def test_no_sigma_modification_gives_no_bound():
    with pytest.raises(ValueError, match="epsilon2"):
        theorem2_constants(CHI, H, [30, 30], [1] * 6, [0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])


def test_V_stays_under_its_bound_on_a_30_s_run():
    from drake_mm.scenarios import experiment_path
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate

    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.duration = 30.0
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    assert error is None
    log = collect_log(run, context)
    check = theorem2_check(log, sc)
    # eq. (34) written out: 1/2 v~' H M v~ + 1/2 chi~' gamma chi~
    v_t = log["v_c"][:, :2] - log["v"][:, :2]
    chi_t = log["chi_hat"] - np.asarray(sc.chi_true)
    M = np.asarray(sc.chi_true)[:2]
    V = 0.5 * (H[0] * M[0] * v_t[:, 0] ** 2 + H[1] * M[1] * v_t[:, 1] ** 2) + \
        0.5 * chi_t ** 2 @ np.asarray(sc.compensator.gamma, float)
    np.testing.assert_allclose(check["V"], V, rtol=1e-12)
    assert check["holds"]
    assert np.all(V <= check["bound"])
    # V falls well below V(0) once the velocity error has settled
    assert V[-1] < 0.5 * V[0]
