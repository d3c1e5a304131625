"""make_impedance_filter (Z^-1 of eqs. 10-11), both implementations, against hand values
and analytic second-order responses (never against the code's own output)."""

import math

import numpy as np
import pytest
from oracles import impedance_step_response  # test-only: not in the product
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

import drake_mm.control.systems.impedance_filter as impedance_filter_module
from drake_mm.common.errors import NonFiniteSignal
from drake_mm.control.systems.impedance_filter import make_impedance_filter
from drake_mm.schema import ObstacleAvoidanceParams

IMPLEMENTATIONS = ["python", "symbolic"]
T_SAMPLES = np.linspace(0.0, 4.0, 41)
RNG = np.random.default_rng(7)


@pytest.fixture(params=IMPLEMENTATIONS)
def impl(request):
    return request.param


def fixed(filt, d, alpha):
    """A context of the filter alone with d and alpha fixed (state at its initial zeros)."""
    ctx = filt.CreateDefaultContext()
    filt.GetInputPort("d").FixValue(ctx, [d])
    filt.GetInputPort("alpha").FixValue(ctx, [alpha])
    return ctx


def simulate(params, d, alpha, impl, times=T_SAMPLES):
    filt = make_impedance_filter(params, impl)
    ctx = fixed(filt, d, alpha)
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


def hand_derivatives(p, x, f_u, f_w):
    """I y'' + B y' + K y = f for each channel, state [y_u, y_u', y_w, y_w']."""
    return [x[1], (f_u - p.B * x[1] - p.K * x[0]) / p.I,
            x[3], (f_w - p.B * x[3] - p.K * x[2]) / p.I]


def test_one_block_with_the_ports_and_the_state(impl):
    filt = make_impedance_filter(ObstacleAvoidanceParams(), impl)
    assert filt.get_name() == "impedance_filter"
    assert [(filt.get_input_port(i).get_name(), filt.get_input_port(i).size())
            for i in range(filt.num_input_ports())] == [("d", 1), ("alpha", 1)]
    assert [(filt.get_output_port(i).get_name(), filt.get_output_port(i).size())
            for i in range(filt.num_output_ports())] == [("v_obs", 2)]
    # One law block: a LeafSystem, or one SymbolicVectorSystem behind a Diagram.
    inner = {s.get_name() for s in filt.GetSystems()} if impl == "symbolic" else set()
    assert inner == ({"impedance_filter_law", "impedance_filter_law_inputs"}
                     if impl == "symbolic" else set())
    assert filt.block.name == "impedance_filter" and filt.block.num_states == 4
    ctx = filt.CreateDefaultContext()
    np.testing.assert_array_equal(ctx.get_continuous_state_vector().CopyToVector(), np.zeros(4))
    assert ctx.num_discrete_state_groups() == 0 and ctx.num_abstract_states() == 0
    # v_obs is the filter's state: no direct feedthrough from d or alpha.
    assert not filt.HasAnyDirectFeedthrough()


def test_one_box_in_the_picture_of_a_parent_diagram(impl):
    b = DiagramBuilder()
    filt = b.AddSystem(make_impedance_filter(ObstacleAvoidanceParams(), impl))
    for name, value in (("d", 0.5), ("alpha", 0.1)):
        src = b.AddNamedSystem(f"{name}_source", ConstantVectorSource([value]))
        b.Connect(src.get_output_port(), filt.GetInputPort(name))
    dot = b.Build().GetGraphvizString(max_depth=1)
    assert "impedance_filter" in dot
    assert "impedance_filter_law" not in dot


def test_step_response_default_params_matches_analytic(impl):
    p = ObstacleAvoidanceParams()
    d, alpha = p.r - 0.3, 0.2
    f_u, f_w = repulsion(p, d, alpha)
    # Hand numbers: 0.3 * (pi/2 - 0.2) = 0.41124; f_u = 0.20562, f_w = 0.37012.
    assert f_u == pytest.approx(0.5 * 0.3 * (math.pi / 2 - 0.2))
    y = simulate(p, d, alpha, impl)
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


def test_step_response_underdamped_hand_solution(impl):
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

    y = simulate(p, d, alpha, impl)
    np.testing.assert_allclose(y[:, 0], hand(f_u), atol=1e-7)
    np.testing.assert_allclose(y[:, 1], hand(f_w), atol=1e-7)
    # The under-damped response overshoots f/K: first peak at t = pi / wd.
    t_peak = math.pi / wd
    y_peak = simulate(p, d, alpha, impl, times=[t_peak])[0, 0]
    assert y_peak == pytest.approx(f_u / 4 * (1 + math.exp(-t_peak / 2)), rel=1e-6)


