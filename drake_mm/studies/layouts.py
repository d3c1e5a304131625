"""Random obstacle layouts beside a scenario's reference curve, seeded.

:func:`obstacle_layout` draws 1-4 (by default) cylinders or boxes of random size
standing beside the end-effector's ground track of a scenario and rejects every
layout that comes too close to the track, to the platform at its start pose or to
itself.  The sweep engine (:mod:`drake_mm.studies.sweep`) calls it once per run
with a seeded generator; it can be called on its own the same way::

    rng = np.random.default_rng(7)
    scenario.obstacles = obstacle_layout(scenario, ObstacleLayout(), rng)

Every default of :class:`ObstacleLayout` is ours (the paper has one obstacle).
"""

import dataclasses
import itertools
import math

import numpy as np

from drake_mm.common.geometry2d import overlap, place, rectangle
from drake_mm.schema import Obstacle

__all__ = [
    "TRACK_SPACING",
    "TRAJECTORY_STEP",
    "LayoutError",
    "ObstacleLayout",
    "ground_track",
    "obstacle_layout",
]

#: Spacing (m) at which the ground track is resampled for the clearance checks.
TRACK_SPACING = 0.02
#: Time step (s) at which a trajectory reference is sampled for the ground track.
TRAJECTORY_STEP = 0.1


class LayoutError(ValueError):
    """No layout satisfying the rule was found, or the layout parameters are invalid."""


@dataclasses.dataclass
class ObstacleLayout:
    """Parameters of the random obstacle layout (all values ours).

    Attributes
    ----------
    count : [min, max] number of obstacles (inclusive), each layout draws one.
    shapes : the shapes to draw from ("cylinder", "box"), equally likely.
    radius : [min, max] radius of a cylinder (m).
    box_size : [min, max] of each side of a box (m); a box is turned to the track.
    height : m, of every obstacle (0.25: below the arm, like the paper's obstacle).
    lateral_offset : [min, max] distance (m) of an obstacle's centre from the track,
        along the track's normal.
    edge_offset : [min, max] distance (m) of an obstacle's nearest edge from the track,
        along the track's normal; replaces ``lateral_offset`` when given.
    spacing : m, the least distance along the track between two obstacles.
    sides : "alternate" (left/right in turn along the track, the first side drawn),
        "random", "left" or "right" (of the direction of travel).
    along : [min, max] fraction of the track's length where obstacles stand.
    margin : m, the smallest clearance allowed between an obstacle and the
        end-effector's ground track, the platform's footprint at its start pose, and
        another obstacle.
    max_tries : layouts drawn before giving up (:class:`LayoutError`).
    room : True: two obstacles leave at least the platform's width (the smaller side of
        its collision box) plus ``2 margin`` between them, so that the platform can pass
        between them; False: only ``margin``.
    replace : True: the layout replaces the scenario's obstacles; False: it is added
        to them (the margins are then checked against them too).
    """

    count: list[int] = dataclasses.field(default_factory=lambda: [1, 4])
    shapes: list[str] = dataclasses.field(default_factory=lambda: ["cylinder", "box"])
    radius: list[float] = dataclasses.field(default_factory=lambda: [0.08, 0.2])
    box_size: list[float] = dataclasses.field(default_factory=lambda: [0.15, 0.4])
    height: float = 0.25
    lateral_offset: list[float] = dataclasses.field(default_factory=lambda: [0.45, 0.9])
    edge_offset: list[float] = dataclasses.field(default_factory=list)
    spacing: float = 0.0
    sides: str = "alternate"
    along: list[float] = dataclasses.field(default_factory=lambda: [0.1, 0.9])
    margin: float = 0.15
    max_tries: int = 1000
    replace: bool = True
    room: bool = True

    def validate(self, where: str = "obstacle_layout") -> None:
        """Raise :class:`LayoutError` naming the field of a bad value."""
        def interval(name, low_ok):
            val = getattr(self, name)
            if (len(val) != 2 or not all(np.isfinite(v) for v in val)
                    or not low_ok(val[0]) or val[1] < val[0]):
                raise LayoutError(f"{where}.{name} = {val}: need [min, max] with "
                                  "min <= max" + (", min > 0" if name != "along" else
                                                  " inside [0, 1]"))
        if len(self.count) != 2 or not 1 <= self.count[0] <= self.count[1]:
            raise LayoutError(f"{where}.count = {self.count}: need [min, max] with "
                              "1 <= min <= max")
        for name in ("radius", "box_size", "lateral_offset"):
            interval(name, lambda v: v > 0)
        if self.edge_offset:
            interval("edge_offset", lambda v: v > 0)
        if not (np.isfinite(self.spacing) and self.spacing >= 0):
            raise LayoutError(f"{where}.spacing = {self.spacing}: must be >= 0")
        interval("along", lambda v: v >= 0)
        if self.along[1] > 1:
            raise LayoutError(f"{where}.along = {self.along}: need [min, max] inside [0, 1]")
        bad = [s for s in self.shapes if s not in ("cylinder", "box")]
        if not self.shapes or bad:
            raise LayoutError(f"{where}.shapes = {self.shapes}: allowed 'cylinder', 'box'")
        if self.sides not in ("alternate", "random", "left", "right"):
            raise LayoutError(f"{where}.sides = {self.sides!r}: allowed 'alternate', "
                              "'random', 'left', 'right'")
        if not (np.isfinite(self.height) and self.height > 0):
            raise LayoutError(f"{where}.height = {self.height}: must be > 0")
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise LayoutError(f"{where}.margin = {self.margin}: must be >= 0")
        if self.max_tries < 1:
            raise LayoutError(f"{where}.max_tries = {self.max_tries}: must be >= 1")


