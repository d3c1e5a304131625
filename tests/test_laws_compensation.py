"""Tests of drake_mm.control.laws.compensation (eqs. 26-30, 34, platform model 3)."""

import numpy as np
import pytest
from oracles import (
    lyapunov,  # test-only: not in the product
    platform_model_derivative,  # test-only: not in the product
)
from scipy.integrate import solve_ivp

from drake_mm.control.laws.compensation import (
    chi_hat_derivative,
    compensation_law,
    platform_regressor,
    sigma_term,
    velocity_error,
)

CHI_PAPER = np.array([0.2604, 0.2509, -0.0005, 0.9965, 0.0026, 1.0768])

# fixed numbers used by the hand evaluations below
V = np.array([0.5, 0.2])
V_C = np.array([0.6, 0.1])
SIGMA = np.array([0.3, -0.4])


def test_velocity_error_and_sigma_hand_values():
    np.testing.assert_allclose(velocity_error([1.0, 2.0, 3.0], [0.5, 2.5, 3.0]), [0.5, -0.5, 0.0])
    s = sigma_term([0.1, -0.2], [0.4, -1.0], [2.0, 1.0], [0.5, 0.25])
    np.testing.assert_allclose(s, [0.1 + 0.5 * np.tanh(1.6), -0.2 + 0.25 * np.tanh(-4.0)])


def test_regressor_hand_values():
    Phi = platform_regressor(np.array([0.5, 0.2, 9.0]), V_C, SIGMA)  # extra entries ignored
    np.testing.assert_allclose(
        Phi, [[0.3, 0, -0.02, 0.6, 0, 0], [0, -0.4, 0, 0, 0.12, 0.1]], atol=1e-15
    )


def test_compensation_law_hand_values():
    Phi = platform_regressor(V, V_C, SIGMA)
    chi_hat = np.array([0.2, 0.3, 0.0, 1.0, 0.1, 1.0])
    # u_ref = 0.3*0.2 + 0.6*1.0 = 0.66; w_ref = -0.4*0.3 + 0.12*0.1 + 0.1*1.0 = -0.008
    np.testing.assert_allclose(compensation_law(Phi, chi_hat), [0.66, -0.008], atol=1e-15)


def test_chi_hat_derivative_hand_values():
    Phi = platform_regressor(V, V_C, SIGMA)
    H = np.array([2.0, 3.0])
    v_tilde = np.array([0.1, -0.2])
    gamma = np.array([1.0, 2.0, 4.0, 1.0, 0.5, 2.0])
    Gamma = np.full(6, 0.1)
    chi_hat = np.array([0.2, 0.3, 0.0, 1.0, 0.1, 1.0])
    # H v~ = [0.2, -0.6]; Phi^T H v~ = [0.06, 0.24, -0.004, 0.12, -0.072, -0.06]
    # / gamma = [0.06, 0.12, -0.001, 0.12, -0.144, -0.03]
    # Gamma chi_hat / gamma = [0.02, 0.015, 0, 0.1, 0.02, 0.05]
    expected = [0.04, 0.105, -0.001, 0.02, -0.164, -0.08]
    np.testing.assert_allclose(chi_hat_derivative(Phi, H, v_tilde, gamma, Gamma, chi_hat), expected, atol=1e-15)
    # Gamma = 0 (no leakage) is allowed
    np.testing.assert_allclose(
        chi_hat_derivative(Phi, H, v_tilde, gamma, 0.0, chi_hat),
        [0.06, 0.12, -0.001, 0.12, -0.144, -0.03], atol=1e-15,
    )


