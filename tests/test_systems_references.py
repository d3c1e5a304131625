"""TrajectoryReference and PathReference (paper section 3) against hand values."""

import math

import numpy as np
import pytest

from drake_mm.control.laws.paths import PaperPath
from drake_mm.control.laws.trajectories import (
    ConstantPoint,
    PaperTrajectory,
    PiecewisePolynomialTrajectory,
)
from drake_mm.control.systems.references import (
    PathReference,
    TrajectoryReference,
    make_trajectory_reference,
)

W = math.pi / 17.0


# ----------------------------------------------------------------------------
# the C++ reference block (implementation "symbolic") against hand values
# ----------------------------------------------------------------------------
def _outputs(system, t):
    ctx = system.CreateDefaultContext()
    ctx.SetTime(t)
    return [system.GetOutputPort(n).Eval(ctx) for n in ("h_d", "v_hd", "a_hd")]


@pytest.mark.parametrize("t", [0.0, 3.0, 8.5, 17.0, 40.0])
def test_cpp_reference_is_the_papers_trajectory(t):
    ref = make_trajectory_reference(PaperTrajectory(), "symbolic")
    assert type(ref).__name__ == "Diagram" and ref.get_name() == "reference"
    h_d, v_hd, a_hd = _outputs(ref, t)
    np.testing.assert_allclose(h_d, [0.15 * t, math.sin(W * t), 0.47], atol=1e-14)
    np.testing.assert_allclose(v_hd, [0.15, W * math.cos(W * t), 0.0], atol=1e-14)
    np.testing.assert_allclose(a_hd, [0.0, -W * W * math.sin(W * t), 0.0], atol=1e-14)


def test_cpp_reference_of_a_point_and_of_waypoints():
    h_d, v_hd, a_hd = _outputs(make_trajectory_reference(ConstantPoint([3, -2, 0.55])), 7.0)
    np.testing.assert_array_equal(h_d, [3, -2, 0.55])
    np.testing.assert_array_equal(np.concatenate([v_hd, a_hd]), np.zeros(6))
    # Rest-to-rest cubic through (0, 0) and (2, 1) on x: x(t) = 3 t^2/4 - t^3/4,
    # x' = 3 t/2 - 3 t^2/4, x'' = 3/2 - 3 t/2 (by hand); held after t = 2.
    traj = PiecewisePolynomialTrajectory.from_waypoints(
        [0.0, 2.0], [[0.0, 0.0, 0.5], [1.0, 0.0, 0.5]], ends="rest")
    ref = make_trajectory_reference(traj, "symbolic")
    for t in (0.5, 1.0, 1.5):
        h_d, v_hd, a_hd = _outputs(ref, t)
        np.testing.assert_allclose(h_d, [0.75 * t**2 - 0.25 * t**3, 0, 0.5], atol=1e-12)
        np.testing.assert_allclose(v_hd, [1.5 * t - 0.75 * t**2, 0, 0], atol=1e-12)
        np.testing.assert_allclose(a_hd, [1.5 - 1.5 * t, 0, 0], atol=1e-12)
    h_d, v_hd, a_hd = _outputs(ref, 3.0)          # beyond the end: held, at rest
    np.testing.assert_allclose(h_d, [1.0, 0.0, 0.5], atol=1e-12)
    np.testing.assert_array_equal(np.concatenate([v_hd, a_hd]), np.zeros(6))
    # The python implementation is the LeafSystem, with the same values.
    py = make_trajectory_reference(traj, "python")
    assert isinstance(py, TrajectoryReference)
    for got, want in zip(_outputs(py, 1.5), _outputs(ref, 1.5)):
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_a_trajectory_whose_formulas_need_floats_gets_the_python_block():
    class Clipped(PaperTrajectory):
        def _value(self, t):
            return super()._value(min(t, 10.0))       # min() needs a float

    ref = make_trajectory_reference(Clipped(), "symbolic")
    assert isinstance(ref, TrajectoryReference)


