"""The schema of a run: every configuration dataclass and its checks, in one place.

A scenario file is a YAML document of :class:`Scenario`, loaded with
``pydrake.common.yaml.yaml_load_typed`` (a misspelt key is an error).  Each dataclass
checks its own values in ``validate`` (a ``ValueError`` naming the field, the value
and what is allowed); :meth:`Scenario.validate` is the one pass over all of them.
Checks that need the robot model (reach, joint limits, the platform's footprint) are
in :mod:`drake_mm.pipeline.validation`.

Values marked (ours) are not given by the paper or the robot's data sheets.
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from drake_mm.common.checks import require_positive
from drake_mm.control.laws.compensation import intersect_boxes, physical_parameter_box

#: Package URL of the shipped robot model.
DEFAULT_MODEL_URL = "package://drake_mm/urdf/mobile_manipulator.urdf"

PROBLEMS = ("point_stabilization", "trajectory_tracking", "path_following")

#: Modes of the dynamic compensator.
MODES = ("adaptive", "fixed", "none")

#: What a run does at a contact with an obstacle (GuardConfig.on_collision).
ON_COLLISION = ("stop", "continue")

#: Bounds of chi_hat (CompensatorParams.bound.mode): "off" is the paper's eq. (30).
BOUND_MODES = ("off", "projection")

#: Implementations of the plant-rate blocks (one switch for the whole diagram).
from drake_mm.common.law_blocks import IMPLEMENTATIONS  # noqa: E402  (re-exported)

#: chi of the default simulated robot, identified by ``drake-mm identify``
#: (40 s of excitation, least squares with the compensator's regressor).
IDENTIFIED_CHI = [0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848]


@dataclasses.dataclass
class Obstacle:
    """A fixed obstacle standing on the floor.

    Attributes
    ----------
    shape : "cylinder" or "box".
    position : [x, y] of its centre on the floor (m).
    radius : cylinder radius (m).
    size : box [length_x, length_y] (m).
    height : m; keep it below the arm (the paper's obstacles do not touch the arm).
    yaw : box rotation about the vertical (rad).
    appear_time : s; the obstacle is invisible to the range sensor before this time
        (an obstacle that "appears late"); 0 = always there.
    """

    shape: str = "cylinder"
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    radius: float = 0.15
    size: list[float] = dataclasses.field(default_factory=lambda: [0.3, 0.3])
    height: float = 0.3
    yaw: float = 0.0
    appear_time: float = 0.0

    def validate(self, where: str = "obstacle") -> None:
        """Raise ValueError naming the field for a malformed obstacle."""
        if self.shape not in ("cylinder", "box"):
            raise ValueError(f"{where}.shape = {self.shape!r}: allowed 'cylinder' or 'box'")
        if len(self.position) != 2 or not np.all(np.isfinite(self.position)):
            raise ValueError(f"{where}.position = {self.position}: need finite [x, y]")
        if not (self.height > 0 and np.isfinite(self.height)):
            raise ValueError(f"{where}.height = {self.height}: must be > 0")
        if self.shape == "cylinder" and not (self.radius > 0 and np.isfinite(self.radius)):
            raise ValueError(f"{where}.radius = {self.radius}: must be > 0")
        if self.shape == "box" and (
            len(self.size) != 2 or not all(np.isfinite(s) and s > 0 for s in self.size)
        ):
            raise ValueError(f"{where}.size = {self.size}: need [lx, ly], both > 0")

    def drawing(self) -> dict:
        """A plain description for figures (see :func:`drake_mm.analysis.figures.make_figures`)."""
        center = [self.position[0], self.position[1], self.height / 2]
        if self.shape == "cylinder":
            return {"shape": "cylinder", "center": center, "radius": self.radius,
                    "height": self.height}
        return {"shape": "box", "center": center, "size": [*self.size, self.height],
                "yaw": self.yaw}


@dataclasses.dataclass
class RobotConfig:
    """The simulated robot: model, plant step and its low-level loops.

    Values marked (ours) are not from the paper or the robot's data sheets.

    Attributes
    ----------
    model_url : URDF of the mobile manipulator.
    time_step : plant step (s) of the discrete MultibodyPlant (ours: 1 ms).
    discrete_contact_approximation : "sap" (default), "lagged", "similar" or "tamsi" (deprecated in Drake).
    tau_u, tau_omega : time constants (s) of the platform's forward-speed and yaw-rate
        loops (identified Pioneers: about 0.25 s).
    tau_arm : time constant (s) of the arm's joint-rate servo loops (ours).
    arm_integral_time : integral time (s) of the arm's PI loops (ours); removes the
        gravity droop.
    rolling_resistance : N s/m, viscous resistance to forward motion (ours).
    yaw_friction : N m s, viscous resistance to turning of a skid-steer (ours).
    lateral_grip : the tyre-grip damping as a fraction of m/h (m the robot's mass, h the
        plant step; explicit forces are stable below 2 m/h).  1.0 cancels a lateral
        velocity in one step.  Lower it to model poor grip (more slip).
    end_effector_frame : name of the model's frame (a link or a ``<frame>``) that carries
        the end effector.
    end_effector_offset : [x, y, z] (m) of the point h in that frame.
    platform_body : name of the platform's link (the root link of the model; its origin
        is the reference point whose velocity is u).
    arm_joints : names of the arm joints, base to tip; [] (default): every 1-DOF joint
        (revolute, continuous or prismatic) on the chain from the platform to the
        end-effector frame that ``locked_joints`` does not name.  An arm joint without an
        actuator in the model gets one (the run says so).
    locked_joints : {joint: value} (rad or m): joints held at a chosen value (a torso
        lift at 0.2 m, say).  Every moving joint that is neither an arm joint nor a wheel
        (a joint whose name or child link's name has "wheel" or "caster") is locked, at
        0 (or its limit nearest 0) unless given here; a locked joint is welded at load,
        and the run's first line lists them.
    packages : {name: folder} of the model's ``package://`` packages (a folder relative to
        the scenario file's); a ``package.xml`` beside or above the model file and
        ``ROS_PACKAGE_PATH`` are searched too.
    unreadable_meshes : "error" (default: a collision mesh Drake cannot read, e.g. .stl or
        .dae, is refused naming the file) or "bounding_box" (each such mesh collides as
        the box bounding its vertices).
    """

    model_url: str = DEFAULT_MODEL_URL
    time_step: float = 1e-3
    discrete_contact_approximation: str = "sap"
    tau_u: float = 0.25
    tau_omega: float = 0.20
    tau_arm: float = 0.03
    arm_integral_time: float = 0.15
    rolling_resistance: float = 10.0
    yaw_friction: float = 2.0
    lateral_grip: float = 0.9
    firmware_limits: list[float] = dataclasses.field(default_factory=lambda: [1.2, 5.236])
    end_effector_frame: str = "end_effector"
    end_effector_offset: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    platform_body: str = "platform"
    arm_joints: list[str] = dataclasses.field(default_factory=list)
    locked_joints: dict[str, float] = dataclasses.field(default_factory=dict)
    packages: dict[str, str] = dataclasses.field(default_factory=dict)
    unreadable_meshes: str = "error"

    def model_options(self) -> dict:
        """The options that say what the model is (keyword arguments of
        :class:`drake_mm.robot.kinematics.MobileManipulatorKinematics`)."""
        return dict(end_effector_frame=self.end_effector_frame,
                    end_effector_offset=tuple(float(x) for x in self.end_effector_offset),
                    platform_body=self.platform_body,
                    arm_joints=tuple(self.arm_joints),
                    locked_joints=tuple(sorted((k, float(v))
                                               for k, v in self.locked_joints.items())),
                    packages=tuple(sorted(self.packages.items())),
                    unreadable_meshes=self.unreadable_meshes)

    def validate(self, where: str = "robot") -> None:
        """Raise ValueError naming the field of a bad value."""
        for name in ("end_effector_frame", "platform_body"):
            if not getattr(self, name):
                raise ValueError(f"{where}.{name} = {getattr(self, name)!r}: needs a name "
                                 "of the model")
        if len(self.end_effector_offset) != 3 or not np.all(
                np.isfinite(np.asarray(self.end_effector_offset, dtype=float))):
            raise ValueError(f"{where}.end_effector_offset = {self.end_effector_offset}: "
                             "needs finite [x, y, z] (m)")
        if self.unreadable_meshes not in ("error", "bounding_box"):
            raise ValueError(f"{where}.unreadable_meshes = {self.unreadable_meshes!r}: "
                             "allowed 'error', 'bounding_box'")
        for name, value in self.locked_joints.items():
            if not math.isfinite(float(value)):
                raise ValueError(f"{where}.locked_joints.{name} = {value}: must be finite")
        if len(set(self.arm_joints)) != len(self.arm_joints):
            raise ValueError(f"{where}.arm_joints = {self.arm_joints}: a joint is named "
                             "twice")
        require_positive(
            self, ("time_step", "tau_u", "tau_omega", "tau_arm", "arm_integral_time"), where)
        require_positive(self, ("rolling_resistance", "yaw_friction"), where, allow_zero=True)
        if not (0 < self.lateral_grip <= 1.5):
            raise ValueError(
                f"{where}.lateral_grip = {self.lateral_grip}: allowed (0, 1.5] "
                "(fraction of m/h; above 2 the explicit grip force diverges)"
            )
        if len(self.firmware_limits) != 2 or not all(
                np.isfinite(x) and x > 0 for x in self.firmware_limits):
            raise ValueError(f"{where}.firmware_limits = {self.firmware_limits}: need "
                             "[u_max, omega_max], both > 0")
        allowed = ("tamsi", "sap", "lagged", "similar")
        if self.discrete_contact_approximation not in allowed:
            raise ValueError(
                f"{where}.discrete_contact_approximation = "
                f"{self.discrete_contact_approximation!r}: allowed {allowed}"
            )


#: How the kinematic controller gives v_c_dot (KinematicControllerParams.v_c_dot).
V_C_DOT_MODES = ("exact", "difference")


#: Manipulability (eq. 9) below which the kinematic controller's damped least-squares
#: inverse replaces eq. (7) (ours; KinematicControllerParams.w_threshold): far below the
#: manipulability of the configurations the robot normally works in (of order 1e-2 .. 1
#: for sub-metre arms), so in regular operation the exact eq. (7) is used.
DEFAULT_W_THRESHOLD = 1e-4

#: Damping factor (same units as the entries of J) of that damped least-squares
#: fallback (ours; KinematicControllerParams.damping).
DEFAULT_DAMPING = 0.05


@dataclasses.dataclass
class KinematicControllerParams:
    """Gains and limits of the kinematic controller (eq. 8); diagonals as lists.

    Defaults are the paper's section 5 values where it gives them; W, the period,
    the damping threshold are ours.

    Attributes
    ----------
    K, L_K : (m,) gain and saturation of the primary task (paper: 0.12, 0.15).
    D, L_D : (2 + na,) gain and saturation of the secondary task.
    W : (2 + na,) weights of the control actions in J+ (eq. 7) (ours: all 1).
    k_v : (na,) gains pulling the arm to theta_d (eq. 12) (paper: 1).
    theta_d : (na,) desired arm configuration (paper: [0, 0.6065, -1.2346]).
    limits : (2 + na,) command limits (paper: 1 m/s, 2 rad/s, 1.5 rad/s).
    period : s, sampling period of the controller (ours: 0.01 s).
    w_threshold : manipulability under which the damped least-squares inverse is used
        (ours: 1e-4; regular configurations have w of order 0.1).
    damping : damping factor of that fallback.
    v_c_dot : how the controller gives the compensator v_c_dot (ours): "exact", the
        derivative of eq. (8) along the ideal motion (q_dot = T(q) v_c, h_d moving at
        v_hd, v_hd at the reference's exact a_hd), or "difference", the backward
        difference of two samples.
    joint_limit_margin : rad; > 0 adds the joint-limit term of ours to v0 (eq. 12): each
        arm joint inside this band next to one of its limits is pushed back through the
        null space (``drake_mm.control.laws.kinematic_control.joint_limit_gradient``);
        0 (default): off, the paper's eq. (12).
    joint_limit_gain : 1/s, the gain of that term (ours).
    tool_axis : [x, y, z] a tool axis in the end-effector frame: adds the orientation task
        "this axis points along ``tool_axis_target``" to h (h = [h_pos, h_or], m = 5;
        ``drake_mm.control.laws.orientation.ToolAxisTask``); [] (default): the
        position task alone (m = 3).
    tool_axis_target : [x, y, z] the world direction the tool axis points along (default
        down).
    orientation_rpy : [roll, pitch, yaw] (rad) of a fixed desired orientation R_d of the
        end-effector frame in the world: adds the full orientation task (h = [h_pos,
        h_or], m = 6; ``FullOrientationTask``, for arms of 6 joints or more); [] (default):
        none.  Not together with ``tool_axis``.
    K_or, L_K_or : gain and saturation of the orientation rows, one per row (2 for the
        tool axis, 3 for the full orientation); [] (default): 0.5 and 0.3 each (ours).
    """

    K: list[float] = dataclasses.field(default_factory=lambda: [0.12, 0.12, 0.12])
    L_K: list[float] = dataclasses.field(default_factory=lambda: [0.15, 0.15, 0.15])
    D: list[float] = dataclasses.field(default_factory=lambda: [0.14, 0.2, 0.02, 0.02, 0.02])
    L_D: list[float] = dataclasses.field(default_factory=lambda: [0.7, 1.0, 0.1, 0.1, 0.1])
    W: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0, 1.0, 1.0, 1.0])
    k_v: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0, 1.0])
    theta_d: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.6065, -1.2346])
    limits: list[float] = dataclasses.field(default_factory=lambda: [1.0, 2.0, 1.5, 1.5, 1.5])
    period: float = 0.01
    w_threshold: float = DEFAULT_W_THRESHOLD
    damping: float = DEFAULT_DAMPING
    v_c_dot: str = "exact"
    joint_limit_margin: float = 0.0
    joint_limit_gain: float = 10.0
    tool_axis: list[float] = dataclasses.field(default_factory=list)
    tool_axis_target: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, -1.0])
    orientation_rpy: list[float] = dataclasses.field(default_factory=list)
    K_or: list[float] = dataclasses.field(default_factory=list)
    L_K_or: list[float] = dataclasses.field(default_factory=list)

    def orientation_rows(self) -> int:
        """Rows of the orientation task: 0 (none), 2 (tool axis) or 3 (full)."""
        return 2 if self.tool_axis else (3 if self.orientation_rpy else 0)

    def orientation_gains(self):
        """(K_or, L_K_or) with the defaults filled in for the task's rows."""
        m = self.orientation_rows()
        return (list(self.K_or) or [0.5] * m), (list(self.L_K_or) or [0.3] * m)

    def validate(self, na: int, where: str = "controller") -> None:
        """Raise ValueError naming the field for wrong sizes or non-positive values."""
        sizes = {"K": 3, "L_K": 3, "D": 2 + na, "L_D": 2 + na, "W": 2 + na, "k_v": na,
                 "theta_d": na, "limits": 2 + na}
        for name, n in sizes.items():
            val = np.asarray(getattr(self, name), dtype=float)
            if val.shape != (n,):
                raise ValueError(f"{where}.{name} = {val.tolist()}: needs {n} values "
                                 f"(robot with {na} arm joints)")
            if not np.all(np.isfinite(val)):
                raise ValueError(f"{where}.{name} = {val.tolist()}: must be finite")
            if name != "theta_d" and not np.all(val > 0):
                raise ValueError(f"{where}.{name} = {val.tolist()}: every entry must be > 0 "
                                 "(a positive definite diagonal)")
        require_positive(self, ("period", "damping"), where)
        require_positive(self, ("w_threshold",), where, allow_zero=True)
        require_positive(self, ("joint_limit_margin",), where, allow_zero=True)
        require_positive(self, ("joint_limit_gain",), where)
        if self.tool_axis and self.orientation_rpy:
            raise ValueError(f"{where}.orientation_rpy = {self.orientation_rpy}: not "
                             f"together with {where}.tool_axis (choose one orientation task)")
        if self.tool_axis:
            for name in ("tool_axis", "tool_axis_target"):
                val = np.asarray(getattr(self, name), dtype=float)
                if val.shape != (3,) or not np.all(np.isfinite(val)) or not (
                        np.linalg.norm(val) > 1e-9):
                    raise ValueError(f"{where}.{name} = {getattr(self, name)}: needs a "
                                     "finite non-zero [x, y, z]")
        if self.orientation_rpy:
            val = np.asarray(self.orientation_rpy, dtype=float)
            if val.shape != (3,) or not np.all(np.isfinite(val)):
                raise ValueError(f"{where}.orientation_rpy = {self.orientation_rpy}: needs "
                                 "finite [roll, pitch, yaw] (rad)")
        rows = self.orientation_rows()
        if rows:
            for name in ("K_or", "L_K_or"):
                val = np.asarray(getattr(self, name), dtype=float)
                if val.size and (val.shape != (rows,) or not np.all(np.isfinite(val))
                                 or not np.all(val > 0)):
                    raise ValueError(f"{where}.{name} = {getattr(self, name)}: needs {rows} "
                                     "finite values > 0 (one per orientation row)")
            if 2 + na < 3 + rows:
                name = "tool_axis" if self.tool_axis else "orientation_rpy"
                raise ValueError(f"{where}.{name} = {getattr(self, name)}: the position and "
                                 f"orientation task has m = {3 + rows} rows, more than the "
                                 f"robot's 2 + {na} velocities (eq. 8 needs m <= n)")
        if self.v_c_dot not in V_C_DOT_MODES:
            raise ValueError(f"{where}.v_c_dot = {self.v_c_dot!r}: allowed {V_C_DOT_MODES}")


@dataclasses.dataclass
class AdaptationBound:
    """Bounds on the compensator's estimate chi_hat (ours; both off: the paper's eq. 30).

    Attributes
    ----------
    mode : "off" or "projection": each bounded parameter is kept in the box
        ``|chi_hat_i - chi_hat_i(0)| <= relative * |chi_hat_i(0)|`` by the projection
        of eq. (30) (``chi_hat_dot_i = 0`` while chi_hat_i is on a face of the box and
        eq. 30 points out of it; eq. 30 inside;
        :func:`drake_mm.control.laws.compensation.projected_chi_hat_dot`).
    relative : the box's half-width as a fraction of |chi_hat(0)| (ours: 1, i.e.
        chi_hat_i between 0 and twice its initial value).
    parameters : which parameters are bounded, numbered as the paper's theta_1 ..
        theta_6 (default: all six); the others follow eq. (30) unbounded.
    physical : the set the model (3) allows, on by default: theta_1, theta_2, theta_4,
        theta_6 > 0, theta_3 and theta_5 with the sign of b (the platform's centre of
        mass ahead of the wheel axle, from the robot's model), every magnitude within
        ``[|chi_hat_i(0)| / factor, factor |chi_hat_i(0)|]``, by the same projection
        (:func:`drake_mm.control.laws.compensation.physical_parameter_box`).  With
        ``mode: projection`` too, chi_hat is projected onto the intersection.
    factor : > 1, the physical set's factor (ours: 4, so that the fault table's 70 %
        under-estimate, chi_hat_i(0) = 0.3 chi_i, still has chi in the set).
    """

    mode: str = "off"
    relative: float = 1.0
    parameters: list[int] = dataclasses.field(default_factory=lambda: [1, 2, 3, 4, 5, 6])
    physical: bool = True
    factor: float = 4.0

    def validate(self, where: str = "compensator.bound") -> None:
        if self.mode not in BOUND_MODES:
            raise ValueError(f"{where}.mode = {self.mode!r}: allowed {BOUND_MODES}")
        require_positive(self, ("relative",), where)
        bad = [i for i in self.parameters if i not in range(1, 7)]
        if bad or len(set(self.parameters)) != len(self.parameters) or not self.parameters:
            raise ValueError(f"{where}.parameters = {list(self.parameters)}: needs distinct "
                             f"numbers of theta_1 .. theta_6 (1 .. 6), at least one")
        if not (np.isfinite(self.factor) and self.factor > 1.0):
            raise ValueError(f"{where}.factor = {self.factor}: must be > 1")

    def box(self, chi_hat0):
        """(lower, upper) of the projection's box around ``chi_hat0`` (-inf, inf for
        the parameters not bounded)."""
        chi_hat0 = np.asarray(chi_hat0, dtype=float)
        half = np.full(chi_hat0.shape, np.inf)
        index = [i - 1 for i in self.parameters]
        half[index] = self.relative * np.abs(chi_hat0[index])
        return chi_hat0 - half, chi_hat0 + half

    def physical_box(self, chi_hat0, b=None):
        """(lower, upper) of the physical set around ``chi_hat0`` (``b``: m, the centre
        of mass ahead of the wheel axle; None: the signs of ``chi_hat0``)."""
        return physical_parameter_box(chi_hat0, self.factor, b)

    def projection_box(self, chi_hat0, b=None):
        """The box the compensator projects onto and the chi_hat figure draws: :meth:`box`
        in mode "projection", :meth:`physical_box` if ``physical``, their intersection
        when both; None when neither."""
        return intersect_boxes(self.box(chi_hat0) if self.mode == "projection" else None,
                               self.physical_box(chi_hat0, b) if self.physical else None)


#: The gains of the composite law (:class:`CompositeAdaptation`).
COMPOSITE_GAINS = ("constant", "least_squares")


@dataclasses.dataclass
class CompositeAdaptation:
    """The prediction-error term of composite adaptation (ours; off: the paper's eq. 30).

    ``chi_hat' = gamma^-1 (Phi^T H v_tilde - Gamma chi_hat - Y_f^T K_e e)`` with ``e``
    the error with which eq. (3)'s model, filtered by ``1 / (tau p + 1)``, predicts the
    references the robot received
    (:mod:`drake_mm.control.laws.compensation`'s docstring).

    Attributes
    ----------
    enabled : off by default.
    K_e : (2,) weights of the prediction error of the u and omega rows.
    tau : s, the filters' time constant.
    gain : ``"constant"`` (``gamma^-1``, as eq. 30) or ``"least_squares"``: the gain
        ``P(t)``, ``P(0) = gamma^-1``, that decays with the information in the data
        (Slotine & Li 1991, sec. 8.8), so the estimate settles
        (:mod:`drake_mm.control.laws.compensation`'s docstring).
    forgetting : 1/s, >= 0, the least-squares gain's bounded-gain forgetting (0: none,
        the gain only decays).
    """

    enabled: bool = False
    K_e: list[float] = dataclasses.field(default_factory=lambda: [33.4, 16.7])
    tau: float = 0.2
    gain: str = "constant"
    forgetting: float = 0.0

    def validate(self, where: str = "compensator.composite") -> None:
        val = np.asarray(self.K_e, dtype=float)
        if val.shape != (2,) or not np.all(np.isfinite(val) & (val > 0)):
            raise ValueError(f"{where}.K_e = {self.K_e}: needs 2 finite values > 0")
        require_positive(self, ("tau",), where)
        if self.gain not in COMPOSITE_GAINS:
            raise ValueError(f"{where}.gain = {self.gain!r}: must be one of "
                             f"{', '.join(COMPOSITE_GAINS)}")
        f = float(self.forgetting)
        if not (np.isfinite(f) and f >= 0):
            raise ValueError(f"{where}.forgetting = {self.forgetting}: needs a finite "
                             f"value >= 0")


@dataclasses.dataclass
class CompensatorParams:
    """The dynamic compensator (eqs. 27-30). H is the paper's; the rest ours.

    Attributes
    ----------
    mode : "adaptive" (eq. 30), "fixed" (chi_hat held at its initial value) or
        "none" (v_ref = v_c).
    H : (2,) weights of the update law (paper: diag(33.4, 16.7)).
    K_v, L_v : (2,) gain and saturation of the velocity-error term (eq. 28).
    gamma : (6,) adaptation gains' inverse scale (eq. 30: chi_hat_dot = gamma^-1 ...).
    Gamma : (6,) leakage (sigma-modification) gains.
    initial_error : relative error of the initial chi_hat on the identified chi
        (paper: 30 %): chi_hat(0) = (1 + initial_error * sign_pattern) * chi.
    error_signs : (6,) sign of the error on each parameter (+1 over-, -1 under-estimate).
    bound : bounds on chi_hat (ours; by default the physical set only), see
        :class:`AdaptationBound`.
    anti_windup : v_ref saturates at the robot's firmware limits and the adaptation is
        frozen on the saturated platform channels (ours, default on; False: the paper's
        v_ref, which the firmware clamps).  Either way every sample whose demand is
        beyond the limits is a limit event.
    composite : the prediction-error term of composite adaptation (ours; default off),
        see :class:`CompositeAdaptation`.
    dead_zone : (2,) m/s, rad/s: half-widths of the dead zone through which v_tilde's
        u and omega enter eq. (30) (ours; [0, 0]: the paper's law): no adaptation while
        the velocity error is within the error the model (3) leaves unexplained.
    """

    mode: str = "adaptive"
    H: list[float] = dataclasses.field(default_factory=lambda: [33.4, 16.7])
    K_v: list[float] = dataclasses.field(default_factory=lambda: [10.0, 10.0])
    L_v: list[float] = dataclasses.field(default_factory=lambda: [1.0, 2.0])
    gamma: list[float] = dataclasses.field(default_factory=lambda: [2.0] * 6)
    Gamma: list[float] = dataclasses.field(default_factory=lambda: [1e-3] * 6)
    initial_error: float = 0.3
    error_signs: list[float] = dataclasses.field(
        default_factory=lambda: [1.0, 1.0, 1.0, -1.0, 1.0, -1.0])
    bound: AdaptationBound = dataclasses.field(default_factory=AdaptationBound)
    anti_windup: bool = True
    composite: CompositeAdaptation = dataclasses.field(default_factory=CompositeAdaptation)
    dead_zone: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])

    def validate(self, where: str = "compensator") -> None:
        if self.mode not in MODES:
            raise ValueError(f"{where}.mode = {self.mode!r}: allowed {MODES}")
        self.bound.validate(f"{where}.bound")
        self.composite.validate(f"{where}.composite")
        for name, n in (("H", 2), ("K_v", 2), ("L_v", 2), ("gamma", 6), ("Gamma", 6),
                        ("error_signs", 6), ("dead_zone", 2)):
            val = np.asarray(getattr(self, name), dtype=float)
            if val.shape != (n,) or not np.all(np.isfinite(val)):
                raise ValueError(f"{where}.{name} = {getattr(self, name)}: needs {n} "
                                 "finite values")
            if name in ("H", "K_v", "L_v", "gamma") and not np.all(val > 0):
                raise ValueError(f"{where}.{name} = {val.tolist()}: every entry must be > 0")
            if name in ("Gamma", "dead_zone") and not np.all(val >= 0):
                raise ValueError(f"{where}.{name} = {val.tolist()}: every entry must be >= 0")
        if not (np.isfinite(self.initial_error) and -1 < self.initial_error < 10):
            raise ValueError(f"{where}.initial_error = {self.initial_error}: allowed (-1, 10)")

    def initial_chi_hat(self, chi_true) -> np.ndarray:
        """chi_hat(0) = chi * (1 + initial_error * error_signs)."""
        chi_true = np.asarray(chi_true, dtype=float)
        return chi_true * (1.0 + self.initial_error * np.asarray(self.error_signs, float))


