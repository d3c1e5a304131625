"""Contacts of the robot with obstacles during a run: detected, recorded, reported.

A :class:`CollisionMonitor` (added around the station by
:func:`drake_mm.pipeline.simulation.add_run_systems`, next to the watchdog) computes, at
every sample ``k * guards.collision_check_period`` (ours: 1 ms, the default plant step),
the signed distance between every collision geometry of the robot (each body of its model
instance that has one; in the shipped model only the platform's box — the arm's links
carry visual geometry only) and every obstacle
(:func:`drake_mm.robot.obstacles.register_obstacles`, ``obstacle_i``).  *Contact* is a
signed distance <= ``guards.collision_tolerance`` (ours: 0).  Where both geometries are
vertical prisms (the platform's box on a platform whose pose is x, y, psi = q[:3],
every obstacle of a scenario) the distance is computed in closed form
(:mod:`drake_mm.robot.prisms`), for the whole batch of samples at once; other pairs (a
mesh on an arm link, say) go through the scene graph's query object.  This is the same
function as the clearance of :mod:`drake_mm.analysis.metrics` (there at the logged
poses, here at every sample).

When the samples are checked
----------------------------
*Batched*, in every run but a live one, when every pair is a pair of prisms: no Python
runs at the plant's rate.  A C++ buffer (:func:`add_sample_buffer`: a sample counter and
a ``DiscreteTimeDelay``) keeps the plant's state at the last samples, and
:meth:`CollisionMonitor.advance_to` advances the simulator a batch of samples at a time
(one controller period), then checks each sample of the batch in order
(:meth:`CollisionMonitor.catch_up`).  With ``on_collision: stop``, while the last
sample's distance is within :data:`NEAR` of the tolerance a batch is one sample, so the
run stops at the sample of the contact, as when every sample had its own event.
*Per step* (live runs, whose page moves obstacles and resets the state, and robots with
geometry that is no prism): a Python publish event at every sample, the obstacles read
from the run's scene graph at each.

Episodes
--------
One *episode* is a run of consecutive samples in contact for one (obstacle, robot body)
pair: ``{obstacle, obstacle_name, body, t_start, t_end, max_penetration_m}``
(``t_start``, ``t_end``: the first and the last sample in contact; penetration =
``-distance``, >= 0 once the geometries overlap).  With ``guards.on_collision: stop``
(default) the first contact raises :class:`Collision` and the simulator stops there
(``complete: false``, ``stopped_because`` naming obstacle, body, time and
penetration); with ``continue`` the run goes on and every episode is recorded.  Either
way ``summary.json`` lists them under ``collisions``.

The episodes are kept by the monitor object (one run per built diagram, as
:func:`drake_mm.pipeline.simulation.prepare_run` makes it), cleared when the simulator is
initialised.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.math import RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, DiscreteTimeDelay, Multiplexer

from drake_mm.robot.prisms import lower_bounds, prism, prism_distances, stack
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


#: m (ours): with ``on_collision: stop``, a batch is one sample while a robot-obstacle
#: distance is within this of the tolerance.  A batch is one controller period
#: (5-10 ms): to close this gap within one batch the platform would have to move at
#: 5 m/s or more, five times its firmware limit.
NEAR = 0.05


def platform_height(plant, body) -> float | None:
    """The height (m) of the platform's frame if its pose is x, y and yaw psi = q[:3]
    (checked at two configurations), else None."""
    context = plant.CreateDefaultContext()
    heights = []
    for q3 in ([0.0, 0.0, 0.0], [0.7, -0.4, 2.5]):
        q = plant.GetPositions(context)
        q[:3] = q3
        plant.SetPositions(context, q)
        X = plant.EvalBodyPoseInWorld(context, body)
        R = X.rotation().matrix()
        expected = RotationMatrix.MakeZRotation(q3[2]).matrix()
        if (not np.allclose(X.translation()[:2], q3[:2], atol=1e-12)
                or not np.allclose(R, expected, atol=1e-12)):
            return None
        heights.append(float(X.translation()[2]))
    return heights[0] if abs(heights[0] - heights[1]) <= 1e-12 else None


def pair_prisms(inspector, robot_geometries, obstacle_ids, platform_frame) -> list:
    """For each (robot geometry, obstacle) pair, in the monitor's order: (the robot
    geometry's prism in the platform's frame, the obstacle's in the world), or None
    where either is not a vertical box or cylinder, the robot's is not a box, or the
    robot's is not on the platform (:mod:`drake_mm.robot.prisms`)."""
    out = []
    for gid, _ in robot_geometries:
        mine = None
        if inspector.GetFrameId(gid) == platform_frame:
            mine = prism(inspector.GetShape(gid), inspector.GetPoseInFrame(gid))
        for oid in obstacle_ids:
            theirs = prism(inspector.GetShape(oid), inspector.GetPoseInFrame(oid))
            ok = mine is not None and mine.kind == "box" and theirs is not None
            out.append((mine, theirs) if ok else None)
    return out


