"""Obstacles and what senses and avoids them: the obstacles on the floor
(``obstacles``), obstacle avoidance (``obstacle_avoidance``, eqs. 10-11), the range
sensor (``sensor``) and the safety layer (``safety``).

Values marked (ours) are not given by the paper or the robot's data sheets.
"""

import dataclasses
import math

import numpy as np

from drake_mm.common.checks import require_positive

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
class ObstacleAvoidanceParams:
    """Obstacle avoidance (eqs. 10-11). k_uobs, k_wobs are the paper's; the rest ours.

    These defaults are those of every scenario file that does not set its own (the
    paper's obstacle run does): chosen on the layout study
    ``drake_mm/scenarios/sweeps/obstacle_layouts.yaml`` with the forward scanner of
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


#: Where the safety layer's obstacle points come from.
SAFETY_SOURCES = ("scan", "scene_graph")
#: The QP solvers of the safety layer.
SAFETY_SOLVERS = ("clarabel", "osqp")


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
    lookahead_reference : on by default (ours): where the look-ahead steers, its arcs
        are scored against the reference's h_d at the horizon's end (trajectories:
        h_d(t + T); paths: the point v_P T on from the one closest to h), not against
        the end of eq. (8)'s arc: how much farther it is from the platform at the arc's
        end than the end effector is now, plus ``lookahead_held_weight`` times how far
        the end effector, carried with the arm held, ends from it; off, or with a
        reference of its own (a live run), eq. (8)'s arc's end.
    lookahead_held_weight : 0.25 (ours), that weight.
    arm_takes_up : on by default (ours): the arm's command is changed by
        ``- J_a^+ J_p dv_p`` for the platform's change dv_p by the dampers (as far as
        its limits allow, and only where every constraint still holds): the end
        effector keeps its velocity where the layer slows or turns the platform.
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
    lookahead_reference: bool = True
    lookahead_held_weight: float = 0.25
    arm_takes_up: bool = True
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
                                "recovery_speed", "recovery_turn", "lookahead_slack",
                                "lookahead_held_weight"), where,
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
