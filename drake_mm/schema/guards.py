"""The bounds beyond which a run is stopped as diverged, and what a run does at a
contact with an obstacle (``guards``).
"""

import dataclasses

from drake_mm.common.checks import require_positive

#: What a run does at a contact with an obstacle (GuardConfig.on_collision).
ON_COLLISION = ("stop", "continue")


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
