"""Trajectory references (sec. 3.1, 3.2) against values worked out by hand."""

import math

import numpy as np
import pytest
from oracles import CallableTrajectory  # test trajectory
from pydrake.trajectories import PiecewisePolynomial

from drake_mm.control.laws.trajectories import (
    ConstantPoint,
    PaperTrajectory,
    PiecewisePolynomialTrajectory,
    Trajectory,
)

W = math.pi / 17.0


# --- PaperTrajectory: h_d = [0.15 t, sin(pi t/17), 0.47] ------------------------
@pytest.mark.parametrize(
    "t, h_d, v_hd",
    [
        (0.0, [0.0, 0.0, 0.47], [0.15, W, 0.0]),
        (8.5, [1.275, 1.0, 0.47], [0.15, 0.0, 0.0]),  # crest: sin = 1, cos = 0
        (17.0, [2.55, 0.0, 0.47], [0.15, -W, 0.0]),
        (25.5, [3.825, -1.0, 0.47], [0.15, 0.0, 0.0]),  # trough
        (34.0, [5.1, 0.0, 0.47], [0.15, W, 0.0]),
        (17.0 / 3.0, [0.85, math.sqrt(3) / 2, 0.47], [0.15, W * 0.5, 0.0]),  # pi/3
    ],
)
def test_paper_trajectory_hand_values(t, h_d, v_hd):
    tr = PaperTrajectory()
    np.testing.assert_allclose(tr.value(t), h_d, atol=1e-12)
    np.testing.assert_allclose(tr.derivative(t), v_hd, atol=1e-12)


def test_paper_trajectory_derivative_formula_many_times():
    tr = PaperTrajectory()
    for t in np.linspace(-3.0, 60.0, 37):
        np.testing.assert_allclose(
            tr.derivative(t), [0.15, W * math.cos(W * t), 0.0], atol=1e-14)


def test_paper_trajectory_parameters():
    tr = PaperTrajectory(a=0.3, b=2.0, period_factor=10.0, z=0.55)
    # t = 5: sin(pi/2) = 1, cos = 0
    np.testing.assert_allclose(tr.value(5.0), [1.5, 2.0, 0.55], atol=1e-12)
    np.testing.assert_allclose(tr.derivative(5.0), [0.3, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tr.derivative(0.0), [0.3, 2.0 * math.pi / 10.0, 0.0], atol=1e-12)
    assert isinstance(tr, Trajectory) and tr.dim == 3


# --- ConstantPoint ----------------------------------------------------------------
def test_constant_point():
    cp = ConstantPoint([3.0, -2.0, 0.55])
    for t in (0.0, 1.0, 1e6):
        np.testing.assert_array_equal(cp.value(t), [3.0, -2.0, 0.55])
        np.testing.assert_array_equal(cp.derivative(t), [0.0, 0.0, 0.0])
    v = cp.value(0.0)
    v[0] = 99.0  # caller mutating the result does not change the reference
    assert cp.value(0.0)[0] == 3.0


def test_constant_point_dimension_from_data():
    cp = ConstantPoint([1.0, 2.0])
    assert cp.dim == 2
    np.testing.assert_array_equal(cp.derivative(0.0), [0.0, 0.0])


# --- Trajectory's checks of t and of the results (a test trajectory from callables) --
def test_trajectory_value_and_derivative():
    tr = CallableTrajectory(lambda t: [t**2, 1.0, -t], lambda t: [2 * t, 0.0, -1.0])
    np.testing.assert_allclose(tr.value(3.0), [9.0, 1.0, -3.0])
    np.testing.assert_allclose(tr.derivative(3.0), [6.0, 0.0, -1.0])
    assert tr.dim == 3


def test_trajectory_checks_its_results():
    tr = CallableTrajectory(lambda t: [0.0, 0.0, 0.0], lambda t: [0.0, 0.0])
    with pytest.raises(ValueError, match=r"v_hd\(t=0.0\) must have 3 components"):
        tr.derivative(0.0)
    tr = CallableTrajectory(lambda t: [t, math.nan if t > 0.5 else 0.0, 0.0],
                            lambda t: [1.0, math.inf if t > 0.5 else 0.0, 0.0])
    with pytest.raises(ValueError, match=r"h_d\(t=1.0\) must be finite"):
        tr.value(1.0)
    with pytest.raises(ValueError, match=r"v_hd\(t=1.0\) must be finite"):
        tr.derivative(1.0)


# --- PiecewisePolynomial adapter vs a cubic by hand ----------------------------------
def _cubic(t):
    return np.array([1.0 + 2.0 * t - t**2 + 0.5 * t**3, 3.0 - t**3 / 3.0, 0.47])


def _cubic_dot(t):
    return np.array([2.0 - 2.0 * t + 1.5 * t**2, -(t**2), 0.0])


BREAKS = np.array([0.0, 0.7, 1.5, 2.0, 3.2])


def test_pp_adapter_hermite_exact_cubic():
    samples = np.stack([_cubic(t) for t in BREAKS], axis=1)
    dots = np.stack([_cubic_dot(t) for t in BREAKS], axis=1)
    pp = PiecewisePolynomial.CubicHermite(BREAKS, samples, dots)
    tr = PiecewisePolynomialTrajectory(pp)
    assert tr.dim == 3
    for t in [0.0, 0.1, 0.7, 1.0, 1.9, 2.5, 3.2]:
        np.testing.assert_allclose(tr.value(t), _cubic(t), atol=1e-12)
        np.testing.assert_allclose(tr.derivative(t), _cubic_dot(t), atol=1e-11)
    # hand values at t = 1: p = [2.5, 8/3, 0.47], p' = [1.5, -1, 0]
    np.testing.assert_allclose(tr.value(1.0), [2.5, 8.0 / 3.0, 0.47], atol=1e-12)
    np.testing.assert_allclose(tr.derivative(1.0), [1.5, -1.0, 0.0], atol=1e-11)


def test_pp_from_waypoints_not_a_knot_reproduces_cubic():
    # a not-a-knot C2 spline through samples of a cubic is that cubic
    pts = np.array([_cubic(t) for t in BREAKS])
    tr = PiecewisePolynomialTrajectory.from_waypoints(BREAKS, pts)
    for t in np.linspace(0.0, 3.2, 17):
        np.testing.assert_allclose(tr.derivative(t), _cubic_dot(t), atol=1e-9)
        np.testing.assert_allclose(tr.value(t), _cubic(t), atol=1e-10)


def test_pp_adapter_clamped_ends_reproduces_cubic():
    samples = np.stack([_cubic(t) for t in BREAKS[:2]], axis=1)
    pp = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        BREAKS[:2], samples, _cubic_dot(0.0).reshape(3, 1), _cubic_dot(0.7).reshape(3, 1))
    tr = PiecewisePolynomialTrajectory(pp)
    for t in np.linspace(0.0, 0.7, 8):
        np.testing.assert_allclose(tr.derivative(t), _cubic_dot(t), atol=1e-10)


