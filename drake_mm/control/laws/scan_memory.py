"""A short memory of what the scanner has seen, in the world frame (ours; a local costmap).

A forward-looking scanner stops seeing an obstacle once the platform draws level with
it, exactly when the obstacle comes closest to the platform's flank.  Like a robot's
local costmap, the safety layer therefore keeps the scan's returns for a while:

- every scan's returns (ranges along the scanner's rays) are placed in the world frame
  by the platform's pose from odometry (``q``'s x, y, psi, what the robot knows), and
  merged into square cells of side ``cell`` (the newest return of a cell is kept);
- a cell is forgotten when the platform is more than ``radius`` away from it, or
  ``memory`` seconds after it was last seen unless the platform is within ``near`` of
  it: a forward scanner no longer sees the face of an obstacle the platform is passing
  or turning against, which must not be forgotten then.

Floats only.
"""

from __future__ import annotations

import math

import numpy as np
from drake_mm.common.checks import require

__all__ = ["scan_points_body", "ScanMemory"]


def scan_points_body(ranges, angles, mount) -> np.ndarray:
    """(n, 2) the returns of one scan in the platform's frame (rays reading ``inf``
    are left out): ``mount[:2] + range (cos angle, sin angle)``."""
    ranges = np.asarray(ranges, dtype=float)
    hit = np.isfinite(ranges)
    r, a = ranges[hit], np.asarray(angles, dtype=float)[hit]
    return np.column_stack([mount[0] + r * np.cos(a), mount[1] + r * np.sin(a)])


def body_to_world(points_B, x: float, y: float, psi: float) -> np.ndarray:
    """Points of the platform's frame in the world, at the pose (x, y, psi)."""
    c, s = math.cos(psi), math.sin(psi)
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    return np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]])


def world_to_body(points_W, x: float, y: float, psi: float) -> np.ndarray:
    """World points in the platform's frame at the pose (x, y, psi)."""
    c, s = math.cos(psi), math.sin(psi)
    p = np.asarray(points_W, dtype=float).reshape(-1, 2)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy])


class ScanMemory:
    """World-frame returns of past scans, one per cell, forgotten by age and distance.

    Parameters
    ----------
    cell : m, the side of a cell.
    memory : s, how long a cell is kept after it was last seen (beyond ``near``).
    radius : m, cells farther than this from the platform are forgotten.
    near : m, cells within this of the platform are not forgotten by age.
    """

    def __init__(self, cell: float, memory: float, radius: float, near: float = 0.0):
        require(cell > 0 and memory >= 0 and radius > 0 and near >= 0, (cell, memory, radius))
        self.cell, self.memory, self.radius = float(cell), float(memory), float(radius)
        self.near = float(near)
        self.points = np.zeros((0, 2))
        self.seen = np.zeros(0)

    def clear(self) -> None:
        self.points = np.zeros((0, 2))
        self.seen = np.zeros(0)

    def add(self, points_W, t: float) -> None:
        """Merge the returns ``points_W`` (n, 2) seen at time ``t``."""
        new = np.asarray(points_W, dtype=float).reshape(-1, 2)
        if not len(new):
            return
        points = np.vstack([new, self.points])             # newest first
        seen = np.concatenate([np.full(len(new), float(t)), self.seen])
        keys = np.floor(points / self.cell).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        self.points, self.seen = points[first], seen[first]

    def forget(self, t: float, x: float, y: float) -> np.ndarray:
        """Drop the cells beyond ``radius`` of (x, y), and those older than ``memory`` at
        time ``t`` beyond ``near`` of it; return the distances of the cells kept from
        (x, y), in the order of :attr:`points`."""
        if not len(self.seen):
            return np.zeros(0)
        far = np.hypot(self.points[:, 0] - x, self.points[:, 1] - y)
        keep = (far <= self.radius) & ((t - self.seen <= self.memory) | (far <= self.near))
        self.points, self.seen = self.points[keep], self.seen[keep]
        return far[keep]
