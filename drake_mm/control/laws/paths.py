"""Paths and the path-following references of the paper's section 3.3.

For path following the references of eqs. (4)-(5) are::

    h_d(t, s, h) = P(s),      s = argmin_s |P(s) - h|   (closest point),
    v_hd(t, s, h) = v_P(s, h) tangent to the path at P,
    h_tilde = P - h,          rho = |h_tilde|,

and in the experiment of sec. 5 the speed is ``|v_hd| = v_P / (1 + k1 |h_tilde|)``.
Note that here ``v_hd != dh_d/dt`` unless ``h_tilde = 0`` (sec. 3.3), so
``Upsilon = dh_d/dt - v_hd`` of eq. (23) is not zero.

Contents
--------
- :class:`Path` and the concrete :class:`SplinePath` (waypoints) and
  :class:`PaperPath` (the experiment's curve);
- :func:`closest_point_global` (the whole path: the first sample) and
  :func:`closest_point_local` (near the previous parameter, re-centring its window
  when needed), both pure functions: the loop's
  :class:`~drake_mm.control.systems.references.PathReference` keeps ``s`` in its
  Drake state and calls them;
- :func:`path_following_reference` returning ``(h_d, v_hd, rho)`` and
  :func:`path_following_acceleration`, the exact ``dv_hd/dt`` along the reference's
  own progress (for the kinematic controller's ``v_c_dot``).

The end of the path
-------------------
Over the last ``stop_distance`` metres (ours: :data:`DEFAULT_STOP_DISTANCE`) the
speed is multiplied by the braking factor ``b = sin(pi x / 2)``,
``x = (s_max - s) / Delta_s``, ``Delta_s = stop_distance / |P'(s_max)|`` (the
parameter span of ``stop_distance`` at the end's speed): ``b`` and its derivative are
continuous where braking starts (``b = 1``, ``db/ds = 0``) and ``b = 0`` at ``s_max``,
so ``v_hd`` falls to zero without a jump and, on an arc-length parameter, the
reference's deceleration stays below ``pi v_P^2 / (4 stop_distance)`` (0.063 m/s^2 for
0.2 m/s and 0.5 m; on another parameter times ``|P'(s_max)| / |P'(s)|`` over the braking
span).  Near the end the remaining distance decays like
``exp(-pi v_P t / (2 stop_distance))`` (1.6 s).

The closest-point search
------------------------
``f(s) = |P(s) - h|^2`` is sampled densely on an interval (one vectorised call of
:meth:`Path.points`), and the minimum next to the best sample is the root of
``g(s) = f'(s)/2 = (P - h).P'`` between that sample and the neighbour towards which
``f`` decreases, found by SciPy's bracketed root finder ``brentq`` (``g`` changes
sign there, negative to positive).  Bracketing the root of ``g`` rather than
minimising ``f`` gives ``s`` to ~1e-13 (a minimiser of ``f`` stops at ~1e-8, the
square root of the machine precision, where ``f`` is flat); on a path whose
tangent jumps (a polyline's vertex) ``brentq`` converges onto the jump, the
vertex.  The result is always clamped to ``[s_min, s_max]`` and never farther
from ``h`` than the best sample.

The *global* search samples the whole path and is meant for the first sample
only. Afterwards the *local* search uses the window
``[s_prev - window_back, s_prev + window_fwd]`` so that ``s`` moves
continuously along the path and never jumps to another branch of a path that
passes near itself (a hairpin, a spiral, a self-approaching curve). When the best
point is on an edge of the window that is not an end of the path (``f`` still
decreasing there), the window is re-centred on that point and the search repeated,
at most ``max_extensions`` times: a window that turned out too short for one
sample is not fatal, and ``s`` can advance at most
``(1 + max_extensions) window_fwd`` per call.

Choosing the window (parameter units, i.e. the units of ``s``):

- ``window_fwd`` should exceed the largest advance of the closest point between
  two calls: ``Delta s ~ |h_dot|_max * dt / min|P'|`` (with a safety factor of 2-5;
  it grows near the centre of curvature, where ``1 - kappa rho`` is small);
- ``window_back + window_fwd`` must be smaller than the parameter distance
  between two spatially close pieces of the path (the branches of a hairpin
  ``0.1`` m apart joined by a half circle of radius ``0.05`` m are at least
  ``pi * 0.05 = 0.157`` m of arc apart, at the very turn);
- ``n_samples`` must make the sample spacing smaller than about the radius of
  curvature divided by ``|P'|`` so that ``f`` is unimodal between samples.

For :class:`PaperPath` (``|P'|`` between 0.15 and 0.24 per unit of ``s``,
radius of curvature >= 0.65 m, no nearby branches) ``window_fwd=2.0``,
``window_back=1.0``, ``n_samples=33`` (about 0.3-0.5 m of path ahead, samples
every 0.014-0.022 m) suits control periods up to ~0.5 s. For :class:`SplinePath`
(roughly arc length) the window is in metres: e.g. ``window_fwd = 3 |h_dot|_max dt``
but below the closest-approach arc distance between branches.

Cost: a local search evaluates the path at its ``n_samples`` points; the global
search at 2001, which is why it is kept for the first sample.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from drake_mm.common.checks import finite_scalar as _finite_scalar
from drake_mm.common.checks import finite_vector as _finite_vector

__all__ = [
    "DEFAULT_MAX_EXTENSIONS",
    "Path",
    "SplinePath",
    "PaperPath",
    "closest_point_local",
    "closest_point_global",
    "path_following_reference",
    "path_following_acceleration",
    "path_following_references",
    "closest_point_local_body",
    "braking_factor",
    "DEFAULT_STOP_DISTANCE",
]

#: Re-centrings of the local search's window allowed per call.
DEFAULT_MAX_EXTENSIONS = 8

#: Braking distance before the end of a path, m (ours; see the module docstring).
DEFAULT_STOP_DISTANCE = 0.5


# ----------------------------------------------------------------------------
# validation helpers
# ----------------------------------------------------------------------------
def _positive_scalar(name: str, value) -> float:
    x = _finite_scalar(name, value)
    if x <= 0.0:
        raise ValueError(f"{name} must be > 0, got {x!r}")
    return x


def _nonnegative_scalar(name: str, value) -> float:
    x = _finite_scalar(name, value)
    if x < 0.0:
        raise ValueError(f"{name} must be >= 0, got {x!r}")
    return x


def _int_at_least(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise ValueError(f"{name} must be >= {low}, got {value!r}")
    return int(value)


def _point_array(name: str, points) -> np.ndarray:
    """(N, m) finite array with consecutive duplicates removed, N >= 2."""
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (N, m) array of reals, got {points!r}") from None
    if p.ndim != 2 or p.shape[1] < 1:
        raise ValueError(f"{name} must have shape (N, m), got {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = np.argwhere(~np.isfinite(p))[0]
        raise ValueError(f"{name} must be finite, got {p[bad[0]]!r} at row {bad[0]}")
    if p.shape[0] >= 2:
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 0.0])
        p = p[keep]
    if p.shape[0] < 2:
        raise ValueError(
            f"{name} must contain at least two distinct points (zero-length path), got {p.shape[0]}")
    return p


# ----------------------------------------------------------------------------
# paths
# ----------------------------------------------------------------------------
class Path(ABC):
    """A path ``P(s)``, ``s in [s_min, s_max]``, in an ``m``-dimensional space.

    Subclasses implement :meth:`_eval` (``P``, ``dP/ds`` and ``d2P/ds2`` at an
    in-range float ``s``; the closest-point search uses ``P`` and ``dP/ds``) and the
    vectorised :meth:`points` (the dense sampling of the search); they may override
    :meth:`residual` and :meth:`squared_distances`, what the search evaluates, with
    ``P`` written out (:class:`PaperPath` does).

    Attributes
    ----------
    dim : int
        Dimension ``m``.
    s_min, s_max : float
        Parameter range, ``s_min < s_max``.
    """

    dim: int
    s_min: float
    s_max: float

    # -- public, validated ---------------------------------------------------
    def point(self, s: float) -> np.ndarray:
        """``P(s)``, shape ``(m,)``; ``s`` is clamped to ``[s_min, s_max]``."""
        return self._eval(self._clamp(s))[0]

    def tangent(self, s: float) -> np.ndarray:
        """``dP/ds (s)``, shape ``(m,)`` (not normalised)."""
        return self._eval(self._clamp(s))[1]

    def second_derivative(self, s: float) -> np.ndarray:
        """``d2P/ds2 (s)``, shape ``(m,)``."""
        return self._eval(self._clamp(s))[2]

    @functools.cached_property
    def _end_speed(self) -> float:
        """``|P'(s_max)|`` (at least 1e-12): the braking span's scale, computed once."""
        return max(float(np.linalg.norm(self.tangent(self.s_max))), 1e-12)

    def unit_tangent(self, s: float) -> np.ndarray:
        """``dP/ds / |dP/ds|``; raises ValueError where ``dP/ds = 0``."""
        return _unit_tangent(self.tangent(s), s)[0]

    # -- to implement ----------------------------------------------------------
    @abstractmethod
    def _eval(self, s: float):
        """``(P, dP/ds, d2P/ds2)``, each of shape ``(m,)``, at an in-range float ``s``
        (no checks)."""

    @abstractmethod
    def points(self, s) -> np.ndarray:
        """``P`` at an array of parameters (clamped to the range), shape ``(N, m)``."""

    def _point_and_tangent(self, s):
        """``(P, dP/ds)`` at an in-range float ``s`` (no checks)."""
        p, d, _ = self._eval(s)
        return p, d

    # -- what the closest-point search evaluates (in-range s, no checks) -----------
    def residual(self, s, h) -> float:
        """``g(s) = (P(s) - h) . P'(s)``, half the derivative of ``|P(s) - h|^2``.

        Parameters
        ----------
        s : float
            Path parameter in ``[s_min, s_max]`` (not checked).
        h : ndarray, shape (m,)
            The point whose closest point is searched for (not checked).

        Returns
        -------
        float
            ``g(s)``; the closest-point search finds its root next to the best of
            :meth:`squared_distances`'s samples.
        """
        p, d = self._point_and_tangent(s)
        return float((p - h) @ d)

    def squared_distances(self, s, h) -> np.ndarray:
        """``|P(s_k) - h|^2`` at an array of parameters (the search's samples).

        Parameters
        ----------
        s : ndarray, shape (N,)
            Path parameters in ``[s_min, s_max]`` (not checked).
        h : ndarray, shape (m,)
            The point whose closest point is searched for (not checked).

        Returns
        -------
        ndarray, shape (N,)
        """
        return np.sum((self.points(s) - h) ** 2, axis=1)

    # -- helpers ---------------------------------------------------------------
    def _clamp(self, s) -> float:
        s = _finite_scalar("s", s)
        return min(max(s, self.s_min), self.s_max)

    def _set_range(self, s_min, s_max):
        s_min = _finite_scalar("s_range[0]", s_min)
        s_max = _finite_scalar("s_range[1]", s_max)
        if not s_max > s_min:
            raise ValueError(f"s_range must have s_min < s_max, got ({s_min!r}, {s_max!r})")
        self.s_min, self.s_max = s_min, s_max


class SplinePath(Path):
    """Smooth (C2) natural cubic spline through ``points`` on chord length.

    The parameter is the cumulative chord length ``s_k = sum |p_j - p_(j-1)|``
    of the waypoints, ``s in [0, s_k[-1]]``; it approximates, but is not
    exactly, arc length. Natural end conditions (``P'' = 0`` at both ends);
    with two points the path is the straight segment.  The spline is SciPy's
    ``CubicSpline(knots, points, bc_type="natural")``.

    Parameters
    ----------
    points : array_like, shape (N, m)
        Waypoints; consecutive duplicates are dropped.

    Attributes
    ----------
    waypoints : ndarray, shape (N, m)
        The waypoints kept (consecutive duplicates dropped).
    knots : ndarray, shape (N,)
        Their parameters ``s_k`` (cumulative chord length).

    Raises
    ------
    ValueError
        Non-finite points or fewer than two distinct points.
    """

    def __init__(self, points):
        y = _point_array("points", points)
        self.waypoints = y
        self.dim = y.shape[1]
        chords = np.linalg.norm(np.diff(y, axis=0), axis=1)
        self.knots = np.concatenate([[0.0], np.cumsum(chords)])
        self._set_range(0.0, float(self.knots[-1]))
        self._spline = CubicSpline(self.knots, y, axis=0, bc_type="natural")
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    def _eval(self, s):
        return self._spline(s), self._d1(s), self._d2(s)

    def _point_and_tangent(self, s):
        return self._spline(s), self._d1(s)

    def points(self, s):
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), self.s_min, self.s_max)
        return self._spline(s)


class PaperPath(Path):
    """A path like experiment 2's trajectory (sec. 5, path-following experiment).

    ``P(s) = [a s, b sin(pi s / T), z]`` with the defaults
    ``[0.15 s, sin(pi s / 17), 0.47]`` m: the curve of
    :class:`~drake_mm.control.laws.trajectories.PaperTrajectory` with the time ``t``
    replaced by the path parameter ``s`` (which has no time meaning here: the
    progress along the path is set by ``v_P`` and ``k1`` of
    :func:`path_following_reference`). ``s`` is *not* arc length:
    ``|dP/ds| = sqrt(a^2 + (b pi/T)^2 cos^2(pi s/T))``, between 0.15 and 0.238
    with the defaults.

    Parameters
    ----------
    a, b, period_factor, z : float
        As in :class:`~drake_mm.control.laws.trajectories.PaperTrajectory`
        (0.15, 1.0, 17.0, 0.47).
    s_range : (float, float)
        Parameter range; the default ``(0, 68)`` is two periods of the sinusoid,
        x from 0 to 10.2 m (the paper does not give the path's length).
    """

    def __init__(self, a: float = 0.15, b: float = 1.0, period_factor: float = 17.0,
                 z: float = 0.47, s_range=(0.0, 68.0)):
        self.a = _finite_scalar("a", a)
        self.b = _finite_scalar("b", b)
        self.period_factor = _positive_scalar("period_factor", period_factor)
        self.z = _finite_scalar("z", z)
        if self.a == 0.0 and self.b == 0.0:
            raise ValueError("a and b are both zero: the path is a single point")
        try:
            s_min, s_max = s_range
        except (TypeError, ValueError):
            raise ValueError(f"s_range must be a pair (s_min, s_max), got {s_range!r}") from None
        self._set_range(s_min, s_max)
        self.dim = 3
        self._w = math.pi / self.period_factor

    def _eval(self, s):
        sn, cs = math.sin(self._w * s), math.cos(self._w * s)
        bw = self.b * self._w
        return (np.array([self.a * s, self.b * sn, self.z]), np.array([self.a, bw * cs, 0.0]),
                np.array([0.0, -bw * self._w * sn, 0.0]))

    def residual(self, s, h) -> float:
        # g(s) of Path.residual with the P and P' of _eval written out (scalar math)
        w_s = self._w * s
        return (self.a * (self.a * s - h[0])
                + self.b * self._w * math.cos(w_s) * (self.b * math.sin(w_s) - h[1]))

    def squared_distances(self, s, h) -> np.ndarray:
        # Path.squared_distances with the P of _eval written out (no (N, 3) array)
        return ((self.a * s - h[0]) ** 2 + (self.b * np.sin(self._w * s) - h[1]) ** 2
                + (self.z - h[2]) ** 2)

    def points(self, s):
        # the P of _eval, vectorised (the dense sampling of the search)
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), self.s_min, self.s_max)
        return np.stack([self.a * s, self.b * np.sin(self._w * s), np.full_like(s, self.z)], axis=1)


# ----------------------------------------------------------------------------
# closest point
# ----------------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _unit_grid(n_samples: int) -> np.ndarray:
    """``n_samples`` equally spaced points on [0, 1] (read-only, made once per size)."""
    grid = np.linspace(0.0, 1.0, n_samples)
    grid.flags.writeable = False
    return grid


def _closest_on_interval(path: Path, h: np.ndarray, lo: float, hi: float, n_samples: int) -> float:
    """Dense sampling of f(s) = |P(s) - h|^2 on [lo, hi], then the root of g = f'/2
    next to the best sample (SciPy's brentq on a bracket where g goes - to +)."""
    ss = lo + (hi - lo) * _unit_grid(n_samples)  # np.linspace(lo, hi, n_samples)
    f_k = path.squared_distances(ss, h)
    k = int(np.argmin(f_k))
    s_k = float(ss[k])
    g_k = path.residual(s_k, h)  # g = f'/2
    if k == 0 and g_k >= 0.0:
        return lo  # f increasing away from the window's start: minimum at lo
    if k == n_samples - 1 and g_k <= 0.0:
        return hi  # f still decreasing at the window's end: minimum at hi
    if g_k == 0.0:
        return min(max(s_k, path.s_min), path.s_max)
    # From the best sample f decreases on the side where g < 0 (ahead) or g > 0
    # (behind), yet is not lower at that neighbour: the minimum lies in between.
    other = float(ss[k + 1] if g_k < 0.0 else ss[k - 1])
    a, b = (s_k, other) if g_k < 0.0 else (other, s_k)
    g_a = g_k if g_k < 0.0 else path.residual(a, h)
    g_b = path.residual(b, h) if g_k < 0.0 else g_k
    if not (g_a < 0.0 < g_b):
        # f is not unimodal between the samples (more than one extremum there): the
        # best sample is the answer
        return min(max(s_k, path.s_min), path.s_max)
    tol = 1e-13 * max(1.0, hi - lo, abs(lo), abs(hi))
    s = brentq(path.residual, a, b, args=(h,), xtol=tol, rtol=4 * np.finfo(float).eps)
    if not float(np.sum((path.point(s) - h) ** 2)) <= f_k[k]:
        s = s_k  # never worse than the best sample
    return min(max(s, path.s_min), path.s_max)


def _check_h(path: Path, h) -> np.ndarray:
    if not isinstance(path, Path):
        raise ValueError(f"path must be a drake_mm.control.laws.paths.Path, got {type(path).__name__}")
    return _finite_vector("h", h, path.dim)


def closest_point_local(path: Path, h, s_prev: float, window_back: float,
                        window_fwd: float, n_samples: int = 33,
                        max_extensions: int = DEFAULT_MAX_EXTENSIONS) -> float:
    """Closest point of ``path`` to ``h`` near ``s_prev`` (pure function).

    Searches ``[max(s_min, s_prev - window_back), min(s_max, s_prev + window_fwd)]``:
    ``n_samples`` equally spaced samples of ``f(s) = |P(s) - h|^2``, then the root of
    ``f'`` next to the best one (SciPy's ``brentq``).  If the answer is on an edge
    of the window that is not an end of the path, the window is re-centred there and
    the search repeated, at most ``max_extensions`` times.  See the module
    docstring for the choice of the window.

    This is the search the loop's
    :class:`~drake_mm.control.systems.references.PathReference` runs at every sample,
    with its ``s`` (Drake state) as ``s_prev``.

    Parameters
    ----------
    path : Path
    h : array_like, shape (m,)
        Current end-effector position.
    s_prev : float
        Previous path parameter (clamped into ``[s_min, s_max]``).
    window_back, window_fwd : float
        Non-negative extent of the window behind and ahead of ``s_prev``, in
        units of ``s``; not both zero.
    n_samples : int
        Samples on the window, >= 3.
    max_extensions : int
        Re-centrings allowed, >= 0 (0: the window only).

    Returns
    -------
    float
        ``s`` in ``[s_min, s_max]``; ``h_d = path.point(s)``.
    """
    h = _check_h(path, h)
    s = _finite_scalar("s_prev", s_prev)
    wb = _nonnegative_scalar("window_back", window_back)
    wf = _nonnegative_scalar("window_fwd", window_fwd)
    if wb + wf <= 0.0:
        raise ValueError(f"window_back + window_fwd must be > 0, got {wb!r} + {wf!r}")
    n = _int_at_least("n_samples", n_samples, 3)
    extensions = _int_at_least("max_extensions", max_extensions, 0)
    return closest_point_local_body(path, h, s, wb, wf, n, extensions)


def closest_point_local_body(path: Path, h, s_prev, wb, wf, n, extensions) -> float:
    """The body of :func:`closest_point_local` (arguments valid, not checked: what the
    loop's PathReference calls at every sample)."""
    s_min, s_max = path.s_min, path.s_max
    s = min(max(s_prev, s_min), s_max)
    for _ in range(extensions + 1):
        lo = max(s_min, s - wb)
        hi = min(s_max, s + wf)
        if hi <= lo:  # window collapsed onto an end of the path
            return lo
        s_new = _closest_on_interval(path, h, lo, hi, n)
        # f still decreasing past an inner edge of the window: re-centre there
        at_inner_edge = ((s_new >= hi and hi < s_max and s_new > s)
                         or (s_new <= lo and lo > s_min and s_new < s))
        s = s_new
        if not at_inner_edge:
            break
    return s


def closest_point_global(path: Path, h, n_samples: int = 2001) -> float:
    """Closest point of ``path`` to ``h`` over the whole path (first sample only).

    Dense sampling of ``[s_min, s_max]`` with ``n_samples`` points, then the same
    bracketed root of ``f'`` as :func:`closest_point_local`. On a path passing near
    itself the answer may be on either branch: use it to initialise, then
    track with :func:`closest_point_local`.

    Returns
    -------
    float
        ``s`` in ``[s_min, s_max]``.
    """
    h = _check_h(path, h)
    n = _int_at_least("n_samples", n_samples, 3)
    return _closest_on_interval(path, h, path.s_min, path.s_max, n)


# ----------------------------------------------------------------------------
# references
# ----------------------------------------------------------------------------
def braking_factor(path: Path, s: float, stop_distance: float) -> tuple[float, float]:
    """``(b, db/ds)`` of the end-of-path braking (module docstring, "The end of the path").

    ``b = sin(pi x / 2)`` with ``x = min(1, (s_max - s) / Delta_s)``,
    ``Delta_s = stop_distance / |P'(s_max)|``; ``stop_distance = 0``: no braking
    (``b = 1`` before the end, 0 at it).
    """
    if s >= path.s_max:
        return 0.0, 0.0
    if stop_distance <= 0.0:
        return 1.0, 0.0
    span = stop_distance / path._end_speed
    x = (path.s_max - s) / span
    if x >= 1.0:
        return 1.0, 0.0
    return math.sin(0.5 * math.pi * x), -0.5 * math.pi / span * math.cos(0.5 * math.pi * x)


def path_following_reference(path: Path, s: float, h, v_P: float, k1: float,
                             stop_distance: float = 0.0
                             ) -> tuple[np.ndarray, np.ndarray, float]:
    """Path-following references (sec. 3.3 and the experiment of sec. 5).

    ``h_d = P(s)``, ``h_tilde = h_d - h``, ``rho = |h_tilde|`` and
    ``v_hd = b(s) v_P / (1 + k1 |h_tilde|) * P'(s) / |P'(s)|`` (tangent to the path),
    ``b`` the braking factor of :func:`braking_factor` (1 with ``stop_distance = 0``).
    At the end of the path (``s >= s_max``) ``v_hd = 0``, so the robot comes to
    rest on ``P(s_max)``; with ``stop_distance > 0`` it gets there smoothly. ``s`` is
    clamped into ``[s_min, s_max]``.

    Parameters
    ----------
    path : Path
    s : float
        Path parameter of the closest point (from :func:`closest_point_local` or
        :func:`closest_point_global`).
    h : array_like, shape (m,)
        Current end-effector position.
    v_P : float
        Desired speed on the path [m/s], > 0.
    k1 : float
        Speed-reduction gain [1/m], >= 0 (0: constant speed v_P).
    stop_distance : float
        Braking distance before the end [m], >= 0 (0: ``v_hd`` drops to zero at
        ``s_max``).

    Returns
    -------
    h_d : ndarray, shape (m,)
    v_hd : ndarray, shape (m,)
    rho : float
        Distance from ``h`` to ``P(s)``.
    """
    h = _check_h(path, h)
    s = _finite_scalar("s", s)
    v_P = _positive_scalar("v_P", v_P)
    k1 = _nonnegative_scalar("k1", k1)  # k1 = 0: constant speed v_P
    stop_distance = _nonnegative_scalar("stop_distance", stop_distance)
    return path_following_references(path, s, h, v_P, k1, stop_distance)[:3]


def path_following_references(path: Path, s, h, v_P, k1, stop_distance):
    """``(h_d, v_hd, rho, a_hd)`` of :func:`path_following_reference` and
    :func:`path_following_acceleration` (with this rho) from one evaluation of P and its
    derivatives at ``s`` (arguments valid, not checked; ``s`` clamped)."""
    s = min(max(s, path.s_min), path.s_max)
    h_d, d1, d2 = path._eval(s)
    rho = float(np.linalg.norm(h_d - h))
    b, db_ds = braking_factor(path, s, stop_distance)
    if b == 0.0:  # end of the path: stop on P(s_max)
        return h_d, np.zeros(path.dim), rho, np.zeros(path.dim)
    T, n1 = _unit_tangent(d1, s)
    V = v_P / (1.0 + k1 * rho)
    v_hd = T * (b * V)                                         # |v_hd| = b v_P/(1 + k1|h~|)
    return h_d, v_hd, rho, _a_hd(T, n1, d2, b, db_ds, V)


def _unit_tangent(d1, s):
    """``(P'/|P'|, |P'|)``; ValueError where ``P' = 0``."""
    n1 = float(np.linalg.norm(d1))
    if not n1 > 0.0:
        raise ValueError(f"path tangent dP/ds is zero at s={s!r}: no direction for v_hd")
    return d1 / n1, n1


def _a_hd(T, n1, d2, b, db_ds, V):
    """``a_hd = ds/dt (V db/ds T + V b dT/ds)`` (:func:`path_following_acceleration`)."""
    dT_ds = (d2 - T * float(T @ d2)) / n1
    s_dot = V * b / n1
    return s_dot * (V * db_ds * T + V * b * dT_ds)


def path_following_acceleration(path: Path, s: float, rho: float, v_P: float, k1: float,
                                stop_distance: float = 0.0) -> np.ndarray:
    """``a_hd = dv_hd/dt`` of :func:`path_following_reference` along its own progress.

    The reference moves along the path at its speed, ``ds/dt = |v_hd| / |P'(s)|``,
    with ``rho`` constant (its nominal motion, ``h`` on the offset curve); then, with
    ``T = P'/|P'|``, ``V = v_P / (1 + k1 rho)`` and the braking factor ``b(s)``::

        a_hd = ds/dt (V db/ds T + V b dT/ds),   dT/ds = (P'' - T (T . P'')) / |P'|.

    Zero at the end of the path.  Returns an ndarray of shape (m,).
    """
    s = min(max(_finite_scalar("s", s), path.s_min), path.s_max)
    rho = _nonnegative_scalar("rho", rho)
    v_P = _positive_scalar("v_P", v_P)
    k1 = _nonnegative_scalar("k1", k1)
    stop_distance = _nonnegative_scalar("stop_distance", stop_distance)
    b, db_ds = braking_factor(path, s, stop_distance)
    if b == 0.0:
        return np.zeros(path.dim)
    _, d1, d2 = path._eval(s)
    T, n1 = _unit_tangent(d1, s)
    return _a_hd(T, n1, d2, b, db_ds, v_P / (1.0 + k1 * rho))
