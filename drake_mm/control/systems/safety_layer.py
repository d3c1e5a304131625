"""The safety layer (ours): the command closest to eq. (8)'s v_c that cannot hit an obstacle.

A box of its own between the kinematic controller and the dynamic compensator of Fig. 4
(not the paper's; the paper's avoidance, eqs. 10-12 through the impedance filter, stays
as it is and acts first).  Every controller sample:

1. the obstacle points near the platform: by default the range sensor's returns kept
   for a while in the world frame by odometry (:class:`~drake_mm.control.laws.scan_memory.ScanMemory`,
   ``safety.source: scan``), or the scene graph's closest points between every robot
   collision geometry and every obstacle (``scene_graph``);
2. one velocity damper (S1) per point within the influence distance (the nearest per
   arc of the footprint's perimeter), the command's limits, and the W metric plus the
   task's slack (S2) (:mod:`drake_mm.control.laws.safety`);
3. the command v_s (one plant step after the controller's sample, :func:`sample_offset`):
   v_c itself when it satisfies them all (beyond d_i always: the layer
   is then inactive and the loop is the paper's), else the exact one-constraint
   projection where that is the QP's solution, else the QP solved by Clarabel (or OSQP)
   through ``MathematicalProgram``.

The block's outputs are ``v_s = v_c + correction`` and its rate ``v_s_dot`` (C++ Adders;
the corrections are this block's state, 0 when inactive), so an inactive layer passes
v_c and v_c_dot through unchanged; on a corrected channel the rate handed to the
compensator's feed-forward is 0 (v_s is held over the sample), not eq. (8)'s, which
would push the platform on where the layer holds it.

Inside d_s (the velocity loop's lag lets the platform a few mm in) the dampers ask it to
move away; where it cannot (a wall along its flank: a unicycle does not move sideways)
the distances are held instead (``d_dot >= 0``).  When the layer holds the task back with the platform at rest for ``safety.recovery_after``
seconds (a first-order damper cannot see that turning away *later* helps: a corner
approaching an obstacle ahead may not turn without closing in), it runs a *recovery*
(ours, like a mobile robot's navigation stack): for ``recovery_time`` seconds the target
is backing up and turning away from the side of the nearest point, under the same
dampers, then eq. (8) again; at most ``max_recoveries`` times.  When no command
satisfies even that (an obstacle point on the footprint, or the solver fails), or when
after them the layer has held the task back with the platform at rest for
``safety.blocked_after`` seconds (a deadlock before a gap it cannot pass), the robot is
*blocked*: the command is 0 from then on, and ``safety.stop_time`` later the run ends
with :class:`Blocked` (``summary.json``'s ``blocked``: time, point, distance, reason).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder

from drake_mm.common.errors import check_finite
from drake_mm.common.timing import SAMPLE_OFFSET
from drake_mm.control.laws.lookahead import arm_compensation, choose_arc
from drake_mm.control.laws.safety import (
    bounds_of,
    closed_form_command,
    damper_bound,
    feasible,
    perimeter_bins,
    platform_damper_rows,
    reduce_rows,
    task_metric,
)
from drake_mm.control.laws.scan_memory import (
    ScanMemory,
    body_to_world,
    scan_points_body,
    world_to_body,
)
from drake_mm.schema import SafetyParams
from drake_mm.common.checks import require

__all__ = ["Blocked", "RECOVERY_BLEND", "SafetyQP", "SafetyFilter", "make_safety_layer", "obstacle_outlines",
           "sample_offset", "STATUS"]

#: s over which a recovery's target is handed back to eq. (8) (ours).
RECOVERY_BLEND = 0.5
#: m; once the look-ahead steers, eq. (8)'s arc is free again only with this much more
#: clearance than it needs (ours): no flip-flop between the two at the bound.
LOOKAHEAD_RELEASE = 0.02

#: The entries of the ``status`` output, in order.
STATUS = ("active", "clearance", "corrected", "qp_solves", "blocked", "recoveries")


class Blocked(RuntimeError):
    """No command satisfies the safety constraints (or the robot is held at rest by
    them): the robot was stopped.  ``report`` is summary.json's ``blocked``."""

    def __init__(self, message: str, report: dict):
        super().__init__(message)
        self.report = report


