"""Distances between vertical prisms in closed form (drake_mm.robot.prisms), against
the corners-to-edges distance of two rectangles and Drake's scene graph (two boxes; the
scene graph's own tolerance is a few nanometres there), against a dense sampling of the outlines
(box against cylinder: the scene graph's GJK is off by up to millimetres there), and
by hand."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from pydrake.geometry import (
    Box,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix

from drake_mm.robot.prisms import Prism, prism, prism_distances

PLATFORM = Box(0.508, 0.497, 0.274)
X_PG = RigidTransform([0.02, -0.01, 0.137])           # the box's centre, platform frame
BOX = prism(PLATFORM, X_PG)


def _scene_graph_distance(q, shape, X_WO):
    scene = SceneGraph()
    source = scene.RegisterSource("test")
    frame = scene.RegisterFrame(source, GeometryFrame("platform"))

    def instance(X, s, name):
        g = GeometryInstance(X, s.Clone(), name)
        g.set_proximity_properties(ProximityProperties())
        return g

    p = scene.RegisterGeometry(source, frame, instance(X_PG, PLATFORM, "p"))
    o = scene.RegisterAnchoredGeometry(source, instance(X_WO, shape, "o"))
    context = scene.CreateDefaultContext()
    poses = FramePoseVector()
    poses.set_value(frame, RigidTransform(RotationMatrix.MakeZRotation(q[2]),
                                          [q[0], q[1], 0.0]))
    scene.get_source_pose_port(source).FixValue(context, poses)
    query = scene.get_query_output_port().Eval(context)
    return query.ComputeSignedDistancePairClosestPoints(p, o).distance


def _distance(q, other):
    return float(prism_distances(BOX, [q[0]], [q[1]], [q[2]], 0.0, [other])[0, 0])


poses = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi))


def _corners(cx, cy, a, b, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return [(cx + c * u - s * v, cy + s * u + c * v)
            for u, v in ((a, b), (-a, b), (-a, -b), (a, -b))]


def _point_to_segment(p, a, b):
    ab = (b[0] - a[0], b[1] - a[1])
    t = ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / (ab[0] ** 2 + ab[1] ** 2)
    t = min(1.0, max(0.0, t))
    return math.hypot(p[0] - a[0] - t * ab[0], p[1] - a[1] - t * ab[1])


def _rectangles_distance(A, B):
    """Two disjoint convex polygons: the nearest pair is a corner of one against an
    edge of the other."""
    def one_way(P, Q):
        return min(_point_to_segment(p, Q[i], Q[(i + 1) % 4]) for p in P for i in range(4))
    return min(one_way(A, B), one_way(B, A))


@settings(max_examples=150, deadline=None)
@given(q=poses, size=st.tuples(st.floats(0.05, 0.8), st.floats(0.05, 0.8)),
       height=st.floats(0.02, 0.5), z=st.floats(-0.1, 0.4), yaw=st.floats(-3.2, 3.2))
def test_two_boxes_as_the_scene_graph(q, size, height, z, yaw):
    shape = Box(size[0], size[1], height)
    X = RigidTransform(RotationMatrix.MakeZRotation(yaw), [0.3, -0.2, z + height / 2])
    exact = _scene_graph_distance(q, shape, X)
    mine = _distance(q, prism(shape, X))
    if exact > 0.0:
        assert mine == pytest.approx(exact, abs=1e-8)
    else:
        assert mine <= 1e-12            # overlapping: only the sign is used
    # in plan, where the heights overlap: corners against edges, to rounding
    c, s = math.cos(q[2]), math.sin(q[2])
    x, y = X_PG.translation()[:2]
    platform = _corners(q[0] + c * x - s * y, q[1] + s * x + c * y,
                        PLATFORM.width() / 2, PLATFORM.depth() / 2, q[2])
    obstacle = _corners(0.3, -0.2, size[0] / 2, size[1] / 2, yaw)
    if exact > 1e-6 and z < PLATFORM.height() and z + height > 0.0:
        assert mine == pytest.approx(_rectangles_distance(platform, obstacle), abs=1e-12)


def test_nearly_parallel_boxes_by_hand():
    """Turned by -6e-8 rad, the obstacle's corner rises by 0.25 * 6e-8 m: the scene
    graph's answer (0.6914999883) is 3.2 nm off the exact 0.6915 - 1.49e-8."""
    yaw = -5.960464477539063e-08
    X = RigidTransform(RotationMatrix.MakeZRotation(yaw), [0.3, -0.2, 0.03125])
    mine = _distance((0.0, 1.0, 0.0), prism(Box(0.5, 0.5, 0.0625), X))
    corner_y = -0.2 + 0.25 * math.cos(yaw) - 0.25 * math.sin(yaw)
    assert mine == pytest.approx((1.0 - 0.01 - 0.2485) - corner_y, abs=1e-15)


def _outline_distance(q, centre, radius):
    """Box (outline sampled every 0.05 mm) to circle, in the plane; the circle's centre
    outside the box."""
    a, b = PLATFORM.width() / 2, PLATFORM.depth() / 2
    t = np.linspace(-1.0, 1.0, 20001)
    pts = np.concatenate([np.c_[a * t, np.full_like(t, b)], np.c_[a * t, np.full_like(t, -b)],
                          np.c_[np.full_like(t, a), b * t], np.c_[np.full_like(t, -a), b * t]])
    pts += X_PG.translation()[:2]
    c, s = math.cos(q[2]), math.sin(q[2])
    wx, wy = q[0] + c * pts[:, 0] - s * pts[:, 1], q[1] + s * pts[:, 0] + c * pts[:, 1]
    return np.min(np.hypot(wx - centre[0], wy - centre[1])) - radius