# ----------------------------------------------------------------------------
# trajectory tracking: h_d(t) = [0.15 t, sin(pi t / 17), 0.47]
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("t", [0.0, 3.0, 8.5, 17.0, 25.5, 40.0])
def test_trajectory_reference_is_the_papers(t):
    ref = TrajectoryReference(PaperTrajectory())
    ctx = ref.CreateDefaultContext()
    ctx.SetTime(t)
    np.testing.assert_allclose(ref.GetOutputPort("h_d").Eval(ctx),
                               [0.15 * t, math.sin(W * t), 0.47], atol=1e-14)
    np.testing.assert_allclose(ref.GetOutputPort("v_hd").Eval(ctx),
                               [0.15, W * math.cos(W * t), 0.0], atol=1e-14)


def test_trajectory_reference_follows_the_context_time():
    ref = TrajectoryReference(PaperTrajectory())
    ctx = ref.CreateDefaultContext()
    ctx.SetTime(8.5)  # peak of the sinusoid: y = 1, dy/dt = 0
    np.testing.assert_allclose(ref.GetOutputPort("h_d").Eval(ctx), [1.275, 1.0, 0.47],
                               atol=1e-14)
    ctx.SetTime(17.0)  # zero crossing going down: dy/dt = -pi/17
    np.testing.assert_allclose(ref.GetOutputPort("h_d").Eval(ctx), [2.55, 0.0, 0.47],
                               atol=1e-14)
    np.testing.assert_allclose(ref.GetOutputPort("v_hd").Eval(ctx), [0.15, -W, 0.0],
                               atol=1e-14)


# ----------------------------------------------------------------------------
# path following: P(s) = [0.15 s, sin(pi s / 17), 0.47], s in [0, 68]
# ----------------------------------------------------------------------------
V_P, K1, PERIOD = 0.1, 2.0, 0.01


def P(s):
    return np.array([0.15 * s, math.sin(W * s), 0.47])


def unit_tangent(s):
    t = np.array([0.15, W * math.cos(W * s), 0.0])
    return t / np.linalg.norm(t)


def unit_normal(s):
    t = unit_tangent(s)
    return np.array([-t[1], t[0], 0.0])  # in the floor plane, to the left


def outputs(ref, ctx):
    return (ref.GetOutputPort("h_d").Eval(ctx).copy(),
            ref.GetOutputPort("v_hd").Eval(ctx).copy(),
            ref.GetOutputPort("s").Eval(ctx)[0],
            ref.GetOutputPort("rho").Eval(ctx)[0])


def periodic_update(sys, ctx):
    ctx.SetDiscreteState(sys.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector())


def check_reference(ref, ctx, s0, d):
    h_d, v_hd, s, rho = outputs(ref, ctx)
    assert s == pytest.approx(s0, abs=1e-7)
    np.testing.assert_allclose(h_d, P(s0), atol=1e-7)
    assert rho == pytest.approx(abs(d), abs=1e-9)
    speed = V_P / (1 + K1 * abs(d))
    np.testing.assert_allclose(v_hd, speed * unit_tangent(s0), atol=1e-8)


@pytest.mark.parametrize("s0, d", [(10.0, 0.1), (30.0, -0.15), (4.0, 0.0), (50.0, 0.05)])
def test_path_reference_first_evaluation_is_global(s0, d):
    # The radius of curvature is >= 0.65 m, so a point at normal offset |d| < 0.65
    # has P(s0) as its closest point and |h - P(s0)| = |d|.
    ref = PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD)
    ctx = ref.CreateDefaultContext()
    ref.get_input_port(0).FixValue(ctx, P(s0) + d * unit_normal(s0))
    check_reference(ref, ctx, s0, d)


