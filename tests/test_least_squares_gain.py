"""The least-squares gain of composite adaptation (ours): its states, its rates and the
projection in its metric worked out by hand, checked against ``(P^-1)' = Y^T K_e Y`` by
finite differences, and in the block in both implementations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_mm.common.law_blocks import (
    block_state,
    block_state_rate,
    default_context,
    set_block_state,
)
from drake_mm.control.laws.adaptation_bounds import projected_chi_hat_dot
from drake_mm.control.laws.compensation import PlatformCompensationLaw
from drake_mm.control.laws.least_squares_gain import (
    gain_entries,
    gain_matrix,
    gain_projected,
    least_squares_gain_derivative,
)
from drake_mm.control.systems.dynamic_compensator import make_dynamic_compensator
from drake_mm.schema import AdaptationBound, CompensatorParams, CompositeAdaptation

from tests.test_compensator_limits import CHI, LIMITS, Z, _within_the_limits_case

IMPLEMENTATIONS = ["python", "symbolic"]


def _random_gain_states(rng, ridge):
    """The 12 states of a random gain: two blocks A A^T + ridge I, positive definite."""
    blocks = []
    for _ in range(2):
        A = rng.normal(size=(3, 3))
        blocks.append(A @ A.T + ridge * np.eye(3))
    return np.concatenate([[B[a, b] for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2),
                                                 (2, 2))] for B in blocks])


def test_gain_states_are_two_symmetric_blocks():
    """States 0-5: the u row's block on theta_1, theta_3, theta_4 (indices 0, 2, 3);
    states 6-11: the omega row's on theta_2, theta_5, theta_6 (1, 4, 5)."""
    P = gain_matrix(np.arange(1.0, 13.0))
    expected = np.array([[1, 0, 2, 3, 0, 0],
                         [0, 7, 0, 0, 8, 9],
                         [2, 0, 4, 5, 0, 0],
                         [3, 0, 5, 6, 0, 0],
                         [0, 8, 0, 0, 10, 11],
                         [0, 9, 0, 0, 11, 12]], dtype=float)
    np.testing.assert_array_equal(P, expected)
    np.testing.assert_array_equal(gain_entries(expected), np.arange(1.0, 13.0))
    with pytest.raises(ValueError):
        gain_entries(np.eye(5))


def test_gain_rates_by_hand():
    """P_u = diag(1, 2, 3), y_u = [1, 0.5, -1] (Y_f's u row on columns 0, 2, 3): P_u y_u =
    [1, 1, -3], K_e,u = 2: P_u' = -2 [[1, 1, -3], [1, 1, -3], [-3, -3, 9]].  P_w = I, y_w =
    [0.2, 0, 0.1]: P_w' = -1 [[0.04, 0, 0.02], [0, 0, 0], [0.02, 0, 0.01]].  Forgetting 0.5,
    tr P(0) = [12, 6]: + 0.5 (1 - 6/12) P_u and + 0.5 (1 - 3/6) P_w."""
    p = np.array([1, 0, 0, 2, 0, 3, 1, 0, 0, 1, 0, 1], dtype=float)
    Y_f = np.array([[1.0, 0, 0.5, -1.0, 0, 0], [0, 0.2, 0, 0, 0.0, 0.1]])
    no_forgetting = np.array([-2, -2, 6, -2, 6, -18, -0.04, 0, -0.02, 0, 0, -0.01])
    np.testing.assert_allclose(least_squares_gain_derivative(p, Y_f, [2, 1], 0.0, [12, 6]),
                               no_forgetting, atol=1e-15)
    forgetting = 0.25 * p
    np.testing.assert_allclose(least_squares_gain_derivative(p, Y_f, [2, 1], 0.5, [12, 6]),
                               no_forgetting + forgetting, atol=1e-15)
    with pytest.raises(ValueError, match="forgetting"):
        least_squares_gain_derivative(p, Y_f, [2, 1], -1.0, [12, 6])


def test_the_information_grows_by_the_regressor():
    """Without forgetting, ``(P^-1)' = -P^-1 P' P^-1 = Y_f^T K_e Y_f``: checked by a
    central difference of ``P^-1`` along the rates at a random positive-definite P, with
    ``Y_f`` of the structure of eq. (3) (the u row on theta_1, theta_3, theta_4, the omega
    row on theta_2, theta_5, theta_6)."""
    rng = np.random.default_rng(3)
    p = _random_gain_states(rng, 0.5)
    Y_f = rng.normal(size=(2, 6)) * [[1, 0, 1, 1, 0, 0], [0, 1, 0, 0, 1, 1]]
    K_e = np.array([3.0, 0.7])
    rate = least_squares_gain_derivative(p, Y_f, K_e, 0.0, [1e9, 1e9])
    h = 1e-6
    d_inv = (np.linalg.inv(gain_matrix(p + h * rate)) - np.linalg.inv(gain_matrix(p - h * rate))) \
        / (2 * h)
    np.testing.assert_allclose(d_inv, Y_f.T @ np.diag(K_e) @ Y_f, atol=1e-6)