@dataclasses.dataclass
class ObstacleAvoidanceParams:
    """Obstacle avoidance (eqs. 10-11). k_uobs, k_wobs are the paper's; the rest ours.

    These defaults are those of every scenario file that does not set its own (the
    paper's obstacle run does): chosen on the layout study
    ``experiments/sweeps/obstacle_layouts.yaml`` with the forward scanner of
    :class:`RangeSensorParams`.

    Attributes
    ----------
    r : m, radius of the interaction zone (d measured by the range sensor).
    k_uobs, k_wobs : gains of the repulsion (paper: 0.5, 0.9).
    I, B, K : inertia, damping and stiffness of the impedance Z = I p^2 + B p + K.
    """

    r: float = 1.0
    k_uobs: float = 0.5
    k_wobs: float = 0.9
    I: float = 0.05
    B: float = 0.5
    K: float = 1.0

    def validate(self, where: str = "obstacle_avoidance") -> None:
        require_positive(self, ("r", "k_uobs", "k_wobs", "I", "B", "K"), where)


@dataclasses.dataclass
class SafetyParams:
    """The safety layer (ours, not the paper's): velocity dampers on the platform, held
    by a QP (see :mod:`drake_mm.control.laws.safety` and
    :mod:`drake_mm.control.systems.safety_layer`).  Every value is ours.

    Attributes
    ----------
    enabled : on by default; off gives the paper's loop exactly.
    source : where the obstacle points come from: "scan" (default: the range sensor's
        returns, kept for ``memory`` s in the world frame by odometry, like a local
        costmap; needs ``sensor.model: scanner``) or "scene_graph" (the scene graph's
        signed distances between every robot collision geometry and every obstacle).
    influence_distance : m, d_i: no constraint beyond it (the layer is inactive).
    safety_distance : m, d_s: the robot never comes closer (but for the velocity
        loop's lag; d_s is also the margin for it).
    approach_speed : m/s, xi: the largest approach speed allowed, at d = d_i.
    task_weight : rho of M = diag(W) + rho J^T J, the weight of the task's slack.  0
        (default): the command closest to v_c in the W metric alone; the tracking task
        yields wholly to the constraints and eq. (8) takes the error back.  A large rho
        keeps the end effector's line while the platform goes round, but was measured
        to turn the platform into the obstacle and stall it there (docs/safety.md, measured choices).
    cell : m, cell of the scan memory.
    memory : s, how long a scan return is kept after it was last seen.
    memory_radius : m, returns farther than this from the platform are forgotten.
    bins : the footprint's perimeter is cut into this many arcs; each keeps the
        constraint of its nearest obstacle point.
    solver : "clarabel" or "osqp" (pydrake's MathematicalProgram), for the samples
        where the exact one-constraint projection does not hold.
    near_speed : m/s; within d_i of an obstacle point |u| and |omega| times the
        footprint's corner radius are bounded by the distance, from ``near_speed`` at
        d_s to the controller's limit at d_i.
    acceleration : [m/s^2, rad/s^2]: while the layer acts, its command u, omega changes
        by at most this much per second (no step the velocity loops cannot follow, no
        chatter), unless the constraints need more.
    recovery_after : s the platform is held at rest before a recovery starts: backing
        up at ``recovery_speed`` m/s and turning away from the nearest point at
        ``recovery_turn`` rad/s for ``recovery_time`` s (as targets of the same QP), at
        most ``max_recoveries`` times.
    blocked_after : s; the robot is declared blocked when (after the recoveries) the layer has held the task
        back (end-effector velocity lost > ``blocked_task_loss``) with the platform below
        ``blocked_speed`` for this long, or at once when no command satisfies the
        constraints.
    blocked_speed : m/s.
    blocked_task_loss : m/s.
    stop_time : s; once blocked, the robot is commanded to rest for this long, then the
        run ends with ``blocked``.
    lookahead : on by default: where eq. (8)'s platform command held for the horizon
        would bring the footprint nearer than ``lookahead_clearance`` to a remembered
        obstacle point, the layer's target is the admissible arc whose end effector
        ends nearest eq. (8)'s (:mod:`drake_mm.control.laws.lookahead`); the dampers
        still bound it.
    lookahead_time, lookahead_distance : the horizon, s: the longer of
        ``lookahead_time`` and ``lookahead_distance`` / u_c.
    lookahead_clearance : m, the distance an admissible arc keeps from every point.
    lookahead_slack : m; where the footprint is already nearer, an admissible arc
        closes in by at most this much.
    lookahead_turn : rad/s, the candidates' largest turn rate.
    lookahead_period : s between two evaluations of the arcs (the choice holds in
        between; the scan comes at its own period anyway).
    stall_time : s; the robot is also declared blocked when the layer has held the task
        back (end-effector velocity lost > ``blocked_task_loss``) this long without a
        break, however the platform moves (steered along a wall that never leads on).
    """

    enabled: bool = True
    source: str = "scan"
    influence_distance: float = 0.3
    safety_distance: float = 0.03
    approach_speed: float = 0.3
    task_weight: float = 0.0
    cell: float = 0.02
    memory: float = 10.0
    memory_radius: float = 2.5
    bins: int = 24
    solver: str = "clarabel"
    near_speed: float = 0.2
    acceleration: list[float] = dataclasses.field(default_factory=lambda: [1.0, 4.0])
    recovery_after: float = 1.0
    recovery_time: float = 1.5
    recovery_speed: float = 0.1
    recovery_turn: float = 0.5
    max_recoveries: int = 2
    blocked_after: float = 2.0
    blocked_speed: float = 0.02
    blocked_task_loss: float = 0.02
    stop_time: float = 1.0
    lookahead: bool = True
    lookahead_time: float = 2.0
    lookahead_distance: float = 0.8
    lookahead_clearance: float = 0.08
    lookahead_slack: float = 0.01
    lookahead_turn: float = 1.0
    lookahead_period: float = 0.02
    stall_time: float = 10.0

    def validate(self, where: str = "safety") -> None:
        if self.source not in SAFETY_SOURCES:
            raise ValueError(f"{where}.source = {self.source!r}: allowed {SAFETY_SOURCES}")
        if self.solver not in SAFETY_SOLVERS:
            raise ValueError(f"{where}.solver = {self.solver!r}: allowed {SAFETY_SOLVERS}")
        require_positive(self, ("influence_distance", "safety_distance", "approach_speed",
                                "near_speed",
                                "cell", "memory_radius", "blocked_after",
                                "blocked_speed", "blocked_task_loss", "stop_time",
                                "lookahead_time", "lookahead_distance",
                                "lookahead_clearance", "lookahead_turn",
                                "lookahead_period", "stall_time"), where)
        require_positive(self, ("task_weight", "recovery_after", "recovery_time",
                                "recovery_speed", "recovery_turn", "lookahead_slack"), where,
                         allow_zero=True)
        if len(self.acceleration) != 2 or not all(
                math.isfinite(float(a)) and float(a) > 0 for a in self.acceleration):
            raise ValueError(f"{where}.acceleration = {self.acceleration!r}: needs 2 finite "
                             "values > 0 [m/s^2, rad/s^2]")
        if not (isinstance(self.max_recoveries, int) and 0 <= self.max_recoveries <= 100):
            raise ValueError(f"{where}.max_recoveries = {self.max_recoveries!r}: must be an "
                             "integer in [0, 100]")
        if not (math.isfinite(self.memory) and self.memory >= 0):
            raise ValueError(f"{where}.memory = {self.memory}: must be finite and >= 0")
        if self.safety_distance >= self.influence_distance:
            raise ValueError(f"{where}.safety_distance = {self.safety_distance}: must be "
                             f"below influence_distance = {self.influence_distance}")
        if not (isinstance(self.bins, int) and 1 <= self.bins <= 1000):
            raise ValueError(f"{where}.bins = {self.bins!r}: must be an integer in [1, 1000]")


