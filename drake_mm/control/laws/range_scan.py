"""A planar laser scan: the readings of a forward-looking rangefinder (the d and alpha of Fig. 5).

The paper's platform carries a laser rangefinder that sees what is in front of it.  Its
model here (ours; the paper does not describe the sensor) is a SICK LMS-200-class scanner:
rays in one horizontal plane, spread evenly over the field of view (180 deg by default) at
the angular resolution (0.5 deg), each returning the distance to the first obstacle it
meets, ``inf`` beyond the range.  The obstacles are the vertical prisms of the scene
(cylinders and boxes) cut by the scan plane: circles and rectangles.

The reading the obstacle avoidance of eqs. (10)-(11) uses is the closest return:
``d`` = the distance from the platform's footprint to the closest point the scan sees
(:func:`footprint_distances`, what a robot's software does with its scanner's ranges),
``alpha`` = that point's bearing from the platform's reference point, clockwise from the
heading (positive on the right, the sign convention of
:func:`drake_mm.control.systems.range_sensor.incidence_angle`): the d and alpha of Fig. 5,
measured from the platform (:func:`platform_reading`).  A scanner on the front face with a
180 deg field of view sees only points ahead of the reference point, so
``|alpha| < pi / 2``, where eqs. (10)-(11) keep their sign.

Floats only (the scan is piecewise); every function is vectorised over the rays.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["scan_angles", "ray_circle_ranges", "ray_box_ranges", "scan_ranges",
           "footprint_distances", "closest_return", "platform_reading"]


def scan_angles(field_of_view: float, resolution: float) -> np.ndarray:
    """Ray directions (rad, counter-clockwise from the heading) of one scan.

    ``floor(field_of_view / resolution) + 1`` rays, symmetric about the heading, from
    ``-field_of_view / 2`` to ``+field_of_view / 2`` (a 180 deg, 0.5 deg scanner: 361 rays).
    """
    if not (math.isfinite(field_of_view) and 0.0 < field_of_view <= 2.0 * math.pi):
        raise ValueError(f"field_of_view must be in (0, 2 pi] rad, got {field_of_view!r}")
    if not (math.isfinite(resolution) and 0.0 < resolution <= field_of_view):
        raise ValueError(f"resolution must be in (0, field_of_view] rad, got {resolution!r}")
    n = int(math.floor(field_of_view / resolution + 1e-9)) + 1
    half = 0.5 * (n - 1) * resolution
    return np.linspace(-half, half, n)


def ray_circle_ranges(origin, directions, centre, radius) -> np.ndarray:
    """Distance along each ray from ``origin`` to a circle, ``inf`` if the ray misses it.

    ``directions``: (n, 2) unit vectors.  A ray starting inside the circle reads 0.
    """
    w = np.asarray(origin, dtype=float) - np.asarray(centre, dtype=float)
    b = directions @ w                      # u . w
    c = float(w @ w) - radius * radius      # |w|^2 - r^2 (< 0: inside)
    disc = b * b - c
    t = np.full(len(directions), np.inf)
    if c <= 0.0:
        t[:] = 0.0
        return t
    hit = (disc >= 0.0) & (b < 0.0)         # in front of the origin
    t[hit] = -b[hit] - np.sqrt(disc[hit])
    return t


def ray_box_ranges(origin, directions, centre, half_size, yaw) -> np.ndarray:
    """Distance along each ray to a rectangle (centre, half sides, yaw), ``inf`` if missed.

    Slab method in the rectangle's frame.  A ray starting inside the rectangle reads 0.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    R_T = np.array([[c, s], [-s, c]])       # world -> rectangle frame
    o = R_T @ (np.asarray(origin, dtype=float) - np.asarray(centre, dtype=float))
    u = directions @ R_T.T
    hx, hy = half_size
    if abs(o[0]) <= hx and abs(o[1]) <= hy:
        return np.zeros(len(directions))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / u
        t1 = (np.array([-hx, -hy]) - o) * inv
        t2 = (np.array([hx, hy]) - o) * inv
    lo = np.minimum(t1, t2)
    hi = np.maximum(t1, t2)
    # A ray parallel to a slab: inside it -> (-inf, inf); outside -> empty.
    parallel = u == 0.0
    inside_slab = np.abs(o) <= np.array([hx, hy])
    lo = np.where(parallel, np.where(inside_slab, -np.inf, np.inf), lo)
    hi = np.where(parallel, np.where(inside_slab, np.inf, -np.inf), hi)
    t_near = lo.max(axis=1)
    t_far = hi.min(axis=1)
    hit = (t_near <= t_far) & (t_near >= 0.0)
    return np.where(hit, t_near, np.inf)


