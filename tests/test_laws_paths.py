"""Paths, closest-point search and path-following references (sec. 3.3).

Every expected answer below is worked out by hand (geometry), not taken from
the code's own output.  The search is :func:`closest_point_local` (with its
re-centring of the window) and :func:`closest_point_global`, the functions the loop's
:class:`PathReference` calls; the no-branch-jumping tests drive that block itself.
The circles, sinusoids, spirals and polylines are test paths (tests/oracles.py).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import ParametricPath, PolylinePath  # test paths
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_mm.control.laws.paths import (
    DEFAULT_MAX_EXTENSIONS,
    PaperPath,
    Path,
    SplinePath,
    closest_point_global,
    closest_point_local,
    path_following_reference,
)
from drake_mm.control.systems.references import PathReference

# ----------------------------------------------------------------------------
# circle of radius R centred at c: closest point c + R (h-c)/|h-c|, s = atan2
# ----------------------------------------------------------------------------
C = np.array([1.0, -2.0, 0.5])
R = 0.8


def circle():
    P = lambda s: C + R * np.array([math.cos(s), math.sin(s), 0.0])
    dP = lambda s: R * np.array([-math.sin(s), math.cos(s), 0.0])
    d2P = lambda s: -R * np.array([math.cos(s), math.sin(s), 0.0])
    return ParametricPath(P, dP, (-math.pi, math.pi), d2P)


@pytest.mark.parametrize(
    "dx, dy",
    [(1.0, 0.0), (0.3, 0.4), (-0.5, 0.2), (0.0, -2.0), (-1.0, -1.0), (0.2, 0.05), (2.5, 1.5)],
)
def test_circle_closest_point(dx, dy):
    path = circle()
    h = C + np.array([dx, dy, 0.0])
    r = math.hypot(dx, dy)
    s_hand = math.atan2(dy, dx)
    p_hand = C + R * np.array([dx, dy, 0.0]) / r
    rho_hand = abs(r - R)
    s = closest_point_global(path, h)
    assert s == pytest.approx(s_hand, abs=1e-9)
    np.testing.assert_allclose(path.point(s), p_hand, atol=1e-9)
    _, _, rho = path_following_reference(path, s, h, v_P=0.1, k1=1.0)
    assert rho == pytest.approx(rho_hand, abs=1e-9)
    # local search from a nearby previous parameter gives the same answer
    s_loc = closest_point_local(path, h, s_hand - 0.3, 0.5, 0.5, 33)
    assert s_loc == pytest.approx(s_hand, abs=1e-9)


def test_circle_point_out_of_plane():
    # h above the circle's plane by dz: closest point still radial, rho = hypot(r - R, dz)
    path = circle()
    h = C + np.array([0.0, 1.5, 0.3])
    s = closest_point_global(path, h)
    assert s == pytest.approx(math.pi / 2, abs=1e-9)
    _, _, rho = path_following_reference(path, s, h, 0.1, 1.0)
    assert rho == pytest.approx(math.hypot(1.5 - R, 0.3), abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(theta=st.floats(-3.0, 3.0), r=st.floats(0.05, 3.0))
def test_circle_property(theta, r):
    path = circle()
    h = C + r * np.array([math.cos(theta), math.sin(theta), 0.0])
    s = closest_point_global(path, h)
    assert s == pytest.approx(theta, abs=1e-8)
    assert np.linalg.norm(path.point(s) - h) == pytest.approx(abs(r - R), abs=1e-9)


# ----------------------------------------------------------------------------
# sinusoid y = sin x, z const: h = P(x0) + d n(x0) has closest point P(x0), rho = |d|
# (radius of curvature (1 + cos^2)^1.5 / |sin| >= 1, so |d| <= 0.3 is safe)
# ----------------------------------------------------------------------------
Z0 = 0.47


def sinusoid():
    P = lambda x: np.array([x, math.sin(x), Z0])
    dP = lambda x: np.array([1.0, math.cos(x), 0.0])
    d2P = lambda x: np.array([0.0, -math.sin(x), 0.0])
    return ParametricPath(P, dP, (0.0, 4 * math.pi), d2P)


def sin_normal(x0):
    n = np.array([-math.cos(x0), 1.0, 0.0])
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("x0", [0.3, 1.0, math.pi / 2, 2.5, math.pi, 4.0, 3 * math.pi / 2, 8.0])
@pytest.mark.parametrize("d", [0.3, 0.1, 0.01, -0.01, -0.1, -0.3])
def test_sinusoid_normal_offset(x0, d):
    path = sinusoid()
    p0 = np.array([x0, math.sin(x0), Z0])
    h = p0 + d * sin_normal(x0)
    s = closest_point_global(path, h)
    assert s == pytest.approx(x0, abs=1e-8)
    np.testing.assert_allclose(path.point(s), p0, atol=1e-8)
    assert np.linalg.norm(path.point(s) - h) == pytest.approx(abs(d), abs=1e-10)
    s_loc = closest_point_local(path, h, x0 + 0.2, 0.5, 0.5, 33)
    assert s_loc == pytest.approx(x0, abs=1e-8)


def test_sinusoid_normal_and_vertical_offset():
    # the z offset is also normal to the path: rho = hypot(d, e)
    path = sinusoid()
    for x0 in (0.7, 2.0, 5.0):
        h = np.array([x0, math.sin(x0), Z0]) + 0.2 * sin_normal(x0) + np.array([0, 0, 0.15])
        s = closest_point_global(path, h)
        assert s == pytest.approx(x0, abs=1e-8)
        _, _, rho = path_following_reference(path, s, h, 0.1, 1.0)
        assert rho == pytest.approx(0.25, abs=1e-10)


# ----------------------------------------------------------------------------
# PaperPath: P(s) = [0.15 s, sin(pi s / 17), 0.47]
# curvature 0.15 w^2 |sin| / (0.15^2 + w^2 cos^2)^1.5 <= 1.52 (w = pi/17), so the
# radius of curvature is >= 0.65 m and |d| <= 0.2 m is safe
# ----------------------------------------------------------------------------
W = math.pi / 17.0


@pytest.mark.parametrize("s0", [0.5, 4.0, 8.5, 12.0, 17.0, 21.3, 25.5, 30.0, 40.0, 60.0])
@pytest.mark.parametrize("d", [0.2, 0.05, -0.05, -0.2])
def test_paper_path_normal_offset(s0, d):
    path = PaperPath()
    p0 = np.array([0.15 * s0, math.sin(W * s0), 0.47])
    t = np.array([0.15, W * math.cos(W * s0), 0.0])
    n = np.array([-t[1], t[0], 0.0]) / np.linalg.norm(t)
    h = p0 + d * n
    s = closest_point_global(path, h)
    assert s == pytest.approx(s0, abs=1e-7)
    np.testing.assert_allclose(path.point(s), p0, atol=1e-9)
    np.testing.assert_allclose(path.tangent(s), t, atol=1e-9)
    # the station's windows for the paper curve: back 1.0, forward 2.0
    assert closest_point_local(path, h, s0 - 0.7, 1.0, 2.0) == pytest.approx(s0, abs=1e-7)


def test_paper_path_hand_values():
    path = PaperPath()
    assert (path.s_min, path.s_max) == (0.0, 68.0)
    np.testing.assert_allclose(path.point(8.5), [1.275, 1.0, 0.47], atol=1e-14)
    np.testing.assert_allclose(path.tangent(17.0), [0.15, -W, 0.0], atol=1e-14)
    np.testing.assert_allclose(path.second_derivative(8.5), [0.0, -W**2, 0.0], atol=1e-14)
    np.testing.assert_allclose(path.points([0.0, 8.5]), [[0, 0, 0.47], [1.275, 1.0, 0.47]],
                               atol=1e-14)


def test_paper_path_height_offset():
    # h straight above the crest: closest point is the crest, rho = 0.55 - 0.47
    path = PaperPath()
    s = closest_point_global(path, [1.275, 1.0, 0.55])
    assert s == pytest.approx(8.5, abs=1e-7)


# ----------------------------------------------------------------------------
# polyline (0,0,0) -> (2,0,0) -> (2,3,0), length 5
# ----------------------------------------------------------------------------
L_PTS = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 3.0, 0.0]]


@pytest.mark.parametrize(
    "h, s_hand, p_hand",
    [
        ([1.0, 0.5, 0.2], 1.0, [1.0, 0.0, 0.0]),  # inside segment 1
        ([0.3, -0.4, 0.0], 0.3, [0.3, 0.0, 0.0]),
        ([2.4, 1.5, 0.0], 3.5, [2.0, 1.5, 0.0]),  # inside segment 2: s = 2 + 1.5
        ([2.5, -0.5, 0.0], 2.0, [2.0, 0.0, 0.0]),  # outside the corner -> vertex
        ([2.1, 4.0, 0.0], 5.0, [2.0, 3.0, 0.0]),  # beyond the last vertex -> end
        ([-1.0, 0.3, 0.0], 0.0, [0.0, 0.0, 0.0]),  # behind the start -> start
    ],
)
def test_polyline_closest_point(h, s_hand, p_hand):
    path = PolylinePath(L_PTS)
    assert path.length == 5.0 and (path.s_min, path.s_max) == (0.0, 5.0)
    s = closest_point_global(path, h)
    assert s == pytest.approx(s_hand, abs=1e-9)
    np.testing.assert_allclose(path.point(s), p_hand, atol=1e-9)
    s_prev = min(max(s_hand - 0.3, 0.0), 5.0)
    assert closest_point_local(path, h, s_prev, 0.5, 1.0) == pytest.approx(s_hand, abs=1e-9)


def test_polyline_tangents_and_duplicates():
    # the test path itself (tests/oracles.py)
    path = PolylinePath([[0, 0, 0], [0, 0, 0], [2, 0, 0], [2, 3, 0], [2, 3, 0]])
    assert path.vertices.shape == (3, 3)  # consecutive duplicates dropped
    np.testing.assert_array_equal(path.tangent(1.0), [1, 0, 0])
    np.testing.assert_array_equal(path.tangent(2.0), [0, 1, 0])  # vertex: next segment
    np.testing.assert_array_equal(path.tangent(5.0), [0, 1, 0])
    np.testing.assert_allclose(path.points([0.0, 2.5, 9.0]), [[0, 0, 0], [2, 0.5, 0], [2, 3, 0]])


def test_never_backwards_past_start():
    path = PolylinePath(L_PTS)
    assert closest_point_local(path, [-2.0, 0.1, 0.0], 0.1, 0.5, 0.5) == 0.0
    assert closest_point_local(path, [-2.0, 0.1, 0.0], 0.2, 1.0, 1.0, 9) == 0.0
    pp = PaperPath()
    assert closest_point_global(pp, [-1.0, 0.0, 0.47]) == 0.0
    assert closest_point_local(pp, [-1.0, -0.3, 0.47], 0.5, 3.0, 3.0, 33) == 0.0


def test_local_search_catches_up_through_window_extensions():
    # h jumps 3 m ahead with a 0.5 m window: re-centring reaches it
    path = PolylinePath([[0, 0, 0], [10, 0, 0]])
    assert closest_point_global(path, [1.0, 0.2, 0.0]) == pytest.approx(1.0)
    assert DEFAULT_MAX_EXTENSIONS == 8
    assert closest_point_local(path, [4.0, 0.2, 0.0], 1.0, 0.25, 0.5) == pytest.approx(4.0, abs=1e-9)
    # each re-centring moves the window by window_fwd = 0.5: the window only ends at
    # 1.5, two re-centrings at 2.5
    assert closest_point_local(path, [4.0, 0.2, 0.0], 1.0, 0.25, 0.5, max_extensions=0) == 1.5
    assert closest_point_local(path, [4.0, 0.2, 0.0], 1.0, 0.25, 0.5,
                               max_extensions=2) == pytest.approx(2.5, abs=1e-12)
    # and backwards, by window_back = 0.25
    assert closest_point_local(path, [4.0, 0.2, 0.0], 6.0, 0.25, 0.5,
                               max_extensions=3) == pytest.approx(5.0, abs=1e-12)
    assert closest_point_local(path, [4.0, 0.2, 0.0], 6.0, 0.25, 0.5) == pytest.approx(4.0, abs=1e-9)
    # ... but not past the path's ends: h beyond the end gives s_max
    assert closest_point_local(path, [12.0, 0.2, 0.0], 9.0, 0.25, 0.5) == 10.0


PERIOD = 0.01


def periodic_update(ref, ctx):
    """One sample of the block's periodic update of s."""
    ctx.SetDiscreteState(ref.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector())


