"""The robot's own low-level velocity-tracking loops (what the paper's model (3) wraps).

Commercial robots take velocity references: the Pioneer's firmware and the arm's
servos close PI loops on u, omega and each joint rate.  This block stands in for
them on the simulated plant: it turns ``v_ref`` into the platform's forward force and
yaw torque (as generalized forces on the planar base) and the arm's joint torques, and
applies the tyre grip: a stiff lateral damping force at the platform's reference
point, which keeps the non-holonomic constraint (no sideways slip).

The law is written once, as the plain functions below (numpy operations only, so they
run on float arrays and on arrays of ``pydrake.symbolic`` expressions), and
:func:`low_level_loops_block` describes the block from them; ``build_block`` makes
the LeafSystem or the C++ SymbolicVectorSystem implementation of it.  The arm's gravity
feed-forward is the model's own computation: for a short arm (up to
:data:`GRAVITY_IN_LAW_MAX_JOINTS` joints) the model's gravity torque inside the law
(``MultibodyPlant_[Expression]``'s gravity forces for the C++ block, the plant's for the
LeafSystem); for a longer one Drake's ``InverseDynamics`` in gravity-compensation mode
(:func:`make_arm_gravity_feedforward`), a separate block feeding the loops' ``tau_g``
input, in both implementations (:func:`drake_mm.robot.subsystem.make_robot` chooses).

Block ``low_level_velocity_loops``
----------------------------------
Inputs: ``v_ref`` (2 + na) [u_ref, omega_ref, theta_dot_ref ...]; ``plant_state``
(nq_plant + nv_plant); ``tau_g`` (na) the arm torque holding it against gravity (only
when the gravity torque is not inside the law).
Output: ``generalized_force`` (nv_plant) for the plant's ``applied_generalized_force``
port: [f_x, f_y, tau_psi] on the planar joint and the arm's joint torques (the arm
motors act on their joints directly; the actuators carry the reflected rotor inertia).
Continuous state: the integral of (v_ref - v) per channel, zero at the start.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from drake_mm.common.law_blocks import LawBlock, Output, build_block
from drake_mm.robot.sensors import (
    encoder_velocities,
    platform_body_velocities,
    split_plant_state,
)


#: Arms of up to this many joints get the gravity torque inside the loops' law (ours):
#: their symbolic gravity forces are a few hundred terms, cheaper to evaluate than a
#: second plant; a 7-joint arm's are ~12 000 characters, dearer than the plant, so it
#: keeps the separate gravity block (benchmarks/framework_costs.py measures both).
GRAVITY_IN_LAW_MAX_JOINTS = 3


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


def pi_effort(v_ref, v, integral, gains: LowLevelGains):
    """Per-channel PI effort ``kp (v_ref - v) + ki integral``."""
    return np.asarray(gains.kp) * (v_ref - v) + np.asarray(gains.ki) * integral


def platform_generalized_force(psi, f_forward, f_lateral, tau_yaw):
    """Body-frame forward/lateral forces and the yaw torque as planar-joint forces.

    Returns [f_x, f_y, tau_psi] (world frame).
    """
    c, s = np.cos(psi), np.sin(psi)
    return np.array([c * f_forward - s * f_lateral, s * f_forward + c * f_lateral, tau_yaw])


def low_level_generalized_forces(qd, psi, v_ref, integral, gains: LowLevelGains, tau_gravity):
    """Generalized forces of the platform and the arm torques (the loops' law).

    Parameters
    ----------
    qd : [x_dot, y_dot, psi_dot, theta_dot ...] (world-frame platform velocities).
    psi : platform heading (rad).
    v_ref : [u_ref, omega_ref, theta_dot_ref ...].
    integral : integral of (v_ref - v) per channel.
    gains : :class:`LowLevelGains`.
    tau_gravity : (na,) arm torque that holds the arm against gravity (feed-forward).

    Returns
    -------
    base_force : [f_x, f_y, tau_psi] on the planar joint.
    arm_torque : (na,) joint torques.
    v : [u, omega, theta_dot ...] the measured velocities.
    """
    v = encoder_velocities(qd, psi)
    _, v_lateral = platform_body_velocities(qd, psi)
    effort = pi_effort(v_ref, v, integral, gains)
    f_lateral = -gains.lateral_damping * v_lateral                  # tyre grip
    base = platform_generalized_force(psi, effort[0], f_lateral, effort[1])
    return base, effort[2:] + tau_gravity, v


def low_level_loops_block(gains: LowLevelGains, indices, nq_plant: int,
                          nv_plant: int, gravity=None) -> LawBlock:
    """The ports and laws of ``low_level_velocity_loops`` (see the module docstring).

    ``gravity`` : None (the arm's gravity torque comes in on the ``tau_g`` input), or a
    function ``theta -> tau_g`` on floats and on symbolic expressions (e.g.
    :meth:`MobileManipulatorKinematics.arm_gravity_torque`): then the block has no
    ``tau_g`` input and its law adds ``gravity(theta)`` itself.
    """
    nv, na = indices.nv, indices.na
    dof = np.asarray(indices.qd_index)  # plant velocity index of each qd entry

    def generalized_force(integral, v_ref, plant_state, tau_g=None):
        q, qd = split_plant_state(plant_state, indices, nq_plant)
        if gravity is not None:
            tau_g = gravity(q[3:])                                  # the model's gravity
        base, arm, _ = low_level_generalized_forces(qd, q[2], v_ref, integral, gains, tau_g)
        out = np.full(nv_plant, 0.0, dtype=np.result_type(base, arm))
        out[dof[:3]] = base
        out[dof[3:]] = arm
        return out

    def dynamics(integral, v_ref, plant_state, tau_g=None):
        q, qd = split_plant_state(plant_state, indices, nq_plant)
        return v_ref - encoder_velocities(qd, q[2])                 # d/dt integral

    inputs = {"v_ref": nv, "plant_state": nq_plant + nv_plant}
    if gravity is None:
        inputs["tau_g"] = na
    return LawBlock(
        name="low_level_velocity_loops", inputs=inputs,
        outputs={"generalized_force": Output(nv_plant, generalized_force, tuple(inputs))},
        initial_state=np.zeros(nv), dynamics=dynamics)


def make_low_level_loops(gains: LowLevelGains, indices, nq_plant: int, nv_plant: int,
                         implementation: str = "symbolic", gravity=None):
    """The loops as a system named ``low_level_velocity_loops`` ("symbolic" or "python");
    ``gravity`` as in :func:`low_level_loops_block`."""
    return build_block(low_level_loops_block(gains, indices, nq_plant, nv_plant, gravity),
                       implementation)


def make_arm_gravity_feedforward(kinematics, enabled: bool = True):
    """The arm's gravity torque from the plant's state: a Diagram ``arm_gravity_feedforward``.

    Input ``plant_state`` (the robot plant's state, same layout as ``kinematics.plant``);
    output ``tau_g`` (na): Drake's ``InverseDynamics`` in gravity-compensation mode on the
    kinematics' plant (-tau_gravity(q)), its arm entries selected by a MatrixGain.  With
    ``enabled`` False the output is zero (a constant source; the input is not read).
    """
    plant, idx = kinematics.plant, kinematics.indices
    nx, nv_plant = plant.num_multibody_states(), plant.num_velocities()
    builder = DiagramBuilder()
    if enabled:
        gravity = builder.AddNamedSystem(
            "inverse_dynamics",
            InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
        select = np.zeros((idx.na, nv_plant))
        select[np.arange(idx.na), np.asarray(idx.qd_index[3:])] = 1.0
        arm = builder.AddNamedSystem("arm_entries", MatrixGain(select))
        builder.Connect(gravity.get_output_port_generalized_force(), arm.get_input_port())
        builder.ExportInput(gravity.get_input_port_estimated_state(), "plant_state")
        builder.ExportOutput(arm.get_output_port(), "tau_g")
    else:
        from pydrake.systems.primitives import PassThrough

        sink = builder.AddNamedSystem("plant_state_unused", PassThrough(nx))
        builder.ExportInput(sink.get_input_port(), "plant_state")
        zero = builder.AddNamedSystem("no_gravity_feedforward",
                                      ConstantVectorSource(np.zeros(idx.na)))
        builder.ExportOutput(zero.get_output_port(), "tau_g")
    diagram = builder.Build()
    diagram.set_name("arm_gravity_feedforward")
    return diagram
