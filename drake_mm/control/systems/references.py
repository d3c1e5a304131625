"""Reference sources h_d, v_hd for the three motion problems (paper section 3).

The one kinematic controller serves point stabilisation, trajectory tracking and
path following; only these blocks differ.

Both also give a_hd = dv_hd/dt (exact), for the kinematic controller's v_c_dot.

- :class:`TrajectoryReference`: h_d(t) and v_hd = dh_d/dt (exact) from a
  :class:`drake_mm.control.laws.trajectories.Trajectory`; a constant point
  (:class:`~drake_mm.control.laws.trajectories.ConstantPoint`) is point stabilisation.
- :class:`PathReference`: h_d = the closest point of the path to h (searched near
  the last sample's, :func:`drake_mm.control.laws.paths.closest_point_local`),
  v_hd tangent there with |v_hd| = b v_P / (1 + k1 |h_tilde|), b the braking factor
  over the last ``stop_distance`` metres of the path.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from drake_mm.common.checks import require
from drake_mm.common.errors import NonFiniteSignal, check_finite
from drake_mm.common.timing import SAMPLE_OFFSET
from drake_mm.control.laws.paths import (
    DEFAULT_MAX_EXTENSIONS,
    DEFAULT_STOP_DISTANCE,
    Path,
    closest_point_global,
    closest_point_local_body,
    path_following_references,
)


class TrajectoryReference(LeafSystem):
    """h_d(t) and v_hd(t) = dh_d/dt of a trajectory (sections 3.1, 3.2).

    Output ports
    ------------
    h_d : (m,) desired end-effector position (m)
    v_hd : (m,) desired end-effector velocity (m/s), the exact derivative.
    a_hd : (m,) desired acceleration dv_hd/dt (m/s^2), exact.
    """

    def __init__(self, trajectory):
        super().__init__()
        self._traj = trajectory
        self._memo_t, self._memo = None, None
        m = len(np.atleast_1d(trajectory.value(0.0)))
        deps = {self.time_ticket()}
        self.DeclareVectorOutputPort("h_d", m, self._CalcHd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("v_hd", m, self._CalcVhd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("a_hd", m, self._CalcAhd, prerequisites_of_calc=deps)

    def _CalcAhd(self, context, output: BasicVector):
        output.SetFromVector(self._evaluate(context)[2])

    def _CalcHd(self, context, output: BasicVector):
        output.SetFromVector(self._evaluate(context)[0])

    def _CalcVhd(self, context, output: BasicVector):
        output.SetFromVector(self._evaluate(context)[1])

    def _evaluate(self, context):
        # The three outputs from one evaluation per time (memoised on t).
        t = context.get_time()
        if t != self._memo_t:
            values = []
            for port, fn in (("h_d", self._traj.value), ("v_hd", self._traj.derivative),
                             ("a_hd", self._traj.acceleration)):
                try:
                    values.append(fn(t))
                except ValueError as err:  # the trajectory gave NaN/inf (or failed) at t
                    raise NonFiniteSignal(f"{self.get_name()}: output '{port}' at "
                                          f"t = {t:.3f} s: {err}") from err
            self._memo_t, self._memo = t, tuple(values)
        return self._memo


def make_trajectory_reference(trajectory, implementation: str = "symbolic"):
    """The reference block of a time-parameterised trajectory (sections 3.1, 3.2): a
    system with the output ports ``h_d``, ``v_hd``, ``a_hd`` of
    :class:`TrajectoryReference`.

    ``implementation``: "python" gives :class:`TrajectoryReference` (a LeafSystem calling
    the trajectory's methods, with their checks); "symbolic" a C++ Diagram, no Python at
    run time: ``TrajectorySource`` of a
    :class:`~drake_mm.control.laws.trajectories.PiecewisePolynomialTrajectory`'s
    polynomial (value and exact derivatives, held and zero outside its time span, as the
    Python class does), otherwise a ``SymbolicVectorSystem`` of the trajectory's own
    formulas on a symbolic time (:meth:`~drake_mm.control.laws.trajectories.Trajectory.
    expressions`; one constant dummy state, since a stateless one cannot run among
    continuous states).  A trajectory whose formulas need a float gets the Python block.
    """
    from pydrake.symbolic import Expression, Variable
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import (
        Demultiplexer,
        SymbolicVectorSystem,
        TrajectorySource,
    )

    from drake_mm.control.laws.trajectories import PiecewisePolynomialTrajectory

    require(implementation in ("symbolic", "python"), implementation)
    if implementation == "python":
        return TrajectoryReference(trajectory)
    m = trajectory.dim
    if isinstance(trajectory, PiecewisePolynomialTrajectory):
        source = TrajectorySource(trajectory.pp, output_derivative_order=2,
                                  zero_derivatives_beyond_limits=True)
    else:
        t = Variable("t")
        try:
            exprs = [e if isinstance(e, Expression) else Expression(float(e))
                     for e in trajectory.expressions(t)]
        except (TypeError, ValueError, RuntimeError):
            return TrajectoryReference(trajectory)
        require(len(exprs) == 3 * m, (len(exprs), m))
        dummy = Variable("reference_dummy_state")
        source = SymbolicVectorSystem(time=t, state=[dummy], dynamics=[Expression(0.0)],
                                      output=exprs)
    builder = DiagramBuilder()
    builder.AddNamedSystem("reference_law", source)
    demux = builder.AddNamedSystem("reference_outputs", Demultiplexer([m, m, m]))
    builder.Connect(source.get_output_port(), demux.get_input_port())
    for k, name in enumerate(("h_d", "v_hd", "a_hd")):
        builder.ExportOutput(demux.get_output_port(k), name)
    diagram = builder.Build()
    diagram.set_name("reference")
    return diagram


def default_search_windows(path, v_P: float, period: float) -> tuple[float, float]:
    """:class:`PathReference`'s default search window (back, ahead) in units of s:
    ``d = max(20 period v_P / |P'(s_min)|, 0.02 (s_max - s_min))`` and ``2 d``."""
    span = path.s_max - path.s_min
    speed = max(np.linalg.norm(path.tangent(path.s_min)), 1e-9)
    default = max(20 * period * v_P / speed, 0.02 * span)
    return default, 2 * default


class PathReference(LeafSystem):
    """Closest-point path reference for path following (section 3.3).

    The path parameter s of the last closest point is discrete state, updated every
    ``period``.  Each evaluation searches near it with
    :func:`~drake_mm.control.laws.paths.closest_point_local` (window
    [s - window_back, s + window_fwd], re-centred up to ``max_extensions`` times when
    the closest point lies on an inner edge of the window), so the reference never
    jumps to another branch of a path that passes near itself, and never goes back
    past the start.  Before the first update (state not initialized) the whole path
    is searched (:func:`~drake_mm.control.laws.paths.closest_point_global`).  The
    references are those of :func:`~drake_mm.control.laws.paths.path_following_reference`.

    The outputs are a function of the context alone (the input h and the state s):
    they share one Drake cache entry (prerequisites: h and the state), so the search
    runs once per sample however many ports ask.

    Input ports
    -----------
    h : (m,) end-effector position.

    Output ports
    ------------
    h_d : closest point P(s) of the path to h.
    v_hd : tangent at P(s), |v_hd| = b v_P / (1 + k1 |h_tilde|) (b: braking factor).
    a_hd : dv_hd/dt along the reference's own progress
        (:func:`~drake_mm.control.laws.paths.path_following_acceleration`).
    s : (1,) path parameter of h_d.
    rho : (1,) distance from h to the path.

    Parameters
    ----------
    path : drake_mm.control.laws.paths.Path
    v_P : m/s, > 0; k1 : 1/m, >= 0; period : s, the sampling period of the update of
        s.  All three are checked when the scenario is resolved, not here.
    window_back, window_fwd : extent of the search window in units of s.  Default:
        ``d = max(20 period v_P / |P'(s_min)|, 0.02 (s_max - s_min))`` back and ``2 d``
        ahead (a few controller periods of travel at v_P, at least 2 % of the path).
    n_samples : samples per window (>= 3).
    max_extensions : re-centrings of the window per search (>= 0).
    stop_distance : m, >= 0: braking distance before the path's end (ours, default
        :data:`~drake_mm.control.laws.paths.DEFAULT_STOP_DISTANCE`; 0: v_hd drops to
        zero at the end).
    """

    def __init__(self, path, v_P: float, k1: float, period: float,
                 window_back: float | None = None, window_fwd: float | None = None,
                 n_samples: int = 33, max_extensions: int = DEFAULT_MAX_EXTENSIONS,
                 stop_distance: float = DEFAULT_STOP_DISTANCE):
        super().__init__()
        require(isinstance(path, Path), f"path = {path!r}: must be a Path", TypeError)
        self._path = path
        self._v_P = float(v_P)
        self._k1 = float(k1)
        require(np.isfinite(stop_distance) and stop_distance >= 0,
                f"stop_distance = {stop_distance}: must be >= 0")
        self._stop = float(stop_distance)
        back, fwd = default_search_windows(path, v_P, period)
        self._back = float(window_back if window_back is not None else back)
        self._fwd = float(window_fwd if window_fwd is not None else fwd)
        require(self._back >= 0 and self._fwd >= 0 and self._back + self._fwd > 0,
                f"window_back, window_fwd = {self._back}, {self._fwd}: both must be >= 0, "
                "their sum > 0")
        self._n = int(n_samples)
        self._max_extensions = int(max_extensions)
        require(self._n >= 3, f"n_samples = {n_samples}: must be >= 3")
        require(self._max_extensions >= 0, f"max_extensions = {max_extensions}: must be >= 0")
        m = path.dim
        self._h = self.DeclareVectorInputPort("h", m)
        # [s, initialized]
        self._s_state = self.DeclareDiscreteState(np.array([path.s_min, 0.0]))
        # Sampled just after the plant's step (drake_mm.common.timing).
        self.DeclarePeriodicDiscreteUpdateEvent(period, SAMPLE_OFFSET, self._UpdateS)
        self._reference = self.DeclareCacheEntry(
            "closest point s and the references (s, h_d, v_hd, rho, a_hd)",
            ValueProducer(allocate=lambda: AbstractValue.Make(None),
                          calc=self._CalcReference),
            {self._h.ticket(), self.discrete_state_ticket(self._s_state)})
        deps = {self._reference.ticket()}
        self.DeclareVectorOutputPort("h_d", m, self._CalcHd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("v_hd", m, self._CalcVhd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("a_hd", m, self._CalcAhd, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("s", 1, self._CalcS, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("rho", 1, self._CalcRho, prerequisites_of_calc=deps)

    @property
    def search_windows(self) -> tuple[float, float]:
        """The local search's window around the last closest point.

        Returns
        -------
        (float, float)
            ``(window_back, window_fwd)`` in units of s: the given ones, or the defaults
            of :func:`default_search_windows`.
        """
        return self._back, self._fwd

    def _CalcReference(self, context, value):
        h = self._h.Eval(context)
        if not np.isfinite(h).all():
            check_finite(self.get_name(), "h", h, context.get_time())
        s_prev, initialized = context.get_discrete_state(self._s_state).get_value()
        # The laws' bodies, without their argument checks: the parameters were checked
        # when the scenario was resolved and at construction, h just above.
        if initialized:
            s = closest_point_local_body(self._path, h, s_prev, self._back, self._fwd,
                                         self._n, self._max_extensions)
        else:
            s = closest_point_global(self._path, h)
        h_d, v_hd, rho, a_hd = path_following_references(          # sec. 3.3, dv_hd/dt
            self._path, s, h, self._v_P, self._k1, self._stop)
        value.set_value((s, h_d, v_hd, rho, a_hd))

    def _UpdateS(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._s_state).SetFromVector(
            [self._reference.Eval(context)[0], 1.0])

    def _CalcHd(self, context, output):
        output.SetFromVector(self._reference.Eval(context)[1])

    def _CalcVhd(self, context, output):
        output.SetFromVector(self._reference.Eval(context)[2])

    def _CalcAhd(self, context, output):
        output.SetFromVector(self._reference.Eval(context)[4])

    def _CalcS(self, context, output):
        output.SetFromVector([self._reference.Eval(context)[0]])

    def _CalcRho(self, context, output):
        output.SetFromVector([self._reference.Eval(context)[3]])