def test_path_reference_local_search_after_an_update():
    ref = PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD)
    ctx = ref.CreateDefaultContext()
    s0, d = 10.0, 0.1
    ref.GetInputPort("h").FixValue(ctx, P(s0) + d * unit_normal(s0))
    periodic_update(ref, ctx)
    s_state, initialized = ctx.get_discrete_state_vector().CopyToVector()
    assert initialized == 1.0
    assert s_state == pytest.approx(s0, abs=1e-7)
    check_reference(ref, ctx, s0, d)
    # A small move of h along the path: the local search follows it.
    s1, d1 = 10.4, -0.08
    ref.GetInputPort("h").FixValue(ctx, P(s1) + d1 * unit_normal(s1))
    check_reference(ref, ctx, s1, d1)
    periodic_update(ref, ctx)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(s1, abs=1e-7)
    check_reference(ref, ctx, s1, d1)


def test_path_reference_default_windows():
    # d = max(20 period v_P / |P'(0)|, 0.02 * 68) with |P'(0)| = hypot(0.15, pi/17) = 0.238:
    # max(0.084, 1.36) = 1.36 back, 2 d = 2.72 ahead
    ref = PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD)
    assert ref.search_windows == pytest.approx((1.36, 2.72), abs=1e-12)
    ref = PathReference(PaperPath(), V_P, K1, PERIOD, window_back=1.0, window_fwd=2.0)
    assert ref.search_windows == (1.0, 2.0)  # the station's windows for the paper curve


def test_path_reference_local_search_does_not_jump_far():
    # Once tracking near s = 10, a point next to s = 40 is not searched for globally:
    # the answer stays within the reach of the local search around s = 10: the window
    # (default: back 1.36, fwd 2.72) re-centred at most 8 times, s <= 10 + 9 * 2.72.
    ref = PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD)
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("h").FixValue(ctx, P(10.0))
    periodic_update(ref, ctx)
    ref.GetInputPort("h").FixValue(ctx, P(40.0))
    s = ref.GetOutputPort("s").Eval(ctx)[0]
    assert 10.0 - 9 * 1.36 - 1e-9 <= s <= 10.0 + 9 * 2.72 + 1e-9
    # without re-centring, the window itself
    ref0 = PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD, max_extensions=0)
    ctx0 = ref0.CreateDefaultContext()
    ref0.GetInputPort("h").FixValue(ctx0, P(10.0))
    periodic_update(ref0, ctx0)
    ref0.GetInputPort("h").FixValue(ctx0, P(40.0))
    s = ref0.GetOutputPort("s").Eval(ctx0)[0]
    assert 10.0 - 1.36 - 1e-9 <= s <= 10.0 + 2.72 + 1e-9


def test_path_reference_re_centres_on_an_inner_window_edge():
    # h moves 3.5 units of s ahead in one sample, more than window_fwd = 2 (the station's
    # windows): the window is re-centred and the block still finds P(13.5), rho = |d|.
    ref = PathReference(PaperPath(), V_P, K1, PERIOD, window_back=1.0, window_fwd=2.0)
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("h").FixValue(ctx, P(10.0))
    periodic_update(ref, ctx)
    ref.GetInputPort("h").FixValue(ctx, P(13.5) + 0.1 * unit_normal(13.5))
    check_reference(ref, ctx, 13.5, 0.1)
    periodic_update(ref, ctx)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(13.5, abs=1e-7)


def test_path_reference_one_search_per_sample(monkeypatch):
    from drake_mm.control.systems import references

    calls = []
    real = references.closest_point_local_body
    monkeypatch.setattr(references, "closest_point_local_body",
                        lambda *a, **k: calls.append(a[2]) or real(*a, **k))
    ref = PathReference(PaperPath(), V_P, K1, PERIOD, window_back=1.0, window_fwd=2.0)
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("h").FixValue(ctx, P(10.0))
    periodic_update(ref, ctx)  # the global search
    assert calls == []
    for k, s0 in enumerate((10.01, 10.02, 10.03)):
        ref.GetInputPort("h").FixValue(ctx, P(s0))
        for _ in range(2):
            outputs(ref, ctx)  # four ports, twice
        periodic_update(ref, ctx)  # the update reads the same search
        assert len(calls) == k + 1


