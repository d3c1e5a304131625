"""Seeded property tests (hypothesis) of the kinematic controller and the update law.

- eq. (8) + the limit scaling, as the loop runs them (KinematicController.compute: J(q)
  of the plant, eq. 12, eq. 8, scaling): a finite command inside the limits for any
  configuration within the joint limits, any error in a +-5 m box, any |v_hd| < 1, any
  v_obs;
- eq. (8) (the loop's KinematicControlLaw, without limits): the secondary task lives in
  the null space of J (h_dot does not depend on v0);
- eq. (30): with sigma-modification (Gamma > 0) chi_hat stays inside the bound the
  leakage gives, for bounded inputs over 500 s.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

from drake_mm.control.laws.compensation import (
    PlatformCompensationLaw,
    chi_hat_derivative,
    platform_regressor,
    sigma_term,
    velocity_error,
)
from drake_mm.control.laws.kinematic_control import KinematicControlLaw
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.schema import IDENTIFIED_CHI, CompensatorParams, KinematicControllerParams

SETTINGS = settings(derandomize=True, max_examples=100, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

CTRL = KinematicControllerParams()
LIMITS = np.array([1.0, 2.0, 1.5, 1.5, 1.5])
assert np.allclose(CTRL.limits, LIMITS)

# Joint limits of the default model (checked against the model in the fixture below).
ARM_LO = (-3.5, -1.7, -2.6)
ARM_HI = (3.5, 1.9, 2.6)


def finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


configurations = st.tuples(
    finite(-10, 10), finite(-10, 10), finite(-np.pi, np.pi),
    *[finite(lo, hi) for lo, hi in zip(ARM_LO, ARM_HI)]).map(np.array)
errors = st.tuples(*[finite(-5, 5)] * 3).map(np.array)
# |v_hd| < 1: a point of the cube, pulled inside the unit ball.
desired_velocities = st.tuples(*[finite(-1, 1)] * 3).map(
    lambda v: np.array(v) * (0.999 / max(1.0, float(np.linalg.norm(v)))))
obstacle_velocities = st.tuples(finite(-5, 5), finite(-5, 5))
secondary_vectors = st.tuples(*[finite(-5, 5)] * 5).map(np.array)


@pytest.fixture(scope="module")
def kin(kinematics):
    lo, hi = kinematics.joint_limits()
    assert np.allclose(lo, ARM_LO) and np.allclose(hi, ARM_HI)
    return kinematics


@pytest.fixture(scope="module")
def controller(kin):
    return KinematicController(kin, CTRL)


#: eq. (8) with the controller's gains, without the limits (the scaling would break
#: the null-space property by design).
law = KinematicControlLaw(CTRL.K, CTRL.L_K, CTRL.D, CTRL.L_D, CTRL.W,
                          w_threshold=CTRL.w_threshold, damping=CTRL.damping)


# ----------------------------------------------------------------------------
# eq. (8) with the limits
# ----------------------------------------------------------------------------
@SETTINGS
@given(q=configurations, h_tilde=errors, v_hd=desired_velocities, v_obs=obstacle_velocities)
# The arm straight up: J has rank 2 (w = 0), the damped inverse is used.
@example(q=np.array([0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0]), h_tilde=np.array([5.0, -5.0, 5.0]),
         v_hd=np.array([0.0, 0.0, 0.999]), v_obs=(5.0, -5.0))
def test_command_is_finite_and_inside_the_limits(kin, controller, q, h_tilde, v_hd, v_obs):
    h_d = kin.h(q) + h_tilde
    v, h_tilde_out, w, scaled, damped = controller.compute(q, h_d, v_hd, np.array(v_obs))
    np.testing.assert_allclose(h_tilde_out, h_tilde, atol=1e-12)
    event(f"scaled to the limits: {scaled}")
    event(f"damped inverse: {damped}")
    assert damped == (w < CTRL.w_threshold)
    assert np.all(np.isfinite(v))
    assert np.all(np.abs(v) <= LIMITS * (1 + 1e-12)), (v, LIMITS)


# ----------------------------------------------------------------------------
# eq. (8): the null space
# ----------------------------------------------------------------------------
@SETTINGS
@given(q=configurations, h_tilde=errors, v_hd=desired_velocities, a=secondary_vectors,
       b=secondary_vectors)
def test_secondary_task_does_not_change_h_dot(kin, q, h_tilde, v_hd, a, b):
    J = kin.J(q)
    ra, rb = law(J, h_tilde, v_hd, a), law(J, h_tilde, v_hd, b)
    # The damped inverse (w < 1e-4, singular configurations) trades exactness for
    # boundedness: J J+ != I there, so the property is for eq. (7)'s J+ only.
    assume(not ra.damped)
    va, vb = ra.v_c, rb.v_c
    scale = np.linalg.norm(J, 2) * (np.linalg.norm(va) + np.linalg.norm(vb))
    assert np.linalg.norm(J @ (va - vb)) <= 1e-9 * scale
    # ... and h_dot is the primary task itself.
    primary = v_hd + CTRL.L_K * np.tanh(np.multiply(CTRL.K, h_tilde) / CTRL.L_K)
    assert np.linalg.norm(J @ va - primary) <= 1e-9 * (np.linalg.norm(J, 2)
                                                        * np.linalg.norm(va) + 1.0)


# ----------------------------------------------------------------------------
# eq. (30): sigma-modification keeps chi_hat bounded
# ----------------------------------------------------------------------------
COMP = CompensatorParams()
H = np.asarray(COMP.H)
K_V = np.asarray(COMP.K_v)
L_V = np.asarray(COMP.L_v)
GAMMA_ADAPT = np.asarray(COMP.gamma, dtype=float)
U_MAX, W_MAX = 1.0, 2.0           # |u|, |u_c| < 1 m/s; |omega|, |omega_c| < 2 rad/s
A_MAX = np.array([1.0, 2.0])      # |u_c_dot| < 1 m/s^2, |omega_c_dot| < 2 rad/s^2 (ours)
T_END, T_PIECE, DT = 500.0, 0.5, 0.1


def forcing_bound() -> np.ndarray:
    """c with |Phi^T H v_tilde| <= c componentwise, from the input bounds.

    Phi^T H v_tilde = [s1 H1 e1, s2 H2 e2, -w w_c H1 e1, u_c H1 e1, w u_c H2 e2, w_c H2 e2]
    with e = v_c - v (|e1| < 2 U, |e2| < 2 W) and s = v_c_dot + L_v tanh(..)
    (|s_i| < A_i + L_v,i).
    """
    e1, e2 = 2 * U_MAX, 2 * W_MAX
    s1, s2 = A_MAX + L_V
    return np.array([s1 * H[0] * e1, s2 * H[1] * e2, W_MAX * W_MAX * H[0] * e1,
                     U_MAX * H[0] * e1, W_MAX * U_MAX * H[1] * e2, W_MAX * H[1] * e2])


def input_pieces(seed):
    """(v, v_c, v_c_dot) piecewise constant, a new random value every T_PIECE."""
    rng = np.random.default_rng(seed)
    n = int(round(T_END / T_PIECE))
    box = np.array([U_MAX, W_MAX])
    v = rng.uniform(-1, 1, (n, 2)) * box
    v_c = rng.uniform(-1, 1, (n, 2)) * box
    v_c_dot = rng.uniform(-1, 1, (n, 2)) * A_MAX
    return v, v_c, v_c_dot


def integrate(seed, Gamma, chi0, check=None):
    """Explicit Euler (DT) of eq. (30) under the inputs of ``seed``; calls check(chis)
    with the chi_hat of every step of each input piece (rows)."""
    chi = np.array(chi0, dtype=float)
    steps = int(round(T_PIECE / DT))
    c = forcing_bound()
    law = PlatformCompensationLaw(H, K_V, L_V, GAMMA_ADAPT, Gamma)   # the loop's law
    piece = np.empty((steps, 6))
    for k, (v, v_c, v_c_dot) in enumerate(zip(*input_pieces(seed))):
        Phi, v_tilde = law.regressor(v_c, v_c_dot, v)
        if k == 0:  # the loop's law is the public functions' law
            v_tilde_ = velocity_error(v_c, v)
            Phi_ = platform_regressor(v, v_c, sigma_term(v_c_dot, v_tilde_, K_V, L_V))
            np.testing.assert_array_equal(Phi, Phi_)
            np.testing.assert_array_equal(
                law.chi_hat_dot(Phi, v_tilde, chi),
                chi_hat_derivative(Phi_, H, v_tilde_, GAMMA_ADAPT, Gamma, chi))
        assert np.all(np.abs(Phi.T @ (H * v_tilde)) <= c)  # the bound's premise
        for j in range(steps):
            chi = chi + DT * law.chi_hat_dot(Phi, v_tilde, chi)
            piece[j] = chi
        if check is not None:
            check(piece)  # every step's chi, checked once per piece
    return chi


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1),
       log_Gamma=st.lists(finite(-3, 1), min_size=6, max_size=6),
       chi0=st.lists(finite(-5, 5), min_size=6, max_size=6))
@example(seed=0, log_Gamma=[-3.0] * 6,   # the scenario's default Gamma = 1e-3 ...
         chi0=list(COMP.initial_chi_hat(IDENTIFIED_CHI)))  # ... and initial chi_hat
def test_chi_hat_stays_inside_the_leakage_bound(seed, log_Gamma, chi0):
    """|chi_hat_k(t)| <= max(|chi_hat_k(0)|, c_k / Gamma_k) for all t (diagonal Gamma).

    Each component obeys gamma_k chi' = f_k - Gamma_k chi with |f_k| <= c_k, so chi'
    points inwards wherever |chi| > c_k / Gamma_k.  The same holds for explicit Euler
    while a = DT Gamma_k / gamma_k <= 1: chi+ = (1 - a) chi + a f_k / Gamma_k is a convex
    combination of two numbers inside the bound (here a <= 0.1 * 10 / 2 = 0.5).

    Contrast, not asserted: with Gamma = 0 the same inputs make chi_hat drift without
    bound.  The inputs here are open loop (v does not respond to v_ref), and
    e.g. f_4 = u_c H_1 (u_c - u) has the positive mean H_1 E[u_c^2] = 33.4 / 3, so
    theta_4_hat grows about 5.6 / s (mean f_4 / gamma_4), ~2800 after 500 s (seed 0:
    2748), and keeps growing; f_1 (through tanh(K_v e_1) e_1 > 0), f_2 and f_6 drift the
    same way (seed 0 after 500 s: chi_hat ~ [5600, 10780, -206, 2748, 145, 5300]).  With
    the leakage the growth stops at the equilibrium mean(f) / Gamma (Gamma = 1:
    theta_4_hat ~ 10.5 ~ 33.4 / 3; the default Gamma = 1e-3 has a time constant
    gamma / Gamma = 2000 s, so after 500 s chi_hat is still ~0.9 of the drift).
    """
    Gamma = 10.0 ** np.asarray(log_Gamma)
    assert np.all(DT * Gamma / GAMMA_ADAPT <= 1.0)
    bound = np.maximum(np.abs(chi0), forcing_bound() / Gamma)

    def check(chi):
        assert np.all(np.isfinite(chi))
        assert np.all(np.abs(chi) <= bound * (1 + 1e-12)), (chi, bound)

    integrate(seed, Gamma, chi0, check)
