"""Odometry and encoders: the paper's q, v and h read off the plant's state.

The paper's experiments compute the control errors from the robot's internal
sensors (odometry for the platform pose, encoders for the joints).  This block
gives the controller those signals in the paper's coordinates.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def platform_body_velocities(qd_base, psi):
    """Forward speed u and lateral speed of the reference point from world velocities.

    Returns ``(u, v_lateral)``; the non-holonomic constraint is ``v_lateral = 0``.
    """
    c, s = np.cos(psi), np.sin(psi)
    return c * qd_base[0] + s * qd_base[1], -s * qd_base[0] + c * qd_base[1]


class OdometryAndEncoders(LeafSystem):
    """q, v, h and the platform slip from the plant's state.

    Input ports
    -----------
    plant_state : the MultibodyPlant's state.

    Output ports
    ------------
    q : (3 + na,) [x, y, psi, theta_1 ...] (m, m, rad, rad)
    v : (2 + na,) [u, omega, theta_dot_1 ...] (m/s, rad/s, rad/s)
    h : (3,) end-effector position in the world (m)
    slip : (1,) lateral speed of the platform's reference point (m/s)
    """

    def __init__(self, kinematics, nq_plant: int, nv_plant: int):
        super().__init__()
        self._kin = kinematics
        idx = kinematics.indices
        self._qi = np.asarray(idx.q_index)
        self._vi = nq_plant + np.asarray(idx.qd_index)
        self._state = self.DeclareVectorInputPort("plant_state", nq_plant + nv_plant)
        deps = {self.input_port_ticket(self._state.get_index())}
        self.DeclareVectorOutputPort("q", idx.nq, self._CalcQ, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("v", idx.nv, self._CalcV, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("h", 3, self._CalcH, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("slip", 1, self._CalcSlip, prerequisites_of_calc=deps)

    def _CalcQ(self, context, output: BasicVector):
        output.SetFromVector(self._state.Eval(context)[self._qi])

    def _CalcV(self, context, output: BasicVector):
        x = self._state.Eval(context)
        qd = x[self._vi]
        u, _ = platform_body_velocities(qd, x[self._qi[2]])
        out = np.empty(len(qd) - 1)
        out[0] = u
        out[1:] = qd[2:]
        output.SetFromVector(out)

    def _CalcH(self, context, output: BasicVector):
        output.SetFromVector(self._kin.h(self._state.Eval(context)[self._qi]))

    def _CalcSlip(self, context, output: BasicVector):
        x = self._state.Eval(context)
        _, lat = platform_body_velocities(x[self._vi], x[self._qi[2]])
        output.SetFromVector([lat])


def make_velocity_encoder_symbolic(indices, nq_plant: int, nv_plant: int):
    """v = [u, omega, theta_dot...] from the plant's state as a C++ SymbolicVectorSystem.

    The same as :class:`OdometryAndEncoders`' ``v`` output, without Python at plant
    rate.  It carries one constant continuous state: a SymbolicVectorSystem without
    state cannot sit in a diagram that integrates continuous states.
    """
    from pydrake.symbolic import MakeVectorVariable, cos, sin
    from pydrake.systems.primitives import SymbolicVectorSystem

    x = MakeVectorVariable(nq_plant + nv_plant, "x")
    dummy = MakeVectorVariable(1, "unused")
    psi = x[int(indices.q_index[2])]
    qd = [x[nq_plant + int(i)] for i in indices.qd_index]
    u = cos(psi) * qd[0] + sin(psi) * qd[1]
    system = SymbolicVectorSystem(state=dummy, input=x, dynamics=[0.0 * dummy[0]],
                                  output=[u] + qd[2:])
    system.set_name("velocity_encoders")
    return system
