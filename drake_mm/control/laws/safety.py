"""The safety layer's laws (ours): velocity dampers on the platform and the closest safe command.

The paper's avoidance (eqs. 10-12) is a preference in the null space of the task; it
loses to the task exactly when the robot is close.  The safety layer makes contact
impossible instead, with the standard *velocity damper* (Faverjon & Tournassoud 1987):
for an obstacle point o and the closest point p of the robot to it, with
``d = |p - o|`` and ``n = (p - o) / d``, inside the influence distance ``d_i``

    d_dot = n^T J_p(q) v  >=  -xi (d - d_s) / (d_i - d_s)                          (S1)

(``d_s`` the safety distance, ``xi`` the largest approach speed, reached at d = d_i).
At d = d_s the bound is 0: the robot may no longer approach; below it, it must move
away.  (S1) is linear in the command v, so the command closest to eq. (8)'s v_c

    v_s = argmin (v - v_c)^T M (v - v_c)   s.t.  A v >= b,  |v_j| <= limit_j       (S2)
    M = diag(W) + rho J^T J

is a small convex QP.  ``rho J^T J`` is the task's slack: the task equation
``J v = J v_c + s`` carries a slack s weighted by rho, so the tracking task yields
(the end effector keeps its line where the null space allows: the arm makes up for the
platform going round) and the dampers and limits never do.

For a point fixed on the platform at body coordinates (p_x, p_y) from its reference
point, the velocity in the platform's frame is ``[u - omega p_y, omega p_x]`` (eq. 1),
so with n written in the platform's frame the row of (S1) is

    a = [n_x, n_y p_x - n_x p_y, 0, ..., 0]                                         (S3)

For the platform's footprint (a convex rectangle) the derivative of the distance is
exactly ``n^T`` times the velocity of the closest point (the closest point may slide
along the boundary, but that motion is tangent to it).

Floats only; every function takes numpy arrays and returns new ones.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bounds_of", "within", "damper_bound", "footprint_closest", "platform_damper_rows", "perimeter_bins",
           "reduce_rows", "task_metric", "project_one", "feasible", "closed_form_command"]

#: Tolerance (m/s, rad/s) of a command satisfying a constraint row or a limit.
FEASIBILITY_TOL = 1e-9


def damper_bound(d, d_i: float, d_s: float, xi: float):
    """The right-hand side of (S1): ``-xi (d - d_s) / (d_i - d_s)`` (m/s), per distance.

    Positive below ``d_s`` (the robot must move away), 0 at ``d_s``, ``-xi`` at ``d_i``.
    """
    return -xi * (np.asarray(d, dtype=float) - d_s) / (d_i - d_s)


def footprint_closest(points_B, footprint):
    """The closest point of the footprint rectangle to each point, and the distance.

    Parameters
    ----------
    points_B : (n, 2) points in the platform's frame (m).
    footprint : (cx, cy, half_x, half_y), the rectangle in the platform's frame.

    Returns
    -------
    closest : (n, 2) the closest points of the rectangle (on its boundary for outside
        points; the point itself for a point inside).
    d : (n,) distances (0 inside or on the boundary).
    """
    cx, cy, hx, hy = footprint
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    closest = np.column_stack([np.clip(p[:, 0], cx - hx, cx + hx),
                               np.clip(p[:, 1], cy - hy, cy + hy)])
    d = np.hypot(p[:, 0] - closest[:, 0], p[:, 1] - closest[:, 1])
    return closest, d


def platform_damper_rows(points_B, footprint, nv: int, d_i: float, d_s: float, xi: float):
    """The rows (S3) and bounds (S1) of the points within ``d_i`` of the footprint.

    Parameters
    ----------
    points_B : (n, 2) obstacle points in the platform's frame (m).
    footprint : (cx, cy, half_x, half_y) of the platform (m).
    nv : size of the command v = [u, omega, theta_dot...].
    d_i, d_s, xi : influence distance (m), safety distance (m), approach speed (m/s).

    Returns
    -------
    A : (m, nv) rows of ``A v >= b`` (m <= n: only the points with d < d_i).
    b : (m,) bounds.
    d : (m,) the points' distances from the footprint (0: touching or inside).
    closest : (m, 2) the footprint's closest points (platform frame).
    index : (m,) indices of the points kept, into ``points_B``.
    """
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    closest, d = footprint_closest(p, footprint)
    index = np.flatnonzero(d < d_i)
    closest, d, p = closest[index], d[index], p[index]
    A = np.zeros((len(index), nv))
    with np.errstate(invalid="ignore", divide="ignore"):
        n = (closest - p) / d[:, None]          # from the obstacle point to the robot
    n[d <= 0.0] = 0.0                            # no direction: contact (handled by caller)
    A[:, 0] = n[:, 0]
    A[:, 1] = n[:, 1] * closest[:, 0] - n[:, 0] * closest[:, 1]
    return A, damper_bound(d, d_i, d_s, xi), d, closest, index


def perimeter_bins(closest, footprint, n_bins: int) -> np.ndarray:
    """The bin (0 .. n_bins-1) of each footprint point along the rectangle's perimeter.

    The perimeter is walked counter-clockwise from the front-right corner; a bin is an
    arc of equal length.  Points of one bin are guarded by the nearest of them
    (:func:`reduce_rows`): a wall along a side gives one row per stretch of the side, so
    a turn that swings a corner into it is still seen.
    """
    cx, cy, hx, hy = footprint
    x, y = closest[:, 0] - cx, closest[:, 1] - cy
    w, h = 2.0 * hx, 2.0 * hy
    tol = 1e-9 * max(hx, hy)
    # Side by side (front, left, back, right), each from its counter-clockwise start.
    s = np.where(np.abs(x - hx) <= tol, y + hy,
        np.where(np.abs(y - hy) <= tol, h + (hx - x),
        np.where(np.abs(x + hx) <= tol, h + w + (hy - y), 2 * h + w + (x + hx))))
    perimeter = 2.0 * (w + h)
    return np.minimum((s / perimeter * n_bins).astype(int), n_bins - 1)


def reduce_rows(bins, d) -> np.ndarray:
    """Indices keeping, in each bin, the row of the smallest distance."""
    bins = np.asarray(bins)
    order = np.lexsort((np.asarray(d), bins))          # by bin, then distance
    first = np.ones(len(order), dtype=bool)
    first[1:] = bins[order][1:] != bins[order][:-1]
    return order[first]


def task_metric(W, J, rho: float) -> np.ndarray:
    """M = diag(W) + rho J^T J of (S2): the W metric of eq. (7) plus the task's slack."""
    J = np.asarray(J, dtype=float)
    return np.diag(np.asarray(W, dtype=float)) + rho * J.T @ J