def _groups(prisms) -> list:
    """The pairs' prisms grouped by the robot's and the obstacles' kind: [(its prism,
    the obstacles' kind, the pairs' indices, the obstacles' prisms stacked)]."""
    groups = {}
    for k, pair in enumerate(prisms):
        if pair is not None:
            group = groups.setdefault((id(pair[0]), pair[1].kind), (pair[0], [], []))
            group[1].append(k)
            group[2].append(pair[1])
    return [(mine, kind, columns, stack(theirs))
            for (_, kind), (mine, columns, theirs) in groups.items()]


def add_sample_buffer(builder, plant_state_port, period: float, size: int):
    """A C++ buffer of the plant's state at the last ``size + 1`` samples
    ``k * period``, added to ``builder`` as one diagram ``collision_samples`` fed by
    ``plant_state_port``: a counter (an AffineSystem x <- x + 1 at each sample, holding
    the number of samples taken) and a DiscreteTimeDelay of [k, plant state] (its state,
    oldest first, the newest the sample ``counter - 1``).  Returns (counter, delay)."""
    n = plant_state_port.size()
    inner = DiagramBuilder()
    counter = inner.AddNamedSystem("sample_counter", AffineSystem(
        A=[[1.0]], B=np.zeros((1, 0)), f0=[1.0], C=[[1.0]], D=np.zeros((1, 0)),
        y0=[0.0], time_period=period))
    mux = inner.AddNamedSystem("sample", Multiplexer([1, n]))
    inner.Connect(counter.get_output_port(), mux.get_input_port(0))
    inner.ExportInput(mux.get_input_port(1), "plant_state")
    delay = inner.AddNamedSystem("samples", DiscreteTimeDelay(period, size, 1 + n))
    inner.Connect(mux.get_output_port(), delay.get_input_port())
    buffer = builder.AddNamedSystem("collision_samples", inner.Build())
    builder.Connect(plant_state_port, buffer.get_input_port())
    return counter, delay