def test_pp_adapter_shape_preserving_passes_through_waypoints_and_holds_outside():
    times = [0.0, 1.0, 2.0, 4.0]
    pts = [[0.0, 0.0, 0.5], [1.0, 2.0, 0.5], [2.0, 2.0, 0.5], [3.0, 0.0, 0.5]]
    tr = PiecewisePolynomialTrajectory(PiecewisePolynomial.CubicShapePreserving(
        times, np.array(pts).T, zero_end_point_derivatives=True))
    for t, p in zip(times, pts):
        np.testing.assert_allclose(tr.value(t), p, atol=1e-12)
    np.testing.assert_allclose(tr.derivative(0.0), [0, 0, 0], atol=1e-12)
    # flat between the two equal y waypoints: shape preserving => y' = 0 on [1, 2]
    assert abs(tr.derivative(1.5)[1]) < 1e-12
    # outside the time span the value is held, so v_hd = 0
    np.testing.assert_allclose(tr.value(10.0), pts[-1], atol=1e-12)
    np.testing.assert_array_equal(tr.derivative(10.0), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(tr.derivative(-1.0), [0.0, 0.0, 0.0])


def test_pp_bad_input():
    with pytest.raises(ValueError, match="times must be strictly increasing"):
        PiecewisePolynomialTrajectory.from_waypoints([0.0, 1.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="times must be finite"):
        PiecewisePolynomialTrajectory.from_waypoints([0.0, np.nan, 2.0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="points must be finite"):
        PiecewisePolynomialTrajectory.from_waypoints([0, 1, 2], [[0, 0, 0], [np.inf, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match="points must have shape"):
        PiecewisePolynomialTrajectory.from_waypoints([0, 1, 2], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="needs >= 3 waypoints, got 2"):
        PiecewisePolynomialTrajectory.from_waypoints([0, 1], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="pp must be"):
        PiecewisePolynomialTrajectory(np.zeros(3))
    with pytest.raises(ValueError, match="m x 1"):
        PiecewisePolynomialTrajectory(PiecewisePolynomial(np.zeros((2, 2))))


# --- bad input ------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "abc", None])
def test_bad_time(bad):
    tr = PaperTrajectory()
    with pytest.raises(ValueError, match="t must be"):
        tr.value(bad)
    with pytest.raises(ValueError, match="t must be"):
        tr.derivative(bad)


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="period_factor must be > 0, got 0.0"):
        PaperTrajectory(period_factor=0.0)
    with pytest.raises(ValueError, match="a must be finite"):
        PaperTrajectory(a=float("nan"))
    with pytest.raises(ValueError, match="z must be finite"):
        PaperTrajectory(z=float("inf"))
    with pytest.raises(ValueError, match="h_d must be finite"):
        ConstantPoint([0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="h_d must be a non-empty 1-D vector"):
        ConstantPoint(np.zeros((2, 2)))