#: Where the safety layer's obstacle points come from.
SAFETY_SOURCES = ("scan", "scene_graph")
#: The QP solvers of the safety layer.
SAFETY_SOLVERS = ("clarabel", "osqp")


@dataclasses.dataclass
class RangeSensorParams:
    """The range sensor (ours: the paper does not give its settings).

    The defaults are those of a SICK LMS-200-class laser scanner, the kind a Pioneer
    carries (see :mod:`drake_mm.control.systems.range_sensor`).

    Attributes
    ----------
    model : "scanner" (a forward-looking planar laser scan, the default) or "all_round"
        (the platform's distance to each obstacle, seen all round).
    max_range : m; obstacles farther than this are not seen (d = inf).
    period : s; scan period.
    field_of_view_deg : deg, centred on the heading ("scanner").
    resolution_deg : deg between two rays ("scanner").
    mount : [x, y, z] m, the scanner's place in the platform's frame; empty: the centre
        of the platform's front face, at its collision box's mid height ("scanner").
    """

    model: str = "scanner"
    max_range: float = 8.0
    period: float = 0.02
    field_of_view_deg: float = 180.0
    resolution_deg: float = 0.5
    mount: list[float] = dataclasses.field(default_factory=list)

    def validate(self, where: str = "sensor") -> None:
        if self.model not in ("scanner", "all_round"):
            raise ValueError(f"{where}.model = {self.model!r}: must be 'scanner' or "
                             "'all_round'")
        require_positive(self, ("max_range", "period", "field_of_view_deg",
                                "resolution_deg"), where)
        if self.field_of_view_deg > 360.0:
            raise ValueError(f"{where}.field_of_view_deg = {self.field_of_view_deg}: must "
                             "be at most 360")
        if self.resolution_deg > self.field_of_view_deg:
            raise ValueError(f"{where}.resolution_deg = {self.resolution_deg}: must be at "
                             f"most field_of_view_deg = {self.field_of_view_deg}")
        if len(self.mount) not in (0, 3) or not all(math.isfinite(float(v))
                                                    for v in self.mount):
            raise ValueError(f"{where}.mount = {self.mount!r}: must be empty or 3 finite "
                             "values [x, y, z] (m)")