class SafetyQP:
    """(S2) as a MathematicalProgram built once and updated at every solve.

    ``max_rows`` damper rows (unused rows are ``-inf <= 0 v``), the limits as bounds.
    """

    def __init__(self, nv: int, max_rows: int, limits, solver: str = "clarabel"):
        self.nv, self.max_rows = nv, max_rows
        self.prog = MathematicalProgram()
        self.v = self.prog.NewContinuousVariables(nv, "v")
        self.cost = self.prog.AddQuadraticCost(np.eye(nv), np.zeros(nv), self.v,
                                               is_convex=True)
        self.rows = self.prog.AddLinearConstraint(
            np.zeros((max_rows, nv)), np.full(max_rows, -np.inf), np.full(max_rows, np.inf),
            self.v)
        limits = np.asarray(limits, dtype=float)
        self.box = self.prog.AddBoundingBoxConstraint(-limits, limits, self.v)
        self.limits = limits
        self.solver = ClarabelSolver() if solver == "clarabel" else OsqpSolver()
        self.solver_name = solver

    def solve(self, v_c, A, b, M, bounds=None):
        """``(v, status)``: the solution of (S2) and "solved"; ``(None, reason)`` when
        the problem is infeasible or the solver fails (a solution it returns that
        violates a constraint by more than 1e-6 counts as a failure).  ``bounds``:
        ``(lower, upper)`` of v, default the limits."""
        bounds = (-self.limits, self.limits) if bounds is None else bounds
        self.box.evaluator().set_bounds(bounds[0], bounds[1])
        m = len(b)
        require(m <= self.max_rows, (m, self.max_rows))
        A_full = np.zeros((self.max_rows, self.nv))
        lb = np.full(self.max_rows, -np.inf)
        A_full[:m], lb[:m] = A, b
        self.rows.evaluator().UpdateCoefficients(A_full, lb, np.full(self.max_rows, np.inf))
        self.cost.evaluator().UpdateCoefficients(2.0 * M, -2.0 * M @ v_c)
        result = self.solver.Solve(self.prog)
        if not result.is_success():
            return None, f"{self.solver_name}: {result.get_solution_result().name}"
        v = result.GetSolution(self.v)
        if not feasible(v, A, b, tuple(bounds), tol=1e-6):
            return None, f"{self.solver_name}: its solution violates a constraint"
        return v, "solved"


