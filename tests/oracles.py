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
  the paper, as a simulated plant for the identification tests;
- :func:`lyapunov`: V of eq. (34), for the stability tests of the compensator;
- :func:`impedance_step_response`: the closed-form step response of Z^-1 (eqs. 10-11);
- :func:`default_signals`, :func:`wait_for_stderr`: for tests that signal a child
  ``drake-mm`` process.
"""

from __future__ import annotations

import bisect
import math
import signal
import time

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


def _as_vector(name, value):
    a = np.asarray(value, dtype=float)
    assert a.ndim == 1, (name, a.shape)
    return a


def lyapunov(v_tilde, HM, chi_tilde, gamma):
    """Lyapunov function of the adaptive compensation (eq. 34).

    ``V = 1/2 v_tilde^T HM v_tilde + 1/2 chi_tilde^T gamma chi_tilde``.

    Parameters
    ----------
    v_tilde : array_like, shape (m,)
        Velocity error.
    HM : array_like, shape (m, m) or (m,)
        Symmetric positive definite matrix ``H M`` (full matrix or its
        diagonal).
    chi_tilde : array_like, shape (l,)
        Parameter error ``chi_hat - chi``.
    gamma : array_like, shape (l,), (l, l) or scalar
        Adaptation-gain matrix (diagonal or full).

    Returns
    -------
    V : float
    """
    v_tilde = _as_vector("v_tilde", v_tilde)
    chi_tilde = _as_vector("chi_tilde", chi_tilde)
    m, l = v_tilde.shape[0], chi_tilde.shape[0]
    HM = np.asarray(HM, dtype=float)
    if HM.shape == (m, m):
        Vv = v_tilde @ HM @ v_tilde
    elif HM.shape == (m,):
        Vv = v_tilde @ (HM * v_tilde)
    else:
        raise ValueError(f"HM must have shape ({m}, {m}) or ({m},), got shape {HM.shape}")
    gamma = np.asarray(gamma, dtype=float)
    if gamma.shape == (l, l):
        Vc = chi_tilde @ gamma @ chi_tilde
    else:
        Vc = chi_tilde @ (np.broadcast_to(gamma, (l,)).astype(float) * chi_tilde)
    return 0.5 * float(Vv) + 0.5 * float(Vc)  # eq. (34)


def impedance_step_response(t, f, I, B, K):
    """Analytic response of ``Z^-1`` from rest to a constant input applied at t = 0.

    Solves ``I y'' + B y' + K y = f`` with ``y(0) = y'(0) = 0``.  With
    ``w_n = sqrt(K / I)`` and ``zeta = B / (2 sqrt(K I))``:

    * under-damped (``zeta < 1``), ``w_d = w_n sqrt(1 - zeta^2)``:
      ``y = f/K [1 - e^{-zeta w_n t} (cos w_d t + zeta/sqrt(1-zeta^2) sin w_d t)]``
    * critically damped (``zeta = 1``, within 1e-9):
      ``y = f/K [1 - (1 + w_n t) e^{-w_n t}]``
    * over-damped (``zeta > 1``), poles ``s_{1,2} = -w_n (zeta -+ sqrt(zeta^2 - 1))``:
      ``y = f/K [1 + (s_2 e^{s_1 t} - s_1 e^{s_2 t}) / (s_1 - s_2)]``

    Intended as an independent reference for numerical integrations.

    Parameters
    ----------
    t : float or array_like
        Time(s) since the step (``y = 0`` for ``t < 0``).
    f : float or array_like
        Constant input(s), broadcast against ``t``.
    I, B, K : float
        Positive impedance constants.

    Returns
    -------
    y : float or ndarray
        Output, with the broadcast shape of ``t`` and ``f``.
    """
    I = float(I)
    B = float(B)
    K = float(K)
    t = np.asarray(t, dtype=float)
    tp = np.maximum(t, 0.0)
    wn = math.sqrt(K / I)
    zeta = B / (2.0 * math.sqrt(K * I))
    if abs(zeta - 1.0) <= 1e-9:
        s = 1.0 - (1.0 + wn * tp) * np.exp(-wn * tp)
    elif zeta < 1.0:
        root = math.sqrt(1.0 - zeta * zeta)
        wd = wn * root
        s = 1.0 - np.exp(-zeta * wn * tp) * (np.cos(wd * tp) + zeta / root * np.sin(wd * tp))
    else:
        root = math.sqrt(zeta * zeta - 1.0)
        s1 = -wn * (zeta - root)
        s2 = -wn * (zeta + root)
        s = 1.0 + (s2 * np.exp(s1 * tp) - s1 * np.exp(s2 * tp)) / (s1 - s2)
    y = np.asarray(f, dtype=float) / K * np.where(t < 0.0, 0.0, s)
    return y[()] if y.ndim == 0 else y


def default_signals():
    """In the child (``preexec_fn``): SIGINT, SIGTERM and SIGHUP back to their defaults.
    A child started while SIGINT is ignored (pytest run as a background job of a shell)
    inherits the ignore, and a program leaves an inherited ignore as it is (like nohup's
    SIGHUP)."""
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_DFL)


def wait_for_stderr(proc, text, timeout):
    """Read the child's stderr until a line holds ``text`` (at most ``timeout`` s, or
    until the child ends); assert it came; the lines read."""
    deadline, lines = time.time() + timeout, []
    while time.time() < deadline:
        line = proc.stderr.readline()
        lines.append(line)
        if text in line or (not line and proc.poll() is not None):
            break
    assert text in lines[-1], "".join(lines)
    return lines