@dataclasses.dataclass
class GuardConfig:
    """Bounds beyond which a run is stopped as diverged (ours).

    Attributes
    ----------
    max_error : m, largest |h_tilde| allowed.
    max_platform_speed : m/s, largest |u| of the platform.
    max_yaw_rate : rad/s, largest |omega|.
    max_joint_speed : rad/s, largest arm joint rate.
    max_distance : m, largest distance of the platform from the world origin.
    check_period : s between the watchdog's checks of the plant's state.
    on_collision : "stop" (default: the run ends at the first contact,
        ``complete: false``) or "continue" (the run goes on; each contact is
        recorded).  Either way summary.json lists the contacts under ``collisions``
        (:mod:`drake_mm.pipeline.collisions`).
    collision_check_period : s between the collision monitor's checks (ours: 1 ms, the
        default plant step).
    collision_tolerance : m; contact is a signed distance <= this between a robot
        collision geometry and an obstacle (ours: 0, touching or overlapping).
    """

    max_error: float = 3.0
    max_platform_speed: float = 3.0
    max_yaw_rate: float = 6.0
    max_joint_speed: float = 6.0
    max_distance: float = 1000.0
    check_period: float = 0.05
    on_collision: str = "stop"
    collision_check_period: float = 1e-3
    collision_tolerance: float = 0.0

    def validate(self, where: str = "guards") -> None:
        require_positive(self, ("max_error", "max_platform_speed", "max_yaw_rate",
                                "max_joint_speed", "max_distance", "check_period",
                                "collision_check_period"), where)
        require_positive(self, ("collision_tolerance",), where, allow_zero=True)
        if self.on_collision not in ON_COLLISION:
            raise ValueError(f"{where}.on_collision = {self.on_collision!r}: allowed "
                             f"{ON_COLLISION}")


