"""Plane geometry of footprints on the floor: convex polygons and circles.

A shape is ``("poly", (N, 2) counter-clockwise vertices)`` or
``("circle", centre (2,), radius)``.  Overlap is strict: shapes that only touch do
not overlap.
"""

import math

import numpy as np
from scipy.spatial import ConvexHull

_EPS = 1e-12


def convex_hull(points) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (SciPy's Qhull), shape (K, 2)."""
    pts = np.unique(np.round(np.asarray(points, dtype=float), 12), axis=0)
    if len(pts) <= 2:
        return pts
    return pts[ConvexHull(pts).vertices]  # 2-D hulls come counter-clockwise


def rectangle(center, size, yaw) -> np.ndarray:
    """Corners of a ``size[0] x size[1]`` rectangle centred at ``center``, turned by yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    hx, hy = size[0] / 2, size[1] / 2
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return np.asarray(center, dtype=float) + corners @ R.T


def _poly_poly(a, b) -> bool:
    for poly in (a, b):
        for i in range(len(poly)):
            e = poly[(i + 1) % len(poly)] - poly[i]
            nrm = np.array([-e[1], e[0]])
            pa, pb = a @ nrm, b @ nrm
            if pa.max() <= pb.min() + _EPS or pb.max() <= pa.min() + _EPS:
                return False  # a separating axis
    return True


def _poly_circle(poly, c, r) -> bool:
    c = np.asarray(c, dtype=float)
    inside = True
    dmin = math.inf
    for i in range(len(poly)):
        p0, p1 = poly[i], poly[(i + 1) % len(poly)]
        e = p1 - p0
        t = np.clip(np.dot(c - p0, e) / max(np.dot(e, e), 1e-300), 0.0, 1.0)
        dmin = min(dmin, float(np.linalg.norm(c - (p0 + t * e))))
        if e[0] * (c[1] - p0[1]) - e[1] * (c[0] - p0[0]) < 0:  # CCW polygon: right of edge
            inside = False
    return inside or dmin < r - _EPS


def overlap(s1, s2) -> bool:
    """True when two shapes overlap (separating-axis test for polygons)."""
    if s1[0] == "poly" and s2[0] == "poly":
        return _poly_poly(s1[1], s2[1])
    if s1[0] == "circle" and s2[0] == "circle":
        return float(np.linalg.norm(np.subtract(s1[1], s2[1]))) < s1[2] + s2[2] - _EPS
    poly, circ = (s1, s2) if s1[0] == "poly" else (s2, s1)
    return _poly_circle(poly[1], circ[1], circ[2])


def place(shape, x, y, psi):
    """A shape given in a body frame, placed at pose (x, y, psi) in the world."""
    c, s = math.cos(psi), math.sin(psi)
    R = np.array([[c, -s], [s, c]])
    t = np.array([x, y])
    if shape[0] == "poly":
        return ("poly", shape[1] @ R.T + t)
    return ("circle", R @ shape[1] + t, shape[2])