def test_projection_in_the_gain_metric_by_hand():
    """u block P_u = [[2, 1, 0], [1, 2, 0], [0, 0, 1]] on theta_1, theta_3, theta_4; theta_1
    on its upper face, f = [2, 1, 0.5] there: f - P e_1 f_1 / P_11 = [2 - 2, 1 - 1, 0.5] =
    [0, 0, 0.5].  Pointing in (f_1 = -2): unchanged.  A diagonal P gives the component-wise
    projection."""
    P = gain_matrix([2, 1, 0, 2, 0, 1, 1, 0, 0, 1, 0, 1])
    lower, upper = np.zeros(6), np.ones(6)
    chi = np.array([1.0, 0.5, 0.5, 0.5, 0.5, 0.5])
    out = gain_projected([2, 0, 1, 0.5, 0, 0], P, chi, lower, upper)
    np.testing.assert_allclose(out, [0, 0, 0, 0.5, 0, 0])
    np.testing.assert_allclose(gain_projected([-2, 0, 1, 0.5, 0, 0], P, chi, lower, upper),
                               [-2, 0, 1, 0.5, 0, 0])
    f = np.array([1.0, -1, 1, -1, 1, -1])
    on_faces = np.array([1.0, 0, 1, 0, 0.5, 0.5])
    np.testing.assert_allclose(gain_projected(f, np.diag([1, 2, 3, 4, 5, 6.0]), on_faces,
                                              lower, upper),
                               projected_chi_hat_dot(f, on_faces, lower, upper))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_the_projection_never_leaves_the_box_and_never_raises_the_lyapunov_term(seed):
    """At random states on and inside the box (one face active), with chi inside it, the
    projected rate (i) leaves no face it is on and (ii) gives ``(chi_hat - chi)^T P^-1 f_projected <=
    (chi_hat - chi)^T P^-1 f`` for one active face (Theorem 2's term)."""
    rng = np.random.default_rng(seed)
    p = _random_gain_states(rng, 0.2)
    P = gain_matrix(p)
    lower, upper = -np.ones(6), np.ones(6)
    chi_hat = rng.uniform(-0.9, 0.9, 6)
    face = rng.integers(0, 6)
    chi_hat[face] = rng.choice([-1.0, 1.0])
    chi = rng.uniform(-1, 1, 6)
    f = rng.normal(size=6)
    out = gain_projected(f, P, chi_hat, lower, upper)
    tol = 1e-12 * (1 + abs(f[face]))   # the step leaves f_i - P_ii f_i / P_ii: round-off
    assert not (chi_hat[face] >= 1 and out[face] > tol) and not (chi_hat[face] <= -1
                                                                  and out[face] < -tol)
    err = chi_hat - chi
    Pinv = np.linalg.inv(P)
    assert err @ Pinv @ out <= err @ Pinv @ f + 1e-9


def _ls_block(impl, forgetting=0.0):
    p = CompensatorParams(bound=AdaptationBound(physical=False),
                          composite=CompositeAdaptation(enabled=True, K_e=[33.4, 16.7],
                                                        tau=0.2, gain="least_squares",
                                                        forgetting=forgetting))
    return make_dynamic_compensator(p, CHI, 3, impl, limits=LIMITS)


@pytest.mark.parametrize("impl", IMPLEMENTATIONS)
def test_least_squares_block_by_hand(impl):
    """test_composite_block_by_hand's case (gamma = 2) with the gain at P(0) = gamma^-1 =
    0.5 I: the same chi rate; the gain's rates -K_e,r (P_r y_r)(P_r y_r)^T with y_u = [0.5,
    -0.04, 0.2], y_w = [-1, 0.03, 0.1].  A P_u with 0.1 between theta_1 and theta_3 mixes
    their rates: chi_dot = P (2 (eq. 30 + term))."""
    inputs, u, w, eq30 = _within_the_limits_case()
    term = -np.array([0.5 * -1.672672, -1.0 * -6.66998, -0.04 * -1.672672,
                      0.2 * -1.672672, 0.03 * -6.66998, 0.1 * -6.66998]) / 2
    comp = _ls_block(impl)
    ctx = default_context(comp)
    p0 = np.array([0.5, 0, 0, 0.5, 0, 0.5, 0.5, 0, 0, 0.5, 0, 0.5])
    np.testing.assert_array_equal(block_state(comp, ctx),
                                  np.concatenate([CHI, np.zeros(6), p0]))
    for name, value in inputs.items():
        comp.GetInputPort(name).FixValue(ctx, value)
    set_block_state(comp, ctx, np.concatenate([CHI, Z, p0]))
    x_dot = block_state_rate(comp, ctx)
    np.testing.assert_allclose(x_dot[:6], eq30 + term, rtol=1e-12)
    Pu_y, Pw_y = np.array([0.25, -0.02, 0.1]), np.array([-0.5, 0.015, 0.05])
    upper = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    gain_rate = np.concatenate([[-33.4 * Pu_y[a] * Pu_y[b] for a, b in upper],
                                [-16.7 * Pw_y[a] * Pw_y[b] for a, b in upper]])
    np.testing.assert_allclose(x_dot[12:], gain_rate, rtol=1e-12)
    mixed = p0.copy()
    mixed[1] = 0.1
    set_block_state(comp, ctx, np.concatenate([CHI, Z, mixed]))
    x_dot = block_state_rate(comp, ctx)
    tau = 2 * (eq30 + term)
    expected = 0.5 * tau
    expected[0] += 0.1 * tau[2]
    expected[2] += 0.1 * tau[0]
    np.testing.assert_allclose(x_dot[:6], expected, rtol=1e-12)


def test_least_squares_needs_the_prediction_term():
    with pytest.raises(ValueError, match="needs prediction"):
        PlatformCompensationLaw([33.4, 16.7], 10, [1, 2], 2, 1e-3, least_squares=0.0)
    with pytest.raises(ValueError, match="gain"):
        CompositeAdaptation(enabled=True, gain="recursive").validate()
    with pytest.raises(ValueError, match="forgetting"):
        CompositeAdaptation(enabled=True, gain="least_squares", forgetting=-0.1).validate()