class SafetyFilter(LeafSystem):
    """The sampled part of the safety layer: the correction ``v_s - v_c`` as state.

    Input ports
    -----------
    v_c : (nv,) the kinematic controller's command (eq. 8).
    v_c_dot : (nv,) its rate (the compensator's feed-forward).
    q : (3 + na,) odometry and encoders (the pose the points are registered with).
    scan : the range sensor's ``scan`` port ("scan" source).
    query : the scene graph's QueryObject ("scene_graph" source).

    Output ports
    ------------
    correction : (nv,) v_s - v_c, held between samples (served from the state).
    rate_correction : (nv,) v_s_dot - v_c_dot: -v_c_dot on the corrected channels (the
        command v_s is held over the sample, its rate 0), else 0.
    status : (6,) :data:`STATUS`: [active constraints, clearance (m: the smallest
        distance of an obstacle point to the robot; inf: none within the memory),
        corrected samples so far, QP solves so far, blocked (0/1), recoveries so far].

    Parameters
    ----------
    params : :class:`~drake_mm.schema.SafetyParams` (valid).
    kinematics : the robot's kinematics (J for the task's slack, point Jacobians).
    W : (nv,) the controller's weights of eq. (7).
    limits : (nv,) the command's limits.
    period : s, the controller's sampling period.
    offset : s, the samples' offset: after the controller's (its v_c is read), at an
        event time the loop has anyway (:func:`sample_offset`).
    footprint : (cx, cy, half_x, half_y) of the platform in its frame ("scan").
    angles, mount : the scanner's rays and mount ("scan").
    robot_geometries : [(GeometryId, body name, X_BG)] of the robot's collision
        geometries ("scene_graph"; the platform's are guarded by ``outlines``).
    obstacle_ids : the obstacles' GeometryIds ("scene_graph").
    appear_times : per obstacle, s ("scene_graph").
    outlines : per obstacle, (n, 2) world points along its outline where it meets the
        platform's height ("scene_graph"; :func:`obstacle_outlines`).
    reference_ahead : None, or ``f(t, tau, h) -> (2,)`` (ours): the reference's h_d
        (its ground point, world) ``tau`` s after ``t``, the end effector at ``h``; with
        ``safety.lookahead_reference`` the look-ahead scores its arcs against it.
    """

    def __init__(self, params: SafetyParams, kinematics, W, limits, period: float, *,
                 offset: float = 2.0 * SAMPLE_OFFSET, footprint=None, angles=None,
                 mount=None, robot_geometries=(), obstacle_ids=(), appear_times=None,
                 outlines=None, reference_ahead=None):
        super().__init__()
        self._p = params
        self._ahead = reference_ahead if params.lookahead_reference else None
        self._kin = kinematics
        na = kinematics.na
        self._nv = nv = 2 + na
        self._W = np.asarray(W, dtype=float)
        self._limits = np.asarray(limits, dtype=float)
        self._source = params.source
        self._v_c = self.DeclareVectorInputPort("v_c", nv)
        self._v_c_dot = self.DeclareVectorInputPort("v_c_dot", nv)
        self._q = self.DeclareVectorInputPort("q", 3 + na)
        require(footprint is not None, 'footprint is not None')
        self._footprint = tuple(float(x) for x in footprint)
        # The footprint's farthest corner from the reference point (m): omega times it
        # is the fastest a footprint point moves by the turn.
        cx, cy, hx, hy = self._footprint
        self._corner = math.hypot(abs(cx) + hx, abs(cy) + hy)
        if self._source == "scan":
            require(angles is not None and mount is not None,
                    'angles is not None and mount is not None')
            self._angles = np.asarray(angles, dtype=float)
            self._mount = np.asarray(mount, dtype=float)
            # Points near the platform are kept however old (the reference point's
            # distance: the footprint's corner radius plus the influence distance).
            self._memory = ScanMemory(params.cell, params.memory, params.memory_radius,
                                      near=self._corner + params.influence_distance)
            self._scan = self.DeclareVectorInputPort("scan", 3 + len(self._angles))
            max_rows = params.bins
        else:
            # The platform against the obstacles' outlines (exact, all round); every other
            # collision geometry of the robot by the scene graph's closest points.
            require(outlines is not None and len(outlines) == len(obstacle_ids),
                    'outlines is not None and len(outlines) == len(obstacle_ids)')
            self._outlines = [np.asarray(o, dtype=float).reshape(-1, 2) for o in outlines]
            self._robot_geometries = [g for g in robot_geometries
                                      if g[1] != kinematics.indices.platform_body.name()]
            self._obstacles = list(obstacle_ids)
            self._appear = (np.zeros(len(self._obstacles)) if appear_times is None
                            else np.asarray(appear_times, dtype=float))
            self._query = self.DeclareAbstractInputPort(
                "query", AbstractValue.Make(QueryObject()))
            max_rows = params.bins + max(1, len(self._robot_geometries)
                                         * len(self._obstacles))
        self._qp = SafetyQP(nv, max_rows, self._limits, params.solver)
        #: The arm's change of the last command by ``safety.arm_takes_up`` (0: none).
        self._taken_up = np.zeros(nv)
        self._zeros = np.zeros(nv)      # (copied into the state, never written)
        self._no_rows = (np.zeros((0, nv)), np.zeros(0), np.zeros(0), np.zeros((0, 2)))
        # State groups: the corrections (served to the Adders with no Python), and the
        # internal state below.
        self._correction = self.DeclareDiscreteState(np.zeros(nv))
        self._rate_correction = self.DeclareDiscreteState(np.zeros(nv))
        # status (6) | last scan time | start of a hold | time blocked | end of a
        # recovery | its turn direction | the last v_s (nv) | the platform's pose (x, y,
        # psi) where the hold began | the look-ahead's next evaluation time, whether it
        # steered, its (u, omega) | the start of the task held back (any motion)
        self._x0 = np.concatenate([[0.0, np.inf, 0.0, 0.0, 0.0, 0.0, -np.inf, np.nan,
                                    np.nan, -np.inf, 0.0], np.zeros(nv), np.zeros(3),
                                   [-np.inf, 0.0, 0.0, 0.0], [np.nan]])
        self._v_s = slice(11, 11 + nv)
        self._anchor = slice(11 + nv, 14 + nv)
        self._steer = slice(14 + nv, 18 + nv)
        self._stall = slice(18 + nv, 19 + nv)
        #: The obstacle points of the last sample (all the memory holds, or the
        #: outlines): in the world, their distances from the platform's origin (None:
        #: not computed), the pose; in the platform's frame once asked for
        #: (:meth:`points_B`, for the look-ahead).
        self._set_points(np.zeros((0, 2)), None, np.zeros(3))
        # The largest change of v_s in one sample while the layer acts (inf: free).
        self._dv = period * np.concatenate([[params.acceleration[0], params.acceleration[1]],
                                            np.full(na, np.inf)])
        self._internal = self.DeclareDiscreteState(self._x0)
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._Update)
        self.DeclareInitializationDiscreteUpdateEvent(self._Initialize)
        self.DeclareStateOutputPort("correction", self._correction)
        self.DeclareStateOutputPort("rate_correction", self._rate_correction)
        self.DeclareVectorOutputPort(
            "status", len(STATUS), self._CalcStatus,
            prerequisites_of_calc={self.discrete_state_ticket(self._internal)})
        #: summary.json's ``blocked`` once the robot was blocked (kept by the object,
        #: like the collision monitor's episodes; cleared at initialization).
        self.blocked = None
        #: Samples corrected by the one-constraint projection, and by the QP.
        self.counts = {"closed_form": 0, "qp": 0}
        #: Samples whose target the look-ahead steered.
        self.steered = 0
        self.recoveries = 0

    def forget_scans(self) -> None:
        """Empty the scan memory ("scan" source): the obstacles it remembers are known
        to be gone (a live run's obstacles cleared, the robot put back)."""
        if self._source == "scan":
            self._memory.clear()

    def _CalcStatus(self, context, output):
        output.SetFromVector(
            context.get_discrete_state(self._internal).get_value()[:len(STATUS)])

    # -- the constraints ---------------------------------------------------------------
    def scan_points(self, context, q, t, last_scan: float):
        """The remembered scan returns in the platform's frame (n, 2), after merging the
        newest scan (if newer than ``last_scan``); and that scan's time."""
        x, y, psi = float(q[0]), float(q[1]), float(q[2])
        scan = self._scan.Eval(context)
        t_scan = float(scan[2])
        if math.isfinite(t_scan) and t_scan > last_scan and math.isfinite(scan[0]):
            # (d = inf: the scan saw nothing, there are no returns to add)
            self._memory.add(body_to_world(
                scan_points_body(scan[3:], self._angles, self._mount), x, y, psi), t_scan)
        if not len(self._memory.seen):
            self._set_points(self._no_rows[3], None, q)
            return self._no_rows[3], t_scan
        far = self._memory.forget(t, x, y)
        self._set_points(self._memory.points, far, q)
        if not len(far) or float(np.min(far)) > self._corner + self._p.influence_distance:
            # Every point is beyond d_i of the footprint (the footprint lies within
            # ``corner`` of the platform's origin): no damper rows.
            return self._no_rows[3], t_scan
        return self.points_B(), t_scan

    def _set_points(self, points_W, far, q) -> None:
        """Keep the obstacle points of this sample (world frame) for :meth:`points_B`:
        ``far`` their distances from the platform's origin (None: not known)."""
        self._points_W, self._far, self._pose = points_W, far, (q[0], q[1], q[2])
        self._points_B = None

    def points_B(self, reach: float = math.inf) -> np.ndarray:
        """This sample's obstacle points in the platform's frame, (n, 2): all of them, or
        a subset holding every one within ``reach`` of the platform's origin."""
        if self._points_B is not None:
            return self._points_B
        pts, far = self._points_W, self._far
        if math.isfinite(reach) and far is not None:
            # (a margin over ``reach``: the caller's own test on the platform-frame
            # points decides)
            return world_to_body(pts[far <= reach + 1e-6], *self._pose)
        self._points_B = world_to_body(pts, *self._pose)
        return self._points_B

    def platform_rows(self, points_B):
        """``(A, b, d, kept)``: the damper rows (S3) of the obstacle points ``points_B``
        (platform frame) within the influence distance, the nearest per arc of the
        footprint's perimeter, and the indices of those points in ``points_B``."""
        p = self._p
        A, b, d, closest, index = platform_damper_rows(
            points_B, self._footprint, self._nv, p.influence_distance, p.safety_distance,
            p.approach_speed)
        keep = reduce_rows(perimeter_bins(closest, self._footprint, p.bins), d)
        return A[keep], b[keep], d[keep], index[keep]

    def constraints(self, context, q, t, last_scan: float):
        """``(A, b, d, points_W, t_scan)``: the damper rows (S1) ``A v >= b`` of the
        obstacle points within the influence distance, their distances, those points
        in the world (for reports) and the newest scan's time (None: no scan)."""
        p = self._p
        if self._source == "scan":
            points_B, t_scan = self.scan_points(context, q, t, last_scan)
            if not len(points_B):
                return self._no_rows + (t_scan,)
            A, b, d, kept = self.platform_rows(points_B)
            return A, b, d, body_to_world(points_B[kept], q[0], q[1], q[2]), t_scan
        there = [o for o, t_appear in zip(self._outlines, self._appear) if t >= t_appear]
        outline_W = np.vstack(there) if there else self._no_rows[3]
        self._set_points(outline_W, None, q)
        A0, _, d0, kept = self.platform_rows(self.points_B())
        query = self._query.Eval(context)
        rows, dists, points = list(A0), list(d0), list(outline_W[kept])
        for gid, t_appear in zip(self._obstacles, self._appear):
            if t < t_appear:
                continue
            for rid, body, X_BG in self._robot_geometries:
                res = query.ComputeSignedDistancePairClosestPoints(rid, gid)
                if res.distance >= p.influence_distance:
                    continue
                # The witness points in their geometries' frames: robot's, obstacle's.
                p_RG, p_OG = ((res.p_ACa, res.p_BCb) if res.id_A == rid
                              else (res.p_BCb, res.p_ACa))
                p_R = query.GetPoseInWorld(rid) @ p_RG
                p_O = query.GetPoseInWorld(gid) @ p_OG
                d = max(float(res.distance), 0.0)
                n = (p_R - p_O) / d if d > 0 else np.zeros(3)
                rows.append(n @ self._kin.point_jacobian(q, body, X_BG @ p_RG))
                dists.append(d)
                points.append(p_O[:2])
        d = np.asarray(dists, dtype=float)
        A = np.reshape(rows, (-1, self._nv))
        b = damper_bound(d, p.influence_distance, p.safety_distance, p.approach_speed)
        return A, b, d, np.reshape(points, (-1, 2)), None

    # -- one sample ---------------------------------------------------------------------
    def command(self, v_c, q, A, b, d, previous=None):
        """``(v_s, how)``: the command of (S2) for ``v_c`` at ``q`` under the rows
        ``A v >= b`` of points at distances ``d``; ``v_s`` None when no command satisfies
        them (``how`` says why).  ``how``: "inactive" (v_c satisfies them),
        "closed_form", "solved" (the QP), "held" (inside d_s with no way to move away:
        the distances held, ``b`` capped at 0).

        ``previous``: the last v_s when the layer acted then: v_s then stays within
        ``safety.acceleration`` of it (no jump the velocity loops could not follow),
        unless the constraints need more (safety first)."""
        if self._taken_up.any():
            self._taken_up = np.zeros(self._nv)
        if not len(d) and previous is None:
            return v_c, "inactive"
        lower, upper = bounds_of(self._limits)
        if len(d):
            # Near obstacles the platform's speed is bounded by the distance (ours): a
            # closest point turning round a corner changes a damper's normal at once,
            # and from a high speed no command could follow it.
            p = self._p
            s = p.near_speed + (self._limits[0] - p.near_speed) * max(
                0.0, min(1.0, (float(np.min(d)) - p.safety_distance)
                         / (p.influence_distance - p.safety_distance)))
            near = np.concatenate([[s, s / self._corner], np.full(len(upper) - 2, np.inf)])
            lower, upper = np.maximum(lower, -near), np.minimum(upper, near)
        limits = (lower, upper)
        bounds = None
        if previous is not None:
            bounds = (np.maximum(lower, np.minimum(previous - self._dv, upper)),
                      np.minimum(upper, np.maximum(previous + self._dv, lower)))
        if feasible(v_c, A, b, limits if bounds is None else bounds):
            return v_c, "inactive"
        if len(d) and np.min(d) <= 0.0:
            return None, "an obstacle point touches the robot"
        M = task_metric(self._W, self._kin.h_and_J(q)[1], self._p.task_weight)
        # Inside d_s (the velocity loop's lag) the dampers ask to move away, which a
        # non-holonomic platform cannot do from a wall along its flank: then the distances
        # are held instead (d_dot >= 0, which v = 0 satisfies).  In order: the dampers,
        # the held distances, each within the acceleration bounds first (a jump of the
        # command is what the first-order dampers predict worst), then without them.
        held = np.minimum(b, 0.0)
        tries = [(b, bounds, ""), (held, bounds, "held")] if np.any(b > 0.0) else [
            (b, bounds, "")]
        if bounds is not None:
            tries += [(rows_b, limits, name) for rows_b, _, name in tries]
        else:
            tries = [(rows_b, limits, name) for rows_b, _, name in tries]
        for rows_b, box, name in tries:
            v, how = self._solve(v_c, A, rows_b, M, box)
            if v is not None:
                return self._arm_takes_up(v, v_c, q, A, rows_b, box), name or how
        return v, how

    def _arm_takes_up(self, v, v_c, q, A, b, box):
        """(ours, ``safety.arm_takes_up``) ``v`` with the arm's command changed by
        ``- J_a^+ J_p (v_p - v_c,p)`` (as far as its limits allow): the end effector
        keeps the velocity the platform's correction takes from it.  Kept only where
        it satisfies every row and bound as ``v`` does (the platform's rows have no
        arm part; the scene graph's rows of the arm's links may), else ``v``.  The
        change is kept in ``_taken_up`` (the held-back rules leave it out)."""
        dv_p = v[:2] - v_c[:2]
        if not self._p.arm_takes_up or not np.any(dv_p):
            return v
        lower, upper = bounds_of(self._limits if box is None else box)
        arm_v, arm_lim = v[2:], np.minimum(-lower[2:], upper[2:])
        out = v.copy()
        out[2:] = arm_v + arm_compensation(self._kin.h_and_J(q)[1], dv_p, arm_v, arm_lim)
        if not feasible(out, A, b, self._limits if box is None else box):
            return v
        self._taken_up = out - v
        return out

    def _solve(self, v_c, A, b, M, bounds=None):
        """(S2): the exact one-constraint projection where it is the solution, else the
        QP; ``(None, reason)`` when infeasible or the solver failed.  ``bounds``:
        ``(lower, upper)`` of v, default the limits."""
        limits = self._limits if bounds is None else bounds
        v = closed_form_command(v_c, A, b, M, limits)
        if v is not None:
            self.counts["closed_form"] += 1
            return v, "closed_form"
        self.counts["qp"] += 1
        return self._qp.solve(v_c, A, b, M, bounds)

    def _Initialize(self, context, discrete_state):
        self.blocked = None
        self.counts = {"closed_form": 0, "qp": 0}
        self.steered = 0
        self.recoveries = 0
        self._set_points(self._no_rows[3], None, np.zeros(3))
        if self._source == "scan":
            self._memory.clear()
        self._sample(context, discrete_state, self._x0.copy())

    def _Update(self, context, discrete_state):
        self._sample(context, discrete_state,
                     context.get_discrete_state(self._internal).get_value().copy())

    def _sample(self, context, discrete_state, x):
        """One sample from the internal state ``x`` (status | last scan | hold | blocked)."""
        t = context.get_time()
        v_c = self._v_c.Eval(context)
        q = self._q.Eval(context)
        for name, value in (("v_c", v_c), ("q", q)):
            if not math.isfinite(value @ value):
                check_finite(self.get_name(), name, value, t)
        p = self._p
        if x[4]:                                        # blocked: at rest, then the end
            discrete_state.get_mutable_vector(self._correction).SetFromVector(-v_c)
            discrete_state.get_mutable_vector(self._rate_correction).SetFromVector(
                -self._v_c_dot.Eval(context))
            if t - x[8] >= p.stop_time - 1e-12:
                raise Blocked(self._message(), self.blocked)
            return
        A, b, d, points_W, t_scan = self.constraints(context, q, t, x[6])
        if t_scan is not None and math.isfinite(t_scan):
            x[6] = t_scan
        recovering = t < x[9] + RECOVERY_BLEND
        target = v_c
        if recovering:                  # back up and turn away, under the same dampers
            # (handed back to eq. 8 over RECOVERY_BLEND s: no step the compensator
            # would turn into a v_ref beyond the firmware limits)
            w = min(1.0, (x[9] + RECOVERY_BLEND - t) / RECOVERY_BLEND)
            target = v_c.copy()
            target[:2] = (1.0 - w) * v_c[:2] + w * np.array(
                [-p.recovery_speed, x[10] * p.recovery_turn])
        steered = False
        if p.lookahead and not recovering:
            target, steered = self.look_ahead(v_c, q, t, x[self._steer])
        acted = bool(context.get_discrete_state(self._correction).get_value().any())
        v_s, how = self.command(target, q, A, b, d,
                                previous=x[self._v_s] if acted else None)
        if recovering and v_s is not None:
            how = "recovery"
        elif steered and v_s is not None:
            self.steered += 1
            how = "steered" if how == "inactive" else how
        x[0] = 0.0 if not len(b) else float(
            np.count_nonzero(A @ (v_c if v_s is None else v_s) <= b + 1e-9))
        x[1] = float(np.min(d)) if len(d) else math.inf
        if v_s is None:
            self._block(x, t, q, d, points_W, f"no command satisfies the safety "
                        f"constraints ({how})")
        else:
            x[2] += how != "inactive"
            x[3] = self.counts["qp"]
            # The end-effector velocity the layer takes from the task (0 where it
            # passes v_c: no Jacobian then), before the arm takes any of it up
            # (safety.arm_takes_up): an arm reaching out cannot keep it for long, and
            # the stall and deadlock rules must still see the platform held back.
            # (v_s - 0 is v_s itself, bit for bit: no arithmetic when nothing was taken up)
            held_v = v_s - self._taken_up if self._taken_up.any() else v_s
            loss = 0.0 if held_v is v_c or np.array_equal(held_v, v_c) else float(
                np.linalg.norm(self._kin.h_and_J(q)[1] @ (v_c - held_v)))
            held_for = 0.0 if recovering else self._held(x, loss, q, t)
            if x[5] < p.max_recoveries and held_for >= p.recovery_after - 1e-12:
                # A recovery (ours): turn away from the side of the nearest point.
                x[5] += 1
                self.recoveries = int(x[5])
                x[7], x[9] = np.nan, t + p.recovery_time
                k = int(np.argmin(d))
                x[10] = 1.0 if world_to_body(points_W[k], q[0], q[1], q[2])[0, 1] < 0 else -1.0
            elif held_for >= p.blocked_after - 1e-12:
                self._block(x, t, q, d, points_W, (
                    f"held at rest by the safety constraints for {p.blocked_after:g} s "
                    f"after {int(x[5])} recoveries (no way past the obstacle with the "
                    "safety distance)"))
            elif self._stalled(x, loss, t) >= p.stall_time - 1e-12:
                self._block(x, t, q, d, points_W, (
                    f"the safety layer has held the task back for {p.stall_time:g} s "
                    "without a break (the platform kept moving, but found no way on "
                    "past the obstacles with the safety distance)"))
        correction = -v_c if x[4] else v_s - v_c
        x[self._v_s] = v_c + correction
        discrete_state.set_value(self._correction, correction)
        # A corrected channel is held over the sample: its rate is 0, not eq. (8)'s.
        discrete_state.set_value(
            self._rate_correction,
            np.where(correction != 0.0, -self._v_c_dot.Eval(context), 0.0)
            if correction.any() else self._zeros)
        discrete_state.set_value(self._internal, x)

    def look_ahead(self, v_c, q, t, steer):
        """``(target, steered)``: v_c, or where eq. (8)'s arc would bring the footprint
        too near a point (:func:`~drake_mm.control.laws.lookahead.choose_arc`), the
        steered platform command with the arm's correction keeping the end effector's
        velocity (:func:`~drake_mm.control.laws.lookahead.arm_compensation`).

        The arcs are evaluated every ``safety.lookahead_period`` s; in between the last
        choice holds.  ``steer`` (the state's slot, updated in place): next evaluation
        time, steered (0/1), the chosen (u, omega)."""
        p = self._p
        if t >= steer[0] - 1e-12:
            was_steered = bool(steer[1])
            steer[0] = t + p.lookahead_period
            steer[1:] = (0.0, 0.0, 0.0)
            u_c = float(v_c[0])
            horizon = max(p.lookahead_time, p.lookahead_distance / max(abs(u_c), 1e-3))
            reach = self._corner + p.lookahead_clearance + abs(u_c) * horizon
            pts = self.points_B(reach) if len(self._points_W) else self._no_rows[3]
            if len(pts):
                pts = pts[np.einsum("ij,ij->i", pts, pts) <= reach * reach]
            if len(pts):
                reference = None
                if self._ahead is not None:
                    # (ours) the end effector now and the reference at the horizon's
                    # end, in the platform's frame
                    h = self._kin.h_and_J(q)[0]
                    target = self._ahead(t, horizon, h)
                    if target is not None:
                        reference = (world_to_body(h[:2], q[0], q[1], q[2])[0],
                                     world_to_body(np.asarray(target, dtype=float)[:2],
                                                   q[0], q[1], q[2])[0])
                u, w, how = choose_arc(
                    pts, self._footprint, u_c, float(v_c[1]), horizon=horizon,
                    clearance=p.lookahead_clearance, slack=p.lookahead_slack,
                    u_max=float(self._limits[0]),
                    omega_max=min(float(self._limits[1]), p.lookahead_turn),
                    release=LOOKAHEAD_RELEASE if was_steered else 0.0,
                    reference=reference, held_weight=p.lookahead_held_weight)
                if how == "steered":
                    steer[1:] = (1.0, u, w)
        if not steer[1]:
            return v_c, False
        target = v_c.copy()
        target[:2] = steer[2:]
        target[2:] = v_c[2:] + arm_compensation(self._kin.h_and_J(q)[1],
                                                steer[2:] - v_c[:2], v_c[2:],
                                                self._limits[2:])
        return target, True

    def _stalled(self, x, loss: float, t) -> float:
        """How long (s) the layer has held the task back (end-effector velocity lost >
        ``blocked_task_loss``) without a break, however the platform moves (a way along
        a wall that never leads on); 0 when it does not now.  The start in its slot."""
        if loss <= self._p.blocked_task_loss:
            x[self._stall] = np.nan
            return 0.0
        if math.isnan(x[self._stall][0]):
            x[self._stall] = t
        return t - float(x[self._stall][0])

    def _held(self, x, loss: float, q, t) -> float:
        """How long (s) the layer has held the task back (end-effector velocity lost >
        ``blocked_task_loss``) with the platform at rest: its mean speed since the hold
        began (its reference point's displacement; turning on the spot is at rest)
        below ``blocked_speed``, judged over at least ``recovery_after`` s, so a
        command chattering round 0 is still at rest.  0 when it does not now.  Keeps
        the start of the hold in ``x[7]`` and the pose there in the anchor slot."""
        p = self._p
        if loss <= p.blocked_task_loss:
            x[7] = np.nan
            return 0.0
        a = x[self._anchor]
        moved = math.hypot(q[0] - a[0], q[1] - a[1])
        if math.isnan(x[7]) or moved > p.blocked_speed * max(t - x[7], p.recovery_after):
            x[7] = t
            x[self._anchor] = q[:3]
            return 0.0
        return t - x[7]

    def _block(self, x, t, q, d, points_W, reason: str) -> None:
        x[4], x[8] = 1.0, t
        k = int(np.argmin(d)) if len(d) else None
        self.blocked = {
            "t": float(t), "reason": reason,
            "clearance_m": None if k is None else float(d[k]),
            "point": None if k is None else [float(v) for v in points_W[k]],
            "platform_pose": [float(v) for v in q[:3]],
            "stop_time_s": float(self._p.stop_time)}

    def _message(self) -> str:
        b = self.blocked
        where = "" if b["point"] is None else (
            f" by the obstacle point ({b['point'][0]:.3f}, {b['point'][1]:.3f}) m at "
            f"{b['clearance_m']:.3f} m")
        return (f"{self.get_name()}: blocked at t = {b['t']:.3f} s{where}: {b['reason']}; "
                "the robot was stopped")


