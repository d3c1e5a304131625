"""Orientation tasks (ours): the rows h_or appended to the position task h of eq. (8).

:class:`ToolAxisTask` points a tool axis along a fixed world direction (2 rows);
:class:`FullOrientationTask` holds the whole end-effector orientation at ``R_d``
(3 rows, for arms of 6 joints or more).  Each gives its error ``h_tilde_or`` and its
Jacobian rows ``J_or`` in the conventions of
:mod:`drake_mm.control.laws.kinematic_control` (``v = [u, omega, theta_dot]``).
"""

from __future__ import annotations

import math

import numpy as np

from drake_mm.common.checks import finite_vector

__all__ = ["ToolAxisTask", "FullOrientationTask", "rotation_log", "right_jacobian_inverse"]


# ----------------------------------------------------------------------------
# orientation task: the tool axis pointing along a direction
# ----------------------------------------------------------------------------
def _orthonormal_complement(target):
    """(2, 3): two unit vectors orthogonal to the unit vector ``target`` and each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(target[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(target, helper)
    e1 /= np.linalg.norm(e1)
    return np.vstack([e1, np.cross(target, e1)])


class ToolAxisTask:
    """The orientation part h_or of the task h = [h_pos, h_or] (ours): a tool axis
    pointing along a fixed world direction.

    With ``a = R_WE axis`` the tool axis in the world (``R_WE`` the end-effector frame's
    orientation, ``axis`` the tool axis in that frame) and ``e1, e2`` two unit vectors
    orthogonal to the target direction ``t``, the orientation output is
    ``h_or = [e1 . a, e2 . a]`` and its desired value 0 (the tool points along ``t``):
    ``h_tilde_or = -h_or``, ``h_or_dot = J_or v`` with ``J_or = -E^T [a]x J_omega``
    (``a_dot = omega x a``, ``omega = J_omega v``).

    Why this error: a pointing task has 2 degrees of freedom (the turn about the axis is
    free), so two rows keep J of eq. (8) full row rank (the three components of ``a``
    or of ``a x t`` would give a rank-deficient 3-row J, and eq. (7) would not exist);
    ``|h_or| = sin(angle between a and t)``, so near the target the error is the angle
    itself, and the two rows are smooth everywhere.  It is unambiguous in the hemisphere
    ``a . t > 0`` (the start must lie there; the validation checks it).

    Parameters
    ----------
    axis : array_like, shape (3,)
        The tool axis in the end-effector frame (normalised here).
    target : array_like, shape (3,)
        The direction in the world it must point along (e.g. ``[0, 0, -1]``: down).
    """

    m = 2

    def __init__(self, axis, target):
        axis = finite_vector("axis", axis, 3)
        target = finite_vector("target", target, 3)
        for name, v in (("axis", axis), ("target", target)):
            if not (np.all(np.isfinite(v)) and np.linalg.norm(v) > 1e-9):
                raise ValueError(f"{name} must be a finite non-zero 3-vector, got {v!r}")
        self.axis = axis / np.linalg.norm(axis)
        self.target = target / np.linalg.norm(target)
        self.E = _orthonormal_complement(self.target)  # rows e1, e2

    def tool_axis(self, R_WE):
        """``a = R_WE axis``, the tool axis in the world."""
        return np.asarray(R_WE, dtype=float) @ self.axis

    def h_or(self, R_WE):
        """``[e1 . a, e2 . a]``, shape (2,); zero when the axis points along the target."""
        return self.E @ self.tool_axis(R_WE)

    def jacobian(self, R_WE, J_omega):
        """``J_or = E (omega x a)/omega = -E [a]x J_omega``, shape (2, n)."""
        a = self.tool_axis(R_WE)
        a_cross = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        return -self.E @ a_cross @ np.asarray(J_omega, dtype=float)

    def alignment(self, R_WE) -> float:
        """``a . t``: 1 on target, > 0 in the hemisphere where the error is unambiguous."""
        return float(self.tool_axis(R_WE) @ self.target)

    def error(self, R_WE):
        """The task error of eq. (8), ``h_tilde_or = 0 - h_or``, shape (2,)."""
        return -self.h_or(R_WE)


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation_log(R):
    """The rotation vector ``e`` (axis times angle, angle in [0, pi]) of a rotation
    matrix: ``R = exp([e]x)``."""
    from pydrake.math import RotationMatrix

    aa = RotationMatrix(np.asarray(R, dtype=float)).ToAngleAxis()
    return np.asarray(aa.axis()) * aa.angle()


def right_jacobian_inverse(e):
    """``J_r(e)^-1`` of SO(3): ``d/dt Exp(e) = Exp(e) [J_r(e) e_dot]x``;
    ``J_r^-1 = I + [e]x / 2 + (1/theta^2 - (1 + cos theta) / (2 theta sin theta)) [e]x^2``
    (the last coefficient 1/12 + theta^2/720 for small theta)."""
    e = np.asarray(e, dtype=float)
    theta = float(np.linalg.norm(e))
    E = _skew(e)
    if theta < 1e-4:
        c = 1.0 / 12.0 + theta * theta / 720.0
    else:
        c = 1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    return np.eye(3) + 0.5 * E + c * (E @ E)


class FullOrientationTask:
    """The orientation part of h = [h_pos, h_or] (ours): the whole end-effector
    orientation held at a fixed ``R_d`` (m = 3 rows; for arms of 6 joints or more).

    Error: the rotation vector ``h_tilde_or = e = log(R_d R^T)`` (world frame) of the
    rotation that takes the end effector to ``R_d`` -- zero exactly on target, its norm
    the angle left, and, unlike Euler-angle differences, free of singularities short of
    pi.  Its exact rate is ``e_dot = -J_r(e)^-1 omega`` (``R_d`` fixed;
    :func:`right_jacobian_inverse`), so eq. (8)'s rows are ``J_or = J_r(e)^-1 J_omega``
    (``e_dot = 0 - J_or v``, the convention of the position rows).  Defined for angles
    below pi (the validation asks the start to be below 170 deg).

    Parameters
    ----------
    R_d : array_like, shape (3, 3)
        The desired orientation of the end-effector frame in the world.
    """

    m = 3

    def __init__(self, R_d):
        from pydrake.math import RotationMatrix

        self.R_d = RotationMatrix(np.asarray(R_d, dtype=float)).matrix()  # checks it

    def error(self, R_WE):
        """``e = log(R_d R^T)``, shape (3,)."""
        return rotation_log(self.R_d @ np.asarray(R_WE, dtype=float).T)

    def jacobian(self, R_WE, J_omega):
        """``J_or = J_r(e)^-1 J_omega``, shape (3, n)."""
        return right_jacobian_inverse(self.error(R_WE)) @ np.asarray(J_omega, dtype=float)

    def angle(self, R_WE) -> float:
        """The angle left to ``R_d`` (rad)."""
        return float(np.linalg.norm(self.error(R_WE)))
