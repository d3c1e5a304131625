"""Signed distances between vertical prisms, in closed form, for many poses at once.

A *prism* here is a box or a cylinder whose axis is vertical: a rectangle (centre,
half-sizes, yaw) or a circle (centre, radius) in the floor's plane, times an interval
[z_lo, z_hi].  The platform's collision box and the obstacles of a scenario are prisms
(:func:`prism`), so their distance is that of two plane figures and two intervals:

* separated both in the plane (distance d_xy > 0) and in height (gap d_z > 0): the
  distance is sqrt(d_xy^2 + d_z^2); separated in one only: that one's distance;
* overlapping in both: the prisms overlap and the value returned is <= 0 (for a
  circle and a rectangle max(d_xy, d_z), the depth of the overlap along the cheaper of
  the horizontal and vertical directions; for two rectangles at most that); it is only
  ever compared with 0 here.

In the plane: a circle's distance to a rectangle is the distance from its centre to the
rectangle (negative inside: minus the distance to the nearest side) minus its radius;
two rectangles overlap exactly when none of their four side normals separates them,
and when they are apart the closest points include a corner of one of them, so their
distance is the smallest distance from a corner of one to the other.

These are the distances the scene graph computes for the same shapes (to its own
rounding); :class:`drake_mm.pipeline.collisions.CollisionMonitor` uses them to decide
which samples need the scene graph at all.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.geometry import Box, Cylinder

#: How far from vertical a prism's axis may be (the cosine's distance from 1).
VERTICAL = 1e-12


@dataclasses.dataclass(frozen=True)
class Prism:
    """A vertical prism: ``kind`` "box" (half-sizes ``a``, ``b`` along its own x, y,
    turned by ``yaw``) or "cylinder" (radius ``a``); centre (``x``, ``y``) and height
    interval [``z_lo``, ``z_hi``], in the frame it was given in."""

    kind: str
    a: float
    b: float
    x: float
    y: float
    yaw: float
    z_lo: float
    z_hi: float


def prism(shape, X) -> Prism | None:
    """The prism of a pydrake Box or Cylinder at pose ``X`` (RigidTransform), or None if
    it is another shape or its axis is not vertical."""
    R = X.rotation().matrix()
    if abs(R[2, 2] - 1.0) > VERTICAL:
        return None
    yaw = math.atan2(R[1, 0], R[0, 0])
    x, y, z = X.translation()
    if isinstance(shape, Box):
        a, b, h = shape.width() / 2, shape.depth() / 2, shape.height() / 2
        return Prism("box", a, b, x, y, yaw, z - h, z + h)
    if isinstance(shape, Cylinder):
        h = shape.length() / 2
        return Prism("cylinder", shape.radius(), shape.radius(), x, y, 0.0, z - h, z + h)
    return None


def _point_to_rectangle(px, py, a, b):
    """Signed distance from points (px, py), in a rectangle's frame, to the rectangle
    [-a, a] x [-b, b] (negative inside)."""
    dx, dy = np.abs(px) - a, np.abs(py) - b
    outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
    return outside + np.minimum(np.maximum(dx, dy), 0.0)


def _to_frame(px, py, x, y, c, s):
    """Points (px, py) in the frame at (x, y) turned by the angle of cosine c, sine s."""
    dx, dy = px - x, py - y
    return c * dx + s * dy, -s * dx + c * dy


_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def _corners(x, y, c, s, a, b):
    """The corners of rectangles (centres, cosines and sines of their yaws, half-sizes:
    arrays that broadcast together), stacked along a new first axis of 4."""
    u = _SIGNS[:, 0].reshape((4,) + (1,) * np.ndim(x)) * a
    v = _SIGNS[:, 1].reshape((4,) + (1,) * np.ndim(x)) * b
    return x + c * u - s * v, y + s * u + c * v


def _projected_half(c_axis, s_axis, c, s, a, b):
    """Half the extent of rectangles (yaw cosine c, sine s, half-sizes a, b) along the
    unit axis (c_axis, s_axis)."""
    return a * np.abs(c_axis * c + s_axis * s) + b * np.abs(-c_axis * s + s_axis * c)


def _rectangles_overlap(x1, y1, c1, s1, a1, b1, x2, y2, c2, s2, a2, b2):
    """Whether rectangles overlap: no side normal of either separates them."""
    overlap = True
    for ux, uy in ((c1, s1), (-s1, c1), (c2, s2), (-s2, c2)):
        gap = np.abs((x1 - x2) * ux + (y1 - y2) * uy)
        reach = (_projected_half(ux, uy, c1, s1, a1, b1)
                 + _projected_half(ux, uy, c2, s2, a2, b2))
        overlap = overlap & (gap <= reach)
    return overlap


@dataclasses.dataclass(frozen=True)
class Stack:
    """Fixed prisms as arrays of shape (1, O), for :func:`prism_distances`."""

    a: np.ndarray
    b: np.ndarray
    x: np.ndarray
    y: np.ndarray
    c: np.ndarray           # cosine and sine of the yaw
    s: np.ndarray
    z_lo: np.ndarray
    z_hi: np.ndarray
    cylinder: np.ndarray    # bool
    any_cylinder: bool
    all_cylinders: bool
    radius: np.ndarray      # of the circle round each in the plane


def stack(others) -> Stack:
    """The list of fixed prisms ``others`` as a :class:`Stack`."""
    f = np.array([[o.a, o.b, o.x, o.y, math.cos(o.yaw), math.sin(o.yaw), o.z_lo, o.z_hi]
                  for o in others], dtype=float).reshape(-1, 8).T.reshape(8, 1, -1)
    cylinder = np.array([[o.kind == "cylinder" for o in others]], dtype=bool)
    radius = np.where(cylinder, f[0], np.hypot(f[0], f[1]))
    return Stack(*f, cylinder=cylinder, any_cylinder=bool(cylinder.any()),
                 all_cylinders=bool(cylinder.all()), radius=radius)


def lower_bounds(box: Prism, x, y, yaw, others: Stack) -> np.ndarray:
    """Lower bounds of :func:`prism_distances`, cheaper: the distances between the
    prisms' circumscribed circles in the plane (a prism lies within its circle, and two
    prisms are at least as far apart as their shadows on the floor), shape (n, O)."""
    x, y, yaw = (np.reshape(np.asarray(v, dtype=float), (-1, 1)) for v in (x, y, yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    bx, by = x + (c * box.x - s * box.y), y + (s * box.x + c * box.y)
    return np.hypot(bx - others.x, by - others.y) - (math.hypot(box.a, box.b)
                                                      + others.radius)


def prism_distances(box: Prism, x, y, yaw, z: float, others) -> np.ndarray:
    """Signed distances between the box prism ``box`` of a moving frame and fixed
    prisms (see the module docstring; negative or 0: they overlap).

    Parameters
    ----------
    box : the moving box, in the moving frame.
    x, y, yaw : arrays of n: the moving frame's poses on the floor.
    z : the moving frame's height.
    others : list of O :class:`Prism` (boxes and cylinders), in the world, or their
        :func:`stack`.

    Returns
    -------
    ndarray, shape (n, O)
    """
    o = others if isinstance(others, Stack) else stack(others)
    x, y, yaw = (np.reshape(np.asarray(v, dtype=float), (-1, 1)) for v in (x, y, yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    bx, by = x + (c * box.x - s * box.y), y + (s * box.x + c * box.y)    # (n, 1)
    if box.yaw:
        c, s = np.cos(yaw + box.yaw), np.sin(yaw + box.yaw)
    if o.any_cylinder:
        px, py = _to_frame(o.x, o.y, bx, by, c, s)
        d_xy = _point_to_rectangle(px, py, box.a, box.b) - o.a
    if not o.all_cylinders:
        cx, cy = _corners(bx, by, c, s, box.a, box.b)                    # (4, n, 1)
        mine = _point_to_rectangle(*_to_frame(cx, cy, o.x, o.y, o.c, o.s), o.a, o.b)
        cx, cy = _corners(o.x, o.y, o.c, o.s, o.a, o.b)                  # (4, 1, O)
        theirs = _point_to_rectangle(*_to_frame(cx, cy, bx, by, c, s), box.a, box.b)
        d = np.minimum(mine.min(axis=0), theirs.min(axis=0))
        # Overlapping (the corners may all lie outside the other, as in a cross): <= 0.
        overlap = _rectangles_overlap(bx, by, c, s, box.a, box.b, o.x, o.y, o.c, o.s,
                                      o.a, o.b)
        d = np.where(overlap, np.minimum(d, 0.0), d)
        d_xy = np.where(o.cylinder, d_xy, d) if o.any_cylinder else d
    d_z = np.maximum(o.z_lo - (z + box.z_hi), (z + box.z_lo) - o.z_hi)   # (1, O)
    if np.all(d_z == 0.0):
        return d_xy
    return np.where(d_z > 0.0, np.where(d_xy > 0.0, np.hypot(np.maximum(d_xy, 0.0), d_z),
                                        d_z),
                    np.where((d_z < 0.0) & (d_xy <= 0.0), np.maximum(d_xy, d_z), d_xy))