def test_obstacle_leaving_the_zone_superposes_two_steps(impl):
    # d = 0.4 for t < 1, then 1.5 > r: f(t) = f1 (H(t) - H(t - 1)), so by linearity
    # y(t) = step(t) - step(t - 1) with the analytic step response of f1.
    p = ObstacleAvoidanceParams()
    alpha = -0.3
    f_u, f_w = repulsion(p, 0.4, alpha)
    filt = make_impedance_filter(p, impl)
    ctx = fixed(filt, 0.4, alpha)
    sim = Simulator(filt, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    sim.get_mutable_integrator().set_maximum_step_size(1e-2)
    sim.AdvanceTo(1.0)
    filt.GetInputPort("d").FixValue(ctx, [1.5])
    for t in (1.0, 1.25, 1.5, 2.0, 3.0):
        sim.AdvanceTo(t)
        expected = [impedance_step_response(t, f, p.I, p.B, p.K)
                    - impedance_step_response(t - 1.0, f, p.I, p.B, p.K) for f in (f_u, f_w)]
        np.testing.assert_allclose(filt.GetOutputPort("v_obs").Eval(ctx), expected, atol=1e-7)


@pytest.mark.parametrize("d", [0.8, 0.8000001, 1.5, math.inf])
def test_no_input_outside_the_interaction_zone(d, impl):
    p = ObstacleAvoidanceParams(r=0.8)
    filt = make_impedance_filter(p, impl)
    ctx = fixed(filt, d, 0.3)
    np.testing.assert_array_equal(filt.EvalTimeDerivatives(ctx).CopyToVector(), np.zeros(4))
    np.testing.assert_array_equal(filt.GetOutputPort("v_obs").Eval(ctx), [0.0, 0.0])


def test_derivatives_at_a_state_by_hand(impl):
    p = ObstacleAvoidanceParams()  # I = 0.05, B = 0.5, K = 1
    filt = make_impedance_filter(p, impl)
    d, alpha = 0.5, 0.4
    ctx = fixed(filt, d, alpha)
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


def test_random_states_and_readings_by_hand(impl):
    p = ObstacleAvoidanceParams()
    filt = make_impedance_filter(p, impl)
    cases = [(0.4, 0.3), (0.4, 0.0), (0.1, -1.2), (p.r, 0.2), (2.0, 0.1), (np.inf, 0.0)]
    for d, alpha in cases:
        x = RNG.uniform(-1, 1, 4)
        ctx = fixed(filt, d, alpha)
        ctx.SetContinuousState(x)
        f_u, f_w = repulsion(p, d, alpha) if d < p.r else (0.0, 0.0)
        np.testing.assert_allclose(filt.EvalTimeDerivatives(ctx).CopyToVector(),
                                   hand_derivatives(p, x, f_u, f_w), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(filt.GetOutputPort("v_obs").Eval(ctx), [x[0], x[2]])


@pytest.mark.parametrize("alpha, sign", [(0.0, 1.0), (0.3, 1.0), (-1e-9, -1.0), (-0.3, -1.0)])
def test_sign_convention(alpha, sign, impl):
    # sign(0) = +1: an obstacle dead ahead is passed turning left (omega_obs > 0).
    p = ObstacleAvoidanceParams()
    y = simulate(p, 0.4, alpha, impl, times=[0.0, 0.2, 0.5])
    assert np.all(np.diff(y[:, 1]) * sign > 0)        # omega_obs grows with that sign
    assert np.all(np.diff(y[:, 0]) > 0)               # u_obs >= 0 either side
    assert np.sign(y[-1, 1]) == sign


@pytest.mark.parametrize("d, alpha, port", [(math.nan, 0.1, "d"), (0.5, math.nan, "alpha"),
                                            (0.5, math.inf, "alpha"), (0.5, -math.inf, "alpha")])
def test_non_finite_reading_raises(d, alpha, port, impl):
    filt = make_impedance_filter(ObstacleAvoidanceParams(), impl)
    ctx = fixed(filt, d, alpha)
    if impl == "python":
        with pytest.raises(NonFiniteSignal, match=rf"impedance_filter: input port '{port}'"):
            filt.EvalTimeDerivatives(ctx)
        return
    # C++: no check in the block; the value reaches the derivatives (then the state and
    # v_obs, which the kinematic controller checks: tests/test_guards.py), never a
    # silent "no obstacle".
    derivatives = filt.EvalTimeDerivatives(ctx).CopyToVector()
    assert not np.all(np.isfinite(derivatives[[1, 3]]))


def test_infinite_d_is_no_obstacle(impl):
    filt = make_impedance_filter(ObstacleAvoidanceParams(), impl)
    ctx = fixed(filt, math.inf, 0.0)
    np.testing.assert_array_equal(filt.EvalTimeDerivatives(ctx).CopyToVector(), np.zeros(4))


def test_the_cpp_filter_runs_no_python(impl, monkeypatch):
    calls = []
    force = impedance_filter_module.repulsion

    def counting(*args):
        calls.append(args[:2])
        return force(*args)

    monkeypatch.setattr(impedance_filter_module, "repulsion", counting)
    filt = make_impedance_filter(ObstacleAvoidanceParams(), impl)
    # The C++ block is made by calling the law once, on symbolic variables; the
    # LeafSystem calls it at every evaluation of its derivatives, with the held reading.
    traced = len(calls)
    assert traced == (1 if impl == "symbolic" else 0)
    ctx = fixed(filt, 0.4, 0.2)
    sim = Simulator(filt, ctx)
    sim.get_mutable_integrator().set_maximum_step_size(1e-2)
    sim.AdvanceTo(1.0)   # at least 100 steps of the integrator
    if impl == "symbolic":
        assert len(calls) == traced
    else:
        assert len(calls) >= 100 and set(calls) == {(0.4, 0.2)}


def test_validation(impl):
    # The parameters are validated by the schema, when the scenario is resolved.
    with pytest.raises(ValueError, match=r"\bB\b"):
        ObstacleAvoidanceParams(B=0.0).validate()
    with pytest.raises(ValueError, match=r"\br\b"):
        ObstacleAvoidanceParams(r=-1.0).validate()
    with pytest.raises(ValueError):
        make_impedance_filter(ObstacleAvoidanceParams(), "bogus")
