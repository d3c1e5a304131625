"""Tests of drake_mm.control.laws.impedance (eqs. 10, 11)."""

import math

import numpy as np
import pytest
from oracles import impedance_step_response  # test-only: not in the product
from pydrake.symbolic import Evaluate, MakeVectorVariable
from scipy.integrate import solve_ivp

from drake_mm.control.laws.impedance import (
    impedance_derivatives,
    impedance_output,
    obstacle_force,
)

# (I, B, K, hand-written step response for f = 1)
CASES = {
    # poles -1 +- 2j: y = 1/5 (1 - e^-t (cos 2t + 1/2 sin 2t))
    "under": (1.0, 2.0, 5.0, lambda t: (1 - np.exp(-t) * (np.cos(2 * t) + 0.5 * np.sin(2 * t))) / 5),
    # double pole -2 (I = 0.5, B = 2, K = 2): y = 1/2 (1 - (1 + 2t) e^-2t)
    "critical": (0.5, 2.0, 2.0, lambda t: (1 - (1 + 2 * t) * np.exp(-2 * t)) / 2),
    # poles -1, -2: y = 1/2 (1 - 2 e^-t + e^-2t)
    "over": (1.0, 3.0, 2.0, lambda t: (1 - 2 * np.exp(-t) + np.exp(-2 * t)) / 2),
}


@pytest.mark.parametrize("case", CASES)
def test_analytic_step_response_hand_values(case):
    I, B, K, hand = CASES[case]
    t = np.linspace(0.0, 10.0, 101)
    f = 1.7
    np.testing.assert_allclose(impedance_step_response(t, f, I, B, K), f * hand(t), atol=1e-14)
    assert impedance_step_response(0.0, f, I, B, K) == 0.0
    assert impedance_step_response(-1.0, f, I, B, K) == 0.0
    assert impedance_step_response(200.0, f, I, B, K) == pytest.approx(f / K)  # final value f/K


@pytest.mark.parametrize("case", CASES)
def test_integrated_filter_matches_analytic(case):
    I, B, K, _ = CASES[case]
    f = np.array([0.8, -0.3])
    t = np.linspace(0.0, 8.0, 161)
    sol = solve_ivp(
        lambda _t, x: impedance_derivatives(x, f, I, B, K),
        (0.0, 8.0), np.zeros(4), t_eval=t, method="DOP853", rtol=1e-12, atol=1e-14,
    )
    assert sol.success
    y = np.array([impedance_output(x) for x in sol.y.T])
    np.testing.assert_allclose(y[:, 0], impedance_step_response(t, f[0], I, B, K), atol=1e-10)
    np.testing.assert_allclose(y[:, 1], impedance_step_response(t, f[1], I, B, K), atol=1e-10)


def test_critical_general_formula():
    # y(t) = f/K (1 - (1 + w t) e^{-w t}) with w = sqrt(K/I)
    I, K = 2.0, 8.0
    w = math.sqrt(K / I)
    B = 2 * math.sqrt(K * I)
    for t in (0.1, 0.5, 1.3, 4.0):
        assert impedance_step_response(t, 3.0, I, B, K) == pytest.approx(3.0 / K * (1 - (1 + w * t) * math.exp(-w * t)), abs=1e-14)


def test_nearly_critical_is_continuous():
    I, K = 1.0, 1.0
    t = np.linspace(0, 10, 50)
    ref = impedance_step_response(t, 1.0, I, 2.0, K)
    for B in (2.0 - 1e-6, 2.0 + 1e-6):
        np.testing.assert_allclose(impedance_step_response(t, 1.0, I, B, K), ref, atol=1e-6)


def test_broadcast_shapes():
    y = impedance_step_response(np.array([[0.5], [1.0]]), np.array([1.0, 2.0, 3.0]), 1.0, 3.0, 2.0)
    assert y.shape == (2, 3)