def block_s(ref, ctx, h):
    """The block's output s for the input h (from its state s)."""
    ref.GetInputPort("h").FixValue(ctx, np.asarray(h, dtype=float))
    return ref.GetOutputPort("s").Eval(ctx)[0]


def test_block_catches_up_through_window_extensions():
    path = PolylinePath([[0, 0, 0], [10, 0, 0]])
    ref = PathReference(path, v_P=0.2, k1=1.0, period=PERIOD, window_back=0.25, window_fwd=0.5)
    ctx = ref.CreateDefaultContext()
    assert block_s(ref, ctx, [1.0, 0.2, 0.0]) == pytest.approx(1.0)  # global: first sample
    periodic_update(ref, ctx)
    assert block_s(ref, ctx, [4.0, 0.2, 0.0]) == pytest.approx(4.0, abs=1e-9)
    periodic_update(ref, ctx)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(4.0, abs=1e-9)
    ref0 = PathReference(path, v_P=0.2, k1=1.0, period=PERIOD, window_back=0.25,
                         window_fwd=0.5, max_extensions=0)
    ctx0 = ref0.CreateDefaultContext()
    block_s(ref0, ctx0, [1.0, 0.2, 0.0])
    periodic_update(ref0, ctx0)
    assert block_s(ref0, ctx0, [4.0, 0.2, 0.0]) == 1.5  # the window's edge only


