"""The robot's own low-level velocity-tracking loops (what the paper's model (3) wraps).

Commercial robots take velocity references: the Pioneer's firmware and the arm's
servos close PI loops on u, omega and each joint rate.  This block stands in for
them on the simulated plant: it turns ``v_ref`` into the platform's forward force and
yaw torque (as generalized forces on the planar base) and the arm's joint torques, and
applies the tyre grip: a stiff lateral damping force at the platform's reference
point, which keeps the non-holonomic constraint (no sideways slip).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


@dataclasses.dataclass
class LowLevelGains:
    """PI gains of the low-level loops, per channel of v = [u, omega, theta_dot...].

    ``force = kp * (v_ref - v) + ki * integral(v_ref - v)``.

    Attributes
    ----------
    kp, ki : arrays of shape (2 + na,).
    lateral_damping : N s/m, the tyre-grip force -c * v_lateral at the reference point.
    gravity_compensation : the arm servos add the model's gravity torque (feed-forward),
        as servo arms with gravity compensation do; the integral handles the rest.
    """

    kp: np.ndarray
    ki: np.ndarray
    lateral_damping: float
    gravity_compensation: bool = True


def low_level_generalized_forces(qd, psi, v_ref, integral, gains: LowLevelGains,
                                 tau_gravity=None):
    """Generalized forces of the platform and the arm torques (plain function).

    Parameters
    ----------
    qd : [x_dot, y_dot, psi_dot, theta_dot ...] (world-frame platform velocities).
    psi : platform heading (rad).
    v_ref : [u_ref, omega_ref, theta_dot_ref ...].
    integral : integral of (v_ref - v) per channel.
    gains : :class:`LowLevelGains`.
    tau_gravity : (na,) arm torque that holds the arm against gravity (feed-forward),
        or None.

    Returns
    -------
    base_force : [f_x, f_y, tau_psi] on the planar joint.
    arm_torque : (na,) joint torques.
    v : [u, omega, theta_dot ...] the measured velocities.
    """
    c, s = np.cos(psi), np.sin(psi)
    u = c * qd[0] + s * qd[1]
    v_lat = -s * qd[0] + c * qd[1]
    v = np.empty(len(qd) - 1)
    v[0] = u
    v[1:] = qd[2:]
    effort = gains.kp * (v_ref - v) + gains.ki * integral
    if tau_gravity is not None:
        effort[2:] += tau_gravity
    f_fwd = effort[0]
    f_lat = -gains.lateral_damping * v_lat
    base = np.array([c * f_fwd - s * f_lat, s * f_fwd + c * f_lat, effort[1]])
    return base, effort[2:], v


class LowLevelVelocityLoops(LeafSystem):
    """PI velocity loops of the platform and the arm servos, with the tyre grip.

    Input ports
    -----------
    v_ref : (2 + na,) [u_ref, omega_ref, theta_dot_ref ...]
    plant_state : the MultibodyPlant's state [positions, velocities].

    Output ports
    ------------
    generalized_force : (nv_plant,) the platform's forces on the planar joint
        [f_x, f_y, tau_psi] and the arm's joint torques, for the plant's
        ``applied_generalized_force`` port (the arm motors' torques act on their
        joints directly; the actuators carry the reflected rotor inertia).

    State
    -----
    Discrete, updated every ``period`` (the plant's step): the integral of
    (v_ref - v) per channel (forward Euler) and the arm's gravity torque at the
    current configuration (used as feed-forward during the next step).
    """

    def __init__(self, gains: LowLevelGains, indices, nq_plant: int, nv_plant: int,
                 period: float, gravity=None):
        super().__init__()
        self._gains = gains
        self._gravity = gravity if gains.gravity_compensation else None
        self._nv = indices.nv
        self._na = indices.na
        self._psi = int(indices.q_index[2])
        self._q_arm = np.asarray(indices.q_index[3:])
        self._qd = nq_plant + np.asarray(indices.qd_index)
        self._dof = np.asarray(indices.qd_index)  # plant velocity index of each channel
        self._nv_plant = nv_plant
        self._period = period
        self._v_ref = self.DeclareVectorInputPort("v_ref", self._nv)
        self._state = self.DeclareVectorInputPort("plant_state", nq_plant + nv_plant)
        self._integral = self.DeclareDiscreteState(self._nv)
        self._tau_g = self.DeclareDiscreteState(self._na)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._UpdateIntegral)
        self.DeclareVectorOutputPort(
            "generalized_force", nv_plant, self._CalcGeneralizedForce,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.all_state_ticket()},
        )

    @property
    def integral_group(self):
        """Discrete-state group index of the integrals."""
        return self._integral

    @property
    def gravity_group(self):
        """Discrete-state group index of the gravity feed-forward torques."""
        return self._tau_g

    def _UpdateIntegral(self, context, discrete_state):
        x = self._state.Eval(context)
        qd = x[self._qd]
        psi = x[self._psi]
        v = qd[1:].copy()
        v[0] = np.cos(psi) * qd[0] + np.sin(psi) * qd[1]
        integral = context.get_discrete_state(self._integral).get_value()
        discrete_state.get_mutable_vector(self._integral).SetFromVector(
            integral + self._period * (self._v_ref.Eval(context) - v)
        )
        if self._gravity is not None:
            discrete_state.get_mutable_vector(self._tau_g).SetFromVector(
                self._gravity(x[self._q_arm]))

    def _CalcGeneralizedForce(self, context, output: BasicVector):
        x = self._state.Eval(context)
        integral = context.get_discrete_state(self._integral).get_value()
        tau_g = context.get_discrete_state(self._tau_g).get_value()
        base, arm, _ = low_level_generalized_forces(
            x[self._qd], x[self._psi], self._v_ref.Eval(context), integral, self._gains,
            tau_g if self._gravity is not None else None,
        )
        out = np.zeros(self._nv_plant)
        out[self._dof[:3]] = base
        out[self._dof[3:]] = arm
        output.SetFromVector(out)


def make_low_level_loops_symbolic(gains: LowLevelGains, indices, nq_plant: int,
                                  nv_plant: int, gravity_plant=None):
    """The same loops built from C++ blocks (no Python at plant rate).

    A ``SymbolicVectorSystem`` holds the PI loops and the tyre grip (the integrals
    are continuous state, integrated by the simulator at the plant step, which is the
    forward-Euler update of :class:`LowLevelVelocityLoops`); the arm's gravity
    feed-forward is Drake's ``InverseDynamics`` in gravity-compensation mode on
    ``gravity_plant`` (a plant of the same model, e.g. the kinematics' plant).
    Unlike the LeafSystem the feed-forward is evaluated at the current state
    instead of one plant step late.

    Returns a Diagram named ``low_level_velocity_loops`` with the ports of
    :class:`LowLevelVelocityLoops`: inputs ``v_ref``, ``plant_state``; output
    ``generalized_force``.
    """
    from pydrake.symbolic import MakeVectorVariable, cos, sin
    from pydrake.systems.controllers import InverseDynamics
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Multiplexer, SymbolicVectorSystem

    nv = indices.nv
    nx = nq_plant + nv_plant
    x = MakeVectorVariable(nx, "x")
    v_ref = MakeVectorVariable(nv, "v_ref")
    tau_g = MakeVectorVariable(nv_plant, "tau_g")
    integral = MakeVectorVariable(nv, "integral")
    psi = x[int(indices.q_index[2])]
    qd = [x[nq_plant + int(i)] for i in indices.qd_index]
    c, s = cos(psi), sin(psi)
    u = c * qd[0] + s * qd[1]
    v_lat = -s * qd[0] + c * qd[1]
    v = [u] + qd[2:]
    error = [v_ref[k] - v[k] for k in range(nv)]
    effort = [gains.kp[k] * error[k] + gains.ki[k] * integral[k] for k in range(nv)]
    f_lat = -gains.lateral_damping * v_lat
    out = [0.0 * x[0]] * nv_plant
    dof = [int(i) for i in indices.qd_index]
    out[dof[0]] = c * effort[0] - s * f_lat
    out[dof[1]] = s * effort[0] + c * f_lat
    out[dof[2]] = effort[1]
    use_gravity = gains.gravity_compensation and gravity_plant is not None
    for k in range(2, nv):
        out[dof[k + 1]] = effort[k] + (tau_g[dof[k + 1]] if use_gravity else 0.0)
    loops = SymbolicVectorSystem(
        state=integral, input=np.concatenate([x, v_ref, tau_g]), dynamics=error, output=out)
    loops.set_name("pi_loops_and_grip")

    builder = DiagramBuilder()
    builder.AddSystem(loops)
    mux = builder.AddNamedSystem("loops_inputs", Multiplexer([nx, nv, nv_plant]))
    builder.Connect(mux.get_output_port(), loops.get_input_port())
    if use_gravity:
        gravity = builder.AddNamedSystem(
            "arm_gravity_feedforward",
            InverseDynamics(gravity_plant,
                            InverseDynamics.InverseDynamicsMode.kGravityCompensation))
        builder.Connect(gravity.get_output_port(), mux.get_input_port(2))
        # The state goes to both the loops and the gravity model.
        from pydrake.systems.primitives import PassThrough

        state_in = builder.AddNamedSystem("plant_state_in", PassThrough(nx))
        builder.Connect(state_in.get_output_port(), mux.get_input_port(0))
        builder.Connect(state_in.get_output_port(), gravity.get_input_port())
        builder.ExportInput(state_in.get_input_port(), "plant_state")
    else:
        from pydrake.systems.primitives import ConstantVectorSource

        zero = builder.AddNamedSystem("no_gravity_feedforward",
                                      ConstantVectorSource(np.zeros(nv_plant)))
        builder.Connect(zero.get_output_port(), mux.get_input_port(2))
        builder.ExportInput(mux.get_input_port(0), "plant_state")
    builder.ExportInput(mux.get_input_port(1), "v_ref")
    builder.ExportOutput(loops.get_output_port(), "generalized_force")
    diagram = builder.Build()
    diagram.set_name("low_level_velocity_loops")
    return diagram
