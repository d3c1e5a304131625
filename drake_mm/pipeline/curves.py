"""The scenario's reference curve: h_d(t) or the path P(s), from its ReferenceConfig.

Used by the station (the reference block) and by the validation (reach checks), so
both see the same curve.
"""

import numpy as np

from drake_mm.control.laws.paths import PaperPath, SplinePath
from drake_mm.control.laws.trajectories import (
    ConstantPoint,
    PaperTrajectory,
    PiecewisePolynomialTrajectory,
)


def make_trajectory(ref):
    """The desired trajectory h_d(t) of a ReferenceConfig (point or trajectory)."""
    if ref.problem == "point_stabilization":
        return ConstantPoint(ref.target)                                      # sec. 3.1
    if ref.curve == "paper":
        p = ref.paper
        return PaperTrajectory(p.a, p.b, p.period_factor, p.z)               # sec. 5, exp. 2
    return PiecewisePolynomialTrajectory.from_waypoints(
        ref.waypoint_times, np.asarray(ref.waypoints, dtype=float), ends="rest")


def make_path(ref):
    """The path P(s) of a path-following ReferenceConfig."""
    if ref.curve == "paper":
        p = ref.paper
        return PaperPath(p.a, p.b, p.period_factor, p.z, s_range=tuple(ref.s_range))
    return SplinePath(np.asarray(ref.waypoints, dtype=float))