@dataclasses.dataclass
class PayloadFault:
    """A load put on the platform at ``on_time`` and taken off at ``off_time`` (ours).

    Attributes
    ----------
    mass : kg (0 = no payload).
    on_time, off_time : s; ``off_time`` <= ``on_time`` or beyond the run: it stays on.
    position : [x, y, z] of the load in the platform frame (m), a point mass.
    """

    mass: float = 0.0
    on_time: float = 0.0
    off_time: float = float("inf")
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.30])


#: Largest noise seed (the sources are seeded with seed + 7919 k, k < 2, in 32 bits).
MAX_SEED = 2 ** 31 - 1


@dataclasses.dataclass
class SensorNoise:
    """Gaussian noise on odometry and encoders, seeded (ours).

    Attributes
    ----------
    q_sigma : (3 + na,) standard deviations on [x, y, psi, theta...] (m, rad); [] = none.
    v_sigma : (2 + na,) on [u, omega, theta_dot...] (m/s, rad/s); [] = none.
    period : s, a new sample every period (held in between).
    seed : seed of the noise, 0 .. :data:`MAX_SEED`.
    """

    q_sigma: list[float] = dataclasses.field(default_factory=list)
    v_sigma: list[float] = dataclasses.field(default_factory=list)
    period: float = 0.01
    seed: int = 0