def test_block_first_sample_searches_the_whole_path():
    path = PolylinePath([[0, 0, 0], [10, 0, 0]])
    ref = PathReference(path, v_P=0.2, k1=1.0, period=PERIOD, window_back=0.25, window_fwd=0.5)
    ctx = ref.CreateDefaultContext()
    assert ctx.get_discrete_state_vector().GetAtIndex(1) == 0.0  # not initialized
    assert block_s(ref, ctx, [7.0, 1.0, 0.0]) == pytest.approx(7.0, abs=1e-9)
    periodic_update(ref, ctx)
    np.testing.assert_allclose(ctx.get_discrete_state_vector().CopyToVector(), [7.0, 1.0],
                               atol=1e-9)


# ----------------------------------------------------------------------------
# spline through waypoints
# ----------------------------------------------------------------------------
def test_spline_through_collinear_points_is_the_line():
    # natural spline of data linear in the chord parameter is linear: P(s) = p0 + s u
    u = np.array([1.0, 2.0, 2.0]) / 3.0
    p0 = np.array([0.5, -1.0, 0.2])
    s_k = np.array([0.0, 0.3, 1.0, 1.2, 2.5, 4.0])
    path = SplinePath(p0 + s_k[:, None] * u)
    assert path.s_max == pytest.approx(4.0)
    np.testing.assert_allclose(path.points(s_k), p0 + s_k[:, None] * u, atol=1e-12)
    for s in (0.1, 0.77, 2.0, 3.9):
        np.testing.assert_allclose(path.tangent(s), u, atol=1e-12)
        np.testing.assert_allclose(path.second_derivative(s), 0.0, atol=1e-12)
    # h = P(1.7) + 0.4 * (unit normal): closest point P(1.7)
    n = np.array([2.0, -1.0, 0.0]) / math.sqrt(5.0)
    assert abs(n @ u) < 1e-15
    s = closest_point_global(path, p0 + 1.7 * u + 0.4 * n)
    assert s == pytest.approx(1.7, abs=1e-9)