def project_one(v_c, a, b: float, M) -> np.ndarray:
    """The closest point to ``v_c`` in the M metric of the half-space ``a^T v >= b``.

    ``v_c`` itself if it satisfies it, else ``v_c + M^-1 a (b - a^T v_c) / (a^T M^-1 a)``
    (the exact solution of (S2) with this one constraint and no limits); None when
    ``a = 0`` and ``v_c`` violates it (no command satisfies it).
    """
    v_c = np.asarray(v_c, dtype=float)
    a = np.asarray(a, dtype=float)
    gap = b - a @ v_c
    if gap <= 0.0:
        return v_c.copy()
    Minv_a = np.linalg.solve(M, a)
    norm = a @ Minv_a
    if not norm > 1e-300:          # a = 0: no command changes this distance
        return None
    return v_c + Minv_a * (gap / norm)


def bounds_of(limits):
    """``(lower, upper)`` of the command: ``limits`` given as (n,) magnitudes (``|v| <=
    limits``) or already as a pair ``(lower, upper)``."""
    if isinstance(limits, tuple):
        return np.asarray(limits[0], dtype=float), np.asarray(limits[1], dtype=float)
    limits = np.asarray(limits, dtype=float)
    return -limits, limits


def within(v, limits, tol: float = FEASIBILITY_TOL) -> bool:
    """Whether ``v`` lies within the bounds ``limits`` (:func:`bounds_of`)."""
    lower, upper = bounds_of(limits)
    return bool(np.all(v >= lower - tol) and np.all(v <= upper + tol))


def feasible(v, A, b, limits, tol: float = FEASIBILITY_TOL) -> bool:
    """Whether ``v`` satisfies every row of ``A v >= b`` and the bounds ``limits``
    (:func:`bounds_of`: ``|v| <= limits``, or ``(lower, upper)``)."""
    v = np.asarray(v, dtype=float)
    return bool(np.all(A @ v >= b - tol) and within(v, limits, tol))


def closed_form_command(v_c, A, b, M, limits):
    """The exact solution of (S2) when one constraint (or none) is active, else None.

    ``v_c`` if it is feasible.  Otherwise, for each violated row alone, the projection of
    :func:`project_one`; the first that satisfies every other row and the limits is the
    solution of the whole QP (it minimises the cost over a larger set, one half-space,
    and lies in the smaller one).  None when no single row does: the QP must be solved.
    """
    v_c = np.asarray(v_c, dtype=float)
    if feasible(v_c, A, b, limits):
        return v_c.copy()
    if not within(v_c, limits):
        return None
    violated = np.flatnonzero(A @ v_c < b - FEASIBILITY_TOL)
    for i in violated[np.argsort(A[violated] @ v_c - b[violated])]:   # worst first
        v = project_one(v_c, A[i], b[i], M)
        if v is not None and feasible(v, A, b, limits):
            return v
    return None
