"""Plane geometry of footprints on the floor: convex polygons and circles.

A shape is ``("poly", (N, 2) counter-clockwise vertices)`` or
``("circle", centre (2,), radius)``.  Overlap is strict: shapes that only touch do
not overlap.

The numerics are library code: hulls are SciPy's Qhull; the overlap of two polygons
is the Chebyshev centre (deepest point) of their intersection and the overlap of a
polygon and a circle the projection of the centre onto the polygon, both on Drake's
convex sets (``pydrake.geometry.optimization.HPolyhedron``, solved by the LP/QP
solvers that come with Drake, to about 1e-9 m).
"""

import math

import numpy as np
from pydrake.geometry.optimization import HPolyhedron, VPolytope
from scipy.spatial import ConvexHull

#: Depth (m) below which two shapes count as touching, not overlapping (above the
#: solvers' ~1e-9 m accuracy, far below any size on the floor; ours).
OVERLAP_TOLERANCE = 1e-7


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


def _polyhedron(poly) -> HPolyhedron:
    """The convex polygon (N, 2) as Drake's H-representation {x : A x <= b}."""
    return HPolyhedron(VPolytope(np.asarray(poly, dtype=float).T))


def _poly_poly(a, b) -> bool:
    """Strict overlap of two convex polygons: the deepest point of their intersection
    (its Chebyshev centre) lies more than OVERLAP_TOLERANCE inside both."""
    both = _polyhedron(a).Intersection(_polyhedron(b))
    if both.IsEmpty():
        return False
    centre = both.ChebyshevCenter()
    A, rhs = both.A(), both.b()
    depth = np.min((rhs - A @ centre) / np.linalg.norm(A, axis=1))
    return bool(depth > OVERLAP_TOLERANCE)


def _poly_circle(poly, c, r) -> bool:
    """Strict overlap of a convex polygon and a circle: the centre is nearer to the
    polygon (its projection onto it; 0 inside) than r - OVERLAP_TOLERANCE."""
    c = np.asarray(c, dtype=float).reshape(2, 1)
    distance, _ = _polyhedron(poly).Projection(c)
    return bool(float(distance[0]) < r - OVERLAP_TOLERANCE)


def overlap(s1, s2) -> bool:
    """True when two shapes overlap (touching is not overlapping).

    Parameters
    ----------
    s1, s2 : ``("poly", (N, 2) vertices of a convex polygon)`` or
        ``("circle", centre (2,), radius)``.
    """
    if s1[0] == "poly" and s2[0] == "poly":
        return _poly_poly(s1[1], s2[1])
    if s1[0] == "circle" and s2[0] == "circle":
        gap = float(np.linalg.norm(np.subtract(s1[1], s2[1]))) - (s1[2] + s2[2])
        return gap < -OVERLAP_TOLERANCE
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
