"""drake_mm.common.law_blocks on tiny made-up blocks, both implementations, against
values worked out by hand (and scipy's integrator for a simulation)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator
from scipy.integrate import solve_ivp

from drake_mm.common.errors import NonFiniteSignal
from drake_mm.common.law_blocks import (
    IMPLEMENTATIONS,
    LawBlock,
    Output,
    Stage,
    block_state,
    block_state_rate,
    build_block,
    default_context,
    set_block_state,
    set_initial_state,
)

X0 = np.array([1.0, -2.0])


def stateful_block(**kw):
    """x' = [-3 x0 + u0 w, x0 x1 + tanh(u1)];  y = x0 + 2 u1 (reads u);  x (reads nothing)."""
    return LawBlock(
        name="tiny_filter",
        inputs={"u": 2, "w": 1},
        outputs={"y": Output(1, lambda x, u: [x[0] + 2 * u[1]], ("u",)),
                 "x": Output(2, lambda x: x)},
        initial_state=X0,
        dynamics=lambda x, u, w: np.array([-3 * x[0] + u[0] * w[0], x[0] * x[1] + np.tanh(u[1])]),
        **kw)


def stateless_block(**kw):
    """sum = a0 b + a1;  scaled = 3 sin(a);  const = 4;  input c read by nothing."""
    return LawBlock(
        name="tiny_map",
        inputs={"a": 2, "b": 1, "c": 3},
        outputs={"sum": Output(1, lambda x, a, b: [a[0] * b[0] + a[1]], ("a", "b")),
                 "scaled": Output(2, lambda x, a: 3 * np.sin(a), ("a",)),
                 "const": Output(1, lambda x: [4.0])},
        **kw)


@pytest.fixture(params=["python", "symbolic"])
def impl(request):
    return request.param


def ports(system):
    inputs = [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
              for i in range(system.num_input_ports())]
    outputs = [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
               for i in range(system.num_output_ports())]
    return inputs, outputs


def fix(system, context, **values):
    for name, value in values.items():
        system.GetInputPort(name).FixValue(context, value)


def test_implementations():
    assert set(IMPLEMENTATIONS) == {"python", "symbolic"}
    with pytest.raises(ValueError):
        build_block(stateful_block(), "bogus")


def test_ports_have_the_declared_names_sizes_and_order(impl):
    s = build_block(stateful_block(), impl)
    assert s.get_name() == "tiny_filter"
    assert ports(s) == ([("u", 2), ("w", 1)], [("y", 1), ("x", 2)])
    m = build_block(stateless_block(), impl)
    assert m.get_name() == "tiny_map"
    assert ports(m) == ([("a", 2), ("b", 1), ("c", 3)], [("sum", 1), ("scaled", 2), ("const", 1)])


def test_stateful_outputs_and_derivatives_by_hand(impl):
    s = build_block(stateful_block(), impl)
    ctx = default_context(s)
    np.testing.assert_array_equal(ctx.get_continuous_state_vector().CopyToVector(), X0)
    fix(s, ctx, u=[0.5, 0.25], w=[4.0])
    # x = [1, -2]: x' = [-3 + 0.5 * 4, 1 * (-2) + tanh(0.25)], y = 1 + 2 * 0.25.
    np.testing.assert_allclose(s.EvalTimeDerivatives(ctx).CopyToVector(),
                               [-1.0, -2.0 + 0.24491866240370913], rtol=1e-15)
    np.testing.assert_allclose(s.GetOutputPort("y").Eval(ctx), [1.5], rtol=1e-15)
    np.testing.assert_array_equal(s.GetOutputPort("x").Eval(ctx), X0)
    # Another state: x = [0.5, 3]: x' = [-1.5 + 2, 1.5 + tanh(0.25)], y = 0.5 + 0.5.
    ctx.SetContinuousState([0.5, 3.0])
    np.testing.assert_allclose(s.EvalTimeDerivatives(ctx).CopyToVector(),
                               [0.5, 1.5 + 0.24491866240370913], rtol=1e-15)
    np.testing.assert_allclose(s.GetOutputPort("y").Eval(ctx), [1.0], rtol=1e-15)
    np.testing.assert_array_equal(s.GetOutputPort("x").Eval(ctx), [0.5, 3.0])


