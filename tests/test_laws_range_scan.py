"""The planar laser scan against hand geometry (rays, circles, rectangles)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_mm.control.laws.range_scan import (
    closest_return,
    footprint_distances,
    platform_reading,
    ray_box_ranges,
    ray_circle_ranges,
    scan_angles,
    scan_ranges,
)


def unit(angle):
    return np.array([[math.cos(angle), math.sin(angle)]])


def test_scan_angles_of_a_180_deg_half_degree_scanner():
    a = scan_angles(math.pi, math.radians(0.5))
    assert len(a) == 361
    assert a[0] == pytest.approx(-math.pi / 2) and a[-1] == pytest.approx(math.pi / 2)
    assert np.allclose(np.diff(a), math.radians(0.5))
    assert a[180] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError, match="field_of_view"):
        scan_angles(0.0, 0.1)
    with pytest.raises(ValueError, match="resolution"):
        scan_angles(1.0, 2.0)


def test_ray_to_circle_by_hand():
    c, r = (2.0, 0.0), 0.5
    assert ray_circle_ranges((0, 0), unit(0.0), c, r)[0] == pytest.approx(1.5)
    # Just inside the tangent (sin = r / D = 0.25): the hit is near the tangent point,
    # sqrt(D^2 - r^2) = sqrt(3.75) away.
    tangent = math.asin(0.25)
    assert ray_circle_ranges((0, 0), unit(tangent - 1e-9), c, r)[0] == pytest.approx(
        math.sqrt(3.75), abs=1e-3)
    assert ray_circle_ranges((0, 0), unit(tangent + 1e-3), c, r)[0] == math.inf
    assert ray_circle_ranges((0, 0), unit(math.pi), c, r)[0] == math.inf  # behind
    assert ray_circle_ranges((2.1, 0), unit(1.0), c, r)[0] == 0.0         # inside
    # A ray at 30 deg to a circle centred on it at distance 3: t = 3 cos d - ... = 3 - r.
    c2 = (3 * math.cos(0.5), 3 * math.sin(0.5))
    assert ray_circle_ranges((0, 0), unit(0.5), c2, 0.4)[0] == pytest.approx(2.6)


def test_ray_to_box_by_hand():
    # Box centred (2, 1), half sides (0.5, 0.25): a ray along +x from (0, 1) meets x = 1.5.
    assert ray_box_ranges((0, 1), unit(0.0), (2, 1), (0.5, 0.25), 0.0)[0] == \
        pytest.approx(1.5)
    # Turned 90 deg, its half side along x is 0.25: x = 1.75.
    assert ray_box_ranges((0, 1), unit(0.0), (2, 1), (0.5, 0.25), math.pi / 2)[0] == \
        pytest.approx(1.75)
    # Along the edge y = 1.25 (a ray parallel to a slab, on its boundary): still a hit.
    assert ray_box_ranges((0, 1.25), unit(0.0), (2, 1), (0.5, 0.25), 0.0)[0] == \
        pytest.approx(1.5)
    assert ray_box_ranges((0, 1.3), unit(0.0), (2, 1), (0.5, 0.25), 0.0)[0] == math.inf
    # 45 deg towards a square centred (3, 3), half side 1: the corner (2, 2), 2 sqrt 2 away.
    assert ray_box_ranges((0, 0), unit(math.pi / 4), (3, 3), (1, 1), 0.0)[0] == \
        pytest.approx(2 * math.sqrt(2))
    # A square turned 45 deg centred (3, 0), half side 1: its corner (3 - sqrt 2, 0).
    assert ray_box_ranges((0, 0), unit(0.0), (3, 0), (1, 1), math.pi / 4)[0] == \
        pytest.approx(3 - math.sqrt(2))
    assert ray_box_ranges((0, 0), unit(math.pi), (3, 0), (1, 1), 0.0)[0] == math.inf
    assert ray_box_ranges((3.2, 0.1), unit(2.0), (3, 0), (1, 1), 0.0)[0] == 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.05, 1.0), st.floats(-math.pi, math.pi))
def test_a_hit_lies_on_the_circle_and_nothing_nearer_does(cx, cy, r, angle):
    origin = np.zeros(2)
    if math.hypot(cx, cy) <= r:
        return
    t = ray_circle_ranges(origin, unit(angle), (cx, cy), r)[0]
    # Independent check: march along the ray in small steps.
    steps = np.linspace(0.0, 8.0, 80001)
    pts = steps[:, None] * unit(angle)
    inside = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) <= r
    if not inside.any():
        assert t == math.inf or abs(math.hypot(*(t * unit(angle)[0] - (cx, cy))) - r) < 1e-9
    else:
        assert t == pytest.approx(steps[np.argmax(inside)], abs=2e-4)


def test_scan_occlusion_range_and_the_closest_return():
    angles = scan_angles(math.pi, math.radians(0.5))
    # Two circles on the ray at -20 deg (on the right): the nearer hides the farther.
    a = math.radians(-20)
    near = (1.0 * math.cos(a), 1.0 * math.sin(a), 0.1)
    far = (2.0 * math.cos(a), 2.0 * math.sin(a), 0.3)
    ranges = scan_ranges((0, 0), 0.0, angles, [near, far])
    d, alpha = closest_return(ranges, angles)
    assert d == pytest.approx(0.9, abs=1e-9)
    assert alpha == pytest.approx(math.radians(20))   # clockwise: on the right, positive
    # Heading turned by +20 deg: the same obstacle is now dead ahead at angle 0 -> -20.
    d2, alpha2 = closest_return(scan_ranges((0, 0), math.radians(20), angles, [near]),
                                angles)
    assert alpha2 == pytest.approx(math.radians(40))
    assert d2 == pytest.approx(0.9, abs=1e-9)
    # Behind the scanner: not seen; beyond max_range: not seen.
    assert closest_return(scan_ranges((0, 0), 0.0, angles, [(-1.0, 0.0, 0.2)]),
                          angles) == (math.inf, 0.0)
    assert closest_return(scan_ranges((0, 0), 0.0, angles, [near], max_range=0.8),
                          angles) == (math.inf, 0.0)
    boxes = [(1.5, 0.0, 0.25, 0.5, 0.0)]
    d, alpha = closest_return(scan_ranges((0, 0), 0.0, angles, boxes=boxes), angles)
    assert d == pytest.approx(1.25) and alpha == pytest.approx(0.0, abs=1e-12)


def test_footprint_distance_and_the_tie_on_a_flat_face():
    angles = scan_angles(math.pi, math.radians(0.5))
    mount = np.array([0.25, 0.0])                    # front face centre of a 0.5 x 0.4 box
    footprint = (0.0, 0.0, 0.25, 0.2)
    # A point 1 m ahead: 1 m from the front face; a point at 90 deg left, 0.5 m from the
    # mount: (0.25, 0.5), 0.3 m from the left side.
    ranges = np.full(len(angles), np.inf)
    ranges[180], ranges[360] = 1.0, 0.5
    dist = footprint_distances(ranges, angles, mount, footprint)
    assert dist[180] == pytest.approx(1.0) and dist[360] == pytest.approx(0.3)
    assert np.isinf(dist[0])
    assert closest_return(dist, angles, ranges) == (pytest.approx(0.3),
                                                    pytest.approx(-math.pi / 2))
    # A wall at x = 1.25 seen by every forward ray: the points within |y| <= 0.2 are all
    # 1 m from the front face; the nearest of them to the scanner is dead ahead.
    wall = [(1.25 + 0.5, 0.0, 0.5, 3.0, 0.0)]
    ranges = scan_ranges(mount, 0.0, angles, boxes=wall)
    dist = footprint_distances(ranges, angles, mount, footprint)
    assert closest_return(dist, angles, ranges) == (pytest.approx(1.0),
                                                    pytest.approx(0.0, abs=1e-12))


def test_platform_reading_measures_from_the_platform():
    angles = scan_angles(math.pi, math.radians(0.5))
    mount = np.array([0.25, 0.0])
    footprint = (0.0, 0.0, 0.25, 0.2)
    # One point at 60 deg left of the scanner, 0.4 m away: (0.45, 0.3464) in the
    # platform's frame; 0.2 m ahead of the front face and 0.1464 m beyond the left side:
    # d = hypot(0.2, 0.1464); its bearing from the reference point atan2(0.3464, 0.45)
    # = 0.6561 rad to the left: alpha = -0.6561.
    ranges = np.full(len(angles), np.inf)
    k = 180 + 120                                   # +60 deg
    ranges[k] = 0.4
    px, py = 0.25 + 0.4 * math.cos(math.radians(60)), 0.4 * math.sin(math.radians(60))
    d, alpha = platform_reading(ranges, angles, mount, footprint)
    assert d == pytest.approx(math.hypot(px - 0.25, py - 0.2))
    assert alpha == pytest.approx(-math.atan2(py, px)) and alpha == pytest.approx(-0.6561,
                                                                                 abs=1e-4)
    assert platform_reading(np.full(len(angles), np.inf), angles, mount, footprint) == \
        (math.inf, 0.0)


def test_obstacles_beyond_the_range_are_skipped_without_changing_the_scan():
    # The scan with the far obstacles culled equals every ray against every obstacle,
    # returns beyond max_range read as inf; layouts straddle the range's edge.
    rng = np.random.default_rng(11)
    angles = scan_angles(math.pi, math.radians(0.5))
    for _ in range(40):
        origin, heading, max_range = rng.uniform(-1, 1, 2), rng.uniform(-3, 3), 2.0
        circles = [(*rng.uniform(-3.5, 3.5, 2), rng.uniform(0.05, 0.6)) for _ in range(4)]
        boxes = [(*rng.uniform(-3.5, 3.5, 2), *rng.uniform(0.05, 0.5, 2), rng.uniform(-3, 3))
                 for _ in range(3)]
        a = heading + angles
        directions = np.column_stack([np.cos(a), np.sin(a)])
        want = np.full(len(a), np.inf)
        for cx, cy, r in circles:
            want = np.minimum(want, ray_circle_ranges(origin, directions, (cx, cy), r))
        for cx, cy, hx, hy, yaw in boxes:
            want = np.minimum(want, ray_box_ranges(origin, directions, (cx, cy), (hx, hy), yaw))
        want[want > max_range] = np.inf
        got = scan_ranges(origin, heading, angles, circles, boxes, max_range)
        np.testing.assert_array_equal(got, want)
