"""Plain-Python functions generated from symbolic expressions (drake_mm.common.codegen)."""

import math

import numpy as np
import pytest
from pydrake.symbolic import (
    MakeVectorVariable,
    atan2,
    cos,
    exp,
    if_then_else,
    log,
    sin,
    sqrt,
    tanh,
)
from pydrake.symbolic import max as smax
from pydrake.symbolic import min as smin

from drake_mm.common.codegen import python_function


def test_hand_values():
    x = MakeVectorVariable(2, "x")
    f = python_function([x], [sin(x[0]) * x[1] + x[0] ** 2 / x[1], 3.0 - 2.0 * x[1],
                              atan2(x[1], x[0]) + sqrt(x[1]) * tanh(x[0])])
    a, b = 0.3, 2.0
    got = f([a, b])
    assert got[0] == pytest.approx(math.sin(0.3) * 2.0 + 0.09 / 2.0, rel=1e-15)
    assert got[1] == -1.0
    assert got[2] == pytest.approx(math.atan2(2.0, 0.3) + math.sqrt(2.0) * math.tanh(0.3),
                                   rel=1e-15)


def test_matches_drake_evaluation_on_random_inputs():
    x, y = MakeVectorVariable(3, "x"), MakeVectorVariable(2, "y")
    shared = cos(x[0] - y[1])
    exprs = np.array([
        x[0] * x[1] * x[2] - y[0] / (1.0 + x[1] ** 2),
        shared * exp(-x[2] ** 2) + log(2.0 + sin(y[0])),
        shared ** 3 - smax(x[0], y[1]) + smin(x[2], 0.5),
        (x[0] + y[0]) ** 2 * abs(x[1]) - 7.5,
    ])
    f = python_function([x, y], exprs)
    # The shared subexpression is computed once.
    assert f.source.count("math.cos(") == 1
    rng = np.random.default_rng(3)
    for _ in range(50):
        xv, yv = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 2)
        env = dict(zip(list(x) + list(y), list(xv) + list(yv)))
        want = [e.Evaluate(env) for e in exprs]
        np.testing.assert_allclose(f(xv.tolist(), yv.tolist()), want, rtol=1e-13, atol=1e-14)


def test_constant_and_variable_outputs():
    x = MakeVectorVariable(2, "x")
    f = python_function([x], [x[1], 0.0 * x[0] + 4.0])
    assert f([1.0, -3.0]) == (-3.0, 4.0)


def test_unsupported_kind_is_named():
    x = MakeVectorVariable(1, "x")
    with pytest.raises(NotImplementedError, match="IfThenElse"):
        python_function([x], [if_then_else(x[0] > 0, x[0], -x[0])])


def test_generated_h_and_J_equal_the_plant(kinematics):
    # The controller's h and J (generated from the symbolic model) against the plant's
    # own CalcPointsPositions and CalcJacobianTranslationalVelocity at random q.
    rng = np.random.default_rng(7)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, kinematics.nq)
        h, J = kinematics.h_and_J(q)
        np.testing.assert_allclose(h, kinematics.h(q), atol=1e-14)
        np.testing.assert_allclose(J, kinematics.J(q), atol=1e-14)
    with pytest.raises(ValueError, match="shape"):
        kinematics.h_and_J(np.zeros(kinematics.nq + 1))