def test_spline_passes_through_waypoints_and_is_c2():
    x = np.array([0.0, 0.5, 1.3, 2.0, 3.1, 4.0])
    pts = np.stack([x, np.sin(x), np.full_like(x, 0.47)], axis=1)
    path = SplinePath(pts)
    np.testing.assert_allclose(path.points(path.knots), pts, atol=1e-12)
    for sk in path.knots[1:-1]:  # C1 and C2 across every interior knot
        e = 1e-9
        np.testing.assert_allclose(path.tangent(sk - e), path.tangent(sk + e), atol=1e-7)
        np.testing.assert_allclose(path.second_derivative(sk - e),
                                   path.second_derivative(sk + e), atol=1e-7)
    np.testing.assert_allclose(path.second_derivative(0.0), 0.0, atol=1e-12)  # natural
    np.testing.assert_allclose(path.second_derivative(path.s_max), 0.0, atol=1e-12)


def test_spline_of_two_points_is_segment():
    path = SplinePath([[0, 0, 0], [3, 4, 0]])
    assert path.s_max == 5.0
    np.testing.assert_allclose(path.point(2.5), [1.5, 2.0, 0.0])
    assert closest_point_global(path, [3.0, 0.0, 0.0]) == pytest.approx(1.8)  # (3, 0).(0.6, 0.8) = 1.8


