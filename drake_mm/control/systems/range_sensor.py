"""The range sensor on the platform, standing in for the paper's laser rangefinder.

Two models (``sensor.model``, ours: the paper does not describe its sensor):

``"scanner"`` (the default)
    A forward-looking planar laser scanner like the SICK LMS-200 of a Pioneer: rays in
    the horizontal plane of its mount (by default the centre of the platform's front face,
    at the collision box's mid height), spread over ``field_of_view_deg`` (180) at
    ``resolution_deg`` (0.5), each reading the distance to the first obstacle it meets
    (:mod:`drake_mm.control.laws.range_scan`).  The obstacles are the scene graph's
    obstacle geometry cut by the scan plane; one lower than the plane is not seen.  The
    reading is that of Fig. 5 from the closest point seen: d = its distance from the
    platform's footprint (its collision box seen from above), alpha = its bearing from
    the platform's reference point.
    Only what is in front is seen, so ``|alpha| <= pi/2`` and eqs. (10)-(11) keep their
    sign.
``"all_round"``
    The signed distance between the platform's collision geometry and each obstacle, all
    round (the scene graph's closest points), and the bearing of the obstacle's closest
    point: an ideal sensor that also sees obstacles behind, where eqs. (10)-(11) with
    ``|alpha| > pi/2`` change the sign of the "repulsion".

Both read the true pose of the platform (the sensor is on the robot), every ``period``.
"""

import copy
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, QueryObject, Role
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_mm.common.errors import check_finite
from drake_mm.common.timing import SAMPLE_OFFSET
from drake_mm.control.laws.range_scan import platform_reading, scan_angles, scan_ranges
from drake_mm.schema import RangeSensorParams
from drake_mm.common.checks import require

__all__ = ["incidence_angle", "obstacle_prisms", "default_scanner_mount", "scanner_mount",
           "platform_footprint_box", "RangeSensor"]


def incidence_angle(p_obstacle_world, x, y, psi) -> float:
    """Incidence angle alpha of an obstacle point seen from the platform.

    alpha is the angle from the platform's heading to the direction of the
    obstacle point, measured clockwise (positive when the obstacle is on the
    right).  With this sign eq. (11) turns the platform away from the obstacle
    (omega_obs > 0, a left turn, for an obstacle on the right), and an obstacle
    dead ahead (alpha = 0, sign(0) = 1) is passed keeping it on the right.
    """
    dx = p_obstacle_world[0] - x
    dy = p_obstacle_world[1] - y
    c, s = np.cos(psi), np.sin(psi)
    forward = c * dx + s * dy
    left = -s * dx + c * dy
    return float(-np.arctan2(left, forward))


def obstacle_prisms(inspector, obstacle_ids) -> list:
    """The obstacles as vertical prisms: ``[(kind, params, z_low, z_high)]``.

    ``kind`` "circle" with params (cx, cy, radius) for a Cylinder, "box" with
    (cx, cy, half_x, half_y, yaw) for a Box, from the scene graph's geometry (obstacles
    stand upright on the world body, see :mod:`drake_mm.robot.obstacles`).
    """
    prisms = []
    for gid in obstacle_ids:
        shape = inspector.GetShape(gid)
        X = inspector.GetPoseInFrame(gid)
        p = X.translation()
        yaw = float(X.rotation().ToRollPitchYaw().yaw_angle())
        if isinstance(shape, Cylinder):
            half_h = shape.length() / 2
            prisms.append(("circle", (p[0], p[1], shape.radius()), p[2] - half_h, p[2] + half_h))
        elif isinstance(shape, Box):
            half_h = shape.height() / 2
            prisms.append(("box", (p[0], p[1], shape.width() / 2, shape.depth() / 2, yaw),
                           p[2] - half_h, p[2] + half_h))
        else:
            raise TypeError(f"obstacle geometry {gid} is a {type(shape).__name__}; the "
                            "scanner sees cylinders and boxes")
    return prisms


def _platform_box(kinematics, needed_for: str):
    found = kinematics.platform_box_geometry()
    if found is None:
        raise ValueError(f"the platform has no box collision geometry: {needed_for}")
    shape, X_PG = found
    return shape, X_PG.translation()