def _resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline ``points`` (N, 2) with no two consecutive points farther apart
    than ``spacing``."""
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(np.linalg.norm(b - a) / spacing))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out)


def ground_track(scenario, kinematics=None) -> np.ndarray:
    """The end-effector's ground track of ``scenario``: (N, 2) points [x, y].

    From the end-effector at the start pose (``initial_q``) to the reference, then
    along the reference over the run: point stabilisation, the straight line to the
    target; trajectory tracking, h_d(t) for t in [0, duration] every
    :data:`TRAJECTORY_STEP`; path following, the path from its point closest to the
    start for ``v_P * duration`` metres (the most the reference can advance).
    Resampled every :data:`TRACK_SPACING` metres.
    """
    from drake_mm.control.laws.paths import closest_point_global
    from drake_mm.pipeline.curves import make_path, make_trajectory
    from drake_mm.pipeline.validation import kinematics_for

    kin = kinematics if kinematics is not None else kinematics_for(scenario.robot)
    h0 = np.asarray(kin.h(np.asarray(scenario.initial_q, dtype=float)), dtype=float)
    ref = scenario.reference
    if ref.problem == "path_following":
        path = make_path(ref)
        s0 = closest_point_global(path, h0)
        s = np.linspace(s0, path.s_max, 4001)
        pts = path.points(s)[:, :2]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        pts = pts[arc <= ref.v_P * scenario.duration + 1e-9]
    else:
        traj = make_trajectory(ref)
        times = np.append(np.arange(0.0, scenario.duration, TRAJECTORY_STEP),
                          scenario.duration)
        pts = np.array([traj.value(float(t))[:2] for t in times])
    track = np.vstack([h0[None, :2], pts])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(track, axis=0), axis=1) > 1e-12])
    return _resample(track[keep], TRACK_SPACING)


def _distance_to_shape(points: np.ndarray, shape) -> np.ndarray:
    """Distance (m) of each point (N, 2) to a shape (0 inside)."""
    if shape[0] == "circle":
        return np.maximum(np.linalg.norm(points - shape[1], axis=1) - shape[2], 0.0)
    poly = shape[1]
    d = np.full(len(points), np.inf)
    inside = np.ones(len(points), dtype=bool)
    for i in range(len(poly)):
        p0, p1 = poly[i], poly[(i + 1) % len(poly)]
        e = p1 - p0
        t = np.clip((points - p0) @ e / max(float(e @ e), 1e-300), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(points - (p0 + t[:, None] * e), axis=1))
        cross = e[0] * (points[:, 1] - p0[1]) - e[1] * (points[:, 0] - p0[0])
        inside &= cross >= 0  # counter-clockwise polygon: left of every edge
    return np.where(inside, 0.0, d)


def _footprint(obs: Obstacle, grow: float = 0.0):
    """The obstacle's footprint, grown by ``grow`` metres on every side."""
    if obs.shape == "cylinder":
        return ("circle", np.asarray(obs.position, dtype=float), obs.radius + grow)
    size = [obs.size[0] + 2 * grow, obs.size[1] + 2 * grow]
    return ("poly", rectangle(obs.position, size, obs.yaw))