@dataclasses.dataclass
class Faults:
    """Faults injected into a run."""

    payload: PayloadFault = dataclasses.field(default_factory=PayloadFault)
    noise: SensorNoise = dataclasses.field(default_factory=SensorNoise)

    def validate(self, nq: int, nv: int, where: str = "faults") -> None:
        p = self.payload
        if not (np.isfinite(p.mass) and p.mass >= 0):
            raise ValueError(f"{where}.payload.mass = {p.mass}: must be >= 0")
        if not (np.isfinite(p.on_time) and p.on_time >= 0):
            raise ValueError(f"{where}.payload.on_time = {p.on_time}: must be >= 0")
        if np.isnan(p.off_time):
            raise ValueError(f"{where}.payload.off_time = {p.off_time}: must be a time "
                             "(.inf: never taken off)")
        if len(p.position) != 3 or not np.all(np.isfinite(p.position)):
            raise ValueError(f"{where}.payload.position = {p.position}: need finite [x, y, z]")
        n = self.noise
        for name, size in (("q_sigma", nq), ("v_sigma", nv)):
            val = np.asarray(getattr(n, name), dtype=float)
            if len(val) and (val.shape != (size,) or not np.all(np.isfinite(val))
                             or np.any(val < 0)):
                raise ValueError(f"{where}.noise.{name} = {getattr(n, name)}: needs {size} "
                                 "finite values >= 0, or [] for none")
        if not (np.isfinite(n.period) and n.period > 0):
            raise ValueError(f"{where}.noise.period = {n.period}: must be > 0")
        if not 0 <= n.seed <= MAX_SEED:
            raise ValueError(f"{where}.noise.seed = {n.seed}: allowed 0 .. {MAX_SEED}")


