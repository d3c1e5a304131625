"""Time-parameterised references of the paper's section 3.1 and 3.2.

For *point stabilisation* (sec. 3.1) and *trajectory tracking* (sec. 3.2) the
references of eqs. (4)-(5) depend on time only::

    h_d(t, s, h) = h_d(t),        v_hd(t, s, h) = dh_d/dt (t).

Every class here returns the desired end-effector position ``h_d`` (shape
``(m,)``) from :meth:`Trajectory.value` and its **exact** time derivative
``v_hd`` from :meth:`Trajectory.derivative` -- analytic or from the polynomial
coefficients, never a finite difference, so that ``Upsilon = dh_d/dt - v_hd`` of
eq. (23) is zero for these two motion problems, as the paper's Cases 1 and 2
assume.

Plain numpy; :class:`PiecewisePolynomialTrajectory` is a thin adapter around
``pydrake.trajectories.PiecewisePolynomial``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Callable

import numpy as np

from drake_mm.common.checks import finite_scalar as _finite_scalar
from drake_mm.common.checks import finite_vector as _finite_vector

__all__ = [
    "Trajectory",
    "CallableTrajectory",
    "PaperTrajectory",
    "PiecewisePolynomialTrajectory",
    "ConstantPoint",
]


class Trajectory(ABC):
    """A desired end-effector trajectory ``h_d(t)`` with exact ``v_hd(t)``.

    Subclasses implement :meth:`_value` and :meth:`_derivative`; the public
    :meth:`value` and :meth:`derivative` validate ``t`` and the result.

    Attributes
    ----------
    dim : int
        Dimension ``m`` of the operational space (3 in the paper's experiments).
    """

    dim: int

    def value(self, t: float) -> np.ndarray:
        """Desired position ``h_d(t)``, shape ``(m,)`` (eq. (4))."""
        t = _finite_scalar("t", t)
        return _finite_vector(f"h_d(t={t!r})", self._value(t), self.dim)

    def derivative(self, t: float) -> np.ndarray:
        """Desired velocity ``v_hd(t) = dh_d/dt (t)``, shape ``(m,)`` (eq. (5), sec. 3.2)."""
        t = _finite_scalar("t", t)
        return _finite_vector(f"v_hd(t={t!r})", self._derivative(t), self.dim)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(h_d(t), v_hd(t))``."""
        return self.value(t), self.derivative(t)

    @abstractmethod
    def _value(self, t: float) -> np.ndarray: ...

    @abstractmethod
    def _derivative(self, t: float) -> np.ndarray: ...


class CallableTrajectory(Trajectory):
    """Trajectory from two user callables ``h_d(t)`` and ``v_hd(t)``.

    Parameters
    ----------
    h_d : callable
        ``t -> (m,)`` desired position.
    v_hd : callable
        ``t -> (m,)`` its exact time derivative. It is the caller's job that
        ``v_hd`` really is ``dh_d/dt``; nothing is differentiated numerically.
    t0 : float, optional
        Time at which both callables are probed once at construction to fix
        ``m`` and check that they agree in shape (default 0).

    Raises
    ------
    ValueError
        If a callable is not callable, or returns a non-finite value or a
        vector of the wrong shape.
    """

    def __init__(self, h_d: Callable[[float], np.ndarray],
                 v_hd: Callable[[float], np.ndarray], t0: float = 0.0):
        if not callable(h_d):
            raise ValueError(f"h_d must be callable, got {h_d!r}")
        if not callable(v_hd):
            raise ValueError(f"v_hd must be callable, got {v_hd!r}")
        self._h_d = h_d
        self._v_hd = v_hd
        t0 = _finite_scalar("t0", t0)
        self.dim = _finite_vector(f"h_d(t0={t0!r})", h_d(t0)).size
        _finite_vector(f"v_hd(t0={t0!r})", v_hd(t0), self.dim)

    def _value(self, t):
        return self._h_d(t)

    def _derivative(self, t):
        return self._v_hd(t)


class PaperTrajectory(Trajectory):
    """Experiment 2's trajectory (sec. 5): ``h_d(t) = [a t, b sin(pi t / T), z]``.

    With the defaults this is the paper's ``h_d(t) = [0.15 t, sin(pi t/17), 0.47]`` m,
    and the exact derivative is ``v_hd(t) = [a, (b pi / T) cos(pi t / T), 0]``.

    Parameters
    ----------
    a : float
        Forward speed along x [m/s] (0.15).
    b : float
        Amplitude of the lateral sinusoid [m] (1.0).
    period_factor : float
        ``T`` in ``sin(pi t / T)`` [s]; the sinusoid's period is ``2 T`` (17.0).
    z : float
        Constant height [m] (0.47).
    """

    def __init__(self, a: float = 0.15, b: float = 1.0,
                 period_factor: float = 17.0, z: float = 0.47):
        self.a = _finite_scalar("a", a)
        self.b = _finite_scalar("b", b)
        self.period_factor = _finite_scalar("period_factor", period_factor)
        if self.period_factor <= 0.0:
            raise ValueError(f"period_factor must be > 0, got {self.period_factor!r}")
        self.z = _finite_scalar("z", z)
        self.dim = 3

    def _value(self, t):
        w = math.pi / self.period_factor
        return np.array([self.a * t, self.b * math.sin(w * t), self.z])

    def _derivative(self, t):
        w = math.pi / self.period_factor
        return np.array([self.a, self.b * w * math.cos(w * t), 0.0])


class PiecewisePolynomialTrajectory(Trajectory):
    """Adapter for a ``pydrake.trajectories.PiecewisePolynomial`` column vector.

    ``v_hd`` comes from ``pp.derivative(1)`` (exact polynomial derivative).
    Outside ``[pp.start_time(), pp.end_time()]`` Drake holds the end value, so
    here ``h_d`` is held too and ``v_hd = 0`` there (the derivative of the held
    value), which keeps ``v_hd = dh_d/dt`` everywhere except at the two kinks.

    Parameters
    ----------
    pp : pydrake.trajectories.PiecewisePolynomial
        An ``m x 1`` piecewise polynomial of time.

    Raises
    ------
    ValueError
        If ``pp`` is not an ``m x 1`` PiecewisePolynomial.
    """

    def __init__(self, pp):
        from pydrake.trajectories import PiecewisePolynomial

        if not isinstance(pp, PiecewisePolynomial):
            raise ValueError(f"pp must be a pydrake PiecewisePolynomial, got {type(pp).__name__}")
        if pp.cols() != 1 or pp.rows() < 1:
            raise ValueError(f"pp must be an m x 1 column trajectory, got {pp.rows()} x {pp.cols()}")
        self.pp = pp
        self._dpp = pp.derivative(1)
        self.dim = int(pp.rows())
        self.start_time = float(pp.start_time())
        self.end_time = float(pp.end_time())

    @classmethod
    def from_waypoints(cls, times, points, method: str = "cubic_c2",
                       v_start=None, v_end=None) -> "PiecewisePolynomialTrajectory":
        """Cubic spline through waypoints.

        Parameters
        ----------
        times : array_like, shape (N,)
            Strictly increasing, finite break times.
        points : array_like, shape (N, m)
            One waypoint ``h_d(times[k])`` per row.
        method : {"cubic_c2", "cubic_shape_preserving"}
            ``"cubic_c2"``: ``PiecewisePolynomial.CubicWithContinuousSecondDerivatives``
            (not-a-knot ends, N >= 3; with ``v_start`` and ``v_end`` given the end
            velocities are clamped instead, N >= 2).
            ``"cubic_shape_preserving"``: ``PiecewisePolynomial.CubicShapePreserving``
            (C1, no overshoot between waypoints, N >= 3).
        v_start, v_end : array_like, shape (m,), optional
            End velocities, both or neither. ``"cubic_c2"``: any values.
            ``"cubic_shape_preserving"``: only zeros (Drake's
            ``zero_end_point_derivatives=True``); omitted, Drake picks them.

        Returns
        -------
        PiecewisePolynomialTrajectory
        """
        from pydrake.trajectories import PiecewisePolynomial

        times = np.asarray(times, dtype=float)
        if times.ndim != 1:
            raise ValueError(f"times must be 1-D, got shape {times.shape}")
        if not np.all(np.isfinite(times)):
            raise ValueError(f"times must be finite, got {times!r}")
        if times.size < 2 or np.any(np.diff(times) <= 0.0):
            raise ValueError(f"times must be strictly increasing with at least 2 entries, got {times!r}")
        pts = np.asarray(points, dtype=float)
        if pts.ndim == 1:
            pts = pts[:, None]
        if pts.ndim != 2 or pts.shape[0] != times.size:
            raise ValueError(f"points must have shape (len(times)={times.size}, m), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"points must be finite, got {pts!r}")
        m = pts.shape[1]
        if (v_start is None) != (v_end is None):
            raise ValueError("v_start and v_end must be given together")
        samples = pts.T.copy()  # Drake: one column per break
        if method == "cubic_c2":
            if v_start is not None:
                v0 = _finite_vector("v_start", v_start, m).reshape(m, 1)
                v1 = _finite_vector("v_end", v_end, m).reshape(m, 1)
                pp = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                    times, samples, v0, v1)
            else:
                if times.size < 3:
                    raise ValueError(
                        f"method='cubic_c2' without end velocities needs >= 3 waypoints, got {times.size}")
                pp = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                    times, samples, periodic_end_condition=False)
        elif method == "cubic_shape_preserving":
            if times.size < 3:
                raise ValueError(
                    f"method='cubic_shape_preserving' needs >= 3 waypoints, got {times.size}")
            zero_ends = False
            if v_start is not None:
                v0 = _finite_vector("v_start", v_start, m)
                v1 = _finite_vector("v_end", v_end, m)
                if np.any(v0 != 0.0) or np.any(v1 != 0.0):
                    raise ValueError(
                        "method='cubic_shape_preserving' supports only zero end velocities, "
                        f"got v_start={v0!r}, v_end={v1!r}")
                zero_ends = True
            pp = PiecewisePolynomial.CubicShapePreserving(
                times, samples, zero_end_point_derivatives=zero_ends)
        else:
            raise ValueError(
                f"method must be 'cubic_c2' or 'cubic_shape_preserving', got {method!r}")
        return cls(pp)

    def _value(self, t):
        t = min(max(t, self.start_time), self.end_time)
        return self.pp.value(t).reshape(-1)

    def _derivative(self, t):
        if t < self.start_time or t > self.end_time:
            return np.zeros(self.dim)  # value is held outside the time span
        return self._dpp.value(t).reshape(-1)


class ConstantPoint(Trajectory):
    """Point stabilisation (sec. 3.1): ``h_d`` constant, ``v_hd = dh_d/dt = 0``.

    Parameters
    ----------
    h_d : array_like, shape (m,)
        Fixed desired end-effector position, e.g. ``[3, -2, 0.55]`` m (experiment 1).
    """

    def __init__(self, h_d):
        self.h_d = _finite_vector("h_d", h_d).copy()
        self.h_d.setflags(write=False)
        self.dim = self.h_d.size

    def _value(self, t):
        return self.h_d.copy()

    def _derivative(self, t):
        return np.zeros(self.dim)