def test_lyapunov_hand_values():
    v_tilde = np.array([0.1, -0.2])
    chi_tilde = np.array([1.0, 0, 0, 0, 0, 2.0])
    gamma = np.array([1.0, 1, 1, 1, 1, 3.0])
    # 1/2 (2*0.01 + 3*0.04) + 1/2 (1 + 3*4) = 0.07 + 6.5
    assert lyapunov(v_tilde, [2.0, 3.0], chi_tilde, gamma) == pytest.approx(6.57)
    assert lyapunov(v_tilde, np.diag([2.0, 3.0]), chi_tilde, np.diag(gamma)) == pytest.approx(6.57)
    HM = np.array([[2.0, 0.5], [0.5, 3.0]])
    assert lyapunov(v_tilde, HM, chi_tilde, gamma) == pytest.approx(6.57 + 0.5 * 2 * 0.5 * 0.1 * -0.2)


def test_property4_regressor_reproduces_model():
    """With chi_hat = chi, v_c = v and sigma = v_dot, Phi chi = v_ref of model (3)."""
    rng = np.random.default_rng(4)
    for _ in range(100):
        chi = np.concatenate([rng.uniform(0.1, 0.5, 2), rng.uniform(-0.1, 0.1, 1), rng.uniform(0.8, 1.2, 1),
                              rng.uniform(-0.1, 0.1, 1), rng.uniform(0.8, 1.2, 1)])
        v = rng.uniform(-1.0, 1.0, 2)
        v_ref = rng.uniform(-1.0, 1.0, 2)
        v_dot = platform_model_derivative(v, v_ref, chi)
        np.testing.assert_allclose(compensation_law(platform_regressor(v, v, v_dot), chi), v_ref, atol=1e-12)
        # and written out by hand
        th1, th2, th3, th4, th5, th6 = chi
        np.testing.assert_allclose(
            [th1 * v_dot[0] - th3 * v[1] ** 2 + th4 * v[0], th2 * v_dot[1] + th5 * v[0] * v[1] + th6 * v[1]],
            v_ref, atol=1e-12,
        )


def _vc(t):
    return np.array([0.3 + 0.2 * np.sin(0.5 * t), 0.4 * np.cos(0.3 * t)])


def _vc_dot(t):
    return np.array([0.1 * np.cos(0.5 * t), -0.12 * np.sin(0.3 * t)])


def _closed_loop(chi, chi_hat0, H, gamma, K_v, L_v, T=30.0):
    """Platform model (3) + compensation (28, 29) + adaptation (30) with Gamma = 0."""

    def rhs(t, x):
        v, chi_hat = x[:2], x[2:]
        v_c = _vc(t)
        v_tilde = velocity_error(v_c, v)
        sigma = sigma_term(_vc_dot(t), v_tilde, K_v, L_v)
        Phi = platform_regressor(v, v_c, sigma)
        v_ref = compensation_law(Phi, chi_hat)
        return np.concatenate([platform_model_derivative(v, v_ref, chi),
                               chi_hat_derivative(Phi, H, v_tilde, gamma, 0.0, chi_hat)])

    x0 = np.concatenate([[0.0, 0.0], chi_hat0])
    t = np.linspace(0.0, T, 3001)
    sol = solve_ivp(rhs, (0.0, T), x0, t_eval=t, method="DOP853", rtol=1e-11, atol=1e-13)
    assert sol.success
    return sol, rhs


# Assumption behind the Lyapunov test (eqs. 34-36).  For this model
# M = diag(th1, th2) and C(v) = [[th4, -th3 w], [th5 w, th6]].  With HM = H M,
# along the closed loop (Gamma = 0)
#     V_dot = -v~^T H M L_v tanh(L_v^-1 K_v v~) - v~^T H C v~,
#     v~^T H C v~ = H1 th4 u~^2 + H2 th6 w~^2 + (H2 th5 - H1 th3) w u~ w~.
# The paper's V_dot <= 0 needs the cross term to vanish (its "skew-symmetric"
# step), which holds if th3 = th5 = 0 (C constant positive diagonal), or for
# th3, th5 > 0 if H is chosen with H1 th3 = H2 th5.  Both cases are tested.
LYAP_CASES = {
    "th3=th5=0": (np.array([0.26, 0.25, 0.0, 0.99, 0.0, 1.07]), np.array([1.0, 1.0])),
    "H1*th3=H2*th5": (np.array([0.3, 0.25, 0.05, 0.95, 0.08, 1.05]), np.array([0.08, 0.05]) / 0.05),
}