def scan_ranges(origin, heading, angles, circles=(), boxes=(), max_range=np.inf):
    """The ranges of one scan from ``origin`` (x, y) with the platform's ``heading`` (rad).

    Parameters
    ----------
    origin : (2,) the scanner's position in the world (m).
    heading : the scanner's heading (rad, counter-clockwise from the world's x).
    angles : (n,) ray directions from the heading (see :func:`scan_angles`).
    circles : iterable of (cx, cy, radius).
    boxes : iterable of (cx, cy, half_x, half_y, yaw).
    max_range : m; longer returns read ``inf``.

    Returns
    -------
    ranges : (n,) the first hit along each ray (m), ``inf`` when none within range.
    """
    ranges = np.full(len(angles), np.inf)
    # An obstacle whose bounding circle lies wholly beyond max_range cannot give a return.
    ox, oy = float(origin[0]), float(origin[1])
    circles = [c for c in circles if math.hypot(c[0] - ox, c[1] - oy) - c[2] <= max_range]
    boxes = [b for b in boxes
             if math.hypot(b[0] - ox, b[1] - oy) - math.hypot(b[2], b[3]) <= max_range]
    if not circles and not boxes:
        return ranges
    a = heading + np.asarray(angles, dtype=float)
    directions = np.column_stack([np.cos(a), np.sin(a)])
    for cx, cy, radius in circles:
        ranges = np.minimum(ranges, ray_circle_ranges(origin, directions, (cx, cy), radius))
    for cx, cy, hx, hy, yaw in boxes:
        ranges = np.minimum(ranges, ray_box_ranges(origin, directions, (cx, cy), (hx, hy), yaw))
    ranges[ranges > max_range] = np.inf
    return ranges


def footprint_distances(ranges, angles, mount, footprint) -> np.ndarray:
    """Distance from each return's point to the platform's footprint (m; ``inf``: none).

    The point of ray k is ``mount + ranges[k] (cos angles[k], sin angles[k])`` in the
    platform's frame; ``footprint = (cx, cy, half_x, half_y)`` is the platform's
    rectangle in that frame (its collision box seen from above).
    """
    cx, cy, hx, hy = footprint
    ranges = np.asarray(ranges, dtype=float)
    out = np.full(len(ranges), np.inf)
    hit = np.isfinite(ranges)
    px = mount[0] + ranges[hit] * np.cos(angles[hit]) - cx
    py = mount[1] + ranges[hit] * np.sin(angles[hit]) - cy
    out[hit] = np.hypot(np.maximum(np.abs(px) - hx, 0.0), np.maximum(np.abs(py) - hy, 0.0))
    return out


def closest_return(distances, angles, ranges=None) -> tuple[float, float]:
    """``(d, alpha)`` of the closest return; ``(inf, 0)`` when every ray reads ``inf``.

    ``distances`` : per ray, the distance used (the range, or
    :func:`footprint_distances`); ``alpha = -angle`` of the chosen ray: clockwise from
    the heading, positive on the right.  Of returns within 1e-6 m of the smallest
    distance (a flat face parallel to the platform's), the one of shortest ``ranges``
    (default: ``distances``) is taken, then the first (the rightmost).
    """
    i = _closest(distances, ranges)
    if i is None:
        return math.inf, 0.0
    return float(distances[i]), float(-angles[i])


def _closest(distances, ranges=None):
    distances = np.asarray(distances, dtype=float)
    d_min = float(np.min(distances))
    if not math.isfinite(d_min):
        return None
    ranges = distances if ranges is None else np.asarray(ranges, dtype=float)
    tied = np.flatnonzero(distances <= d_min + 1e-6)
    return int(tied[np.argmin(ranges[tied])])


def platform_reading(ranges, angles, mount, footprint) -> tuple[float, float]:
    """The (d, alpha) of Fig. 5 from one scan: the closest point seen, from the platform.

    d = the distance from the platform's footprint to the closest point the scan sees
    (:func:`footprint_distances`; of equal ones the nearest to the scanner); alpha = that
    point's bearing from the platform's reference point (the origin of its frame),
    clockwise from the heading.  ``(inf, 0)`` when the scan sees nothing.
    """
    ranges = np.asarray(ranges, dtype=float)
    if ranges.min(initial=math.inf) == math.inf:
        return math.inf, 0.0        # every ray reads inf: no return
    dist = footprint_distances(ranges, angles, mount, footprint)
    i = _closest(dist, ranges)
    if i is None:
        return math.inf, 0.0
    px = mount[0] + ranges[i] * math.cos(angles[i])
    py = mount[1] + ranges[i] * math.sin(angles[i])
    return float(dist[i]), float(-math.atan2(py, px))