@dataclasses.dataclass
class PaperCurve:
    """h(s) = [a s, b sin(pi s / period_factor), z] (section 5, experiment 2)."""

    a: float = 0.15
    b: float = 1.0
    period_factor: float = 17.0
    z: float = 0.47


@dataclasses.dataclass
class ReferenceConfig:
    """The motion problem and its reference (section 3).

    Attributes
    ----------
    problem : "point_stabilization", "trajectory_tracking" or "path_following".
    target : point stabilisation: the constant h_d (m).
    curve : "paper" (the PaperCurve) or "waypoints" (a cubic spline through
        ``waypoints``; for trajectories at ``waypoint_times``).
    paper : parameters of the paper's curve.
    waypoints : list of [x, y, z] points.
    waypoint_times : trajectory tracking with waypoints: times of the points (s).
    s_range : path following on the paper's curve: range of its parameter s.
    v_P : path following: desired speed along the path (m/s) (ours).
    k1 : path following: |v_hd| = v_P / (1 + k1 |h_tilde|) (ours).
    """

    problem: str = "trajectory_tracking"
    target: list[float] = dataclasses.field(default_factory=lambda: [3.0, -2.0, 0.55])
    curve: str = "paper"
    paper: PaperCurve = dataclasses.field(default_factory=PaperCurve)
    waypoints: list[list[float]] = dataclasses.field(default_factory=list)
    waypoint_times: list[float] = dataclasses.field(default_factory=list)
    s_range: list[float] = dataclasses.field(default_factory=lambda: [0.0, 68.0])
    v_P: float = 0.2
    k1: float = 5.0