def test_path_reference_outputs_are_a_function_of_the_context():
    # No state outside the context: two contexts of one block, interleaved, each give
    # the answer of its own state, and a fresh context given the same state and h the
    # same outputs.
    ref = PathReference(PaperPath(), V_P, K1, PERIOD, window_back=1.0, window_fwd=2.0)
    a, b = ref.CreateDefaultContext(), ref.CreateDefaultContext()
    for ctx, s0 in ((a, 10.0), (b, 40.0)):
        ref.GetInputPort("h").FixValue(ctx, P(s0))
        periodic_update(ref, ctx)
    for k in range(3):
        for ctx, s0 in ((a, 10.0 + 0.05 * k), (b, 40.0 - 0.05 * k)):
            ref.GetInputPort("h").FixValue(ctx, P(s0) + 0.05 * unit_normal(s0))
            check_reference(ref, ctx, s0, 0.05)
            periodic_update(ref, ctx)
    fresh = ref.CreateDefaultContext()
    fresh.SetDiscreteState(a.get_discrete_state_vector().CopyToVector())
    h = P(10.2) + 0.05 * unit_normal(10.2)
    for ctx in (a, fresh):
        ref.GetInputPort("h").FixValue(ctx, h)
    for name in ("h_d", "v_hd", "s", "rho"):
        np.testing.assert_array_equal(ref.GetOutputPort(name).Eval(a),
                                      ref.GetOutputPort(name).Eval(fresh))


def test_point_behind_the_start_gives_s_min():
    ref = PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD)
    ctx = ref.CreateDefaultContext()
    back = 0.3
    h = P(0.0) - back * unit_tangent(0.0)
    ref.GetInputPort("h").FixValue(ctx, h)
    h_d, v_hd, s, rho = outputs(ref, ctx)
    assert s == 0.0
    np.testing.assert_allclose(h_d, [0.0, 0.0, 0.47], atol=1e-14)
    assert rho == pytest.approx(back, abs=1e-12)
    np.testing.assert_allclose(v_hd, V_P / (1 + K1 * back) * unit_tangent(0.0), atol=1e-12)
    # And also with the local search, after an update.
    periodic_update(ref, ctx)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == 0.0
    ref.GetInputPort("h").FixValue(ctx, h - [0.05, 0.0, 0.0])
    assert ref.GetOutputPort("s").Eval(ctx)[0] == 0.0


def test_invalid_path_reference_arguments():
    # reference.v_P and reference.k1 are checked when the scenario is resolved
    # (test_validation.py); the block refuses what is not a path, and a bad window.
    with pytest.raises(TypeError, match="must be a Path"):
        PathReference([[0.0, 0.0, 0.0]], v_P=V_P, k1=K1, period=PERIOD)
    with pytest.raises(ValueError, match="n_samples"):
        PathReference(PaperPath(), v_P=V_P, k1=K1, period=PERIOD, n_samples=2)


def test_k1_zero_is_constant_speed():
    ref = PathReference(PaperPath(), v_P=V_P, k1=0.0, period=PERIOD)
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("h").FixValue(ctx, P(10.0) + 0.2 * unit_normal(10.0))
    np.testing.assert_allclose(ref.GetOutputPort("v_hd").Eval(ctx),
                               V_P * unit_tangent(10.0), atol=1e-8)


def test_path_reference_nan_input_names_block_and_port():
    from drake_mm.common.errors import NonFiniteSignal

    ref = PathReference(PaperPath(), V_P, K1, PERIOD, window_back=1.0, window_fwd=2.0)
    ref.set_name("reference")
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("h").FixValue(ctx, [0.0, np.nan, 0.47])
    with pytest.raises(NonFiniteSignal, match=r"reference: input port 'h'"):
        ref.GetOutputPort("h_d").Eval(ctx)
    with pytest.raises(NonFiniteSignal, match=r"reference: input port 'h'"):
        periodic_update(ref, ctx)
