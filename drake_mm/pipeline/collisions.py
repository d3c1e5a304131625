"""Contacts of the robot with obstacles during a run: detected, recorded, reported.

A :class:`CollisionMonitor` (added around the station by
:func:`drake_mm.pipeline.run.add_run_systems`, next to the watchdog) reads the scene
graph's query object every ``guards.collision_check_period`` (ours: 1 ms, the default
plant step) and computes the signed distance between every collision geometry of the
robot (each body of its model instance that has one; in the shipped model only the
platform's box — the arm's links carry visual geometry only) and every obstacle
(:func:`drake_mm.robot.obstacles.register_obstacles`, ``obstacle_i``).  *Contact* is a
signed distance <= ``guards.collision_tolerance`` (ours: 0).  With several pairs one
pairwise query of the scene graph computes, at each check, only the pairs closer than
the smallest distance seen so far (or the tolerance): the pairs it culls can change
neither the contacts nor that smallest distance.  This is the same
geometric quantity as the clearance of :mod:`drake_mm.analysis.metrics` (there at the
logged poses, here at every check).

One *episode* is a run of consecutive checks in contact for one (obstacle, robot body)
pair: ``{obstacle, obstacle_name, body, t_start, t_end, max_penetration_m}`` (``t_start``,
``t_end``: the first and the last check in contact; penetration = ``-distance``, >= 0
once the geometries overlap).  With ``guards.on_collision: stop`` (default) the first
contact raises :class:`Collision` and the simulator stops there (``complete: false``,
``stopped_because`` naming obstacle, body, time and penetration); with ``continue`` the
run goes on and every episode is recorded.  Either way ``summary.json`` lists them
under ``collisions``.

The episodes are kept by the monitor object (one run per built diagram, as
:func:`drake_mm.pipeline.run.prepare_run` makes it), cleared when the simulator is
initialised.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from drake_mm.schema import GuardConfig
from drake_mm.common.checks import require


#: Exit status of a command in which the robot touched an obstacle in a run.
EXIT_COLLISION = 4
#: Exit status of a command in which the safety layer stopped the robot in a run.
EXIT_BLOCKED = 5


def batch_exit_status(summaries, *, all_complete: bool, interrupted: bool = False) -> int:
    """The exit status of a batch of runs: 1 if it was stopped by a signal; else
    :data:`EXIT_COLLISION` if the robot touched an obstacle in a run (``collisions`` in
    one of the ``summaries``); else :data:`EXIT_BLOCKED` if the safety layer stopped the
    robot in a run (``blocked``); else 0 if every run is complete, 1 if not."""
    if interrupted:
        return 1
    if any(s.get("collisions") for s in summaries):
        return EXIT_COLLISION
    if any(s.get("blocked") for s in summaries):
        return EXIT_BLOCKED
    return 0 if all_complete else 1


class Collision(RuntimeError):
    """The robot touched an obstacle (``guards.on_collision: stop``)."""


def robot_collision_geometries(plant, model_instance) -> list:
    """[(GeometryId, body name)] of every collision geometry of the robot's bodies."""
    out = []
    for index in plant.GetBodyIndices(model_instance):
        body = plant.get_body(index)
        out += [(gid, body.name()) for gid in plant.GetCollisionGeometriesForBody(body)]
    return out


def _closed(episode: dict) -> dict:
    return {"obstacle": episode["obstacle"], "obstacle_name": episode["obstacle_name"],
            "body": episode["body"], "t_start": episode["t_start"],
            "t_end": episode["t_end"],
            "max_penetration_m": episode["max_penetration_m"]}


def describe_collision(episode: dict) -> str:
    """"the robot's platform touched obstacle_0 (obstacle 0) at t = 12.345 s
    (penetration 1.20 mm)"."""
    return (f"the robot's {episode['body']} touched {episode['obstacle_name']} (obstacle "
            f"{episode['obstacle']}) at t = {episode['t_start']:.3f} s (penetration "
            f"{1e3 * episode['max_penetration_m']:.2f} mm)")