@settings(max_examples=60, deadline=None)
@given(q=poses, radius=st.floats(0.03, 0.4))
def test_box_and_cylinder_as_the_sampled_outlines(q, radius):
    X = RigidTransform([0.4, 0.25, 0.125])
    mine = _distance(q, prism(Cylinder(radius, 0.25), X))
    sampled = _outline_distance(q, [0.4, 0.25], radius)
    # the circle's centre in the box's frame: inside it, they overlap
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = 0.4 - q[0], 0.25 - q[1]
    local = np.array([c * dx + s * dy, -s * dx + c * dy]) - X_PG.translation()[:2]
    if abs(local[0]) <= PLATFORM.width() / 2 and abs(local[1]) <= PLATFORM.depth() / 2:
        assert mine < 0.0
    elif sampled > 1e-3:
        assert mine == pytest.approx(sampled, abs=2e-8)   # chord error of the sampling
    elif sampled < -1e-3:
        assert mine < 0.0


def test_by_hand():
    # heading +x, the cylinder straight ahead: front face at 0.02 + 0.254
    cyl = Prism("cylinder", 0.1, 0.1, 1.0, 0.01 - 0.01, 0.0, 0.0, 0.25)
    assert _distance([0.0, 0.0, 0.0], cyl) == pytest.approx(1.0 - 0.1 - 0.274)
    # turned by 90 degrees: the box's centre at (0.01, 0.02); its side (half 0.254) ahead
    assert _distance([0.0, 0.0, math.pi / 2], cyl) == pytest.approx(
        math.hypot(1.0 - 0.01, 0.0 - 0.02) - 0.1 - 0.2485, abs=2e-3)
    # the cylinder's centre inside the box: minus (radius + distance to the nearest side)
    inside = Prism("cylinder", 0.05, 0.05, 0.1, 0.0, 0.0, 0.0, 0.25)
    assert _distance([0.0, 0.0, 0.0], inside) == pytest.approx(-(0.05 + (0.274 - 0.1)))
    # above the box (a gap of 0.1 m in height), in plan 0.2 m beside it: hypot
    high = Prism("cylinder", 0.1, 0.1, 0.02 + 0.254 + 0.2 + 0.1, -0.01, 0.0, 0.374, 0.6)
    assert _distance([0.0, 0.0, 0.0], high) == pytest.approx(math.hypot(0.2, 0.1))
    # a bar crossing the box with all its corners outside it: overlapping (<= 0)
    bar = Prism("box", 0.05, 1.0, 0.02, -0.01, 0.0, 0.0, 0.25)
    assert _distance([0.0, 0.0, 0.0], bar) <= 0.0


def test_shapes_that_are_not_prisms():
    tilted = RigidTransform(RotationMatrix.MakeXRotation(0.3), [0.0, 0.0, 0.0])
    assert prism(Box(1, 1, 1), tilted) is None
    from pydrake.geometry import Sphere
    assert prism(Sphere(0.1), RigidTransform()) is None


def test_many_poses_and_obstacles_at_once():
    """Arrays of poses against mixed obstacles: each entry as computed alone."""
    rng = np.random.default_rng(4)
    others = [Prism("cylinder", 0.1, 0.1, 1.0, 0.5, 0.0, 0.0, 0.25),
              Prism("box", 0.2, 0.1, -0.7, 0.3, 0.4, 0.0, 0.25),
              Prism("box", 0.15, 0.15, 0.2, -0.9, -1.0, 0.3, 0.6)]
    q = rng.uniform(-1, 1, (7, 3))
    together = prism_distances(BOX, q[:, 0], q[:, 1], q[:, 2], 0.0, others)
    assert together.shape == (7, 3)
    for i in range(7):
        for j, other in enumerate(others):
            assert together[i, j] == _distance(q[i], other)


@settings(max_examples=100, deadline=None)
@given(q=poses, size=st.tuples(st.floats(0.05, 0.8), st.floats(0.05, 0.8)),
       radius=st.floats(0.03, 0.4), yaw=st.floats(-3.2, 3.2))
def test_lower_bounds_are_below_the_distances(q, size, radius, yaw):
    """The circles round the prisms: below the distance, and equal to it by hand for a
    cylinder straight ahead of the box's corner diagonal."""
    from drake_mm.robot.prisms import lower_bounds, stack
    others = stack([Prism("box", size[0] / 2, size[1] / 2, 0.6, -0.3, yaw, 0.0, 0.25),
                    Prism("cylinder", radius, radius, -0.5, 0.7, 0.0, 0.0, 0.25)])
    exact = prism_distances(BOX, [q[0]], [q[1]], [q[2]], 0.0, others)
    bound = lower_bounds(BOX, [q[0]], [q[1]], [q[2]], others)
    assert np.all(bound <= exact + 1e-12)
    r_box = math.hypot(0.254, 0.2485)
    expected = math.hypot(-0.5 - (q[0] + math.cos(q[2]) * 0.02 + math.sin(q[2]) * 0.01),
                          0.7 - (q[1] + math.sin(q[2]) * 0.02 - math.cos(q[2]) * 0.01))
    assert bound[0, 1] == pytest.approx(expected - r_box - radius)
