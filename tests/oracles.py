"""Test-only helpers: paths, a trajectory and a plant model that the product does not use.

They feed the product's code (the closest-point search, the reference blocks, the
identification) with curves and data whose answers are known by hand; nothing in
``drake_mm`` imports them.

- :class:`ParametricPath`: a :class:`drake_mm.control.laws.paths.Path` from callables
  ``P``, ``dP/ds``, ``d2P/ds2`` (circles, sinusoids, spirals written in the tests);
- :class:`PolylinePath`: an arc-length polyline (closest points by hand geometry: a
  projection onto a segment or a vertex);
- :class:`CallableTrajectory`: a :class:`drake_mm.control.laws.trajectories.Trajectory`
  from callables ``h_d(t)``, ``v_hd(t)``;
- :func:`platform_model_derivative`: the accelerations of the platform model (3) of
  the paper, as a simulated plant for the identification tests.
"""

from __future__ import annotations

import bisect

import numpy as np

from drake_mm.control.laws.paths import Path
from drake_mm.control.laws.trajectories import Trajectory


class ParametricPath(Path):
    """Path from callables ``s -> P(s)``, ``s -> dP/ds`` and ``s -> d2P/ds2`` on ``s_range``.

    The callables must be exact derivatives of each other (nothing is differentiated
    numerically).  ``dim`` is the length of ``P(s_min)``.
    """

    def __init__(self, P, dP, s_range, d2P):
        self._P, self._dP, self._d2P = P, dP, d2P
        self._set_range(*s_range)
        self.dim = np.asarray(P(self.s_min), dtype=float).size

    def _eval(self, s):
        return (np.asarray(self._P(s), dtype=float).reshape(self.dim),
                np.asarray(self._dP(s), dtype=float).reshape(self.dim),
                np.asarray(self._d2P(s), dtype=float).reshape(self.dim))

    def points(self, s):
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), self.s_min, self.s_max)
        return np.array([np.asarray(self._P(si), dtype=float).reshape(self.dim) for si in s])


class PolylinePath(Path):
    """Arc-length-parameterised polyline through ``points`` (N, m), ``s in [0, length]``.

    Consecutive duplicate points are dropped.  The tangent is the unit direction of the
    segment; at an interior vertex the following segment's (at ``s = length`` the last
    one's); ``d2P/ds2 = 0``.
    """

    def __init__(self, points):
        p = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 0.0])
        self.vertices = p[keep]
        assert self.vertices.shape[0] >= 2, "a polyline needs two distinct points"
        self.dim = self.vertices.shape[1]
        seg = np.diff(self.vertices, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        self._dirs = seg / seg_len[:, None]
        self.s_vertices = np.concatenate([[0.0], np.cumsum(seg_len)])
        self.length = float(self.s_vertices[-1])
        self._set_range(0.0, self.length)
        self._s_list = self.s_vertices.tolist()
        self._n_seg = len(seg_len)

    def _segment(self, s):
        return min(max(bisect.bisect_right(self._s_list, s) - 1, 0), self._n_seg - 1)

    def _eval(self, s):
        i = self._segment(s)
        d = self._dirs[i]
        return self.vertices[i] + (s - self._s_list[i]) * d, d.copy(), np.zeros(self.dim)

    def points(self, s):
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), self.s_min, self.s_max)
        i = np.clip(np.searchsorted(self.s_vertices, s, side="right") - 1, 0, self._n_seg - 1)
        return self.vertices[i] + (s - self.s_vertices[i])[:, None] * self._dirs[i]


class CallableTrajectory(Trajectory):
    """Trajectory from callables ``h_d(t)`` and its exact derivative ``v_hd(t)``.

    ``dim`` is the length of ``h_d(t0)``.
    """

    def __init__(self, h_d, v_hd, t0: float = 0.0):
        assert callable(h_d) and callable(v_hd), (h_d, v_hd)
        self._h_d, self._v_hd = h_d, v_hd
        self.dim = np.asarray(h_d(t0), dtype=float).size

    def _value(self, t):
        return self._h_d(t)

    def _derivative(self, t):
        return self._v_hd(t)


def platform_model_derivative(v, v_ref, chi):
    """``[u', omega']`` of the platform model (3) for the references ``v_ref``.

    The model, written from the paper (De La Cruz & Carelli's unicycle model)::

        theta_1 u' - theta_3 omega^2 + theta_4 u          = u_ref
        theta_2 omega' + theta_5 u omega + theta_6 omega  = omega_ref

    solved for the accelerations.  ``v``, ``v_ref``: at least ``[u, omega]``;
    ``chi = [theta_1 .. theta_6]`` with ``theta_1, theta_2 > 0``.
    """
    u, w = float(v[0]), float(v[1])
    th1, th2, th3, th4, th5, th6 = (float(x) for x in chi)
    assert th1 > 0 and th2 > 0, chi
    return np.array([(v_ref[0] + th3 * w * w - th4 * u) / th1,
                     (v_ref[1] - th5 * u * w - th6 * w) / th2])
