"""ImpedanceFilter (Z^-1 of eqs. 10-11) against analytic second-order responses."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_mm.control.laws.impedance import impedance_step_response
from drake_mm.control.systems.impedance_filter import ImpedanceFilter
from drake_mm.schema import ObstacleAvoidanceParams

T_SAMPLES = np.linspace(0.0, 4.0, 41)


def simulate(params, d, alpha, times=T_SAMPLES):
    filt = ImpedanceFilter(params)
    ctx = filt.CreateDefaultContext()
    filt.GetInputPort("d").FixValue(ctx, [d])
    filt.GetInputPort("alpha").FixValue(ctx, [alpha])
    sim = Simulator(filt, ctx)
    integ = sim.get_mutable_integrator()
    integ.set_target_accuracy(1e-10)
    integ.set_maximum_step_size(1e-2)
    out = []
    for t in times:
        sim.AdvanceTo(t)
        out.append(filt.GetOutputPort("v_obs").Eval(ctx).copy())
    return np.array(out)


def repulsion(p, d, alpha):
    """Arguments of Z^-1 in eqs. (10), (11), by hand."""
    g = (p.r - d) * (math.pi / 2 - abs(alpha))
    sgn = 1.0 if alpha >= 0 else -1.0
    return p.k_uobs * g, p.k_wobs * sgn * g


def test_step_response_default_params_matches_analytic():
    p = ObstacleAvoidanceParams()
    d, alpha = p.r - 0.3, 0.2
    f_u, f_w = repulsion(p, d, alpha)
    # Hand numbers: 0.3 * (pi/2 - 0.2) = 0.41124; f_u = 0.20562, f_w = 0.37012.
    assert f_u == pytest.approx(0.5 * 0.3 * (math.pi / 2 - 0.2))
    y = simulate(p, d, alpha)
    np.testing.assert_allclose(y[:, 0], impedance_step_response(T_SAMPLES, f_u, p.I, p.B, p.K),
                               atol=1e-7)
    np.testing.assert_allclose(y[:, 1], impedance_step_response(T_SAMPLES, f_w, p.I, p.B, p.K),
                               atol=1e-7)
    # I = 0.05, B = 0.5, K = 1: wn = sqrt(20), zeta^2 = B^2 / (4 K I) = 1.25 (over-damped),
    # slow pole s1 = -wn (zeta - sqrt(zeta^2 - 1)) = -4.472 (1.118 - 0.5) = -2.764, so
    # after 4 s the output is at its static value f/K within e^{-11}.
    np.testing.assert_allclose(y[-1], [f_u, f_w], rtol=1e-4)
    s1 = -math.sqrt(20) * (0.5 / (2 * math.sqrt(0.05)) - math.sqrt(0.5**2 / 0.2 - 1))
    assert s1 == pytest.approx(-2.7639, abs=1e-4)


def test_step_response_underdamped_hand_solution():
    # I y'' + B y' + K y = f with I = 1, B = 1, K = 4: poles -1/2 +- j wd, wd = sqrt(15)/2.
    # y = f/4 + e^{-t/2} (A cos wd t + C sin wd t), y(0) = 0 -> A = -f/4,
    # y'(0) = -A/2 + wd C = 0 -> C = A / (2 wd) = -f / (8 wd).
    p = ObstacleAvoidanceParams(r=1.0, k_uobs=0.5, k_wobs=0.9, I=1.0, B=1.0, K=4.0)
    d, alpha = p.r - 0.3, -0.2
    f_u, f_w = repulsion(p, d, alpha)
    assert f_w < 0  # alpha < 0: obstacle on the left
    wd = math.sqrt(15.0) / 2
    t = T_SAMPLES

    def hand(f):
        return f / 4 + np.exp(-t / 2) * (-f / 4 * np.cos(wd * t) - f / (8 * wd) * np.sin(wd * t))

    y = simulate(p, d, alpha)
    np.testing.assert_allclose(y[:, 0], hand(f_u), atol=1e-7)
    np.testing.assert_allclose(y[:, 1], hand(f_w), atol=1e-7)
    # The under-damped response overshoots f/K: first peak at t = pi / wd.
    t_peak = math.pi / wd
    y_peak = simulate(p, d, alpha, times=[t_peak])[0, 0]
    assert y_peak == pytest.approx(f_u / 4 * (1 + math.exp(-t_peak / 2)), rel=1e-6)


@pytest.mark.parametrize("d", [0.8, 0.8000001, 1.5, math.inf])
def test_no_input_outside_the_interaction_zone(d):
    p = ObstacleAvoidanceParams()  # r = 0.8
    filt = ImpedanceFilter(p)
    ctx = filt.CreateDefaultContext()
    filt.GetInputPort("d").FixValue(ctx, [d])
    filt.GetInputPort("alpha").FixValue(ctx, [0.3])
    np.testing.assert_array_equal(filt.EvalTimeDerivatives(ctx).CopyToVector(), np.zeros(4))
    np.testing.assert_array_equal(filt.GetOutputPort("v_obs").Eval(ctx), [0.0, 0.0])


def test_derivatives_at_a_state_by_hand():
    p = ObstacleAvoidanceParams()  # I = 0.05, B = 0.5, K = 1
    filt = ImpedanceFilter(p)
    ctx = filt.CreateDefaultContext()
    d, alpha = 0.5, 0.4
    filt.GetInputPort("d").FixValue(ctx, [d])
    filt.GetInputPort("alpha").FixValue(ctx, [alpha])
    x = np.array([0.1, -0.2, 0.3, 0.05])
    ctx.SetContinuousState(x)
    f_u, f_w = repulsion(p, d, alpha)
    expected = [x[1], (f_u - 0.5 * x[1] - 1.0 * x[0]) / 0.05,
                x[3], (f_w - 0.5 * x[3] - 1.0 * x[2]) / 0.05]
    np.testing.assert_allclose(filt.EvalTimeDerivatives(ctx).CopyToVector(), expected,
                               rtol=1e-12)
    np.testing.assert_allclose(filt.GetOutputPort("v_obs").Eval(ctx), [0.1, 0.3])
    # Outside the zone the state relaxes freely: I y'' = -B y' - K y.
    filt.GetInputPort("d").FixValue(ctx, [math.inf])
    np.testing.assert_allclose(filt.EvalTimeDerivatives(ctx).CopyToVector(),
                               [-0.2, (0.1 - 0.1) / 0.05, 0.05, (-0.025 - 0.3) / 0.05],
                               rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("alpha, sign", [(0.0, 1.0), (0.3, 1.0), (-1e-9, -1.0), (-0.3, -1.0)])
def test_sign_convention(alpha, sign):
    # sign(0) = +1: an obstacle dead ahead is passed turning left (omega_obs > 0).
    p = ObstacleAvoidanceParams()
    y = simulate(p, 0.4, alpha, times=[0.0, 0.2, 0.5])
    assert np.all(np.diff(y[:, 1]) * sign > 0)        # omega_obs grows with that sign
    assert np.all(np.diff(y[:, 0]) > 0)               # u_obs >= 0 either side
    assert np.sign(y[-1, 1]) == sign


def test_validation():
    with pytest.raises(ValueError, match=r"\bB\b"):
        ImpedanceFilter(ObstacleAvoidanceParams(B=0.0))
    with pytest.raises(ValueError, match=r"\br\b"):
        ImpedanceFilter(ObstacleAvoidanceParams(r=-1.0))