# ----------------------------------------------------------------------------
# no branch jumping
# ----------------------------------------------------------------------------
def hairpin(L=3.0, gap=0.1, n_arc=40):
    """y = 0 from x = 0 to L, half circle of radius gap/2, back along y = gap."""
    r = gap / 2
    a = np.linspace(-math.pi / 2, math.pi / 2, n_arc + 1)[1:-1]
    arc = np.stack([L + r * np.cos(a), r + r * np.sin(a), 0 * a], axis=1)
    return PolylinePath(np.vstack([[[0, 0, 0], [L, 0, 0]], arc, [[L, gap, 0], [0, gap, 0]]]))


def test_hairpin_no_branch_jumping():
    """The loop's PathReference in a diagram, h(t) from a TrajectorySource.

    h walks along branch 1 (y = 0) offset 0.065 m towards branch 2 (y = 0.1): it is
    nearer to branch 2 (0.035 m), so a global search jumps to branch 2 (s > 3), while
    the block must stay on branch 1, where s = x, rho = 0.065 and v_hd points along +x.
    """
    path = hairpin()
    v_P, k1 = 0.2, 2.0
    ref_builder = DiagramBuilder()
    ref = ref_builder.AddSystem(PathReference(path, v_P, k1, PERIOD, window_back=0.05,
                                              window_fwd=0.1))
    # h(0) = [0.2, -0.02, 0] (nearer branch 1: the global first search finds s = 0.2),
    # then h(t) = [0.2 + t, 0.065, 0] for t >= 0.01 (1 m/s, 0.01 m per sample)
    t_end = 2.3
    times = np.array([0.0, PERIOD, t_end])
    pts = np.array([[0.2, -0.02, 0.0], [0.2 + PERIOD, 0.065, 0.0], [0.2 + t_end, 0.065, 0.0]])
    src = ref_builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, pts.T)))
    ref_builder.Connect(src.get_output_port(), ref.GetInputPort("h"))
    logs = {name: LogVectorOutput(ref.GetOutputPort(name), ref_builder, PERIOD)
            for name in ("s", "rho", "v_hd")}
    diagram = ref_builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(t_end)
    ctx = sim.get_context()
    t = logs["s"].FindLog(ctx).sample_times()
    s = logs["s"].FindLog(ctx).data()[0]
    rho = logs["rho"].FindLog(ctx).data()[0]
    v_hd = logs["v_hd"].FindLog(ctx).data().T
    assert len(t) > 200
    after = t >= PERIOD - 1e-12
    x = 0.2 + t[after]
    np.testing.assert_allclose(s[after], x, atol=1e-9)  # on branch 1: projection onto y = 0
    assert np.all(np.diff(s) >= -1e-12)  # monotone
    np.testing.assert_allclose(rho[after], 0.065, atol=1e-9)
    np.testing.assert_allclose(v_hd[after], np.tile([v_P / (1 + k1 * 0.065), 0.0, 0.0],
                                                    (after.sum(), 1)), atol=1e-9)
    # the state s of the block is the last sample's closest point (AdvanceTo(t_end)
    # stops before the sample at t_end: the last one is at t_end - PERIOD)
    ref_ctx = ref.GetMyContextFromRoot(ctx)
    np.testing.assert_allclose(ref_ctx.get_discrete_state_vector().CopyToVector(),
                               [0.2 + t_end - PERIOD, 1.0], atol=1e-9)
    # the pure function with the same state agrees
    for xk in (0.5, 1.3, 2.0):
        h = np.array([xk, 0.065, 0.0])
        assert closest_point_local(path, h, xk - 0.01, 0.05, 0.1) == pytest.approx(xk, abs=1e-9)
    assert closest_point_global(path, np.array([2.0, 0.065, 0.0])) > 3.0  # global jumps


