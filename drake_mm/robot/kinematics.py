"""Kinematics of the mobile manipulator, computed from its MultibodyPlant.

``h(q)``, ``J(q)`` (paper eq. 1, with respect to v = [u, omega, theta_dot...]),
``T(q)`` (q_dot = T v), the end effector's orientation ``rotation(q)`` and angular
Jacobian ``J_angular(q)`` (for the orientation task), the manipulability ``w(q)``
(eq. 9) and the arm configuration of maximum manipulability (the paper's theta_d,
section 5; the whole robot's where the arm alone has none).

Everything is evaluated on a private MultibodyPlant of the same model, so it
serves the controller, tests and post-processing without a diagram.  The controller's
``h_and_J(q)`` is one plain-Python function generated from that plant's symbolic
version (``MultibodyPlant_[Expression]``, :mod:`drake_mm.common.codegen`), equal to the
plant's own ``h`` and ``J`` to round-off (``tests/test_codegen.py``); ``J_dot(q, q_dot)``
(the rate of J along q_dot, for the exact v_c_dot) is generated the same way from the
symbolic J (``tests/test_v_c_dot_exact.py``: against the hand-derived J).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, PrismaticJoint
from pydrake.symbolic import Expression, Jacobian, MakeVectorVariable, cos, sin

from drake_mm.common.codegen import python_function
from drake_mm.control.laws.kinematic_control import manipulability
from drake_mm.robot.model import (
    N_P,
    add_mobile_manipulator,
    finalize_indices,
    jacobian_wrt_v,
    transformation_matrix,
)
from drake_mm.schema import DEFAULT_MODEL_URL


class MobileManipulatorKinematics:
    """Forward and differential kinematics of the mobile manipulator.

    Parameters
    ----------
    model_url : URDF of the robot (``package://drake_mm/...`` or a file path).
    end_effector_frame : the model's frame carrying h (a link or a ``<frame>``).
    end_effector_offset : [x, y, z] of h in that frame (m).
    platform_body : the platform's link (root of the model).
    arm_joints : names of the arm joints, base to tip; empty: the actuated 1-DOF joints
        on the chain from the platform to the end-effector frame.

    Notes
    -----
    The parameters are the ``robot`` options of :class:`drake_mm.schema.RobotConfig`.

    The object keeps one plant context and only writes the positions into it
    when q changes, so repeated calls at the same q are cheap.  Not thread-safe.
    """

    def __init__(self, model_url: str = DEFAULT_MODEL_URL, *,
                 end_effector_frame: str = "end_effector", end_effector_offset=(0.0, 0.0, 0.0),
                 platform_body: str = "platform", arm_joints=(), locked_joints=(),
                 packages=(), unreadable_meshes: str = "error"):
        self.model_url = model_url
        self.options = dict(end_effector_frame=end_effector_frame,
                            end_effector_offset=tuple(float(x) for x in end_effector_offset),
                            platform_body=platform_body, arm_joints=tuple(arm_joints),
                            locked_joints=_pairs(locked_joints), packages=_pairs(packages),
                            unreadable_meshes=unreadable_meshes)
        self.key = model_key(model_url, self.options)
        plant = MultibodyPlant(0.0)
        # The geometry of the model too (the platform's footprint for the checks and the
        # figures); the plant is never simulated, so no diagram is built.
        self.scene_graph = SceneGraph()
        plant.RegisterAsSourceForSceneGraph(self.scene_graph)
        base, instance, layout = add_mobile_manipulator(
            plant, model_url, **load_options(self.options))
        plant.Finalize()
        self.plant = plant
        self.layout = layout
        self.indices = finalize_indices(plant, base, instance, layout,
                                        end_effector_frame=end_effector_frame,
                                        platform_body=platform_body)
        self._context = plant.CreateDefaultContext()
        self._q_full = plant.GetPositions(self._context).copy()
        self._q_last = None
        self._q_default = self._q_full.copy()
        self._symbolic_plant = None  # made on the first symbolic h
        self._h_and_J = None         # generated on the first h_and_J
        self._J_dot = None           # generated on the first J_dot
        self._optimal_arm = {}       # optimal_arm_configuration results by arguments
        self.na = self.indices.na
        self.nq = self.indices.nq
        self.nv = self.indices.nv
        self._ee = self.indices.end_effector_frame
        self._p_ee = np.asarray(self.options["end_effector_offset"], dtype=float)  # in _ee
        self._world = plant.world_frame()
        # Points of the arm chain, for drawing: the arm base and each joint's child frame.
        self._chain_frames = [j.frame_on_parent() for j in self.indices.arm_joints] + [self._ee]

    # -- state handling -------------------------------------------------------
    def _checked_q(self, q, name: str = "q", dtype=float) -> np.ndarray:
        """``q`` as an array of ``dtype``; ValueError naming ``name`` unless its shape is
        ``(nq,)``."""
        q = np.asarray(q, dtype=dtype)
        if q.shape != (self.nq,):
            raise ValueError(f"{name} must have shape ({self.nq},), got {q.shape}")
        return q

    def _set_q(self, q) -> None:
        q = self._checked_q(q)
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

    def platform_box_geometry(self):
        """(Box, X_PG): the box bounding every collision shape of the platform (boxes,
        cylinders, spheres, capsules, ellipsoids, meshes; axis-aligned in the platform's
        frame, X_PG its centre's pose there), or None if the platform has none.  A
        single box is itself."""
        from pydrake.math import RigidTransform

        shapes = self.platform_collision_shapes()
        if len(shapes) == 1 and isinstance(shapes[0][0], Box):
            return shapes[0]
        points = [shape_outline(shape, X) for shape, X in shapes]
        points = [p for p in points if p is not None]
        if not points:
            return None
        pts = np.concatenate(points)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        size = hi - lo
        return Box(*size), RigidTransform((lo + hi) / 2)

    def platform_box(self):
        """(length, width, height, z_bottom) of :meth:`platform_box_geometry` (m), or None
        if the platform has no collision geometry (the figures draw the platform as this
        box)."""
        found = self.platform_box_geometry()
        if found is None:
            return None
        shape, X = found
        return (shape.width(), shape.depth(), shape.height(),
                float(X.translation()[2] - shape.height() / 2))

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
        return self._h_at_q()

    def _h_at_q(self) -> np.ndarray:
        """h at the context's q (set by ``_set_q``)."""
        return self.plant.CalcPointsPositions(
            self._context, self._ee, self._p_ee, self._world).ravel()

    def _J_at_q(self, q) -> np.ndarray:
        """J at the context's q (set by ``_set_q``; ``q`` the same, as floats)."""
        Jq = self.plant.CalcJacobianTranslationalVelocity(
            self._context, JacobianWrtVariable.kQDot, self._ee, self._p_ee,
            self._world, self._world)
        # J = (df/dq) T(q): columns of the plant's q_dot in the order of q.
        return jacobian_wrt_v(Jq[:, self.indices.q_index], q)             # eq. 1

    def _h_symbolic(self, q) -> np.ndarray:
        q = self._checked_q(q, dtype=object)
        plant, context, ee, world = self._symbolic_at(self.indices.q_index, q)
        return plant.CalcPointsPositions(context, ee, self._p_ee, world).ravel()

    def _symbolic_at(self, index, values):
        """:meth:`_symbolic` with the plant's positions ``index`` set to ``values``
        (variables or expressions), the others at the model's defaults."""
        plant, context, ee, world = self._symbolic()
        q_full = np.array([Expression(v) for v in self._q_default], dtype=object)
        q_full[index] = [v if isinstance(v, Expression) else Expression(v) for v in values]
        plant.SetPositions(context, q_full)
        return plant, context, ee, world

    def T(self, q) -> np.ndarray:
        """T(q) of q_dot = T(q) v, shape (3 + na, 2 + na)."""
        return transformation_matrix(np.asarray(q, dtype=float), self.na)

    def J(self, q) -> np.ndarray:
        """Jacobian of h with respect to v (h_dot = J v, paper eq. 1), shape (3, 2 + na)."""
        self._set_q(q)
        return self._J_at_q(np.asarray(q, dtype=float))

    def point_jacobian(self, q, body_name: str, p_B) -> np.ndarray:
        """Jacobian with respect to v of the world velocity of the point ``p_B`` (m, in
        the frame of the body ``body_name``), shape (3, 2 + na) (paper eq. 1)."""
        self._set_q(q)
        frame = self.plant.GetBodyByName(body_name, self.indices.model_instance).body_frame()
        Jq = self.plant.CalcJacobianTranslationalVelocity(
            self._context, JacobianWrtVariable.kQDot, frame,
            np.asarray(p_B, dtype=float).reshape(3, 1), self._world, self._world)
        return jacobian_wrt_v(Jq[:, self.indices.q_index], np.asarray(q, dtype=float))

    def rotation(self, q) -> np.ndarray:
        """R_WE, the end-effector frame's orientation in the world, shape (3, 3)."""
        self._set_q(q)
        return self.plant.CalcRelativeTransform(
            self._context, self._world, self._ee).rotation().matrix()

    def J_angular(self, q) -> np.ndarray:
        """Jacobian of the end-effector frame's angular velocity in the world with
        respect to v (omega = J_omega v), shape (3, 2 + na)."""
        self._set_q(q)
        Jq = self.plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kQDot, self._ee, self._p_ee,
            self._world, self._world)
        return jacobian_wrt_v(Jq[:3, self.indices.q_index], np.asarray(q, dtype=float))

    def h_and_J(self, q):
        """Both h(q) and J(q), what the controller needs per sample: one call of a
        function generated from the model's symbolic forward kinematics
        (:meth:`h_and_J_function`), no plant call."""
        q = self._checked_q(q)
        if self._h_and_J is None:
            self._h_and_J = self.h_and_J_function()
        values = self._h_and_J(q.tolist())
        return np.array(values[:3]), np.array(values[3:]).reshape(3, self.nv)

    def h_and_J_function(self):
        """A plain-Python function ``f(q) -> (h_x, h_y, h_z, J_00, J_01, ...)`` (J row by
        row, with respect to v) generated from the symbolic model: h = the end
        effector's position on ``MultibodyPlant_[Expression]``, J = (dh/dq) T(q) (eq. 1)
        by symbolic differentiation (:func:`drake_mm.common.codegen.python_function`)."""
        q = MakeVectorVariable(self.nq, "q")
        h, J = self._h_and_J_symbolic(q)
        return python_function([q], np.concatenate([h, J.reshape(-1)]), "h_and_J")

    def _h_and_J_symbolic(self, q):
        """h(q) and J(q) (3 x nv, with respect to v) as Expressions of the variables q."""
        h = self._h_symbolic(q)
        J_q = Jacobian(h, q)
        c, s = cos(q[2]), sin(q[2])
        J = np.empty((3, self.nv), dtype=object)
        J[:, 0] = J_q[:, 0] * c + J_q[:, 1] * s                           # T(q), eq. 1
        J[:, 1:] = J_q[:, 2:]
        return h, J

    def J_dot(self, q, q_dot) -> np.ndarray:
        """dJ/dt = sum_i dJ/dq_i q_dot_i, the rate of J (eq. 1, with respect to v) when q
        moves at ``q_dot`` (3 + na entries, e.g. T(q) v), shape (3, 2 + na): one call of
        a function generated from the symbolic model (:meth:`J_dot_function`)."""
        q, q_dot = self._checked_q(q), self._checked_q(q_dot, "q_dot")
        if self._J_dot is None:
            self._J_dot = self.J_dot_function()
        return np.array(self._J_dot(q.tolist(), q_dot.tolist())).reshape(3, self.nv)

    def J_dot_function(self):
        """A plain-Python function ``f(q, q_dot) -> (J_dot_00, J_dot_01, ...)`` (row by
        row) generated from the symbolic J of :meth:`h_and_J_function` by symbolic
        differentiation: ``J_dot = sum_i (dJ/dq_i) q_dot_i``."""
        q = MakeVectorVariable(self.nq, "q")
        q_dot = MakeVectorVariable(self.nq, "q_dot")
        _, J = self._h_and_J_symbolic(q)
        J_flat = J.reshape(-1)
        with np.errstate(invalid="ignore"):  # see law_blocks._trace: a false warning
            J_dot = Jacobian(J_flat, q) @ q_dot                # d/dt J(q(t)), chain rule
        return python_function([q, q_dot], J_dot, "J_dot")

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

    def link_origins(self, q) -> list:
        """``(name, p_W)`` of every link of the model at ``q``: its frame's origin in
        the world (the model instance's bodies, in body-index order)."""
        self._set_q(q)
        plant = self.plant
        return [(body.name(), plant.EvalBodyPoseInWorld(self._context, body)
                 .translation().copy())
                for body in (plant.get_body(i) for i in
                             plant.GetBodyIndices(self.indices.model_instance))]

    def arm_points(self, q) -> np.ndarray:
        """World positions of the arm's chain (each joint's origin, then h), shape (na + 1, 3)."""
        self._set_q(q)
        pts = [
            self.plant.CalcPointsPositions(
                self._context, f, self._p_ee if f is self._ee else np.zeros(3), self._world
            ).ravel()
            for f in self._chain_frames
        ]
        return np.array(pts)

    def arm_gravity_torque(self, theta) -> np.ndarray:
        """Arm joint torques that hold the arm still against gravity at angles ``theta``.

        ``theta`` of floats: the plant's ``CalcGravityGeneralizedForces``; of
        ``pydrake.symbolic`` variables or expressions: the same on the model's symbolic
        plant (array of Expressions), e.g. for a SymbolicVectorSystem.
        """
        if np.asarray(theta).dtype == object:
            plant, context, _, _ = self._symbolic_at(self.indices.q_index[3:], theta)
            return -plant.CalcGravityGeneralizedForces(context)[self.indices.qd_index[3:]]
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

    def prismatic_joints(self) -> list:
        """Indices of the arm joints that slide (prismatic: a torso lift, say)."""
        return [k for k, j in enumerate(self.indices.arm_joints)
                if isinstance(j, PrismaticJoint)]

    def _axes_at_zero(self):
        """(k, world axis) of each revolute arm joint at the zero configuration."""
        plant = self.plant
        ctx = plant.CreateDefaultContext()
        for k, joint in enumerate(self.indices.arm_joints):
            if isinstance(joint, PrismaticJoint):
                yield k, None
                continue
            R_WF = plant.CalcRelativeTransform(ctx, plant.world_frame(),
                                               joint.frame_on_parent()).rotation().matrix()
            yield k, R_WF @ np.asarray(joint.revolute_axis(), dtype=float)

    def leading_vertical_joints(self) -> list:
        """Indices of the arm joints at the arm's base that turn about the vertical (at
        the zero configuration; a vertical slide before them, a torso lift, leaves their
        axis vertical): they move h round the arm's base without changing any
        manipulability or height."""
        out = []
        for k, axis in self._axes_at_zero():
            if axis is None:
                joint = self.indices.arm_joints[k]
                R = self.plant.CalcRelativeTransform(
                    self.plant.CreateDefaultContext(), self.plant.world_frame(),
                    joint.frame_on_parent()).rotation().matrix()
                if abs(abs((R @ np.asarray(joint.translation_axis(), float))[2]) - 1) < 1e-9:
                    continue  # a vertical slide
                break
            if abs(abs(axis[2]) - 1.0) > 1e-9:
                break
            out.append(k)
        return out

    def pitch_joints(self) -> list:
        """Indices of the revolute arm joints whose axis is horizontal at the zero
        configuration and across the arm's reach (y of the platform; a roll joint along
        its link is horizontal too, but along x): they raise and lower the arm."""
        return [k for k, axis in self._axes_at_zero()
                if axis is not None and abs(axis[2]) < 1e-9 and abs(axis[0]) < 1e-9]

    def manipulability_measure(self) -> str:
        """What :meth:`optimal_arm_configuration` maximises: ``"arm"`` (the arm alone,
        sqrt(det(J_a J_a^T)), na >= 3) or ``"whole robot"`` (eq. 9 on the whole J: an arm
        of fewer than 3 joints has no manipulability of its own)."""
        return "arm" if self.na >= 3 else "whole robot"

    def _measure(self, theta, measure: str) -> float:
        if measure == "arm":
            return self.arm_manipulability(theta)
        q = np.zeros(self.nq)
        q[3:] = theta
        return self.manipulability(q)

    def optimal_arm_configuration(self, theta0=None, *, fixed=None, tol=1e-10):
        """Arm angles that maximise the manipulability (the paper's theta_d).

        The arm's own manipulability sqrt(det(J_a J_a^T)) when it has one (na >= 3);
        an arm of fewer joints has none (J_a J_a^T is singular everywhere), so then the
        whole robot's w of eq. (9) is maximised instead, and a warning says so
        (:meth:`manipulability_measure`).

        Parameters
        ----------
        theta0 : starting guess; default the paper's kind of posture: 0.6 rad on the
            first pitch joint (:meth:`pitch_joints`), -1.2 rad on the second, 0 elsewhere
            (inside the limits), signed so that the first raises the upper arm whichever
            way the model's pitch axes point, and a slide (a torso lift) in the middle of
            its travel (ours: it changes no manipulability).  The optimum found is the local one from
            there (an arm has mirror optima of the same manipulability: this picks the
            elbow-up one).
        fixed : indices of joints kept at ``theta0``; default the leading joints that
            turn about the vertical (:meth:`leading_vertical_joints`) and the slides
            (:meth:`prismatic_joints`): they do not change the manipulability.
        tol : tolerance of the optimiser.

        Returns
        -------
        theta_opt : np.ndarray of shape (na,)
        w_opt : float, the manipulability there.

        The result is computed once per set of arguments and kept on this object.
        """
        if fixed is None:   # (a slide changes no manipulability either)
            fixed = sorted(set(self.leading_vertical_joints()) | set(self.prismatic_joints()))
        lo, hi = self.joint_limits()
        if theta0 is None:
            theta0 = np.zeros(self.na)
            axes = dict(self._axes_at_zero())
            for k, value in zip(self.pitch_joints(), (0.6, -1.2)):
                # a turn about the world axis a lifts a point ahead (x) at rate -a_y
                theta0[k] = value * (1.0 if axes[k][1] < 0 else -1.0)
            for k in self.prismatic_joints():   # a slide in the middle of its travel (ours)
                if np.isfinite(lo[k]) and np.isfinite(hi[k]):
                    theta0[k] = (lo[k] + hi[k]) / 2
            theta0 = np.clip(theta0, lo, hi)
        theta0 = np.asarray(theta0, dtype=float)
        key = (tuple(theta0), tuple(fixed), float(tol))
        if key not in self._optimal_arm:
            measure = self.manipulability_measure()
            if measure != "arm":
                import warnings

                warnings.warn(
                    f"{self.model_url}: the arm has {self.na} joint(s), fewer than the 3 of "
                    "h, so it has no manipulability of its own; theta_d maximises the whole "
                    "robot's manipulability w = sqrt(det(J J^T)) (eq. 9) instead",
                    stacklevel=2)
            self._optimal_arm[key] = self._optimize_arm(theta0, fixed, tol, measure)
        theta, w = self._optimal_arm[key]
        return theta.copy(), w

    def _optimize_arm(self, theta0, fixed, tol, measure="arm"):
        from scipy.optimize import minimize

        free = [i for i in range(self.na) if i not in set(fixed)]
        lo, hi = self.joint_limits()
        lo_f = np.where(np.isfinite(lo), lo, -np.pi)[free]
        hi_f = np.where(np.isfinite(hi), hi, np.pi)[free]
        if not free:
            return theta0.copy(), self._measure(theta0, measure)

        def cost(x):
            th = theta0.copy()
            th[free] = x
            return -self._measure(th, measure)

        best = minimize(cost, theta0[free], method="L-BFGS-B", bounds=list(zip(lo_f, hi_f)),
                        options={"ftol": tol * 1e-3, "gtol": tol})
        # Polish with Nelder-Mead (inside the limits): the optimum is flat,
        # gradient-free polishing is robust.
        res = minimize(cost, best.x, method="Nelder-Mead", bounds=list(zip(lo_f, hi_f)),
                       options={"xatol": 1e-9, "fatol": 1e-15})
        if res.fun > best.fun:
            res = best
        theta = theta0.copy()
        theta[free] = res.x
        return theta, -float(res.fun)


#: Points on a circle used to bound a round shape: the polygon through them is drawn
#: round the circle (its corners at r / cos(pi / n)), so it contains the shape.
ROUND_POINTS = 32


def shape_outline(shape, X_BG):
    """Points (N, 3) in the body's frame whose convex hull contains ``shape`` placed at
    ``X_BG`` (a Box's corners, a polygon round a Cylinder's or Capsule's ends, a Sphere's
    or Ellipsoid's bounding box, a Mesh's or Convex's convex hull); None for a shape
    without extent (a HalfSpace)."""
    from pydrake.geometry import Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                       dtype=float)
    if isinstance(shape, Box):
        local = corners * np.array([shape.width(), shape.depth(), shape.height()]) / 2
    elif isinstance(shape, Sphere):
        local = corners * shape.radius()
    elif isinstance(shape, Ellipsoid):
        local = corners * np.array([shape.a(), shape.b(), shape.c()])
    elif isinstance(shape, (Cylinder, Capsule)):
        n = ROUND_POINTS
        a = 2 * np.pi * np.arange(n) / n
        r = shape.radius() / np.cos(np.pi / n)
        ring = np.column_stack([r * np.cos(a), r * np.sin(a)])
        half = shape.length() / 2 + (shape.radius() if isinstance(shape, Capsule) else 0.0)
        local = np.concatenate([np.column_stack([ring, np.full(n, z)]) for z in (-half, half)])
    elif isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()
        local = np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)
    else:
        return None
    return local @ X_BG.rotation().matrix().T + X_BG.translation()


