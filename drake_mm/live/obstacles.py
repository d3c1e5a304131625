"""Obstacles dropped and cleared during a live run, in the scene graph.

The diagram of a run is fixed once built, so a live run carries a pool of obstacles
from the start (:func:`with_obstacle_pool`): :data:`POOL_SIZE` cylinders registered
like the scenario's own (:func:`drake_mm.robot.obstacles.register_obstacles`, collision
and visual geometry on the world body) and parked far from the robot, beyond every
sensor's range.  "Drop an obstacle ahead" moves a parked one into the scene graph's
context at :data:`DROP_DISTANCE` ahead of the platform's front; "clear" parks them all
again.  Everything that reads the scene graph sees the change at once: the range sensor
(it reads the obstacles' places from the query object), the collision monitor, the
plant's contact and the page.

:class:`ObstaclePool` keeps where and when each obstacle stood, for the run's
clearance, its figures and its summary.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
from pydrake.geometry import Role

from drake_mm.analysis.metrics import clearance_from_shapes
from drake_mm.robot.obstacles import obstacle_pose, obstacle_shape
from drake_mm.schema import Obstacle
from drake_mm.common.checks import require

#: Obstacles a live run can have dropped at once.
POOL_SIZE = 8
#: The dropped obstacle (ours): a cylinder as the paper's obstacle run's, below the arm.
DROPPED = Obstacle(shape="cylinder", radius=0.15, height=0.25)
#: m between the platform's front and the dropped obstacle's near side (ours).
DROP_DISTANCE = 1.0
#: Where the parked obstacles wait (m; far beyond any sensor's range).
PARKING = np.array([-1.0e4, -1.0e4])


def parked_position(k: int) -> list:
    """[x, y] of parked obstacle ``k`` (1 m apart)."""
    return [float(PARKING[0] + k), float(PARKING[1])]


def with_obstacle_pool(scenario):
    """A copy of ``scenario`` with the pool's :data:`POOL_SIZE` parked obstacles after
    its own (obstacle ``len(scenario.obstacles) + k`` is pool slot k)."""
    out = copy.deepcopy(scenario)
    for k in range(POOL_SIZE):
        out.obstacles.append(dataclasses.replace(DROPPED, position=parked_position(k)))
    return out


@dataclasses.dataclass
class Placement:
    """One obstacle dropped: pool slot, obstacle index in the run, the obstacle as it
    stood, and its times (s; ``t_cleared`` None while it stands)."""

    slot: int
    index: int
    obstacle: Obstacle
    t_dropped: float
    t_cleared: float | None = None

    def as_dict(self) -> dict:
        return {"obstacle": self.index, "obstacle_name": f"obstacle_{self.index}",
                "position": [float(v) for v in self.obstacle.position],
                "radius": self.obstacle.radius, "height": self.obstacle.height,
                "t_dropped": self.t_dropped, "t_cleared": self.t_cleared}


class ObstaclePool:
    """The pool of a run built from :func:`with_obstacle_pool` (see the module docstring).

    Parameters
    ----------
    station : the run's :class:`~drake_mm.pipeline.station.Station`.
    first : index of the pool's first obstacle (the scenario's own obstacles' count).
    """

    def __init__(self, station, first: int):
        robot = station.robot
        self._plant, self._scene_graph = robot.plant, robot.scene_graph
        self._station = station
        self._box_front = self._front(station.kinematics)
        inspector = self._scene_graph.model_inspector()
        ids = list(robot.obstacle_ids)
        require(len(ids) == first + POOL_SIZE, (len(ids), first))
        self._first = first
        visual = {inspector.GetName(g): g for g in inspector.GetGeometries(
            inspector.GetFrameId(ids[0]), Role.kIllustration)}
        # Each slot's collision and visual geometry (both named obstacle_i).
        self._ids = [(ids[first + k], visual.get(f"obstacle_{first + k}"))
                     for k in range(POOL_SIZE)]
        self._free = list(range(POOL_SIZE))
        self.placements: list[Placement] = []

    @staticmethod
    def _front(kinematics) -> float:
        """m from the platform's reference point to the front of its footprint."""
        box = kinematics.platform_box_geometry()
        if box is None:
            return 0.5
        shape, X = box
        return float(X.translation()[0] + shape.width() / 2)

    def standing(self) -> list:
        """The placements whose obstacle stands now."""
        return [p for p in self.placements if p.t_cleared is None]

    def _move(self, context, slot: int, position) -> None:
        obs = dataclasses.replace(DROPPED, position=[float(position[0]), float(position[1])])
        sg_context = self._scene_graph.GetMyMutableContextFromRoot(context)
        source = self._plant.get_source_id()
        for gid in self._ids[slot]:
            if gid is not None:
                self._scene_graph.ChangeShape(sg_context, source, gid, obstacle_shape(obs),
                                              obstacle_pose(obs))

    def drop_ahead(self, context, q) -> Placement | None:
        """Drop an obstacle :data:`DROP_DISTANCE` ahead of the platform at pose ``q``
        (its near side that far from the platform's front, on the heading); None when
        all :data:`POOL_SIZE` stand."""
        if not self._free:
            return None
        slot = self._free.pop(0)
        x, y, psi = (float(v) for v in q[:3])
        ahead = self._box_front + DROP_DISTANCE + DROPPED.radius
        position = [x + ahead * math.cos(psi), y + ahead * math.sin(psi)]
        self._move(context, slot, position)
        placement = Placement(slot=slot, index=self._first + slot,
                              obstacle=dataclasses.replace(DROPPED, position=position),
                              t_dropped=float(context.get_time()))
        self.placements.append(placement)
        return placement

    def clear(self, context) -> int:
        """Park every standing obstacle; how many were cleared."""
        t = float(context.get_time())
        cleared = self.standing()
        for p in cleared:
            self._move(context, p.slot, parked_position(p.slot))
            p.t_cleared = t
            self._free.append(p.slot)
        self._free.sort()
        return len(cleared)

    def obstacles(self) -> list:
        """Every obstacle dropped during the run, where it stood (for the figures)."""
        return [p.obstacle for p in self.placements]

    def clearance(self, log, platform_shapes) -> np.ndarray:
        """The clearance at each logged sample (:func:`~drake_mm.analysis.metrics.
        platform_clearance`) to the obstacles standing at that sample; inf where none."""
        t = np.asarray(log["t"])
        out = np.full(t.shape, np.inf)
        for p in self.placements:
            end = np.inf if p.t_cleared is None else p.t_cleared
            there = (t >= p.t_dropped) & (t < end)
            if there.any():
                shapes = [(obstacle_shape(p.obstacle), obstacle_pose(p.obstacle))]
                out[there] = np.minimum(out[there], clearance_from_shapes(
                    np.asarray(log["q"])[there], platform_shapes, shapes))
        return out


def forget_scans(safety_filter) -> None:
    """Empty the safety layer's scan memory (obstacles were cleared or the robot was put
    back: what it remembers is no longer there)."""
    safety_filter.forget_scans()


__all__ = ["POOL_SIZE", "DROPPED", "DROP_DISTANCE", "with_obstacle_pool", "ObstaclePool",
           "Placement", "forget_scans"]
