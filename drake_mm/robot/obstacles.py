"""Obstacles: collision geometry in the scene graph, placed by the scenario."""



import numpy as np
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

OBSTACLE_COLOR = np.array([0.35, 0.55, 0.30, 1.0])




def obstacle_shape(obs):
    """The pydrake Shape of an :class:`~drake_mm.schema.Obstacle`."""
    if obs.shape == "cylinder":
        return Cylinder(obs.radius, obs.height)
    return Box(obs.size[0], obs.size[1], obs.height)


def obstacle_pose(obs) -> RigidTransform:
    """Pose of the obstacle's centre in the world."""
    return RigidTransform(
        RotationMatrix.MakeZRotation(obs.yaw),
        [obs.position[0], obs.position[1], obs.height / 2],
    )


def register_obstacles(plant, obstacles) -> list:
    """Register each obstacle on the world body (collision and visual); return geometry ids."""
    ids = []
    friction = CoulombFriction(0.6, 0.5)
    for i, obs in enumerate(obstacles):
        name = f"obstacle_{i}"
        X = obstacle_pose(obs)
        ids.append(plant.RegisterCollisionGeometry(
            plant.world_body(), X, obstacle_shape(obs), name, friction))
        plant.RegisterVisualGeometry(plant.world_body(), X, obstacle_shape(obs), name,
                                     OBSTACLE_COLOR)
    return ids