def obstacle_outlines(prisms, spacing: float, z_range) -> list:
    """Per obstacle prism (:func:`~drake_mm.control.systems.range_sensor.obstacle_prisms`),
    (n, 2) world points every ``spacing`` m along its outline, or none when the prism
    does not reach the height range ``z_range`` (z_low, z_high) of the platform."""
    out = []
    for kind, params, z_low, z_high in prisms:
        if z_high < z_range[0] or z_low > z_range[1]:
            out.append(np.zeros((0, 2)))
            continue
        if kind == "circle":
            cx, cy, r = params
            n = max(8, int(math.ceil(2 * math.pi * r / spacing)))
            a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
            out.append(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
            continue
        cx, cy, hx, hy, yaw = params
        corners = np.array([(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy), (hx, hy)])
        pts = []
        for p0, p1 in zip(corners[:-1], corners[1:]):
            n = max(1, int(math.ceil(np.linalg.norm(p1 - p0) / spacing)))
            pts.append(p0 + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (p1 - p0))
        local = np.vstack(pts)
        c, s = math.cos(yaw), math.sin(yaw)
        out.append(np.column_stack([cx + c * local[:, 0] - s * local[:, 1],
                                    cy + s * local[:, 0] + c * local[:, 1]]))
    return out


def sample_offset(period: float, time_step: float) -> float:
    """The safety layer's sample offset: one plant step after the controller's sample
    (``time_step``, when it is shorter than the controller's period), so the layer reads
    the new v_c and the plant's state of that step, at an instant the simulator stops at
    anyway: an inactive layer leaves every step of the loop as it was (no extra event
    splits the integration of the continuous states).  The correction reaches the plant
    one step (1 ms) after the controller's sample.  Else 2 SAMPLE_OFFSET."""
    return time_step if time_step < period else 2.0 * SAMPLE_OFFSET


def make_safety_layer(params: SafetyParams, kinematics, W, limits, period: float, **kw):
    """The safety layer as one Diagram named ``safety_layer``: inputs ``v_c``,
    ``v_c_dot``, ``q`` and ``scan`` (or ``query``), outputs ``v_s`` = v_c + correction
    and ``v_s_dot`` = v_c_dot + rate correction (C++ Adders) and the filter's
    ``status``.  Returns ``(diagram, filter)``."""
    builder = DiagramBuilder()
    filt = builder.AddNamedSystem("safety_qp", SafetyFilter(
        params, kinematics, W, limits, period, **kw))
    add = builder.AddNamedSystem("v_s", Adder(2, 2 + kinematics.na))
    builder.ExportInput(add.get_input_port(0), "v_c")
    builder.ConnectInput("v_c", filt.GetInputPort("v_c"))
    builder.Connect(filt.GetOutputPort("correction"), add.get_input_port(1))
    add_rate = builder.AddNamedSystem("v_s_dot", Adder(2, 2 + kinematics.na))
    builder.ExportInput(add_rate.get_input_port(0), "v_c_dot")
    builder.ConnectInput("v_c_dot", filt.GetInputPort("v_c_dot"))
    builder.Connect(filt.GetOutputPort("rate_correction"), add_rate.get_input_port(1))
    builder.ExportInput(filt.GetInputPort("q"), "q")
    source = "scan" if params.source == "scan" else "query"
    builder.ExportInput(filt.GetInputPort(source), source)
    builder.ExportOutput(add.get_output_port(), "v_s")
    builder.ExportOutput(add_rate.get_output_port(), "v_s_dot")
    builder.ExportOutput(filt.GetOutputPort("status"), "status")
    diagram = builder.Build()
    diagram.set_name("safety_layer")
    return diagram, filt
