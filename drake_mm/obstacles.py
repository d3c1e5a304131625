"""Obstacles: collision geometry in the scene graph, placed by the scenario."""


import dataclasses

import numpy as np
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

OBSTACLE_COLOR = np.array([0.35, 0.55, 0.30, 1.0])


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

    def geometry(self):
        """The pydrake Shape."""
        if self.shape == "cylinder":
            return Cylinder(self.radius, self.height)
        return Box(self.size[0], self.size[1], self.height)

    def pose(self) -> RigidTransform:
        """Pose of the shape's centre in the world."""
        return RigidTransform(
            RotationMatrix.MakeZRotation(self.yaw),
            [self.position[0], self.position[1], self.height / 2],
        )

    def drawing(self) -> dict:
        """A plain description for figures (see :func:`drake_mm.figures.make_figures`)."""
        center = [self.position[0], self.position[1], self.height / 2]
        if self.shape == "cylinder":
            return {"shape": "cylinder", "center": center, "radius": self.radius,
                    "height": self.height}
        return {"shape": "box", "center": center, "size": [*self.size, self.height],
                "yaw": self.yaw}


def register_obstacles(plant, obstacles) -> list:
    """Register each obstacle on the world body (collision and visual); return geometry ids."""
    ids = []
    friction = CoulombFriction(0.6, 0.5)
    for i, obs in enumerate(obstacles):
        obs.validate(f"obstacles[{i}]")
        name = f"obstacle_{i}"
        X = obs.pose()
        ids.append(plant.RegisterCollisionGeometry(
            plant.world_body(), X, obs.geometry(), name, friction))
        plant.RegisterVisualGeometry(plant.world_body(), X, obs.geometry(), name,
                                     OBSTACLE_COLOR)
    return ids