def _draw(params: ObstacleLayout, track: np.ndarray, arc: np.ndarray, rng) -> list[Obstacle]:
    n = int(rng.integers(params.count[0], params.count[1] + 1))
    lo, hi = params.along[0] * arc[-1], params.along[1] * arc[-1]
    room = hi - lo - (n - 1) * params.spacing
    if room < 0:
        raise LayoutError(
            f"obstacle_layout: {n} obstacles (count {params.count}) {params.spacing:g} m "
            f"apart do not fit in along = {params.along} of the {arc[-1]:.2f} m ground "
            "track: lower count[1] or spacing, widen along, or make the run longer")
    # Uniform over the positions at least ``spacing`` apart: n sorted uniform draws in
    # the room left once the gaps are taken out, the gaps put back.
    fractions = (lo + np.sort(rng.uniform(0.0, room, n))
                 + params.spacing * np.arange(n)) / arc[-1]
    first = 1.0 if rng.random() < 0.5 else -1.0
    out = []
    for k, f in enumerate(fractions):
        i = int(np.clip(np.searchsorted(arc, f * arc[-1]), 1, len(track) - 1))
        tangent = track[i] - track[i - 1]
        heading = math.atan2(tangent[1], tangent[0])
        normal = np.array([-math.sin(heading), math.cos(heading)])  # left of travel
        side = {"alternate": first * (-1.0) ** k, "left": 1.0, "right": -1.0}.get(
            params.sides)
        if side is None:
            side = 1.0 if rng.random() < 0.5 else -1.0
        offset = rng.uniform(*(params.edge_offset or params.lateral_offset))
        shape = params.shapes[int(rng.integers(len(params.shapes)))]
        if shape == "cylinder":
            radius = float(rng.uniform(*params.radius))
            centre = track[i] + side * (offset + radius * bool(params.edge_offset)) * normal
            obs = Obstacle(shape="cylinder", position=[float(c) for c in centre],
                           radius=radius, height=params.height)
        else:
            size = [float(rng.uniform(*params.box_size)) for _ in range(2)]
            centre = track[i] + side * (offset + size[1] / 2 * bool(params.edge_offset)) * normal
            obs = Obstacle(shape="box", position=[float(c) for c in centre],
                           size=size, height=params.height, yaw=float(heading))
        out.append(obs)
    return out


def obstacle_layout(scenario, params: ObstacleLayout, rng, kinematics=None
                    ) -> list[Obstacle]:
    """A random obstacle layout beside the reference of ``scenario`` (the rule below).

    The rule
    --------
    1. The end-effector's ground track G of the scenario (:func:`ground_track`).
    2. A layout draws a number n uniformly in ``count``; n positions uniformly in the
       ``along`` fraction of G's length among those at least ``spacing`` apart (n
       sorted uniform draws in the length less the n - 1 gaps, the gaps put back; a
       :class:`LayoutError` when n of them do not fit); at each, a side (``sides``:
       alternating left/right, the first one drawn; random; or one side), a distance
       uniformly in ``lateral_offset`` along G's normal, a shape uniformly among
       ``shapes`` and its size uniformly in ``radius`` (cylinder) or, for each side,
       ``box_size`` (a box turned to G's direction there), height ``height``.
    3. The layout is rejected, and a whole new one drawn, if any obstacle comes
       closer than ``margin`` to G (G sampled every :data:`TRACK_SPACING` m) or to the
       platform's footprint at its start pose (the model's collision geometry at
       ``initial_q``), or closer than ``gap`` to another obstacle of the layout (or, with
       ``replace: false``, to one of the scenario's own obstacles): ``gap`` = the
       platform's width + ``2 margin`` with ``room`` (the platform can pass between any
       two), else ``margin``.
    4. After ``max_tries`` rejected layouts: :class:`LayoutError`.

    Parameters
    ----------
    scenario : the :class:`~drake_mm.schema.Scenario` (reference, initial_q, duration,
        robot model and, with ``replace: false``, its obstacles).
    params : :class:`ObstacleLayout`.
    rng : a ``numpy.random.Generator``: the same generator state gives the same layout.
    kinematics : the model's kinematics (default: built once per model URL).

    Returns
    -------
    list of :class:`~drake_mm.schema.Obstacle`: the new obstacles (with
    ``replace: false`` the scenario's own first, then the new ones).
    """
    from drake_mm.pipeline.validation import kinematics_for, platform_footprint

    params.validate()
    kin = kinematics if kinematics is not None else kinematics_for(scenario.robot)
    track = ground_track(scenario, kin)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(track, axis=0), axis=1))])
    if not arc[-1] > 0:
        raise LayoutError("obstacle_layout: the end-effector's ground track has zero "
                          "length (start on the target): nothing to place obstacles beside")
    shapes, _ = platform_footprint(kin)
    x, y, psi = (float(v) for v in scenario.initial_q[:3])
    platform = [place(s, x, y, psi) for s in shapes]
    existing = [] if params.replace else list(scenario.obstacles)
    m = params.margin
    box = kin.platform_box()
    gap = (min(box[0], box[1]) + 2 * m) if (params.room and box is not None) else m
    for _ in range(params.max_tries):
        layout = _draw(params, track, arc, rng)
        if layout is None:
            continue
        ok = True
        placed = list(existing)
        for obs in layout:
            grown = _footprint(obs, m)
            if (np.min(_distance_to_shape(track, _footprint(obs))) < m
                    or any(overlap(grown, p) for p in platform)
                    or any(overlap(_footprint(obs, gap / 2), _footprint(o, gap / 2))
                           for o in placed)):
                ok = False
                break
            placed.append(obs)
        if ok:
            return existing + layout
    raise LayoutError(
        f"obstacle_layout: no layout in {params.max_tries} tries keeps {m} m clear of "
        f"the end-effector's ground track, the platform at its start pose and the other "
        f"obstacles (count {params.count}, lateral_offset {params.lateral_offset}, "
        f"radius {params.radius}, box_size {params.box_size}): widen lateral_offset or "
        "lower the margin or the sizes")