def test_spiral_no_branch_jumping():
    # Archimedean spiral r = k theta with turns 0.1 m apart (k = 0.1/(2 pi))
    k = 0.1 / (2 * math.pi)
    # The loop's PathReference, stepped through its periodic update with fixed inputs.
    P = lambda t: np.array([k * t * math.cos(t), k * t * math.sin(t), 0.5])
    dP = lambda t: np.array([k * (math.cos(t) - t * math.sin(t)), k * (math.sin(t) + t * math.cos(t)), 0.0])
    d2P = lambda t: np.array([k * (-2 * math.sin(t) - t * math.cos(t)),
                              k * (2 * math.cos(t) - t * math.sin(t)), 0.0])
    path = ParametricPath(P, dP, (2 * math.pi, 8 * math.pi), d2P)
    ref = PathReference(path, v_P=0.1, k1=1.0, period=PERIOD, window_back=0.2, window_fwd=0.4,
                        n_samples=33)
    ctx = ref.CreateDefaultContext()
    theta0 = 2 * math.pi + 0.5
    assert block_s(ref, ctx, P(theta0)) == pytest.approx(theta0, abs=1e-8)
    periodic_update(ref, ctx)
    jumped_globally = 0
    for theta in np.arange(theta0, 6 * math.pi, 0.05):
        t = dP(theta)
        n_out = np.array([t[1], -t[0], 0.0]) / np.linalg.norm(t)  # outward normal (CCW spiral)
        assert n_out @ (P(theta) - np.array([0, 0, 0.5])) > 0
        h = P(theta) + 0.065 * n_out  # 0.065 m out, ~0.035 m from the next turn
        s = block_s(ref, ctx, h)
        assert s == pytest.approx(theta, abs=1e-7)
        assert ref.GetOutputPort("rho").Eval(ctx)[0] == pytest.approx(0.065, abs=1e-9)
        np.testing.assert_allclose(ref.GetOutputPort("h_d").Eval(ctx), P(theta), atol=1e-8)
        periodic_update(ref, ctx)
        assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(theta, abs=1e-7)
        if closest_point_global(path, h) > theta + 3.0:
            jumped_globally += 1
    assert jumped_globally > 0  # the test really has a nearer branch


# ----------------------------------------------------------------------------
# path_following_reference
# ----------------------------------------------------------------------------
def test_reference_hand_numbers_straight_line():
    path = PolylinePath([[0, 0, 0], [4, 0, 0]])
    h = np.array([1.0, 0.3, 0.4])
    s = closest_point_global(path, h)
    assert s == pytest.approx(1.0)
    h_d, v_hd, rho = path_following_reference(path, s, h, v_P=0.2, k1=2.0)
    np.testing.assert_allclose(h_d, [1.0, 0.0, 0.0], atol=1e-12)
    assert rho == pytest.approx(0.5)  # |(0, -0.3, -0.4)|
    np.testing.assert_allclose(v_hd, [0.1, 0.0, 0.0], atol=1e-12)  # 0.2 / (1 + 2 * 0.5)


def test_reference_hand_numbers_paper_path():
    path = PaperPath()
    h = np.array([0.0, 0.0, 0.77])  # 0.3 m above P(0)
    h_d, v_hd, rho = path_following_reference(path, 0.0, h, v_P=0.13, k1=10.0)
    np.testing.assert_allclose(h_d, [0.0, 0.0, 0.47], atol=1e-14)
    assert rho == pytest.approx(0.3)
    speed = 0.13 / (1.0 + 10.0 * 0.3)  # 0.0325
    assert np.linalg.norm(v_hd) == pytest.approx(speed, rel=1e-12)
    t = np.array([0.15, W, 0.0])
    np.testing.assert_allclose(v_hd, speed * t / np.linalg.norm(t), atol=1e-14)


@pytest.mark.parametrize("s", [3.0, 10.0, 20.0, 50.0])
def test_reference_parallel_to_tangent(s):
    path = PaperPath()
    h = path.point(s) + np.array([0.0, 0.0, 0.1])
    _, v_hd, rho = path_following_reference(path, s, h, 0.2, 3.0)
    t = path.tangent(s)
    assert np.linalg.norm(np.cross(v_hd, t)) < 1e-14 and v_hd @ t > 0
    assert np.linalg.norm(v_hd) == pytest.approx(0.2 / (1 + 3.0 * 0.1))


