"""The minimum-norm kinematic controller with tanh saturation (paper eqs. 7, 8, 9, 12).

A sampled block, like the robot's own controller: every ``period`` it reads q,
h_d, v_hd and v_obs, computes h(q) and J(q) from the plant
(:class:`drake_mm.robot.kinematics.MobileManipulatorKinematics`), evaluates the
secondary task (12) and eq. (8) with the limit scaling, and holds the command until
the next sample.  The equations are those of
:mod:`drake_mm.control.laws.kinematic_control`: one
:class:`~drake_mm.control.laws.kinematic_control.SecondaryTask` and one
:class:`~drake_mm.control.laws.kinematic_control.KinematicControlLaw`, built once from
the parameters, are called at every sample (see :meth:`KinematicController.compute`).

v_c_dot
-------
With ``params.v_c_dot = "exact"`` (default) the rate handed to the compensator is the
time derivative of eq. (8) at the sample along the ideal closed-loop motion: the
robot moving at the command (``q_dot = T(q) v_c``), ``h_d`` moving at ``v_hd`` and
``v_hd`` changing at the reference's exact ``a_hd`` (``v_obs`` held).  For the position
task it is computed in the same pass as v_c (:meth:`KinematicController.compute_with_rate`):
eq. (8) differentiated term by term
(:meth:`~drake_mm.control.laws.kinematic_control.KinematicControlLaw.rate`) with the
model's ``J_dot`` (a function generated from the symbolic plant,
:meth:`~drake_mm.robot.kinematics.MobileManipulatorKinematics.J_dot`), so eq. (8) is
evaluated once per sample.  With orientation rows (``tool_axis``, ``orientation_rpy``)
it is the forward difference of :meth:`KinematicController.compute` over
:data:`RATE_STEP` seconds of that motion (one more evaluation of eq. 8; truncation
``RATE_STEP / 2 |d2 v_c/dt2|``).  ``tests/test_v_c_dot_exact.py`` holds both within
1e-7 of eq. (8) written out and differentiated numerically, so a jump of the reference
or a sample-to-sample jump of the command never becomes a spike of ``v_c_dot``.
``"difference"`` gives the backward difference of two samples,
``(v_c[k] - v_c[k-1]) / period``.
"""

import math

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem

from drake_mm.common.errors import Divergence, NonFiniteSignal, check_finite
from drake_mm.common.timing import SAMPLE_OFFSET
from drake_mm.control.laws.kinematic_control import KinematicControlLaw, SecondaryTask
from drake_mm.control.laws.orientation import FullOrientationTask, ToolAxisTask
from drake_mm.robot.model import platform_qdot
from drake_mm.schema import KinematicControllerParams

#: Step (s) of the forward difference of eq. (8) along the ideal motion.
RATE_STEP = 1e-6