@pytest.mark.parametrize("case", LYAP_CASES)
def test_lyapunov_non_increasing_closed_loop(case):
    chi, H = LYAP_CASES[case]
    chi_hat0 = chi * np.array([0.5, 1.8, 0.0, 0.6, 0.0, 1.5]) + np.array([0, 0, 0.1, 0, -0.1, 0])
    gamma = np.full(6, 0.5)
    K_v = np.array([2.0, 2.0])
    L_v = np.array([1.0, 1.0])
    sol, rhs = _closed_loop(chi, chi_hat0, H, gamma, K_v, L_v)
    HM = H * chi[:2]
    Vs = []
    for t, x in zip(sol.t, sol.y.T):
        v_tilde = _vc(t) - x[:2]
        chi_tilde = x[2:] - chi
        Vs.append(lyapunov(v_tilde, HM, chi_tilde, gamma))
        # V_dot from the state derivatives equals the analytic expression and is <= 0
        xd = rhs(t, x)
        vd_tilde = _vc_dot(t) - xd[:2]
        V_dot = v_tilde @ (HM * vd_tilde) + chi_tilde @ (gamma * xd[2:])
        w = x[1]
        C = np.array([[chi[3], -chi[2] * w], [chi[4] * w, chi[5]]])
        V_dot_an = -v_tilde @ (HM * L_v * np.tanh(K_v * v_tilde / L_v)) - v_tilde @ (H * (C @ v_tilde))
        assert V_dot == pytest.approx(V_dot_an, abs=1e-10)
        assert V_dot <= 1e-12
    Vs = np.array(Vs)
    assert np.all(np.diff(Vs) <= 1e-9)
    assert Vs[-1] < 0.9 * Vs[0]  # it actually decreases
    # velocity error becomes small
    assert np.linalg.norm(_vc(sol.t[-1]) - sol.y[:2, -1]) < 0.05


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: velocity_error(np.zeros(3), np.zeros(2)), "v"),
        (lambda: sigma_term(np.zeros(2), np.zeros(2), [1.0, 0.0], 1.0), "K_v"),
        (lambda: sigma_term(np.zeros(2), np.zeros(2), 1.0, -1.0), "L_v"),
        (lambda: sigma_term(np.zeros(2), np.zeros(3), 1.0, 1.0), "v_tilde"),
        (lambda: platform_regressor(np.zeros(1), np.zeros(2), np.zeros(2)), "v"),
        (lambda: platform_regressor(np.zeros(2), np.zeros(2), np.zeros((2, 1))), "sigma"),
        (lambda: compensation_law(np.zeros((2, 6)), np.zeros(5)), "chi_hat"),
        (lambda: compensation_law(np.zeros(6), np.zeros(6)), "Phi"),
        (lambda: chi_hat_derivative(np.zeros((2, 6)), [1.0, -1.0], np.zeros(2), 1.0, 0.0, np.zeros(6)), "H"),
        (lambda: chi_hat_derivative(np.zeros((2, 6)), 1.0, np.zeros(2), np.zeros(6), 0.0, np.zeros(6)), "gamma"),
        (lambda: chi_hat_derivative(np.zeros((2, 6)), 1.0, np.zeros(2), 1.0, -1.0, np.zeros(6)), "Gamma"),
        (lambda: chi_hat_derivative(np.zeros((2, 6)), 1.0, np.zeros(3), 1.0, 0.0, np.zeros(6)), "v_tilde"),
    ],
)
def test_bad_arguments(call, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        call()


def test_paper_parameters_model_is_stable_first_order():
    """Sanity: with the published Pioneer parameters and w = 0, u' = (u_ref - th4 u)/th1."""
    d = platform_model_derivative([0.2, 0.0], [0.5, 0.0], CHI_PAPER)
    np.testing.assert_allclose(d, [(0.5 - 0.9965 * 0.2) / 0.2604, 0.0])
