"""Kinematics of the mobile manipulator, computed from its MultibodyPlant.

``h(q)``, ``J(q)`` (paper eq. 1, with respect to v = [u, omega, theta_dot...]),
``T(q)`` (q_dot = T v), the manipulability ``w(q)`` (eq. 9) and the arm
configuration of maximum manipulability (the paper's theta_d, section 5).

Everything is evaluated on a private MultibodyPlant of the same model, so it
serves the controller, tests and post-processing without a diagram.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.symbolic import Expression

from drake_mm.control.laws.kinematic_control import manipulability
from drake_mm.robot.model import (
    N_P,
    add_mobile_manipulator,
    finalize_indices,
    transformation_matrix,
)
from drake_mm.schema import DEFAULT_MODEL_URL


class MobileManipulatorKinematics:
    """Forward and differential kinematics of the mobile manipulator.

    Parameters
    ----------
    model_url : URDF of the robot (``package://drake_mm/...`` or a file path).

    Notes
    -----
    The object keeps one plant context and only writes the positions into it
    when q changes, so repeated calls at the same q are cheap.  Not thread-safe.
    """

    def __init__(self, model_url: str = DEFAULT_MODEL_URL):
        self.model_url = model_url
        plant = MultibodyPlant(0.0)
        # The geometry of the model too (the platform's footprint for the checks and the
        # figures); the plant is never simulated, so no diagram is built.
        self.scene_graph = SceneGraph()
        plant.RegisterAsSourceForSceneGraph(self.scene_graph)
        base, instance = add_mobile_manipulator(plant, model_url)
        plant.Finalize()
        self.plant = plant
        self.indices = finalize_indices(plant, base, instance)
        self._context = plant.CreateDefaultContext()
        self._q_full = plant.GetPositions(self._context).copy()
        self._q_last = None
        self._q_default = self._q_full.copy()
        self._symbolic_plant = None  # made on the first symbolic h
        self._optimal_arm = {}       # optimal_arm_configuration results by arguments
        self.na = self.indices.na
        self.nq = self.indices.nq
        self.nv = self.indices.nv
        self._ee = self.indices.end_effector_frame
        self._world = plant.world_frame()
        # Points of the arm chain, for drawing: the arm base and each joint's child frame.
        self._chain_frames = [j.frame_on_parent() for j in self.indices.arm_joints] + [self._ee]

    # -- state handling -------------------------------------------------------
    def _set_q(self, q) -> None:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ValueError(f"q must have shape ({self.nq},), got {q.shape}")
        if self._q_last is not None and (q == self._q_last).all():
            return
        self._q_full[self.indices.q_index] = q
        self.plant.SetPositions(self._context, self._q_full)
        self._q_last = q.copy()

    def _symbolic(self):
        """The model as a ``MultibodyPlant_[Expression]`` and a context of it (made once)."""
        if self._symbolic_plant is None:
            plant = self.plant.ToSymbolic()
            self._symbolic_plant = (plant, plant.CreateDefaultContext(),
                                    plant.get_frame(self._ee.index()), plant.world_frame())
        return self._symbolic_plant

    # -- geometry ---------------------------------------------------------------
    def platform_collision_shapes(self) -> list:
        """[(shape, X_PG)] of the platform's collision geometry, poses in its body frame."""
        inspector = self.scene_graph.model_inspector()
        return [(inspector.GetShape(gid), inspector.GetPoseInFrame(gid))
                for gid in self.plant.GetCollisionGeometriesForBody(self.indices.platform_body)]

    def platform_box(self):
        """(length, width, height, z_bottom) of the platform's box collision geometry (m),
        or None if it has none (the figures draw the platform as this box)."""
        for shape, X in self.platform_collision_shapes():
            if isinstance(shape, Box):
                return (shape.width(), shape.depth(), shape.height(),
                        float(X.translation()[2] - shape.height() / 2))
        return None

    # -- kinematics -----------------------------------------------------------
    def h(self, q) -> np.ndarray:
        """End-effector position in the world frame, shape (3,).

        ``q`` of floats: evaluated on the plant (float array).  ``q`` of
        ``pydrake.symbolic`` variables or expressions: the same forward kinematics on
        the model's symbolic plant (array of Expressions), e.g. for a
        SymbolicVectorSystem.
        """
        q_array = np.asarray(q)
        if q_array.dtype == object:
            return self._h_symbolic(q_array)
        self._set_q(q)
        return self.plant.CalcPointsPositions(
            self._context, self._ee, np.zeros(3), self._world
        ).ravel()

    def _h_symbolic(self, q) -> np.ndarray:
        if q.shape != (self.nq,):
            raise ValueError(f"q must have shape ({self.nq},), got {q.shape}")
        plant, context, ee, world = self._symbolic()
        q_full = np.array([Expression(v) for v in self._q_default], dtype=object)
        q_full[self.indices.q_index] = [Expression(v) for v in q]
        plant.SetPositions(context, q_full)
        return plant.CalcPointsPositions(context, ee, np.zeros(3), world).ravel()

    def T(self, q) -> np.ndarray:
        """T(q) of q_dot = T(q) v, shape (3 + na, 2 + na)."""
        return transformation_matrix(np.asarray(q, dtype=float), self.na)

    def J(self, q) -> np.ndarray:
        """Jacobian of h with respect to v (h_dot = J v, paper eq. 1), shape (3, 2 + na)."""
        self._set_q(q)
        Jq = self.plant.CalcJacobianTranslationalVelocity(
            self._context,
            JacobianWrtVariable.kQDot,
            self._ee,
            np.zeros(3),
            self._world,
            self._world,
        )
        # J = (df/dq) T(q): columns of the plant's q_dot in the order of q.
        return Jq[:, self.indices.q_index] @ self.T(q)

    def h_and_J(self, q):
        """Both h(q) and J(q) (one context update)."""
        return self.h(q), self.J(q)

    def manipulability(self, q) -> float:
        """w = sqrt(det(J J^T)) of the whole mobile manipulator (paper eq. 9)."""
        return manipulability(self.J(q))

    def arm_jacobian(self, q) -> np.ndarray:
        """The columns of J that belong to the arm joints, shape (3, na)."""
        return self.J(q)[:, N_P:]

    def arm_manipulability(self, theta) -> float:
        """Manipulability of the arm alone, sqrt(det(J_a J_a^T)), at joint angles ``theta``."""
        q = np.zeros(self.nq)
        q[3:] = theta
        Ja = self.arm_jacobian(q)  # 3 x na: na < 3 arms have none (0), not eq. 9's m <= n
        return float(np.sqrt(max(np.linalg.det(Ja @ Ja.T), 0.0)))

    def arm_points(self, q) -> np.ndarray:
        """World positions of the arm's chain (each joint's origin, then h), shape (na + 1, 3)."""
        self._set_q(q)
        pts = [
            self.plant.CalcPointsPositions(self._context, f, np.zeros(3), self._world).ravel()
            for f in self._chain_frames
        ]
        return np.array(pts)

    def arm_gravity_torque(self, theta) -> np.ndarray:
        """Arm joint torques that hold the arm still against gravity at angles ``theta``."""
        theta = np.asarray(theta, dtype=float)
        q = self._q_last.copy() if self._q_last is not None else np.zeros(self.nq)
        q[3:] = theta  # gravity on the arm does not depend on the platform pose
        self._set_q(q)
        tau = self.plant.CalcGravityGeneralizedForces(self._context)
        return -tau[self.indices.qd_index[3:]]

    def joint_limits(self):
        """(lower, upper) position limits of the arm joints, from the model."""
        lo = np.array([j.position_lower_limits()[0] for j in self.indices.arm_joints])
        hi = np.array([j.position_upper_limits()[0] for j in self.indices.arm_joints])
        return lo, hi

    def joint_velocity_limits(self) -> np.ndarray:
        """Velocity limits of the arm joints, from the model (rad/s)."""
        return np.array([j.velocity_upper_limits()[0] for j in self.indices.arm_joints])

    def optimal_arm_configuration(self, theta0=None, *, fixed=(0,), tol=1e-10):
        """Arm angles that maximise the arm's manipulability (the paper's theta_d).

        Parameters
        ----------
        theta0 : starting guess; default 0.6 rad on the first pitch joint and
            -1.2 rad on the second, 0 elsewhere.
        fixed : indices of joints kept at ``theta0`` (the base yaw does not change
            the arm's manipulability).
        tol : tolerance of the optimiser.

        Returns
        -------
        theta_opt : np.ndarray of shape (na,)
        w_opt : float, the arm manipulability there.

        The result is computed once per set of arguments and kept on this object.
        """
        if theta0 is None:
            theta0 = np.zeros(self.na)
            if self.na >= 3:
                theta0[1], theta0[2] = 0.6, -1.2
        theta0 = np.asarray(theta0, dtype=float)
        key = (tuple(theta0), tuple(fixed), float(tol))
        if key not in self._optimal_arm:
            self._optimal_arm[key] = self._optimize_arm(theta0, fixed, tol)
        theta, w = self._optimal_arm[key]
        return theta.copy(), w

    def _optimize_arm(self, theta0, fixed, tol):
        from scipy.optimize import minimize

        free = [i for i in range(self.na) if i not in set(fixed)]
        lo, hi = self.joint_limits()

        def cost(x):
            th = theta0.copy()
            th[free] = x
            return -self.arm_manipulability(th)

        res = minimize(
            cost,
            theta0[free],
            method="L-BFGS-B",
            bounds=list(zip(lo[free], hi[free])),
            options={"ftol": tol * 1e-3, "gtol": tol},
        )
        # Polish with Nelder-Mead: the optimum is flat, gradient-free polishing is robust.
        res = minimize(
            cost, res.x, method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-15}
        )
        theta = theta0.copy()
        theta[free] = res.x
        return theta, -float(res.fun)


#: The kinematics of each model URL built in this process (see :func:`shared_kinematics`).
KINEMATICS_BY_URL: dict = {}


def shared_kinematics(model_url: str = DEFAULT_MODEL_URL) -> MobileManipulatorKinematics:
    """The :class:`MobileManipulatorKinematics` of ``model_url``, built once per process
    and shared by everything that needs the model without simulating it (the scenario
    checks, the station, the metrics, the figures)."""
    kin = KINEMATICS_BY_URL.get(model_url)
    if kin is None:
        kin = KINEMATICS_BY_URL[model_url] = MobileManipulatorKinematics(model_url)
    return kin
