"""The ``reference`` block of a live run (Fig. 4): h_d, v_hd for the problem the page
(or a script) chooses, read every controller period.

Point stabilisation (section 3.1)
    h_d = the target sliders' point, v_hd = 0.
Trajectory tracking (section 3.2)
    h_d = h_d^traj(t - t0) + offset, v_hd = dh_d^traj/dt (t - t0), with t0 the time
    the trajectory was chosen (0 when the run starts with it: the scenario's own
    reference) and the offset sliders' shift.
Path following (section 3.3)
    The path shifted by the offset: s the closest point of P to h - offset (searched
    near the last sample's s as :class:`~drake_mm.control.systems.references.PathReference`
    does, the whole path after a change of problem), h_d = P(s) + offset, v_hd tangent
    there with |v_hd| = b v_P / (1 + k1 |h_tilde|).

The block samples the interactions at its period, 1 ns after the plant's step as the
loop's other sampled blocks (:mod:`drake_mm.common.timing`): what changed is in its
discrete state from that sample on, and recorded (:meth:`~drake_mm.live.interactions.
Interactions.record`) at the sample's time, so a replay of the record takes every change
at the same sample.  The controller and the compensator are those of every run.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_mm.common.errors import NonFiniteSignal, check_finite
from drake_mm.common.timing import SAMPLE_OFFSET
from drake_mm.control.laws.paths import (
    DEFAULT_MAX_EXTENSIONS,
    DEFAULT_STOP_DISTANCE,
    closest_point_global,
    closest_point_local_body,
    path_following_references,
)
from drake_mm.control.systems.references import default_search_windows
from drake_mm.live.controls import PROBLEM_BUTTONS, SLIDERS, ScriptEvent
from drake_mm.common.checks import require

#: The problems in the order of the state's problem index.
PROBLEM_ORDER = tuple(PROBLEM_BUTTONS)          # ("point", "trajectory", "path")

# The discrete state: problem index | problem presses seen | t0 | target (3) |
# offset (3) | s | s initialised.
_PROBLEM, _PRESSES, _T0, _TARGET, _OFFSET, _S, _S_INIT = 0, 1, 2, 3, 6, 9, 10
_STATE_SIZE = 11
_TARGETS = ("target_x", "target_y", "target_z")
_OFFSETS = ("offset_x", "offset_y", "offset_z")


class LiveReference(LeafSystem):
    """h_d, v_hd, a_hd of the problem chosen live (see the module docstring).

    Input ports
    -----------
    h : (3,) end-effector position (path following).

    Output ports
    ------------
    h_d, v_hd, a_hd : (3,) as :class:`~drake_mm.control.systems.references.TrajectoryReference`.
    s : (1,) path parameter of h_d (held outside path following).
    rho : (1,) distance from h to the shifted path; NaN outside path following.

    Parameters
    ----------
    interactions : an :class:`~drake_mm.live.interactions.Interactions` source.
    period : s, the sampling period (the controller's).
    trajectory : the scenario's :class:`~drake_mm.control.laws.trajectories.Trajectory`,
        or None (the problem "trajectory" is then refused).
    path : the scenario's :class:`~drake_mm.control.laws.paths.Path`, or None.
    v_P, k1 : path following's speed (m/s) and its reduction (1/m).
    windows : (back, ahead) of the path's local search in units of s; default
        :func:`~drake_mm.control.systems.references.default_search_windows`.
    on_refused : called with a message when a problem the scenario lacks is chosen.
    """

    def __init__(self, interactions, period: float, *, trajectory=None, path=None,
                 v_P: float = 0.2, k1: float = 5.0, windows=None, on_refused=None):
        super().__init__()
        require(period > 0, period)
        self._source = interactions
        self._traj, self._path = trajectory, path
        self._v_P, self._k1 = float(v_P), float(k1)
        if path is not None:
            self._back, self._fwd = (windows if windows is not None
                                     else default_search_windows(path, v_P, period))
        self._on_refused = on_refused or (lambda message: None)
        start = interactions.initial
        problem = interactions.initial_problem
        if not self.available(problem):
            raise ValueError(f"problem {problem!r}: the scenario has no {problem} "
                             "reference")
        x0 = np.zeros(_STATE_SIZE)
        x0[_PROBLEM] = PROBLEM_ORDER.index(problem)
        x0[_TARGET:_TARGET + 3] = [start[n] for n in _TARGETS]
        x0[_OFFSET:_OFFSET + 3] = [start[n] for n in _OFFSETS]
        x0[_S] = path.s_min if path is not None else 0.0
        self._state = self.DeclareDiscreteState(x0)
        self._h = self.DeclareVectorInputPort("h", 3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, SAMPLE_OFFSET, self._Update)
        self._reference = self.DeclareCacheEntry(
            "the references of the problem chosen (h_d, v_hd, a_hd, s, rho)",
            ValueProducer(allocate=lambda: AbstractValue.Make(None),
                          calc=self._CalcReference),
            {self._h.ticket(), self.discrete_state_ticket(self._state), self.time_ticket()})
        deps = {self._reference.ticket()}
        for k, (name, size) in enumerate((("h_d", 3), ("v_hd", 3), ("a_hd", 3), ("s", 1),
                                          ("rho", 1))):
            self.DeclareVectorOutputPort(
                name, size, lambda context, out, k=k: out.SetFromVector(
                    np.atleast_1d(self._reference.Eval(context)[k])),
                prerequisites_of_calc=deps)

    def available(self, problem: str) -> bool:
        """Whether the scenario has a reference for ``problem`` ("point", "trajectory",
        "path")."""
        return problem == "point" or (problem == "trajectory" and self._traj is not None) \
            or (problem == "path" and self._path is not None)

    def problem(self, context) -> str:
        """The problem in force ("point", "trajectory" or "path"); ``context`` is this
        block's."""
        x = context.get_discrete_state(self._state).get_value()
        return PROBLEM_ORDER[int(x[_PROBLEM])]

    def restart(self, context, t: float) -> None:
        """The problem in force starts again at ``t`` (a trajectory from its beginning,
        the path's closest point searched anew): the loop's reset."""
        x = context.get_mutable_discrete_state(self._state).get_mutable_value()
        x[_T0], x[_S_INIT] = t, 0.0

    def _CalcReference(self, context, value):
        x = context.get_discrete_state(self._state).get_value()
        t = context.get_time()
        problem = PROBLEM_ORDER[int(x[_PROBLEM])]
        offset = x[_OFFSET:_OFFSET + 3]
        zero = np.zeros(3)
        s, rho = float(x[_S]), np.nan
        if problem == "point":                                              # sec. 3.1
            h_d, v_hd, a_hd = x[_TARGET:_TARGET + 3].copy(), zero, zero
        elif problem == "trajectory":                                       # sec. 3.2
            tau = max(t - x[_T0], 0.0)
            try:
                h_d = self._traj.value(tau) + offset
                v_hd, a_hd = self._traj.derivative(tau), self._traj.acceleration(tau)
            except ValueError as err:
                raise NonFiniteSignal(f"{self.get_name()}: the trajectory at t = {t:.3f} s "
                                      f"(t - t0 = {tau:.3f} s): {err}") from err
        else:                                                               # sec. 3.3
            h = self._h.Eval(context)
            if not np.isfinite(h).all():
                check_finite(self.get_name(), "h", h, t)
            h_rel = h - offset
            if x[_S_INIT]:
                s = closest_point_local_body(self._path, h_rel, s, self._back, self._fwd,
                                             33, DEFAULT_MAX_EXTENSIONS)
            else:
                s = closest_point_global(self._path, h_rel)
            p, v_hd, rho, a_hd = path_following_references(
                self._path, s, h_rel, self._v_P, self._k1, DEFAULT_STOP_DISTANCE)
            h_d = p + offset
        value.set_value((h_d, v_hd, a_hd, s, rho))

    def _Update(self, context, discrete_state):
        t = context.get_time()
        old = context.get_discrete_state(self._state).get_value()
        x = old.copy()
        if PROBLEM_ORDER[int(old[_PROBLEM])] == "path":
            x[_S], x[_S_INIT] = self._reference.Eval(context)[3], 1.0
        values = self._source.sliders(t)
        for k, name in enumerate(_TARGETS + _OFFSETS):
            if values[name] != old[_TARGET + k]:
                x[_TARGET + k] = values[name]
                self._source.record(ScriptEvent(t=t, set=name, value=float(values[name])))
        chosen, presses = self._source.problem(t)
        if presses != old[_PRESSES]:
            x[_PRESSES] = presses
            self._source.record(ScriptEvent(t=t, press=chosen))
            if self.available(chosen):
                x[_PROBLEM], x[_T0], x[_S_INIT] = PROBLEM_ORDER.index(chosen), t, 0.0
            else:
                self._on_refused(f"t = {t:.2f} s: the scenario has no {chosen}; the "
                                 f"{PROBLEM_ORDER[int(old[_PROBLEM])]} goes on")
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)


