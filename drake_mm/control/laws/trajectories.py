"""Time-parameterised references of the paper's section 3.1 and 3.2.

For *point stabilisation* (sec. 3.1) and *trajectory tracking* (sec. 3.2) the
references of eqs. (4)-(5) depend on time only::

    h_d(t, s, h) = h_d(t),        v_hd(t, s, h) = dh_d/dt (t).

Every class here returns the desired end-effector position ``h_d`` (shape
``(m,)``) from :meth:`Trajectory.value` and its **exact** time derivative
``v_hd`` from :meth:`Trajectory.derivative` -- analytic or from the polynomial
coefficients, never a finite difference, so that ``Upsilon = dh_d/dt - v_hd`` of
eq. (23) is zero for these two motion problems, as the paper's Cases 1 and 2
assume.  :meth:`Trajectory.acceleration` is ``dv_hd/dt``, exact as well for the
classes here; the kinematic controller's exact ``v_c_dot`` uses it.

Plain numpy; :class:`PiecewisePolynomialTrajectory` is a thin adapter around
``pydrake.trajectories.PiecewisePolynomial``.  :class:`PaperTrajectory` and
:class:`ConstantPoint` also run on a ``pydrake.symbolic`` time variable
(:meth:`Trajectory.expressions`): the C++ reference block is generated from them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from drake_mm.common.checks import finite_scalar as _finite_scalar
from drake_mm.common.checks import finite_vector as _finite_vector

__all__ = [
    "Trajectory",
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

    def acceleration(self, t: float) -> np.ndarray:
        """Desired acceleration ``a_hd(t) = dv_hd/dt (t)``, shape ``(m,)``.

        Exact in the classes of this module.  A subclass that does not override
        :meth:`_acceleration` gets the central difference of :meth:`derivative` over
        ``t +- 1e-6 s`` (the derivative of its smooth ``v_hd`` at one instant).
        """
        t = _finite_scalar("t", t)
        return _finite_vector(f"a_hd(t={t!r})", self._acceleration(t), self.dim)

    def expressions(self, t):
        """``[h_d; v_hd; a_hd]`` (3 m entries) as functions of a ``pydrake.symbolic``
        time variable ``t``: the same ``_value``, ``_derivative`` and ``_acceleration``
        called on ``t`` (for the C++ reference block).  Raises TypeError or ValueError
        where a subclass's formulas need a float."""
        # numpy's object loop reports a floating-point flag pydrake's sin/cos leave set;
        # the expressions are exact (tests/test_systems_references.py).
        with np.errstate(invalid="ignore"):
            return np.concatenate([np.asarray(f(t), dtype=object).reshape(-1) for f in
                                   (self._value, self._derivative, self._acceleration)])

    @abstractmethod
    def _value(self, t: float) -> np.ndarray: ...

    @abstractmethod
    def _derivative(self, t: float) -> np.ndarray: ...

    def _acceleration(self, t: float) -> np.ndarray:
        dt = 1e-6
        return (np.asarray(self._derivative(t + dt), float)
                - np.asarray(self._derivative(t - dt), float)) / (2 * dt)


class PaperTrajectory(Trajectory):
    """Experiment 2's trajectory (sec. 5): ``h_d(t) = [a t, b sin(pi t / T), z]``.

    With the defaults this is the paper's ``h_d(t) = [0.15 t, sin(pi t/17), 0.47]`` m,
    and the exact derivatives are ``v_hd(t) = [a, (b pi / T) cos(pi t / T), 0]`` and
    ``a_hd(t) = [0, -b (pi / T)^2 sin(pi t / T), 0]``.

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

    # np.sin / np.cos: on a float t, and on a pydrake.symbolic time variable for the
    # C++ reference block (drake_mm.control.systems.references.make_trajectory_reference).
    def _value(self, t):
        w = math.pi / self.period_factor
        return np.array([self.a * t, self.b * np.sin(w * t), self.z])

    def _derivative(self, t):
        w = math.pi / self.period_factor
        return np.array([self.a, self.b * w * np.cos(w * t), 0.0])

    def _acceleration(self, t):
        w = math.pi / self.period_factor
        return np.array([0.0, -self.b * w * w * np.sin(w * t), 0.0])


class PiecewisePolynomialTrajectory(Trajectory):
    """Adapter for a ``pydrake.trajectories.PiecewisePolynomial`` column vector.

    ``v_hd`` comes from ``pp.derivative(1)`` (exact polynomial derivative).
    Outside ``[pp.start_time(), pp.end_time()]`` Drake holds the end value, so
    here ``h_d`` is held too and ``v_hd = 0`` there (the derivative of the held
    value), which keeps ``v_hd = dh_d/dt`` everywhere except at the two kinks
    (none with ``from_waypoints(..., ends="rest")``, whose end velocities are zero).
    ``a_hd`` comes from ``pp.derivative(2)`` (0 outside the time span).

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
        self._ddpp = pp.derivative(2)
        self.dim = int(pp.rows())
        self.start_time = float(pp.start_time())
        self.end_time = float(pp.end_time())

    @classmethod
    def from_waypoints(cls, times, points, ends: str = "not_a_knot"
                       ) -> "PiecewisePolynomialTrajectory":
        """C2 cubic spline through waypoints
        (``PiecewisePolynomial.CubicWithContinuousSecondDerivatives``).

        Parameters
        ----------
        times : array_like, shape (N,)
            Strictly increasing, finite break times, N >= 3 (N >= 2 with
            ``ends="rest"``).
        points : array_like, shape (N, m)
            One waypoint ``h_d(times[k])`` per row.
        ends : "not_a_knot" or "rest"
            ``"rest"``: clamped ends with zero velocity, so the trajectory starts and
            stops at rest -- ``v_hd`` is continuous at the end time, where ``h_d`` is
            then held (the deceleration into the last waypoint is the spline's own
            last piece).  ``"not_a_knot"``: the spline's end velocities are free, and
            ``v_hd`` jumps to 0 at the end time.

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
        if ends not in ("not_a_knot", "rest"):
            raise ValueError(f"ends must be 'not_a_knot' or 'rest', got {ends!r}")
        if times.size < 3 and ends == "not_a_knot":
            raise ValueError(f"a not-a-knot cubic spline needs >= 3 waypoints, got {times.size}")
        pts = np.asarray(points, dtype=float)
        if pts.ndim == 1:
            pts = pts[:, None]
        if pts.ndim != 2 or pts.shape[0] != times.size:
            raise ValueError(f"points must have shape (len(times)={times.size}, m), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"points must be finite, got {pts!r}")
        if ends == "rest":
            zero = np.zeros((pts.shape[1], 1))
            return cls(PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                times, pts.T.copy(), zero, zero))  # v_hd = 0 at both ends
        return cls(PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
            times, pts.T.copy(), periodic_end_condition=False))  # one column per break

    def _value(self, t):
        t = min(max(t, self.start_time), self.end_time)
        return self.pp.value(t).reshape(-1)

    def _derivative(self, t):
        if t < self.start_time or t > self.end_time:
            return np.zeros(self.dim)  # value is held outside the time span
        return self._dpp.value(t).reshape(-1)

    def _acceleration(self, t):
        if t < self.start_time or t > self.end_time:
            return np.zeros(self.dim)
        return self._ddpp.value(t).reshape(-1)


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

    def _acceleration(self, t):
        return np.zeros(self.dim)