def default_scanner_mount(kinematics) -> np.ndarray:
    """The scanner's default place (ours): the centre of the front face of the platform's
    box collision geometry, at the box's mid height, in the platform's frame (m)."""
    shape, p = _platform_box(kinematics, "give sensor.mount [x, y, z] (m, in the "
                                         "platform's frame)")
    return np.array([p[0] + shape.width() / 2, p[1], p[2]])


def platform_footprint_box(kinematics) -> tuple:
    """(cx, cy, half_x, half_y): the platform's box collision geometry seen from above,
    in the platform's frame (m)."""
    shape, p = _platform_box(kinematics, "the scanner needs its footprint")
    return (float(p[0]), float(p[1]), shape.width() / 2, shape.depth() / 2)


def scanner_mount(params: RangeSensorParams, kinematics) -> np.ndarray:
    """``params.mount`` if given, else :func:`default_scanner_mount`."""
    if len(params.mount):
        return np.asarray(params.mount, dtype=float)
    return default_scanner_mount(kinematics)


class RangeSensor(LeafSystem):
    """Distance and incidence angle of the closest obstacle (eqs. 10-11 inputs).

    Input ports
    -----------
    query : the scene graph's QueryObject (the platform's true pose, the obstacles).
    q : (3 + na,) robot configuration (used by the "all_round" model for alpha).

    Output ports
    ------------
    d : (1,) distance (m) to the closest obstacle seen, ``inf`` when none is: from the
        scanner ("scanner") or from the platform's collision geometry ("all_round").
    alpha : (1,) its incidence angle (rad, clockwise from the heading); 0 when none.
    scan : ("scanner" only) [d, alpha, t_scan, ranges...]: the whole state, the last
        scan's time (s; inf before the first) and its ranges along :attr:`angles`
        (m, inf: no return), for the safety layer's memory.

    Parameters
    ----------
    params : :class:`~drake_mm.schema.RangeSensorParams` (valid).
    platform_geometry_ids : the platform's collision GeometryIds ("all_round").
    obstacle_ids : the obstacles' GeometryIds.
    platform_frame_id : the platform body's FrameId in the scene graph ("scanner").
    prisms : :func:`obstacle_prisms` of ``obstacle_ids`` ("scanner").
    mount : (3,) the scanner's position in the platform's frame ("scanner").
    footprint : (cx, cy, half_x, half_y) of :func:`platform_footprint_box` ("scanner").
    appear_times : s, per obstacle; an obstacle is seen from its appear time on.
    nq : size of ``q``.
    """

    def __init__(self, params: RangeSensorParams, *, platform_geometry_ids=(),
                 obstacle_ids=(), platform_frame_id=None, prisms=None, mount=None,
                 footprint=None, appear_times=None, nq: int = 6):
        super().__init__()
        self._model = params.model
        self._platform = list(platform_geometry_ids)
        self._obstacles = list(obstacle_ids)
        self._appear = (np.zeros(len(self._obstacles)) if appear_times is None
                        else np.asarray(appear_times, dtype=float))
        self._range = float(params.max_range)
        if self._model == "scanner":
            require(platform_frame_id is not None and prisms is not None and mount is not None,
                    'platform_frame_id is not None and prisms is not None and mount is not None')
            require(footprint is not None and len(footprint) == 4,
                    'footprint is not None and len(footprint) == 4')
            self._footprint = tuple(float(v) for v in footprint)
            require(len(prisms) == len(self._obstacles), 'len(prisms) == len(self._obstacles)')
            self._frame = platform_frame_id
            self._prisms = list(prisms)
            self._version = None            # the scene graph's, at the last scan
            self._mount = np.asarray(mount, dtype=float)
            self._angles = scan_angles(math.radians(params.field_of_view_deg),
                                       math.radians(params.resolution_deg))
        self._query = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._q = self.DeclareVectorInputPort("q", nq)
        # State: d | alpha, then for the scanner its scan: time | ranges (one per ray).
        n_scan = 1 + len(self._angles) if self._model == "scanner" else 0
        self._state = self.DeclareDiscreteState(
            np.concatenate([[np.inf, 0.0], np.full(n_scan, np.inf)]))
        # Sampled just after the plant's step (drake_mm.common.timing).
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, SAMPLE_OFFSET, self._Update)
        self.DeclareInitializationDiscreteUpdateEvent(self._Update)  # first scan at t = 0
        deps = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("d", 1, self._CalcD, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("alpha", 1, self._CalcAlpha, prerequisites_of_calc=deps)
        if n_scan:
            # The last scan for the safety layer, served from the state (no Python).
            self.DeclareStateOutputPort("scan", self._state)

    @property
    def angles(self) -> np.ndarray:
        """The scanner's ray directions (rad, counter-clockwise from the heading)."""
        return self._angles

    def _current_prisms(self, query_object) -> list:
        """The obstacles' prisms as the scene graph holds them now: recomputed when its
        proximity geometry changed since the last scan (an obstacle moved during a run)."""
        inspector = query_object.inspector()
        version = inspector.geometry_version()
        if self._version is None or not version.IsSameAs(self._version, Role.kProximity):
            self._prisms = obstacle_prisms(inspector, self._obstacles)
            self._version = copy.copy(version)
        return self._prisms

    def scan(self, query_object, t):
        """The scanner's ranges (one per ray) at time ``t``, and the scan's origin (x, y)."""
        prisms = self._current_prisms(query_object)
        X_WP = query_object.GetPoseInWorld(self._frame)
        origin = X_WP.multiply(self._mount)   # (the same product as ``@``, unwrapped)
        R = X_WP.rotation().matrix()
        heading = math.atan2(R[1, 0], R[0, 0])
        circles, boxes = [], []
        for (kind, params, z_low, z_high), t_appear in zip(prisms, self._appear):
            if t < t_appear or not (z_low <= origin[2] <= z_high):
                continue  # not there yet, or not cut by the scan plane
            (circles if kind == "circle" else boxes).append(params)
        return scan_ranges(origin[:2], heading, self._angles, circles, boxes,
                           self._range), origin[:2]

    def measure(self, query_object, q, t):
        """(d, alpha) of the closest obstacle seen at time ``t``."""
        return self.reading(query_object, q, t)[:2]

    def reading(self, query_object, q, t):
        """``(d, alpha, ranges)`` at time ``t``: :meth:`measure`'s reading and, for the
        scanner, the scan's ranges along :attr:`angles` (None for "all_round")."""
        if self._model == "scanner":
            ranges = self.scan(query_object, t)[0]
            return platform_reading(ranges, self._angles, self._mount,
                                    self._footprint) + (ranges,)
        return self._all_round(query_object, q, t) + (None,)

    def _all_round(self, query_object, q, t):
        """(d, alpha) of the "all_round" model: the scene graph's closest points."""
        best_d, best_alpha = np.inf, 0.0
        for gid, t_appear in zip(self._obstacles, self._appear):
            if t < t_appear:
                continue
            for pid in self._platform:
                res = query_object.ComputeSignedDistancePairClosestPoints(pid, gid)
                d = res.distance
                if d < best_d and d <= self._range:
                    X_WB = query_object.GetPoseInWorld(res.id_B)
                    p_obs = X_WB @ res.p_BCb if res.id_B == gid else (
                        query_object.GetPoseInWorld(res.id_A) @ res.p_ACa)
                    best_d = max(d, 0.0)
                    best_alpha = incidence_angle(p_obs, q[0], q[1], q[2])
        return best_d, best_alpha

    def _Update(self, context, discrete_state):
        q = self._q.Eval(context)
        t = context.get_time()
        if not math.isfinite(q @ q):   # (NaN/inf when an entry is, or on an overflow)
            check_finite(self.get_name(), "q", q, t)
        d, alpha, ranges = self.reading(self._query.Eval(context), q, t)
        # The state: d | alpha, then for the scanner its scan: time | ranges.
        discrete_state.set_value(
            self._state,
            [d, alpha] if ranges is None else np.concatenate([[d, alpha, t], ranges]))

    def _CalcD(self, context, output: BasicVector):
        output.SetFromVector([context.get_discrete_state(self._state).get_value()[0]])

    def _CalcAlpha(self, context, output: BasicVector):
        output.SetFromVector([context.get_discrete_state(self._state).get_value()[1]])