class KinematicController(LeafSystem):
    """Eq. (8) sampled every ``params.period``.

    Input ports
    -----------
    q : (3 + na,) [x, y, psi, theta...]
    h_d : (3,) desired end-effector position
    v_hd : (3,) desired end-effector velocity
    v_obs : (2,) [u_obs, omega_obs] from the impedance filter (eqs. 10-11)
    a_hd : (3,) dv_hd/dt from the reference (read only with ``v_c_dot = "exact"``;
        left unconnected it is taken as 0, a reference of constant v_hd)

    Output ports
    ------------
    v_c : (2 + na,) the command [u_c, omega_c, theta_dot_c...], held between samples.
    v_c_dot : (2 + na,) the command's rate, held: "exact", the derivative of eq. (8)
        along the ideal motion (module docstring); "difference",
        (v_c[k] - v_c[k-1]) / period (0 at the first sample).  The compensator's sigma
        (eq. 28) uses it as v_c_dot.
    h_tilde : (3,) h_d - h at the last sample.
    w : (1,) manipulability (eq. 9) at the last sample.
    scaling_count : (1,) number of samples at which the command was scaled down to the
        limits (keeping its direction).
    damped_count : (1,) number of samples at which the damped least-squares inverse
        replaced J+ (w below ``w_threshold``).

    Each output is a discrete state group of its own, declared as a state output port:
    reading one runs no Python (only the sample does).
    """

    def __init__(self, kinematics, params: KinematicControllerParams,
                 max_error: float = np.inf):
        """``params`` must be valid for the robot: ``params.validate(kinematics.na)``,
        done once per run when the scenario is resolved; not checked again here."""
        super().__init__()
        self._max_error = float(max_error)
        na = kinematics.na
        self._kin = kinematics
        self._nv = 2 + na
        self._T = float(params.period)
        self._exact_rate = getattr(params, "v_c_dot", "exact") == "exact"
        self._secondary = SecondaryTask(                                          # eq. 12
            params.theta_d, params.k_v, joint_limits=kinematics.joint_limits(),
            limit_margin=params.joint_limit_margin, limit_gain=params.joint_limit_gain)
        self._tool = None                                                         # h_or (ours)
        if len(params.tool_axis):
            self._tool = ToolAxisTask(params.tool_axis, params.tool_axis_target)
        elif len(params.orientation_rpy):
            self._tool = FullOrientationTask(
                RotationMatrix(RollPitchYaw(params.orientation_rpy)).matrix())
        K, L_K = params.K, params.L_K
        if self._tool is not None:
            K_or, L_K_or = params.orientation_gains()
            K, L_K = list(K) + list(K_or), list(L_K) + list(L_K_or)
        self._law = KinematicControlLaw(K, L_K, params.D, params.L_D,
                                        params.W, limits=params.limits,
                                        w_threshold=params.w_threshold,
                                        damping=params.damping)                   # eqs. 7-9
        self._q = self.DeclareVectorInputPort("q", 3 + na)
        self._h_d = self.DeclareVectorInputPort("h_d", 3)
        self._v_hd = self.DeclareVectorInputPort("v_hd", 3)
        self._v_obs = self.DeclareVectorInputPort("v_obs", 2)
        self._a_hd = self.DeclareVectorInputPort("a_hd", 3)
        self._inputs = (self._q, self._h_d, self._v_hd, self._v_obs)
        self._zero3 = np.zeros(3)
        nv = self._nv
        # One discrete state group per output (the port is the group itself: reading it
        # runs no Python), and one of bookkeeping: [started, t_init], t_init the time of
        # the initialization sample (or -1).
        sizes = {"v_c": nv, "v_c_dot": nv, "h_tilde": 3, "w": 1, "scaling_count": 1,
                 "damped_count": 1}
        self._groups = {name: self.DeclareDiscreteState(n) for name, n in sizes.items()}
        self._meta = self.DeclareDiscreteState(np.array([0.0, -1.0]))
        # The groups each sample writes, in the order of compute_with_rate's results.
        self._written = tuple(self._groups[name] for name in ("v_c", "v_c_dot", "h_tilde", "w"))
        # Sampled just after the plant's step (drake_mm.common.timing).
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, SAMPLE_OFFSET, self._Update)
        # The first sample is taken at initialization, so t = 0 already holds a command.
        self.DeclareInitializationDiscreteUpdateEvent(self._Initialize)
        for name, index in self._groups.items():
            self.DeclareStateOutputPort(name, index)

    @property
    def law(self) -> KinematicControlLaw:
        """The eq. (7)-(9) law with the limit scaling that every sample calls.

        Returns
        -------
        KinematicControlLaw
            Built once from the parameters (with the orientation rows' gains, if any).
        """
        return self._law

    @property
    def secondary_task(self) -> SecondaryTask:
        """The eq. (12) secondary task that every sample calls.

        Returns
        -------
        SecondaryTask
            Built once from the parameters and the model's joint limits.
        """
        return self._secondary

    def compute(self, q, h_d, v_hd, v_obs):
        """One control cycle (no Drake context): returns (v_c, h_tilde, w, scaled, damped).

        ``q`` (3 + na), ``h_d``, ``v_hd`` (3) and ``v_obs`` (2) are float arrays.
        """
        if self._tool is None:
            _, h_tilde, (v_c, w, damped, scaled), _ = self._position_task(q, h_d, v_hd, v_obs)
            return v_c, h_tilde, w, scaled, damped
        h, J = self._kin.h_and_J(q)
        h_tilde = h_d - h
        v0 = self._secondary(q[3:], v_obs[0], v_obs[1])          # eq. 12
        # h = [h_pos, h_or]: the orientation rows (ToolAxisTask, FullOrientationTask)
        R = self._kin.rotation(q)
        J = np.vstack([J, self._tool.jacobian(R, self._kin.J_angular(q))])
        v_c, w, damped, scaled = self._law(
            J, np.concatenate([h_tilde, self._tool.error(R)]),
            np.concatenate([v_hd, np.zeros(self._tool.m)]), v0)
        return v_c, h_tilde, w, scaled, damped

    def compute_with_rate(self, q, h_d, v_hd, v_obs, a_hd):
        """:meth:`compute` and the exact v_c_dot in one pass: ``(v_c, h_tilde, w, scaled,
        damped, v_c_dot)``.

        For the position task, v_c_dot is eq. (8) differentiated along the ideal motion
        (``q_dot = T(q) v_c``, ``h_d_dot = v_hd``, ``v_hd_dot = a_hd``, ``v_obs`` held):
        :meth:`KinematicControlLaw.rate` with ``J_dot`` of the model
        (:meth:`MobileManipulatorKinematics.J_dot`), ``h_tilde_dot = v_hd - J v_c`` and
        :meth:`SecondaryTask.rate`; no second evaluation of eq. (8).  With orientation
        rows, the forward difference :meth:`rate`.
        """
        if self._tool is not None:
            v_c, h_tilde, w, scaled, damped = self.compute(q, h_d, v_hd, v_obs)
            return v_c, h_tilde, w, scaled, damped, self.rate(q, h_d, v_hd, v_obs, a_hd, v_c)
        J, h_tilde, (v_c, w, damped, scaled), terms = self._position_task(q, h_d, v_hd, v_obs)
        J_dot = self._kin.J_dot(q, platform_qdot(q, v_c))         # along q_dot = T(q) v_c
        v_c_dot = self._law.rate(terms, J_dot, v_hd - J @ v_c, a_hd,
                                 self._secondary.rate(q[3:], v_c[2:]))
        return v_c, h_tilde, w, scaled, damped, v_c_dot

    def _position_task(self, q, h_d, v_hd, v_obs):
        """``(J, h_tilde, result, terms)`` of eq. (8) for the position task (h of the
        model, ``KinematicControlLaw.evaluate``)."""
        h, J = self._kin.h_and_J(q)
        h_tilde = h_d - h
        v0 = self._secondary(q[3:], v_obs[0], v_obs[1])          # eq. 12
        return (J, h_tilde) + self._law.evaluate(J, h_tilde, v_hd, v0)

    def rate(self, q, h_d, v_hd, v_obs, a_hd, v_c):
        """d v_c / dt of eq. (8) along the ideal motion, by a forward difference.

        ``q_dot = T(q) v_c``, ``h_d_dot = v_hd``, ``v_hd_dot = a_hd``, ``v_obs`` held: the
        forward difference of :meth:`compute` over :data:`RATE_STEP` s from ``v_c``
        (= ``compute(q, h_d, v_hd, v_obs)[0]``, the sample's command).  What the
        controller uses with orientation rows; :meth:`compute_with_rate` otherwise.
        """
        q_dot = platform_qdot(q, v_c)                                  # T(q) v_c, eq. 1
        e = RATE_STEP
        ahead = self.compute(q + e * q_dot, h_d + e * v_hd, v_hd + e * a_hd, v_obs)[0]
        return (ahead - v_c) / e

    def _Initialize(self, context, discrete_state):
        self._Update(context, discrete_state)
        discrete_state.get_mutable_vector(self._meta).SetFromVector([1.0, context.get_time()])

    def _Update(self, context, discrete_state):
        # ``discrete_state`` holds the current state when the handler is called (Drake's
        # contract for discrete updates): a group left unwritten keeps its value.
        started, t_init = context.get_discrete_state(self._meta).get_value()
        t = context.get_time()
        if t - t_init <= 2.0 * SAMPLE_OFFSET:
            # The periodic sample at the initialization instant (SAMPLE_OFFSET after it):
            # the command of the initialization sample is kept; taken once, counted once.
            discrete_state.set_value(self._meta, [started, -1.0])
            return
        values = [port.Eval(context) for port in self._inputs]
        q, h_d, v_hd, v_obs = values
        # One sum of dot products is NaN/inf when any entry is (an overflow is let pass:
        # then each input is looked at, and none is refused).
        if not math.isfinite(q @ q + h_d @ h_d + v_hd @ v_hd + v_obs @ v_obs):
            for port, value in zip(self._inputs, values):
                check_finite(self.get_name(), port.get_name(), value, t)
        if self._exact_rate:
            a_hd = self._a_hd.Eval(context) if self._a_hd.HasValue(context) else self._zero3
            if not math.isfinite(a_hd @ a_hd):
                check_finite(self.get_name(), "a_hd", a_hd, t)
            v_c, h_tilde, w, scaled, damped, v_c_dot = self.compute_with_rate(*values, a_hd)
        else:
            v_c, h_tilde, w, scaled, damped = self.compute(*values)
        if not math.isfinite(v_c @ v_c):
            raise NonFiniteSignal(f"{self.get_name()}: output 'v_c' = {v_c} is not finite "
                                  f"at t = {t:.3f} s (w = {w:.3g})")
        e = math.sqrt(h_tilde @ h_tilde)
        if e > self._max_error:
            raise Divergence(f"{self.get_name()}: |h_tilde| = {e:.3f} m > guards.max_error = "
                             f"{self._max_error} m at t = {t:.3f} s")
        groups = self._groups
        if not self._exact_rate:  # (the exact rate came with v_c)
            v_c_dot = ((v_c - context.get_discrete_state(groups["v_c"]).get_value())
                       / self._T if started else np.zeros(self._nv))
        i_v_c, i_v_c_dot, i_h_tilde, i_w = self._written
        discrete_state.set_value(i_v_c, v_c)
        discrete_state.set_value(i_v_c_dot, v_c_dot)
        discrete_state.set_value(i_h_tilde, h_tilde)
        discrete_state.set_value(i_w, (w,))
        for name, step in (("scaling_count", scaled), ("damped_count", damped)):
            if step:  # (a count that does not step keeps its value)
                count = context.get_discrete_state(groups[name]).get_value()[0]
                discrete_state.set_value(groups[name], (count + step,))
        if started != 1.0 or t_init != -1.0:
            discrete_state.set_value(self._meta, [1.0, -1.0])