class CollisionMonitor(LeafSystem):
    """Checks robot-obstacle signed distances periodically (see the module docstring).

    Parameters
    ----------
    robot_geometries : [(GeometryId, body name)] (:func:`robot_collision_geometries`).
    obstacle_ids : GeometryIds of the obstacles, in the scenario's order.
    guards : ``on_collision``, ``collision_check_period``, ``collision_tolerance``.

    Input ports
    -----------
    query : the scene graph's QueryObject.

    Attributes
    ----------
    checks : checks made so far.
    min_distance : the smallest signed distance (m) seen at a check (inf: none yet).
    """

    def __init__(self, robot_geometries, obstacle_ids, guards: GuardConfig):
        super().__init__()
        require(guards.on_collision in ("stop", "continue"), guards.on_collision)
        require(guards.collision_check_period > 0, guards)
        self._stop = guards.on_collision == "stop"
        self._tolerance = float(guards.collision_tolerance)
        self._pairs = [(gid, body, oid, i) for gid, body in robot_geometries
                       for i, oid in enumerate(obstacle_ids)]
        # (id_A, id_B) of the scene graph's pairwise query, either order -> pair index
        self._pair_index = {}
        for k, (gid, _, oid, _) in enumerate(self._pairs):
            self._pair_index[gid, oid] = self._pair_index[oid, gid] = k
        self._pairwise = True   # False once the pairwise query refused a shape pair
        self._query = self.DeclareAbstractInputPort("query", AbstractValue.Make(QueryObject()))
        self._open: dict = {}
        self._episodes: list = []
        self.checks = 0
        self.min_distance = np.inf
        if self._pairs:
            self.DeclareInitializationPublishEvent(self._Reset)
            self.DeclarePeriodicPublishEvent(guards.collision_check_period, 0.0, self._Check)

    def _Reset(self, context):
        self._open, self._episodes, self.checks, self.min_distance = {}, [], 0, np.inf

    def _distances(self, query, bound: float) -> list:
        """[(pair index, signed distance)] of every robot-obstacle pair closer than
        ``bound`` (others may be in it too), in the order of the pairs.

        With more than one pair, one pairwise query of the scene graph, which culls the
        pairs farther than ``bound`` in its broad phase (if it refuses a shape pair
        anywhere in the scene, e.g. two meshes of the robot: the pairs one by one from
        then on); with one pair, that pair.
        """
        if self._pairwise and len(self._pairs) > 1:
            try:
                found = query.ComputeSignedDistancePairwiseClosestPoints(bound)
            except RuntimeError:
                self._pairwise = False
            else:
                index = self._pair_index
                return sorted((index[r.id_A, r.id_B], r.distance) for r in found
                              if (r.id_A, r.id_B) in index)
        return [(k, query.ComputeSignedDistancePairClosestPoints(gid, oid).distance)
                for k, (gid, _, oid, _) in enumerate(self._pairs)]

    def _Check(self, context):
        query = self._query.Eval(context)
        t = context.get_time()
        self.checks += 1
        touching = set()
        # A pair farther than both the smallest distance seen and the tolerance changes
        # neither: only the pairs within that bound need computing (all at the first).
        bound = max(self.min_distance, self._tolerance)
        for k, distance in self._distances(query, bound):
            _, body, _, i = self._pairs[k]
            self.min_distance = min(self.min_distance, distance)
            if distance > self._tolerance:
                continue
            key = (i, body)
            touching.add(key)
            episode = self._open.get(key)
            if episode is None:
                episode = self._open[key] = {
                    "obstacle": i, "obstacle_name": f"obstacle_{i}", "body": body,
                    "t_start": t, "t_end": t, "max_penetration_m": -distance}
            episode["t_end"] = t
            episode["max_penetration_m"] = max(episode["max_penetration_m"], -distance)
            if self._stop:
                self._episodes.append(_closed(episode))
                del self._open[key]
                raise Collision(f"{self.get_name()}: {describe_collision(episode)}")
        for key in [k for k in self._open if k not in touching]:
            self._episodes.append(_closed(self._open.pop(key)))

    def episodes(self) -> list:
        """The contact episodes so far (those still open end at the last check), in the
        order they started."""
        out = self._episodes + [_closed(e) for e in self._open.values()]
        return sorted(out, key=lambda e: (e["t_start"], e["obstacle"], e["body"]))