def test_stateless_outputs_by_hand(impl):
    m = build_block(stateless_block(), impl)
    ctx = default_context(m)
    fix(m, ctx, a=[2.0, -1.0], b=[3.0], c=[7.0, 8.0, 9.0])
    np.testing.assert_allclose(m.GetOutputPort("sum").Eval(ctx), [2.0 * 3.0 - 1.0])
    # 3 sin(2) = 2.7278922804770, 3 sin(-1) = -2.5244129544237.
    np.testing.assert_allclose(m.GetOutputPort("scaled").Eval(ctx),
                               [2.7278922804770, -2.5244129544237], rtol=1e-12)
    np.testing.assert_array_equal(m.GetOutputPort("const").Eval(ctx), [4.0])
    # No dynamics: nothing moves (the symbolic systems' constant dummy state included).
    np.testing.assert_array_equal(m.EvalTimeDerivatives(ctx).CopyToVector(),
                                  np.zeros(m.num_continuous_states()))


def test_a_stateful_block_without_inputs(impl):
    # Harmonic oscillator x' = [x1, -x0] from x(0) = [1, 0]: x0(t) = cos t.
    block = LawBlock(name="oscillator", inputs={}, outputs={"y": Output(1, lambda x: x[:1])},
                     initial_state=[1.0, 0.0], dynamics=lambda x: np.array([x[1], -x[0]]))
    s = build_block(block, impl)
    assert ports(s) == ([], [("y", 1)])
    ctx = default_context(s)
    np.testing.assert_array_equal(s.EvalTimeDerivatives(ctx).CopyToVector(), [0.0, -1.0])
    sim = Simulator(s, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    sim.AdvanceTo(2.0)
    assert s.GetOutputPort("y").Eval(ctx)[0] == pytest.approx(math.cos(2.0), abs=1e-7)


def test_python_outputs_read_only_their_prerequisites():
    s = build_block(stateful_block(), "python")
    ctx = s.CreateDefaultContext()
    np.testing.assert_array_equal(s.GetOutputPort("x").Eval(ctx), X0)  # no input connected
    fix(s, ctx, u=[0.5, 0.25])                                          # w left unconnected
    np.testing.assert_allclose(s.GetOutputPort("y").Eval(ctx), [1.5])
    # Direct feedthrough is exactly ``reads``.
    u, w = s.GetInputPort("u").get_index(), s.GetInputPort("w").get_index()
    y, x = s.GetOutputPort("y").get_index(), s.GetOutputPort("x").get_index()
    assert s.HasDirectFeedthrough(u, y)
    assert not s.HasDirectFeedthrough(w, y)
    assert not s.HasDirectFeedthrough(u, x) and not s.HasDirectFeedthrough(w, x)


def test_stateless_outputs_read_only_their_prerequisites(impl):
    # Both implementations: one system per output in the symbolic one.
    m = build_block(stateless_block(), impl)
    ctx = default_context(m)
    np.testing.assert_array_equal(m.GetOutputPort("const").Eval(ctx), [4.0])
    fix(m, ctx, a=[2.0, -1.0])                                         # b, c unconnected
    np.testing.assert_allclose(m.GetOutputPort("scaled").Eval(ctx),
                               [2.7278922804770, -2.5244129544237], rtol=1e-12)
    a, b, c = (m.GetInputPort(n).get_index() for n in "abc")
    total, scaled, const = (m.GetOutputPort(n).get_index() for n in ("sum", "scaled", "const"))
    assert m.HasDirectFeedthrough(a, total) and m.HasDirectFeedthrough(b, total)
    assert m.HasDirectFeedthrough(a, scaled) and not m.HasDirectFeedthrough(b, scaled)
    assert not any(m.HasDirectFeedthrough(c, k) for k in (total, scaled, const))
    assert not any(m.HasDirectFeedthrough(i, const) for i in (a, b))


def test_set_initial_state_in_a_root_diagram(impl):
    b = DiagramBuilder()
    s = b.AddSystem(build_block(stateful_block(), impl))
    other = b.AddNamedSystem("other_state", Integrator(2))
    for name, value in (("u", [0.5, 0.25]), ("w", [4.0])):
        src = b.AddNamedSystem(f"{name}_source", ConstantVectorSource(value))
        b.Connect(src.get_output_port(), s.GetInputPort(name))
    b.Connect(s.GetOutputPort("x"), other.get_input_port())
    root = b.Build()
    ctx = root.CreateDefaultContext()
    other.GetMyMutableContextFromRoot(ctx).SetContinuousState([7.0, 8.0])
    block_state = s.GetMyContextFromRoot(ctx).get_continuous_state_vector()
    # The LeafSystem has the initial state by default, a SymbolicVectorSystem zero.
    expected_default = X0 if impl == "python" else np.zeros(2)
    np.testing.assert_array_equal(block_state.CopyToVector(), expected_default)
    set_initial_state(s, ctx)
    np.testing.assert_array_equal(s.GetMyContextFromRoot(ctx).get_continuous_state_vector()
                                  .CopyToVector(), X0)
    np.testing.assert_array_equal(other.GetMyContextFromRoot(ctx).get_continuous_state_vector()
                                  .CopyToVector(), [7.0, 8.0])  # the rest untouched
    # The stateless block has nothing to set.
    m = build_block(stateless_block(), impl)
    mctx = m.CreateDefaultContext()
    set_initial_state(m, mctx)


def test_simulated_in_a_diagram_like_scipy(impl):
    # tiny_filter with u = [0.5, 0.25], w = 4 from x(0) = [1, -2], and tiny_map's
    # "sum" (a = [2, -1], b = 3: sum = 5) integrated next to it: 5 t.  The stateless
    # block inside a diagram with continuous states is the case a SymbolicVectorSystem
    # without state does not survive (docs/symbolic_vector_system_without_state.md).
    b = DiagramBuilder()
    s = b.AddSystem(build_block(stateful_block(), impl))
    m = b.AddSystem(build_block(stateless_block(), impl))
    integ = b.AddNamedSystem("integrator", Integrator(1))
    for system, name, value in ((s, "u", [0.5, 0.25]), (s, "w", [4.0]), (m, "a", [2.0, -1.0]),
                                (m, "b", [3.0]), (m, "c", [0.0, 0.0, 0.0])):
        src = b.AddNamedSystem(f"{system.get_name()}_{name}", ConstantVectorSource(value))
        b.Connect(src.get_output_port(), system.GetInputPort(name))
    b.Connect(m.GetOutputPort("sum"), integ.get_input_port())
    root = b.Build()
    ctx = root.CreateDefaultContext()
    set_initial_state(s, ctx)
    sim = Simulator(root, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    ref = solve_ivp(lambda t, x: [-3 * x[0] + 2.0, x[0] * x[1] + np.tanh(0.25)], (0.0, 1.0),
                    X0, rtol=1e-12, atol=1e-12, dense_output=True)
    for t in (0.25, 0.5, 1.0):
        sim.AdvanceTo(t)
        x = ref.sol(t)
        s_ctx = s.GetMyContextFromRoot(ctx)
        np.testing.assert_allclose(s.GetOutputPort("x").Eval(s_ctx), x, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(s.GetOutputPort("y").Eval(s_ctx), [x[0] + 0.5], rtol=1e-6)
        np.testing.assert_allclose(
            integ.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector(),
            [5.0 * t], rtol=1e-9)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_python_non_finite_input_raises(bad):
    s = build_block(stateful_block(), "python")
    ctx = s.CreateDefaultContext()
    fix(s, ctx, u=[bad, 0.25], w=[4.0])
    with pytest.raises(NonFiniteSignal, match=r"tiny_filter: input port 'u'"):
        s.GetOutputPort("y").Eval(ctx)
    with pytest.raises(NonFiniteSignal, match=r"tiny_filter: input port 'u'"):
        s.EvalTimeDerivatives(ctx)
    fix(s, ctx, u=[0.5, 0.25], w=[bad])
    s.GetOutputPort("y").Eval(ctx)  # y does not read w
    with pytest.raises(NonFiniteSignal, match=r"tiny_filter: input port 'w'"):
        s.EvalTimeDerivatives(ctx)
    m = build_block(stateless_block(), "python")
    mctx = m.CreateDefaultContext()
    fix(m, mctx, a=[2.0, -1.0], b=[bad], c=[bad, 0.0, 0.0])
    with pytest.raises(NonFiniteSignal, match=r"tiny_map: input port 'b'"):
        m.GetOutputPort("sum").Eval(mctx)
    m.GetOutputPort("scaled").Eval(mctx)  # reads neither b nor c


def test_python_unchecked_inputs_pass_non_finite_values():
    s = build_block(stateful_block(check_inputs=False), "python")
    ctx = s.CreateDefaultContext()
    fix(s, ctx, u=[0.5, math.nan], w=[4.0])
    assert np.isnan(s.GetOutputPort("y").Eval(ctx)[0])


def test_malformed_blocks_are_refused():
    with pytest.raises(ValueError):      # dynamics without a state
        LawBlock(name="bad", inputs={}, outputs={}, dynamics=lambda x: x)
    with pytest.raises(ValueError):      # a state without dynamics
        LawBlock(name="bad", inputs={}, outputs={}, initial_state=[1.0])
    with pytest.raises(ValueError):      # an output reading an undeclared input
        LawBlock(name="bad", inputs={"u": 1}, outputs={"y": Output(1, lambda x, v: v, ("v",))})
    wrong_size = LawBlock(name="bad", inputs={"u": 1},
                          outputs={"y": Output(2, lambda x, u: u, ("u",))})
    with pytest.raises(ValueError, match="bad.y"):
        build_block(wrong_size, "symbolic")


def staged_block():
    """c = x1 / 2 (the state alone);  s = [x0 + u0, 2 u1];  r = s0 s1 (reads s);
    x' = [-r, x0 - s1 + c];  y = r + u1 (in r's system);  x."""
    return LawBlock(
        name="tiny_staged",
        inputs={"u": 2, "w": 1},
        stages={"c": Stage(1, lambda x: [0.5 * x[1]]),
                "s": Stage(2, lambda x, u: [x[0] + u[0], 2 * u[1]], ("u",)),
                "r": Stage(1, lambda x, s: [s[0] * s[1]], ("s",))},
        outputs={"y": Output(1, lambda x, u, r: [r[0] + u[1]], ("u", "r")),
                 "x": Output(2, lambda x: x)},
        initial_state=X0,
        dynamics=lambda x, u, w, c, s, r: np.array([-r[0], x[0] - s[1] + c[0]]))


def test_staged_outputs_and_derivatives_by_hand(impl):
    s = build_block(staged_block(), impl)
    assert ports(s) == ([("u", 2), ("w", 1)], [("y", 1), ("x", 2)])
    ctx = default_context(s)
    np.testing.assert_array_equal(block_state(s, ctx), X0)
    fix(s, ctx, u=[0.5, 0.25], w=[4.0])
    # x = [1, -2]: c = -1, s = [1.5, 0.5], r = 0.75: x' = [-0.75, 1 - 0.5 - 1],
    # y = 0.75 + 0.25.
    np.testing.assert_allclose(block_state_rate(s, ctx), [-0.75, -0.5], rtol=1e-15)
    np.testing.assert_allclose(s.GetOutputPort("y").Eval(ctx), [1.0], rtol=1e-15)
    np.testing.assert_array_equal(s.GetOutputPort("x").Eval(ctx), X0)
    # x = [3, 7]: c = 3.5, s = [3.5, 0.5], r = 1.75: x' = [-1.75, 3 - 0.5 + 3.5], y = 2.
    set_block_state(s, ctx, [3.0, 7.0])
    np.testing.assert_allclose(block_state_rate(s, ctx), [-1.75, 6.0], rtol=1e-15)
    np.testing.assert_allclose(s.GetOutputPort("y").Eval(ctx), [2.0], rtol=1e-15)
    np.testing.assert_array_equal(s.GetOutputPort("x").Eval(ctx), [3.0, 7.0])
    # The stages' dummy states (symbolic) never move.
    np.testing.assert_array_equal(s.EvalTimeDerivatives(ctx).CopyToVector()[2:], 0.0)
    # Direct feedthrough: y from u (through the stages), nothing from w, x from nothing.
    u, w = s.GetInputPort("u").get_index(), s.GetInputPort("w").get_index()
    y, x = s.GetOutputPort("y").get_index(), s.GetOutputPort("x").get_index()
    assert s.HasDirectFeedthrough(u, y) and not s.HasDirectFeedthrough(w, y)
    assert not s.HasDirectFeedthrough(u, x)


def test_staged_block_simulated_like_scipy(impl):
    # u = [0.5, 0.25]: x0' = -(x0 + 0.5) 0.5, x1' = x0 - 0.5 + x1 / 2 from x(0) = [1, -2].
    b = DiagramBuilder()
    s = b.AddSystem(build_block(staged_block(), impl))
    for name, value in (("u", [0.5, 0.25]), ("w", [4.0])):
        src = b.AddNamedSystem(f"{name}_source", ConstantVectorSource(value))
        b.Connect(src.get_output_port(), s.GetInputPort(name))
    root = b.Build()
    ctx = root.CreateDefaultContext()
    set_initial_state(s, ctx)
    sim = Simulator(root, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    sim.AdvanceTo(1.5)
    ref = solve_ivp(lambda t, x: [-(x[0] + 0.5) * 0.5, x[0] - 0.5 + 0.5 * x[1]], (0, 1.5), X0,
                    rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(block_state(s, ctx), ref.y[:, -1], atol=1e-7)


def test_malformed_stages_are_refused():
    with pytest.raises(ValueError):      # a stage reading a later stage
        LawBlock(name="bad", inputs={"u": 1}, outputs={}, initial_state=[0.0],
                 dynamics=lambda x, u, a, b: x,
                 stages={"a": Stage(1, lambda x, b: b, ("b",)),
                         "b": Stage(1, lambda x, u: u, ("u",))})
    with pytest.raises(ValueError):      # stages without a state
        LawBlock(name="bad", inputs={"u": 1}, outputs={},
                 stages={"a": Stage(1, lambda x, u: u, ("u",))})
    with pytest.raises(ValueError):      # a stage named like an input
        LawBlock(name="bad", inputs={"u": 1}, outputs={}, initial_state=[0.0],
                 dynamics=lambda x, u: x, stages={"u": Stage(1, lambda x: x)})
