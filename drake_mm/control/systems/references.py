"""Reference sources h_d, v_hd for the three motion problems (paper section 3).

The one kinematic controller serves point stabilisation, trajectory tracking and
path following; only these blocks differ.

- :class:`TrajectoryReference`: h_d(t) and v_hd = dh_d/dt (exact) from a
  :class:`drake_mm.control.laws.trajectories.Trajectory`; a constant point
  (:class:`~drake_mm.control.laws.trajectories.ConstantPoint`) is point stabilisation.
- :class:`PathReference`: h_d = the closest point of the path to h,
  v_hd tangent there with |v_hd| = v_P / (1 + k1 |h_tilde|).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_mm.common.errors import NonFiniteSignal, check_finite
from drake_mm.control.laws.paths import (
    closest_point_global,
    closest_point_local,
    path_following_reference,
)


class TrajectoryReference(LeafSystem):
    """h_d(t) and v_hd(t) = dh_d/dt of a trajectory (sections 3.1, 3.2).

    Output ports
    ------------
    h_d : (m,) desired end-effector position (m)
    v_hd : (m,) desired end-effector velocity (m/s), the exact derivative.
    """

    def __init__(self, trajectory):
        super().__init__()
        self._traj = trajectory
        self._memo_t, self._memo = None, None
        m = len(np.atleast_1d(trajectory.value(0.0)))
        deps = {self.time_ticket()}
        self.DeclareVectorOutputPort("h_d", m, self._CalcHd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("v_hd", m, self._CalcVhd, prerequisites_of_calc=deps)

    def _CalcHd(self, context, output: BasicVector):
        output.SetFromVector(self._evaluate(context)[0])

    def _CalcVhd(self, context, output: BasicVector):
        output.SetFromVector(self._evaluate(context)[1])

    def _evaluate(self, context):
        # Both outputs from one evaluation per time (memoised on t).
        t = context.get_time()
        if t != self._memo_t:
            for port, fn in (("h_d", self._traj.value), ("v_hd", self._traj.derivative)):
                try:
                    value = fn(t)
                except ValueError as err:  # the trajectory gave NaN/inf (or failed) at t
                    raise NonFiniteSignal(f"{self.get_name()}: output '{port}' at "
                                          f"t = {t:.3f} s: {err}") from err
                if port == "h_d":
                    h_d = value
            self._memo_t, self._memo = t, (h_d, value)
        return self._memo


class PathReference(LeafSystem):
    """Closest-point path reference for path following (section 3.3).

    The path parameter s of the last closest point is discrete state, updated
    every ``period``; each evaluation searches only near it (window
    [s - window_back, s + window_fwd]), so the reference never jumps to another
    branch of a path that passes near itself, and never goes back past the start.
    The very first evaluation (s not yet set) searches the whole path.

    Input ports
    -----------
    h : (m,) end-effector position.

    Output ports
    ------------
    h_d : closest point P(s) of the path to h.
    v_hd : tangent at P(s), |v_hd| = v_P / (1 + k1 |h_tilde|).
    s : (1,) path parameter of h_d.
    rho : (1,) distance from h to the path.
    """

    def __init__(self, path, v_P: float, k1: float, period: float,
                 window_back: float | None = None, window_fwd: float | None = None,
                 n_samples: int = 33):
        super().__init__()
        if not (v_P > 0 and np.isfinite(v_P)):
            raise ValueError(f"v_P = {v_P}: must be > 0")
        if not (k1 >= 0 and np.isfinite(k1)):
            raise ValueError(f"k1 = {k1}: must be >= 0")
        self._path = path
        self._v_P = float(v_P)
        self._k1 = float(k1)
        span = path.s_max - path.s_min
        # Default window: a few controller periods of travel at v_P, at least 2 % of
        # the path, measured in the parameter s through |P'(s)| at the start.
        speed = max(np.linalg.norm(path.tangent(path.s_min)), 1e-9)
        default = max(20 * period * v_P / speed, 0.02 * span)
        self._back = window_back if window_back is not None else default
        self._fwd = window_fwd if window_fwd is not None else 2 * default
        self._n = int(n_samples)
        self._memo_key, self._memo = None, None
        self._last_h, self._last_s_prev, self._last_s = None, None, None
        m = len(path.point(path.s_min))
        self._h = self.DeclareVectorInputPort("h", m)
        # [s, initialized]
        self._s_state = self.DeclareDiscreteState(np.array([path.s_min, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._UpdateS)
        deps = {self._h.ticket(), self.discrete_state_ticket(self._s_state)}
        self.DeclareVectorOutputPort("h_d", m, self._CalcHd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("v_hd", m, self._CalcVhd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("s", 1, self._CalcS, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("rho", 1, self._CalcRho, prerequisites_of_calc=deps)

    def closest_s(self, context) -> float:
        """The closest-point parameter s for the current input h."""
        h = self._h.Eval(context)
        if not np.isfinite(h).all():
            check_finite(self.get_name(), "h", h, context.get_time())
        s_prev, initialized = context.get_discrete_state(self._s_state).get_value()
        key = h.tobytes()
        if initialized and key == self._last_h:
            # The same search as the last one, or a search from the point it found
            # (which finds that point again): reuse it, so the search runs once per
            # sample however many ports ask.
            if s_prev == self._last_s_prev or s_prev == self._last_s:
                return self._last_s
        if not initialized:
            s = closest_point_global(self._path, h)
        else:
            s = closest_point_local(self._path, h, s_prev, self._back, self._fwd, self._n)
        self._last_h, self._last_s_prev, self._last_s = key, s_prev, s
        return s

    def _reference(self, context):
        # The four outputs share one closest-point search: memoised on its inputs.
        h = self._h.Eval(context)
        key = (h.tobytes(), context.get_discrete_state(self._s_state).get_value().tobytes())
        if key != self._memo_key:
            s = self.closest_s(context)
            h_d, v_hd, rho = path_following_reference(self._path, s, h, self._v_P, self._k1)
            self._memo_key, self._memo = key, (s, h_d, v_hd, rho)
        return self._memo

    def _UpdateS(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._s_state).SetFromVector(
            [self.closest_s(context), 1.0])

    def _CalcHd(self, context, output):
        output.SetFromVector(self._reference(context)[1])

    def _CalcVhd(self, context, output):
        output.SetFromVector(self._reference(context)[2])

    def _CalcS(self, context, output):
        output.SetFromVector([self._reference(context)[0]])

    def _CalcRho(self, context, output):
        output.SetFromVector([self._reference(context)[3]])
