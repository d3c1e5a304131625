"""The kinematic controller's section of a scenario (``controller``, eq. 8): its
gains, limits and orientation tasks, and the defaults of its damped least-squares
fallback.

Values marked (ours) are not given by the paper.
"""

import dataclasses

import numpy as np

from drake_mm.common.checks import require_positive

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