def live_reference_for(scenario, interactions, *, on_refused=None) -> LiveReference:
    """The :class:`LiveReference` of ``scenario``: its trajectory and its path where its
    reference gives them (the paper's curve gives both; waypoints give a path, and a
    trajectory with ``waypoint_times``), its controller's period, v_P and k1."""
    import copy

    from drake_mm.pipeline.curves import make_path, make_trajectory

    ref = scenario.reference
    curves = {}
    for problem, make in (("trajectory_tracking", make_trajectory),
                          ("path_following", make_path)):
        r = copy.deepcopy(ref)
        r.problem = problem
        try:
            curves[problem] = make(r)
        except (ValueError, TypeError, IndexError):
            curves[problem] = None
    windows = (1.0, 2.0) if ref.curve == "paper" else None   # as the station's path block
    return LiveReference(interactions, scenario.controller.period,
                         trajectory=curves["trajectory_tracking"],
                         path=curves["path_following"], v_P=ref.v_P, k1=ref.k1,
                         windows=windows, on_refused=on_refused)


def initial_sliders(scenario, kinematics) -> dict:
    """The sliders at t = 0: the scenario's target for point stabilisation (else the end
    effector's place at the start, so that choosing "point" holds it there), offsets 0."""
    if scenario.reference.problem == "point_stabilization":
        target = np.asarray(scenario.reference.target, dtype=float)
    else:
        target = np.asarray(kinematics.h_and_J(np.asarray(scenario.initial_q))[0])
    out = dict(zip(_TARGETS, (float(v) for v in target)))
    out.update({name: 0.0 for name in _OFFSETS})
    require(set(out) == set(SLIDERS), 'set(out) == set(SLIDERS)')
    return out