def _pairs(mapping) -> tuple:
    """A {name: value} mapping (or its sorted pairs) as sorted pairs (hashable)."""
    items = mapping.items() if isinstance(mapping, dict) else mapping
    return tuple(sorted((str(k), v) for k, v in items))


def load_options(options: dict) -> dict:
    """The keyword arguments of :func:`~drake_mm.robot.model.add_mobile_manipulator` from
    the model options (those of :class:`MobileManipulatorKinematics`)."""
    return dict(platform_body=options["platform_body"],
                end_effector_frame=options["end_effector_frame"],
                arm_joints=tuple(options["arm_joints"]),
                locked_joints=dict(options["locked_joints"]),
                packages=dict(options["packages"]),
                unreadable_meshes=options["unreadable_meshes"])


#: The model options of the shipped robot's defaults.
DEFAULT_OPTIONS = dict(end_effector_frame="end_effector", end_effector_offset=(0.0, 0.0, 0.0),
                       platform_body="platform", arm_joints=(), locked_joints=(), packages=(),
                       unreadable_meshes="error")


def model_key(model_url: str, options: dict | None = None):
    """The cache key of a model: its URL alone with the default options, else the URL
    and the options (see :class:`MobileManipulatorKinematics`)."""
    default = DEFAULT_OPTIONS
    if not options:
        return model_url
    options = {**default, **options}
    options["end_effector_offset"] = tuple(float(x) for x in options["end_effector_offset"])
    options["arm_joints"] = tuple(options["arm_joints"])
    options["locked_joints"] = _pairs(options["locked_joints"])
    options["packages"] = _pairs(options["packages"])
    if options == default:
        return model_url
    return (model_url,) + tuple(sorted(options.items()))


#: The kinematics of each model URL built in this process (see :func:`shared_kinematics`).
KINEMATICS_BY_URL: dict = {}


def shared_kinematics(model_url=DEFAULT_MODEL_URL) -> MobileManipulatorKinematics:
    """The :class:`MobileManipulatorKinematics` of a model, built once per process and
    shared by everything that needs the model without simulating it (the scenario
    checks, the station, the metrics, the figures).

    ``model_url`` is a URL (the model with the default options) or a
    :class:`~drake_mm.schema.RobotConfig` (its URL and options: end-effector frame and
    offset, platform body, arm joints).
    """
    if isinstance(model_url, str):
        url, options = model_url, {}
    else:
        url, options = model_url.model_url, model_url.model_options()
    key = model_key(url, options)
    kin = KINEMATICS_BY_URL.get(key)
    if kin is None:
        kin = KINEMATICS_BY_URL[key] = MobileManipulatorKinematics(url, **options)
    return kin