class CollisionMonitor(LeafSystem):
    """Checks robot-obstacle signed distances at every sample (see the module docstring).

    Parameters
    ----------
    robot_geometries : [(GeometryId, body name)] (:func:`robot_collision_geometries`).
    obstacle_ids : GeometryIds of the obstacles, in the scenario's order.
    guards : ``on_collision``, ``collision_check_period``, ``collision_tolerance``.
    prisms : :func:`pair_prisms` of the pairs (None: every pair through the scene graph).
    platform_z : m, the height of the platform's frame (for the prisms' heights).
    batch : samples per batch (>= 1; every pair must have its prisms), or 0: a publish
        event at every sample instead (*per step*).  Batched, :meth:`attach` must be
        called on the built diagram.

    Input ports (per step; a batched monitor reads the sample buffer instead)
    -----------
    query : the scene graph's QueryObject.
    plant_state : the plant's state [q, v] (q[:3] = x, y, psi of the platform).

    Attributes
    ----------
    checks : samples checked so far.
    min_distance : the smallest signed distance (m) at a sample (inf: none yet).
    stopped : True once a contact stopped the run (``on_collision: stop``).
    """

    def __init__(self, robot_geometries, obstacle_ids, guards: GuardConfig, *,
                 num_states: int, prisms=None, platform_z: float = 0.0, batch: int = 0):
        super().__init__()
        require(guards.on_collision in ("stop", "continue"), guards.on_collision)
        require(guards.collision_check_period > 0, guards)
        require(int(batch) == batch and batch >= 0, batch)
        self._stop = guards.on_collision == "stop"
        self._tolerance = float(guards.collision_tolerance)
        self._period = float(guards.collision_check_period)
        self._pairs = [(gid, body, oid, i) for gid, body in robot_geometries
                       for i, oid in enumerate(obstacle_ids)]
        self._prisms = list(prisms) if prisms is not None else [None] * len(self._pairs)
        require(len(self._prisms) == len(self._pairs), (len(self._prisms), len(self._pairs)))
        require(not batch or all(p is not None for p in self._prisms),
                "a batched monitor needs the prisms of every pair")
        self._groups = _groups(self._prisms)
        self._z = float(platform_z)
        self.batch = int(batch)
        self._query = self.DeclareAbstractInputPort("query", AbstractValue.Make(QueryObject()))
        self._state = self.DeclareVectorInputPort("plant_state", num_states)
        self._attached = self._cached = None
        self._reset()
        if self._pairs:
            self.DeclareInitializationPublishEvent(self._Reset)
            if not self.batch:
                self.DeclarePeriodicPublishEvent(self._period, 0.0, self._Check)

    # -- the checks ------------------------------------------------------------------
    def _reset(self):
        self._open, self._episodes, self.checks, self.min_distance = {}, [], 0, np.inf
        self.stopped = False
        self._done = -1          # the last sample checked (batched)
        self._last = -np.inf     # its smallest distance (batched; -inf: none yet)

    def _Reset(self, context):
        self._reset()

    def distances(self, poses, prisms=None, floor=None) -> np.ndarray:
        """The signed distances of the prism pairs at platform poses [x, y, psi] (shape
        (n, 3)), shape (n, pairs): NaN for pairs without prisms (``prisms``: the pairs'
        prisms, default the monitor's).  With a ``floor``, the pairs of the robot's box
        and obstacle boxes whose :func:`~drake_mm.robot.prisms.lower_bounds` all exceed
        it get those bounds instead (nothing below the floor changes)."""
        poses = np.atleast_2d(np.asarray(poses, dtype=float))
        prisms = self._prisms if prisms is None else prisms
        out = np.full((len(poses), len(prisms)), np.nan)
        groups = self._groups if prisms is self._prisms else _groups(prisms)
        x, y, psi = poses[:, 0], poses[:, 1], poses[:, 2]
        for mine, kind, columns, theirs in groups:
            if floor is not None and kind == "box":   # the dearer closed form
                bounds = lower_bounds(mine, x, y, psi, theirs)
                if np.all(bounds > floor):
                    out[:, columns] = bounds
                    continue
            out[:, columns] = prism_distances(mine, x, y, psi, self._z, theirs)
        return out

    def _record(self, t: float, distances) -> None:
        """One sample at time ``t``: its signed distance per pair (in the pairs' order)
        into the episodes and the smallest distance."""
        self.checks += 1
        touching = set()
        for k, distance in enumerate(distances):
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
                self.stopped = True
                raise Collision(f"{self.get_name()}: {describe_collision(episode)}")
        for key in [k for k in self._open if k not in touching]:
            self._episodes.append(_closed(self._open.pop(key)))

    def _record_all(self, times, distances) -> None:
        """Samples at ``times`` with their distances (shape (n, pairs)), in order."""
        if not self._open and np.min(distances, initial=np.inf) > self._tolerance:
            # no contact among them: only the count and the smallest distance change
            self.checks += len(times)
            self.min_distance = min(self.min_distance, float(np.min(distances)))
            return
        for t, row in zip(times, distances):
            self._record(t, [float(d) for d in row])

    def _Check(self, context):
        """Per step: the sample at this event's time (the obstacles' prisms read from
        the query object: a live run moves them)."""
        query = self._query.Eval(context)
        inspector = query.inspector()
        prisms = []
        for pair, (_, _, oid, _) in zip(self._prisms, self._pairs):
            theirs = None if pair is None else prism(inspector.GetShape(oid),
                                                    inspector.GetPoseInFrame(oid))
            prisms.append(None if theirs is None else (pair[0], theirs))
        q = self._state.Eval(context)
        row = self.distances(q[:3], prisms)[0]
        for k, (gid, _, oid, _) in enumerate(self._pairs):
            if prisms[k] is None:
                row[k] = query.ComputeSignedDistancePairClosestPoints(gid, oid).distance
        self._record(context.get_time(), [float(d) for d in row])

    # -- batched ---------------------------------------------------------------------
    def attach(self, plant, counter, delay) -> None:
        """Batched: the run's ``plant`` and the sample buffer's ``counter`` and
        ``delay`` (:func:`add_sample_buffer`, of at least ``batch + 1`` samples)."""
        require(self.batch > 0, "attach is for a batched monitor")
        self._attached = (plant, counter, delay)

    def _contexts(self, root_context):
        """(counter's, delay's, plant's) contexts in ``root_context`` (kept for it)."""
        if self._cached is None or self._cached[0] is not root_context:
            plant, counter, delay = self._attached
            self._cached = (root_context, counter.GetMyContextFromRoot(root_context),
                            delay.GetMyContextFromRoot(root_context),
                            plant.GetMyContextFromRoot(root_context))
        return self._cached[1:]

    def _taken(self, root_context) -> int:
        return int(self._contexts(root_context)[0].get_discrete_state_vector()
                   .GetAtIndex(0))

    def catch_up(self, root_context) -> None:
        """Batched: check every sample taken since the last call, in order (those in the
        buffer, and the one at the current time if the simulator stands at a sample).
        Raises :class:`Collision` at the first contact with ``on_collision: stop``;
        RuntimeError if samples were lost (more than the buffer holds since the last
        call)."""
        if not self._pairs or self.stopped:
            return
        plant, _, delay = self._attached
        _, delay_context, plant_context = self._contexts(root_context)
        taken = self._taken(root_context)
        rows = np.empty((0, 4))
        if taken - 1 > self._done:
            buffer = delay_context.get_discrete_state_vector().value().reshape(
                -1, delay.get_input_port().size())
            k = buffer[:, 0]
            rows = buffer[(k > self._done) & (k <= taken - 1), :4]
            if len(rows) != taken - 1 - self._done:
                raise RuntimeError(
                    f"{self.get_name()}: {taken - 1 - self._done} samples to check, "
                    f"{len(rows)} in its buffer (advance with advance_to)")
        if taken * self._period <= root_context.get_time() and taken > self._done:
            q = plant.GetPositions(plant_context)
            rows = np.vstack([rows, [taken, q[0], q[1], q[2]]])
        if not len(rows):
            return
        self._done = int(rows[-1, 0])
        # Pairs bounded beyond both the smallest distance so far and the tolerance (and
        # NEAR, when stopping) change no contact, minimum or batch length.
        floor = max(self.min_distance, self._tolerance + (NEAR if self._stop else 0.0))
        distances = self.distances(rows[:, 1:4], floor=floor)
        self._last = float(np.min(distances[-1]))
        self._record_all([int(k) * self._period for k in rows[:, 0]], distances)

    def _near(self) -> bool:
        """Stopping at a contact, and the last sample checked within NEAR of one."""
        return self._stop and self._last <= self._tolerance + NEAR

    def advance_to(self, simulator, t_end: float) -> None:
        """Batched: ``simulator.AdvanceTo(t_end)`` a batch of samples at a time (one
        sample while :data:`NEAR` with ``on_collision: stop``), each batch then checked
        (:meth:`catch_up`)."""
        context = simulator.get_context()
        if not self._pairs:
            simulator.AdvanceTo(t_end)
            return
        while context.get_time() < t_end:
            taken = self._taken(context)
            # the next sample is `taken` (now or later); the batch ends `step` on
            step = 1 if self._near() else self.batch
            if taken * self._period > context.get_time():
                step -= 1
            simulator.AdvanceTo(min((taken + step) * self._period, t_end))
            self.catch_up(context)

    def episodes(self) -> list:
        """The contact episodes so far (those still open end at the last sample), in the
        order they started."""
        out = self._episodes + [_closed(e) for e in self._open.values()]
        return sorted(out, key=lambda e: (e["t_start"], e["obstacle"], e["body"]))