def test_filter_laws_on_symbolic_signals():
    # The same functions build the C++ filter: on symbolic x and f they return
    # expressions of I y'' + B y' + K y = f (I = 2, B = 3, K = 5), checked at a point.
    x, f = MakeVectorVariable(4, "x"), MakeVectorVariable(2, "f")
    xdot = impedance_derivatives(x, f, 2.0, 3.0, 5.0)
    y = impedance_output(x)
    assert xdot.dtype == object and xdot.shape == (4,)
    assert y.dtype == object and y.shape == (2,)
    x0, f0 = [0.1, -0.2, 0.3, 0.4], [1.0, -0.5]
    env = dict(zip(list(x) + list(f), x0 + f0))
    np.testing.assert_allclose(
        Evaluate(xdot, env).ravel(),
        [-0.2, (1.0 + 0.6 - 0.5) / 2, 0.4, (-0.5 - 1.2 - 1.5) / 2], rtol=1e-15)
    np.testing.assert_array_equal(Evaluate(y, env).ravel(), [0.1, 0.3])
    # Mixed: a float state with a symbolic input, and plain floats stay floats.
    assert impedance_derivatives(np.array(x0), f, 2.0, 3.0, 5.0).dtype == object
    assert impedance_derivatives(x0, f0, 2.0, 3.0, 5.0).dtype == float
    assert impedance_output(x0).dtype == float


def test_obstacle_force_values():
    r, ku, kw = 1.0, 2.0, 3.0
    d, alpha = 0.4, 0.5
    f = obstacle_force(d, alpha, r, ku, kw)
    np.testing.assert_allclose(f, [2.0 * 0.6 * (math.pi / 2 - 0.5), 3.0 * 0.6 * (math.pi / 2 - 0.5)])
    f = obstacle_force(d, -alpha, r, ku, kw)
    np.testing.assert_allclose(f, [2.0 * 0.6 * (math.pi / 2 - 0.5), -3.0 * 0.6 * (math.pi / 2 - 0.5)])


def test_obstacle_force_sign_convention():
    f0 = obstacle_force(0.2, 0.0, 1.0, 1.0, 1.0)
    assert f0[1] > 0  # sign(0) = +1
    assert f0[1] == pytest.approx(0.8 * math.pi / 2)
    assert obstacle_force(0.2, -1e-3, 1.0, 1.0, 1.0)[1] < 0
    assert obstacle_force(0.2, 1e-3, 1.0, 1.0, 1.0)[1] > 0


def test_obstacle_force_zero_outside_zone():
    for d in (1.0, 1.5, math.inf):
        np.testing.assert_array_equal(obstacle_force(d, 0.3, 1.0, 1.0, 1.0), [0.0, 0.0])
    # closer = bigger
    assert obstacle_force(0.2, 0.3, 1.0, 1.0, 1.0)[0] > obstacle_force(0.6, 0.3, 1.0, 1.0, 1.0)[0]


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: obstacle_force(0.5, 0.0, 0.0, 1.0, 1.0), "r"),
        (lambda: obstacle_force(0.5, 0.0, 1.0, -1.0, 1.0), "k_uobs"),
        (lambda: obstacle_force(0.5, 0.0, 1.0, 1.0, 0.0), "k_wobs"),
        (lambda: obstacle_force(-0.5, 0.0, 1.0, 1.0, 1.0), "d"),
        (lambda: obstacle_force(0.5, math.nan, 1.0, 1.0, 1.0), "alpha"),
        (lambda: impedance_derivatives(np.zeros(3), np.zeros(2), 1, 1, 1), "x"),
        (lambda: impedance_derivatives(np.zeros(4), np.zeros(3), 1, 1, 1), "f"),
        (lambda: impedance_derivatives(np.zeros(4), np.zeros(2), 0, 1, 1), "I"),
        (lambda: impedance_derivatives(np.zeros(4), np.zeros(2), 1, -1, 1), "B"),
        (lambda: impedance_output(np.zeros(2)), "x"),
    ],
)
def test_bad_arguments(call, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        call()