def test_reference_zero_at_end_of_path():
    path = PolylinePath(L_PTS)
    h_d, v_hd, rho = path_following_reference(path, 5.0, [2.0, 3.5, 0.0], 0.2, 1.0)
    np.testing.assert_array_equal(v_hd, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(h_d, [2.0, 3.0, 0.0])
    assert rho == pytest.approx(0.5)
    _, v_hd, _ = path_following_reference(path, 7.0, [2.0, 3.0, 0.0], 0.2, 1.0)  # clamped
    np.testing.assert_array_equal(v_hd, [0.0, 0.0, 0.0])


# ----------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------
def test_spline_drops_duplicate_waypoints():
    path = SplinePath([[0, 0, 0], [0, 0, 0], [2, 0, 0], [2, 3, 0], [2, 3, 0]])
    assert path.waypoints.shape == (3, 3)  # consecutive duplicates dropped
    np.testing.assert_allclose(path.knots, [0.0, 2.0, 5.0])  # chord lengths 2 and 3


def test_bad_paths():
    with pytest.raises(ValueError, match="points must be finite"):
        SplinePath([[0, 0, 0], [1, np.nan, 0]])
    with pytest.raises(ValueError, match="at least two distinct points"):
        SplinePath([[1, 2, 3]])
    with pytest.raises(ValueError, match="at least two distinct points"):
        SplinePath([[1, 2, 3], [1, 2, 3], [1, 2, 3]])
    with pytest.raises(ValueError, match="shape"):
        SplinePath([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="points must be finite"):
        SplinePath([[0, 0, 0], [1, 1, np.inf]])
    with pytest.raises(ValueError, match="at least two distinct points"):
        SplinePath([[0, 0, 0], [0, 0, 0]])
    with pytest.raises(ValueError, match=r"s_min < s_max, got \(1.0, 1.0\)"):
        PaperPath(s_range=(1.0, 1.0))
    with pytest.raises(ValueError, match="s_range.*finite"):
        PaperPath(s_range=(0.0, np.inf))
    with pytest.raises(ValueError, match="s_range must be a pair"):
        PaperPath(s_range=3.0)
    with pytest.raises(ValueError, match="period_factor must be > 0"):
        PaperPath(period_factor=-1.0)
    with pytest.raises(ValueError, match="single point"):
        PaperPath(a=0.0, b=0.0)


def test_bad_queries():
    path = PaperPath()
    with pytest.raises(ValueError, match="h must be finite"):
        closest_point_global(path, [0.0, np.nan, 0.47])
    with pytest.raises(ValueError, match="h must have 3 components"):
        closest_point_local(path, [0.0, 0.47], 0.0, 1.0, 1.0, 33)
    with pytest.raises(ValueError, match="s_prev must be finite"):
        closest_point_local(path, [0, 0, 0.47], np.inf, 1.0, 1.0, 33)
    with pytest.raises(ValueError, match=r"window_back must be >= 0, got -1.0"):
        closest_point_local(path, [0, 0, 0.47], 0.0, -1.0, 1.0, 33)
    with pytest.raises(ValueError, match="window_back \\+ window_fwd must be > 0"):
        closest_point_local(path, [0, 0, 0.47], 0.0, 0.0, 0.0, 33)
    with pytest.raises(ValueError, match="n_samples must be >= 3, got 2"):
        closest_point_local(path, [0, 0, 0.47], 0.0, 1.0, 1.0, 2)
    with pytest.raises(ValueError, match="path must be"):
        closest_point_global("not a path", [0, 0, 0])
    with pytest.raises(ValueError, match="max_extensions must be >= 0, got -1"):
        closest_point_local(path, [0, 0, 0.47], 0.0, 1.0, 1.0, 33, -1)
    with pytest.raises(ValueError, match="max_extensions must be an integer"):
        closest_point_local(path, [0, 0, 0.47], 0.0, 1.0, 1.0, 33, 1.5)
    with pytest.raises(ValueError, match="s must be finite"):
        path.point(np.nan)


@pytest.mark.parametrize("v_P, k1, match", [
    (0.0, 1.0, r"v_P must be > 0, got 0.0"),
    (-0.1, 1.0, r"v_P must be > 0, got -0.1"),
    (np.nan, 1.0, "v_P must be finite"),
    (0.1, -1.0, r"k1 must be >= 0, got -1.0"),
    (0.1, -2.0, r"k1 must be >= 0, got -2.0"),
    (0.1, np.inf, "k1 must be finite"),
])
def test_bad_reference_gains(v_P, k1, match):
    with pytest.raises(ValueError, match=match):
        path_following_reference(PaperPath(), 1.0, [0.1, 0.0, 0.47], v_P, k1)


def test_bad_reference_state():
    with pytest.raises(ValueError, match="s must be finite"):
        path_following_reference(PaperPath(), np.nan, [0.1, 0.0, 0.47], 0.1, 1.0)
    with pytest.raises(ValueError, match="h must be finite"):
        path_following_reference(PaperPath(), 1.0, [np.inf, 0.0, 0.47], 0.1, 1.0)
    # zero tangent: no direction for v_hd
    cusp = ParametricPath(lambda s: [s**3, 0, 0], lambda s: [3 * s**2, 0, 0], (-1.0, 1.0),
                          lambda s: [6 * s, 0, 0])
    with pytest.raises(ValueError, match="tangent dP/ds is zero at s=0.0"):
        path_following_reference(cusp, 0.0, [0.0, 0.1, 0.0], 0.1, 1.0)


def test_dimension_from_data_2d():
    path = PolylinePath([[0, 0], [1, 0], [1, 1]])
    assert path.dim == 2 and isinstance(path, Path)
    s = closest_point_global(path, [1.3, 0.6])
    assert s == pytest.approx(1.6)
    h_d, v_hd, rho = path_following_reference(path, s, [1.3, 0.6], 1.0, 1.0)
    np.testing.assert_allclose(v_hd, [0.0, 1.0 / 1.3])


@settings(max_examples=60, deadline=None)
@given(s0=st.floats(0.0, 68.0), dy=st.floats(-0.4, 0.4), dz=st.floats(-0.2, 0.2))
def test_paper_path_never_worse_than_brute_force(s0, dy, dz):
    # the refined distance is never above the minimum over 200001 samples
    path = PaperPath()
    h = path.point(s0) + np.array([0.0, dy, dz])
    ss = np.linspace(0.0, 68.0, 200001)
    brute = np.min(np.linalg.norm(path.points(ss) - h, axis=1))
    s = closest_point_global(path, h)
    assert np.linalg.norm(path.point(s) - h) <= brute + 1e-12
    s_prev = min(max(s + 0.8, 0.0), 68.0)
    assert closest_point_local(path, h, s_prev, 1.5, 3.0) == pytest.approx(s, abs=1e-7)


@pytest.mark.parametrize("make", [lambda: PaperPath(),
                                  lambda: PaperPath(a=0.3, b=-0.5, period_factor=5.0, z=1.0)])
def test_the_search_residual_is_half_the_derivative_of_the_squared_distance(make):
    # g(s) = (P(s) - h) . P'(s), written out for the paper's path, against a central
    # difference of |P(s) - h|^2 / 2.
    path = make()
    rng = np.random.default_rng(5)
    for _ in range(50):
        s = rng.uniform(path.s_min + 1e-3, path.s_max - 1e-3)
        h = rng.uniform(-2, 2, 3)
        e = 1e-6
        half_f = [0.5 * float(np.sum((path.point(x) - h) ** 2)) for x in (s - e, s + e)]
        assert path.residual(s, h) == pytest.approx((half_f[1] - half_f[0]) / (2 * e),
                                                    rel=1e-6, abs=1e-8)


def test_the_searchs_squared_distances_written_out_equal_the_points():
    from drake_mm.control.laws.paths import Path

    path = PaperPath(a=0.3, b=-0.5, period_factor=5.0, z=1.0)
    ss = np.linspace(path.s_min, path.s_max, 101)
    h = np.array([0.7, -0.2, 0.4])
    np.testing.assert_allclose(path.squared_distances(ss, h),
                               Path.squared_distances(path, ss, h), rtol=1e-14)
    # by hand at s = 0: P = [0, 0, 1]
    assert path.squared_distances(np.array([0.0]), h)[0] == pytest.approx(
        0.49 + 0.04 + 0.36, rel=1e-15)


def test_the_loops_references_are_the_checked_functions():
    # PathReference calls path_following_references (one evaluation of P at s); it
    # gives what path_following_reference and path_following_acceleration give,
    # along the path, in its braking zone and at its end.
    from drake_mm.control.laws.paths import (
        path_following_acceleration,
        path_following_references,
    )

    path = PaperPath()
    rng = np.random.default_rng(9)
    for s in [*rng.uniform(path.s_min, path.s_max, 20), path.s_max - 0.5, path.s_max]:
        h = path.point(s) + rng.uniform(-0.05, 0.05, 3)
        for stop in (0.0, 0.3):
            h_d, v_hd, rho, a_hd = path_following_references(path, s, h, 0.1, 2.0, stop)
            want = path_following_reference(path, s, h, 0.1, 2.0, stop)
            np.testing.assert_allclose(h_d, want[0], rtol=0, atol=1e-15)
            np.testing.assert_allclose(v_hd, want[1], rtol=1e-14, atol=1e-17)
            assert rho == pytest.approx(want[2], rel=1e-14)
            np.testing.assert_allclose(
                a_hd, path_following_acceleration(path, s, rho, 0.1, 2.0, stop),
                rtol=1e-14, atol=1e-17)
