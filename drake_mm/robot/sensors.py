"""Odometry and encoders: the paper's q, v and h read off the plant's state.

The paper's experiments compute the control errors from the robot's internal
sensors (odometry for the platform pose, encoders for the joints).  This block
gives the controller those signals in the paper's coordinates.

The block is described once (:func:`odometry_and_encoders_block`) from the plain
functions below, which run on float arrays and on arrays of ``pydrake.symbolic``
expressions, and is built as a LeafSystem or as C++ SymbolicVectorSystems by
:func:`drake_mm.common.law_blocks.build_block`.  ``h`` is the model's own forward
kinematics (:meth:`MobileManipulatorKinematics.h`, symbolic on a symbolic q).

Input ports
-----------
plant_state : the MultibodyPlant's state [positions, velocities].

Output ports
------------
q : (3 + na,) [x, y, psi, theta_1 ...] (m, m, rad, rad)
v : (2 + na,) [u, omega, theta_dot_1 ...] (m/s, rad/s, rad/s)
h : (3,) end-effector position in the world (m)
slip : (1,) lateral speed of the platform's reference point (m/s)
"""

from __future__ import annotations

import numpy as np

from drake_mm.common.law_blocks import LawBlock, Output, build_block


def split_plant_state(x, indices, nq_plant: int):
    """``(q, qd)`` from the plant's state ``x`` = [positions, velocities].

    q = [x, y, psi, theta ...]; qd = [x_dot, y_dot, psi_dot, theta_dot ...] (world-frame
    platform velocities).
    """
    x = np.asarray(x)
    return x[np.asarray(indices.q_index)], x[nq_plant + np.asarray(indices.qd_index)]


def platform_body_velocities(qd_base, psi):
    """Forward speed u and lateral speed of the reference point from world velocities.

    Returns ``(u, v_lateral)``; the non-holonomic constraint is ``v_lateral = 0``.
    """
    c, s = np.cos(psi), np.sin(psi)
    return c * qd_base[0] + s * qd_base[1], -s * qd_base[0] + c * qd_base[1]


def encoder_velocities(qd, psi):
    """v = [u, omega, theta_dot ...] from qd = [x_dot, y_dot, psi_dot, theta_dot ...]."""
    u, _ = platform_body_velocities(qd, psi)
    return np.concatenate([[u], qd[2:]])


def odometry_and_encoders_block(kinematics, nq_plant: int, nv_plant: int) -> LawBlock:
    """The ports and laws of the odometry and encoders (see the module docstring).

    ``kinematics`` : :class:`~drake_mm.robot.kinematics.MobileManipulatorKinematics` of
    the plant's model (gives the indices and h).
    """
    idx = kinematics.indices

    def split(plant_state):
        return split_plant_state(plant_state, idx, nq_plant)

    def q(_, plant_state):
        return split(plant_state)[0]

    def v(_, plant_state):
        q_, qd = split(plant_state)
        return encoder_velocities(qd, q_[2])

    def h(_, plant_state):
        return kinematics.h(split(plant_state)[0])

    def slip(_, plant_state):
        q_, qd = split(plant_state)
        return np.array([platform_body_velocities(qd, q_[2])[1]])

    reads = ("plant_state",)
    # v and slip are cheap and read at plant rate: one C++ system; q (a selection of
    # the state: an AffineSystem) and h (the model's forward kinematics, read by the
    # path reference and the logger only) each their own.
    return LawBlock(
        name="odometry_and_encoders",
        inputs={"plant_state": nq_plant + nv_plant},
        outputs={"q": Output(idx.nq, q, reads),
                 "v": Output(idx.nv, v, reads, group="odometry"),
                 "h": Output(3, h, reads),
                 "slip": Output(1, slip, reads, group="odometry")})


def make_odometry_and_encoders(kinematics, nq_plant: int, nv_plant: int,
                               implementation: str = "symbolic"):
    """The block as a system named ``odometry_and_encoders`` ("symbolic" or "python")."""
    return build_block(odometry_and_encoders_block(kinematics, nq_plant, nv_plant),
                       implementation)
