"""The motion problem and its reference (``reference``, section 3): the point, the
paper's curve or waypoints, the path-following speed.
"""

import dataclasses

#: The motion problems (ReferenceConfig.problem).
PROBLEMS = ("point_stabilization", "trajectory_tracking", "path_following")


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
