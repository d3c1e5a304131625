"""Paths, closest-point search and path-following references (sec. 3.3).

Every expected answer below is worked out by hand (geometry), not taken from
the code's own output.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_mm.control.laws.paths import (
    ClosestPointTracker,
    PaperPath,
    ParametricPath,
    Path,
    PolylinePath,
    SplinePath,
    closest_point_global,
    closest_point_local,
    path_following_reference,
)

# ----------------------------------------------------------------------------
# circle of radius R centred at c: closest point c + R (h-c)/|h-c|, s = atan2
# ----------------------------------------------------------------------------
C = np.array([1.0, -2.0, 0.5])
R = 0.8


def circle(with_d2=True):
    P = lambda s: C + R * np.array([math.cos(s), math.sin(s), 0.0])
    dP = lambda s: R * np.array([-math.sin(s), math.cos(s), 0.0])
    d2P = (lambda s: -R * np.array([math.cos(s), math.sin(s), 0.0])) if with_d2 else None
    return ParametricPath(P, dP, (-math.pi, math.pi), d2P)


@pytest.mark.parametrize("with_d2", [True, False])
@pytest.mark.parametrize(
    "dx, dy",
    [(1.0, 0.0), (0.3, 0.4), (-0.5, 0.2), (0.0, -2.0), (-1.0, -1.0), (0.2, 0.05), (2.5, 1.5)],
)
def test_circle_closest_point(with_d2, dx, dy):
    path = circle(with_d2)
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


def sinusoid(with_d2=True):
    P = lambda x: np.array([x, math.sin(x), Z0])
    dP = lambda x: np.array([1.0, math.cos(x), 0.0])
    d2P = (lambda x: np.array([0.0, -math.sin(x), 0.0])) if with_d2 else None
    return ParametricPath(P, dP, (0.0, 4 * math.pi), d2P)


def sin_normal(x0):
    n = np.array([-math.cos(x0), 1.0, 0.0])
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("with_d2", [True, False])
@pytest.mark.parametrize("x0", [0.3, 1.0, math.pi / 2, 2.5, math.pi, 4.0, 3 * math.pi / 2, 8.0])
@pytest.mark.parametrize("d", [0.3, 0.1, 0.01, -0.01, -0.1, -0.3])
def test_sinusoid_normal_offset(with_d2, x0, d):
    path = sinusoid(with_d2)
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
    tracker = ClosestPointTracker(path, window=2.0, window_back=1.0)
    tracker.reset(s0 - 0.7)
    assert tracker.update(h) == pytest.approx(s0, abs=1e-7)


def test_paper_path_hand_values():
    path = PaperPath()
    assert path.s_range == (0.0, 68.0)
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
    assert path.length == 5.0 and path.s_range == (0.0, 5.0)
    s = closest_point_global(path, h)
    assert s == pytest.approx(s_hand, abs=1e-9)
    np.testing.assert_allclose(path.point(s), p_hand, atol=1e-9)
    tr = ClosestPointTracker(path, window=1.0, window_back=0.5)
    tr.reset(min(max(s_hand - 0.3, 0.0), 5.0))
    assert tr.update(h) == pytest.approx(s_hand, abs=1e-9)


def test_polyline_tangents_and_duplicates():
    path = PolylinePath([[0, 0, 0], [0, 0, 0], [2, 0, 0], [2, 3, 0], [2, 3, 0]])
    assert path.vertices.shape == (3, 3)  # consecutive duplicates dropped
    np.testing.assert_array_equal(path.tangent(1.0), [1, 0, 0])
    np.testing.assert_array_equal(path.tangent(2.0), [0, 1, 0])  # vertex: next segment
    np.testing.assert_array_equal(path.tangent(5.0), [0, 1, 0])
    np.testing.assert_allclose(path.points([0.0, 2.5, 9.0]), [[0, 0, 0], [2, 0.5, 0], [2, 3, 0]])


def test_never_backwards_past_start():
    path = PolylinePath(L_PTS)
    tr = ClosestPointTracker(path, window=0.5, window_back=0.5)
    tr.reset(0.1)
    assert tr.update([-2.0, 0.1, 0.0]) == 0.0
    assert closest_point_local(path, [-2.0, 0.1, 0.0], 0.2, 1.0, 1.0, 9) == 0.0
    pp = PaperPath()
    assert closest_point_global(pp, [-1.0, 0.0, 0.47]) == 0.0
    assert closest_point_local(pp, [-1.0, -0.3, 0.47], 0.5, 3.0, 3.0, 33) == 0.0


def test_tracker_catches_up_through_window_extensions():
    # h jumps 3 m ahead with a 0.5 m window: re-centring reaches it
    path = PolylinePath([[0, 0, 0], [10, 0, 0]])
    tr = ClosestPointTracker(path, window=0.5, window_back=0.25, max_extensions=8)
    assert tr.initialize([1.0, 0.2, 0.0]) == pytest.approx(1.0)
    assert tr.update([4.0, 0.2, 0.0]) == pytest.approx(4.0, abs=1e-9)
    assert tr.s == pytest.approx(4.0, abs=1e-9)


def test_tracker_auto_initializes_with_global_search():
    path = PolylinePath([[0, 0, 0], [10, 0, 0]])
    tr = ClosestPointTracker(path, window=0.5)
    assert not tr.initialized and tr.s is None
    assert tr.update([7.0, 1.0, 0.0]) == pytest.approx(7.0, abs=1e-9)
    assert tr.initialized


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
    path = hairpin()
    # h walks along branch 1 (y = 0) offset 0.065 m towards branch 2 (y = 0.1):
    # it is nearer to branch 2 (0.035 m), so a global search jumps to branch 2
    # (s > 3), while the tracker must stay on branch 1, where s = x.
    h0 = np.array([0.2, -0.02, 0.0])
    tr = ClosestPointTracker(path, window=0.1, window_back=0.05)
    assert tr.initialize(h0) == pytest.approx(0.2, abs=1e-9)
    s_prev = tr.s
    for x in np.arange(0.2, 2.5, 0.01):
        h = np.array([x, 0.065, 0.0])
        s = tr.update(h)
        assert s == pytest.approx(x, abs=1e-9)  # on branch 1: projection onto y = 0
        assert s >= s_prev - 1e-12  # monotone
        s_prev = s
        # the pure function with the same state agrees
        assert closest_point_local(path, h, s, 0.05, 0.1, 33) == pytest.approx(x, abs=1e-9)
    assert closest_point_global(path, np.array([2.0, 0.065, 0.0])) > 3.0  # global jumps


def test_spiral_no_branch_jumping():
    # Archimedean spiral r = k theta with turns 0.1 m apart (k = 0.1/(2 pi))
    k = 0.1 / (2 * math.pi)
    P = lambda t: np.array([k * t * math.cos(t), k * t * math.sin(t), 0.5])
    dP = lambda t: np.array([k * (math.cos(t) - t * math.sin(t)), k * (math.sin(t) + t * math.cos(t)), 0.0])
    d2P = lambda t: np.array([k * (-2 * math.sin(t) - t * math.cos(t)),
                              k * (2 * math.cos(t) - t * math.sin(t)), 0.0])
    path = ParametricPath(P, dP, (2 * math.pi, 8 * math.pi), d2P)
    tr = ClosestPointTracker(path, window=0.4, window_back=0.2, n_samples=33)
    theta0 = 2 * math.pi + 0.5
    assert tr.initialize(P(theta0)) == pytest.approx(theta0, abs=1e-8)
    jumped_globally = 0
    for theta in np.arange(theta0, 6 * math.pi, 0.05):
        t = dP(theta)
        n_out = np.array([t[1], -t[0], 0.0]) / np.linalg.norm(t)  # outward normal (CCW spiral)
        assert n_out @ (P(theta) - np.array([0, 0, 0.5])) > 0
        h = P(theta) + 0.065 * n_out  # 0.065 m out, ~0.035 m from the next turn
        s = tr.update(h)
        assert s == pytest.approx(theta, abs=1e-7)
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
def test_bad_paths():
    with pytest.raises(ValueError, match="points must be finite"):
        PolylinePath([[0, 0, 0], [1, np.nan, 0]])
    with pytest.raises(ValueError, match="at least two distinct points"):
        PolylinePath([[1, 2, 3]])
    with pytest.raises(ValueError, match="at least two distinct points"):
        PolylinePath([[1, 2, 3], [1, 2, 3], [1, 2, 3]])
    with pytest.raises(ValueError, match="shape"):
        PolylinePath([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="points must be finite"):
        SplinePath([[0, 0, 0], [1, 1, np.inf]])
    with pytest.raises(ValueError, match="at least two distinct points"):
        SplinePath([[0, 0, 0], [0, 0, 0]])
    with pytest.raises(ValueError, match=r"s_min < s_max, got \(1.0, 1.0\)"):
        ParametricPath(lambda s: [s, 0, 0], lambda s: [1, 0, 0], (1.0, 1.0))
    with pytest.raises(ValueError, match="s_range.*finite"):
        ParametricPath(lambda s: [s, 0, 0], lambda s: [1, 0, 0], (0.0, np.inf))
    with pytest.raises(ValueError, match="two distinct points"):
        ParametricPath(lambda s: [1, 0, 0], lambda s: [0, 0, 0], (0.0, 1.0))
    with pytest.raises(ValueError, match=r"P\(s=.*\) must be finite"):
        ParametricPath(lambda s: [s, math.nan if s > 0.5 else 0.0, 0], lambda s: [1, 0, 0], (0.0, 1.0))
    with pytest.raises(ValueError, match=r"dP\(s=.*\) must have 3 components"):
        ParametricPath(lambda s: [s, 0, 0], lambda s: [1, 0], (0.0, 1.0))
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
    with pytest.raises(ValueError, match="window must be > 0, got 0.0"):
        ClosestPointTracker(path, window=0.0)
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
    cusp = ParametricPath(lambda s: [s**3, 0, 0], lambda s: [3 * s**2, 0, 0], (-1.0, 1.0))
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
    tr = ClosestPointTracker(path, window=3.0, window_back=1.5)
    tr.reset(min(max(s + 0.8, 0.0), 68.0))
    assert tr.update(h) == pytest.approx(s, abs=1e-7)