@dataclasses.dataclass
class Scenario:
    """One run of the closed loop of the paper's Fig. 4.

    Attributes
    ----------
    name : run name (output folder and figure prefix).
    description : one line for reports.
    duration : simulated seconds.
    log_period : s between logged samples.
    robot : the simulated robot.
    initial_q : [x, y, psi, theta_1 ...] at t = 0.
    reference : motion problem and reference.
    controller : kinematic controller (eq. 8).
    obstacle_avoidance : eqs. 10-11 and the impedance.
    sensor : the range sensor.
    safety : the safety layer (ours).
    obstacles : obstacles on the floor.
    compensator : dynamic compensator (eqs. 27-30).
    chi_true : identified chi of the simulated robot (the reference of the initial error).
    simulator : pydrake SimulatorConfig (integrator of the continuous states).
    implementation : the one switch for the blocks that run at every plant step
        (dynamic compensator, impedance filter, low-level loops, odometry and
        encoders): "symbolic" (default) builds them as C++ ``SymbolicVectorSystem``s
        generated from the laws of :mod:`drake_mm.control.laws`; "python" runs the same
        laws in LeafSystems.  Both give the same run (tests/test_implementations.py).
    guards : bounds beyond which a run is stopped as diverged.
    faults : a payload changed mid-run, sensor noise (see :mod:`drake_mm.pipeline.faults`).
    """

    name: str = "run"
    description: str = ""
    duration: float = 60.0
    log_period: float = 0.05
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    initial_q: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346])
    reference: ReferenceConfig = dataclasses.field(default_factory=ReferenceConfig)
    controller: KinematicControllerParams = dataclasses.field(
        default_factory=KinematicControllerParams)
    obstacle_avoidance: ObstacleAvoidanceParams = dataclasses.field(
        default_factory=ObstacleAvoidanceParams)
    sensor: RangeSensorParams = dataclasses.field(default_factory=RangeSensorParams)
    safety: SafetyParams = dataclasses.field(default_factory=SafetyParams)
    obstacles: list[Obstacle] = dataclasses.field(default_factory=list)
    compensator: CompensatorParams = dataclasses.field(default_factory=CompensatorParams)
    chi_true: list[float] = dataclasses.field(default_factory=lambda: list(IDENTIFIED_CHI))
    simulator: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(
            integration_scheme="explicit_euler", max_step_size=1e-3,
            use_error_control=False, accuracy=1e-3))
    implementation: str = "symbolic"
    guards: GuardConfig = dataclasses.field(default_factory=GuardConfig)
    faults: Faults = dataclasses.field(default_factory=Faults)

    def validate(self, na: int | None = None) -> None:
        """Check every value before anything runs; raise ValueError naming the field."""
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration = {self.duration}: must be finite and > 0")
        if not (np.isfinite(self.log_period) and 0 < self.log_period <= self.duration):
            raise ValueError(f"log_period = {self.log_period}: must be in (0, duration]")
        self.robot.validate()
        na = na if na is not None else len(self.initial_q) - 3
        if len(self.initial_q) != 3 + na or not np.all(np.isfinite(self.initial_q)):
            raise ValueError(f"initial_q = {self.initial_q}: needs {3 + na} finite values "
                             "[x, y, psi, theta_1 ...]")
        self.controller.validate(na)
        if self.controller.period > self.duration:
            raise ValueError(f"controller.period = {self.controller.period}: longer than "
                             f"the run ({self.duration} s)")
        self.obstacle_avoidance.validate()
        self.sensor.validate()
        self.safety.validate()
        if self.safety.enabled and self.safety.source == "scan" \
                and self.sensor.model != "scanner":
            raise ValueError(f"safety.source = 'scan' needs sensor.model = 'scanner' (it is "
                             f"{self.sensor.model!r}): set safety.source: scene_graph")
        if self.sensor.period > self.duration:
            raise ValueError(f"sensor.period = {self.sensor.period}: must be in "
                             "(0, duration]")
        for i, obs in enumerate(self.obstacles):
            obs.validate(f"obstacles[{i}]")
        self.compensator.validate()
        self.guards.validate()
        self.faults.validate(3 + na, 2 + na)
        chi = np.asarray(self.chi_true, dtype=float)
        if chi.shape != (6,) or not np.all(np.isfinite(chi)):
            raise ValueError(f"chi_true = {self.chi_true}: needs 6 finite values")
        if self.implementation not in IMPLEMENTATIONS:
            raise ValueError(f"implementation = {self.implementation!r}: allowed "
                             f"{IMPLEMENTATIONS}")
        ref = self.reference
        if ref.problem not in PROBLEMS:
            raise ValueError(f"reference.problem = {ref.problem!r}: allowed {PROBLEMS}")
        if ref.curve not in ("paper", "waypoints"):
            raise ValueError(f"reference.curve = {ref.curve!r}: allowed 'paper', 'waypoints'")
        if len(ref.target) != 3 or not np.all(np.isfinite(ref.target)):
            raise ValueError(f"reference.target = {ref.target}: needs finite [x, y, z]")
