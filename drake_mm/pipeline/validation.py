"""Checks of a scenario against the robot model, run before anything is simulated.

:func:`check_scenario` first runs :meth:`drake_mm.schema.Scenario.validate` (types,
sizes, signs of the gains, the periods) with the number of arm joints of the model,
then adds what needs the model or more than one field:

- periods: ``robot.time_step`` and ``simulator.max_step_size`` no longer than the run
  (``Scenario.validate`` already checks ``duration``, ``log_period``,
  ``controller.period`` and ``sensor.period``, and the gains' signs);
- ``chi_true``: theta_1, theta_2 (the platform's time constants) > 0;
- ``initial_q`` and ``controller.theta_d`` inside the model's joint limits;
- the reference: finite numbers everywhere (target, waypoints, waypoint times, the
  paper curve), a waypoint path with at least two distinct points, waypoint times
  strictly increasing and one per waypoint, ``s_range``, ``v_P``, ``k1``;
- reachability: every desired end-effector height (the target, the trajectory sampled
  every 0.1 s over [0, duration], the path sampled over its parameter) inside the
  height range of the arm, computed from the model over its joint limits
  (:func:`arm_height_range`);
- obstacles: finite yaw, appear_time >= 0, and none overlapping the platform's
  footprint at the start pose (the footprint comes from the platform's collision
  geometry in the model, :func:`platform_footprint`).

Every error is a :class:`ScenarioError` (a ValueError) whose message names the field
(``controller.K``, ``reference.target``, ``obstacles[0].position``, ``initial_q[4]``),
the bad value and what is allowed.  The kinematics and the facts derived from the
model (height range, footprint) are built once per ``model_url`` and cached.
"""

from __future__ import annotations

import math
import re

import numpy as np

from drake_mm.common.geometry2d import convex_hull, overlap, place, rectangle
from drake_mm.pipeline.scenario import dump_scenario

__all__ = [
    "ScenarioError",
    "check_scenario",
    "kinematics_for",
    "arm_height_range",
    "platform_footprint",
    "TRAJECTORY_SAMPLE_PERIOD",
]

#: Time step (s) at which a trajectory reference is sampled for the reach check.
TRAJECTORY_SAMPLE_PERIOD = 0.1
#: Tolerance (m) of the reach check.
REACH_TOLERANCE = 1e-6


class ScenarioError(ValueError):
    """A scenario value that cannot be run; the message names the field."""


# ----------------------------------------------------------------------------
# formatting
# ----------------------------------------------------------------------------
def _fmt(value) -> str:
    """Compact text of a number or a (nested) list: [3, -2, 1.5]."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    try:
        x = float(value)
    except (TypeError, ValueError):
        return repr(value)
    return f"{x:.6g}"


# ----------------------------------------------------------------------------
# facts from the model (cached per model_url)
# ----------------------------------------------------------------------------
_KINEMATICS: dict = {}
_HEIGHT_RANGE: dict = {}


def kinematics_for(model_url: str):
    """The :class:`MobileManipulatorKinematics` of ``model_url`` (built once, cached)."""
    kin = _KINEMATICS.get(model_url)
    if kin is None:
        from drake_mm.robot.kinematics import MobileManipulatorKinematics

        try:
            kin = MobileManipulatorKinematics(model_url)
        except (RuntimeError, ValueError, FileNotFoundError, OSError) as err:
            raise ScenarioError(
                f"robot.model_url = {model_url!r}: cannot load the robot model ({err})"
            ) from err
        _KINEMATICS[model_url] = kin
    return kin


def _arm_limits(kin):
    lo, hi = kin.joint_limits()
    lo = np.where(np.isfinite(lo), lo, -math.pi)
    hi = np.where(np.isfinite(hi), hi, math.pi)
    return lo, hi


def arm_height_range(kin) -> tuple[float, float]:
    """(z_min, z_max) of the end effector over the arm's joint limits, from the model.

    The platform stands on the floor, so h_z depends only on the arm angles.  Leading
    arm joints whose axis is vertical (a yaw joint at the arm's base) do not change
    any height and are held at 0 (or the nearest limit).  The others are sampled on a
    grid over their limits (about 3000 points; h from the plant) and the best grid
    points are refined with bounded L-BFGS-B using the z row of J.
    Cached on ``kin.model_url``.
    """
    key = kin.model_url
    if key in _HEIGHT_RANGE:
        return _HEIGHT_RANGE[key]
    plant = kin.plant
    lo, hi = _arm_limits(kin)
    q0 = np.zeros(kin.nq)
    q0[3:] = np.clip(0.0, lo, hi)

    # Which leading joints turn about the vertical (at q0; the base yaw is vertical too).
    ctx = plant.CreateDefaultContext()
    q_full = plant.GetPositions(ctx).copy()
    q_full[kin.indices.q_index] = q0
    plant.SetPositions(ctx, q_full)
    free = []
    leading = True
    for k, joint in enumerate(kin.indices.arm_joints):
        R_WF = plant.CalcRelativeTransform(ctx, plant.world_frame(),
                                           joint.frame_on_parent()).rotation().matrix()
        axis_w = R_WF @ np.asarray(joint.revolute_axis(), dtype=float)
        vertical = abs(abs(axis_w[2]) - 1.0) < 1e-9
        if leading and vertical:
            continue
        leading = False
        free.append(k)

    if not free:
        z = float(kin.h(q0)[2])
        _HEIGHT_RANGE[key] = (z, z)
        return z, z

    n = int(min(61, max(3, round(3000 ** (1.0 / len(free))))))
    axes = [np.linspace(lo[k], hi[k], n) for k in free]
    grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    q = q0.copy()
    zs = np.empty(len(grid))
    for i, th in enumerate(grid):
        q[3 + np.asarray(free)] = th
        zs[i] = kin.h(q)[2]

    from scipy.optimize import minimize

    idx = 3 + np.asarray(free)
    cols = 2 + np.asarray(free)  # J is w.r.t. v = [u, omega, theta_dot...]
    bounds = list(zip(lo[free], hi[free]))

    def refine(sign):
        def f(x):
            qq = q0.copy()
            qq[idx] = x
            h, J = kin.h_and_J(qq)
            return sign * h[2], sign * J[2, cols]

        best = sign * (zs.min() if sign > 0 else zs.max())
        for i in np.argsort(sign * zs)[:3]:
            res = minimize(f, grid[i], jac=True, method="L-BFGS-B", bounds=bounds,
                           options=dict(ftol=1e-15, gtol=1e-12))
            best = min(best, float(res.fun))
        return sign * best

    z_range = (refine(+1.0), refine(-1.0))
    _HEIGHT_RANGE[key] = z_range
    return z_range


def platform_footprint(kin):
    """The platform's footprint on the floor in its own frame, from the model.

    Returns ``(shapes, description)``: shapes is a list of ``("poly", (N, 2) array)``
    (a box's projected corners, convex) or ``("circle", centre, radius)`` (a vertical
    cylinder or a sphere), from the platform's collision geometry in the model
    (``kin``: its :class:`MobileManipulatorKinematics`); description is e.g.
    ``"0.508 x 0.497 m box"``.  A platform without box, cylinder or sphere collision
    geometry is an error.
    """
    from pydrake.geometry import Box, Cylinder, Sphere

    shapes, names = [], []
    for shape, X_BG in kin.platform_collision_shapes():
        R, p = X_BG.rotation().matrix(), X_BG.translation()
        if isinstance(shape, Box):
            size = np.array([shape.width(), shape.depth(), shape.height()])
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                for sz in (-1, 1)]) * size / 2
            xy = (corners @ R.T + p)[:, :2]
            shapes.append(("poly", convex_hull(xy)))
            names.append(f"{_fmt(size[0])} x {_fmt(size[1])} m box")
        elif isinstance(shape, Sphere):
            shapes.append(("circle", p[:2].copy(), float(shape.radius())))
            names.append(f"sphere of radius {_fmt(shape.radius())} m")
        elif isinstance(shape, Cylinder) and abs(abs(R[2, 2]) - 1) < 1e-9:
            shapes.append(("circle", p[:2].copy(), float(shape.radius())))
            names.append(f"cylinder of radius {_fmt(shape.radius())} m")
    if not shapes:
        raise ScenarioError(
            f"robot.model_url = {kin.model_url!r}: the platform link has no box, vertical "
            "cylinder or sphere collision geometry (needed for the obstacle checks and "
            "the range sensor)")
    return shapes, " + ".join(names)


def _obstacle_shape(obs):
    if obs.shape == "cylinder":
        return ("circle", np.asarray(obs.position, dtype=float), float(obs.radius))
    return ("poly", rectangle(obs.position, obs.size, obs.yaw))


# ----------------------------------------------------------------------------
# the checks
# ----------------------------------------------------------------------------
def _finite_list(where, value, *, length=None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where} = {value!r}: must be numbers") from None
    if not np.all(np.isfinite(a)):
        raise ScenarioError(f"{where} = {_fmt(value)}: must be finite (no NaN or inf)")
    if length is not None and a.shape != (length,):
        raise ScenarioError(f"{where} = {_fmt(value)}: needs {length} values")
    return a


def _check_periods(sc) -> None:
    # duration, log_period, controller.period, sensor.period: Scenario.validate.
    for where, val in (("robot.time_step", sc.robot.time_step),
                       ("simulator.max_step_size", sc.simulator.max_step_size)):
        if not (np.isfinite(val) and 0 < val <= sc.duration):
            raise ScenarioError(f"{where} = {_fmt(val)}: must be in (0, duration] "
                                f"(duration = {_fmt(sc.duration)} s)")


def _check_chi_true(sc) -> None:
    names = ("theta_1 (time constant of the u loop)", "theta_2 (time constant of the "
             "omega loop)")
    for k in (0, 1):
        val = sc.chi_true[k]
        if not val > 0:
            raise ScenarioError(f"chi_true[{k}] = {_fmt(val)}: {names[k]} must be > 0")


def _check_joint_limits(sc, kin) -> None:
    lo, hi = kin.joint_limits()
    joints = kin.indices.arm_joints
    for k in range(kin.na):
        val = sc.initial_q[3 + k]
        if not lo[k] <= val <= hi[k]:
            raise ScenarioError(
                f"initial_q[{3 + k}] = {_fmt(val)} (joint {joints[k].name()}): outside its "
                f"limits [{_fmt(lo[k])}, {_fmt(hi[k])}] rad")
    for k in range(kin.na):
        val = sc.controller.theta_d[k]
        if not lo[k] <= val <= hi[k]:
            raise ScenarioError(
                f"controller.theta_d[{k}] = {_fmt(val)} (joint {joints[k].name()}): outside "
                f"its limits [{_fmt(lo[k])}, {_fmt(hi[k])}] rad")


def _check_reference_numbers(sc) -> None:
    ref = sc.reference
    for name in ("a", "b", "period_factor", "z"):
        val = getattr(ref.paper, name)
        if not np.isfinite(val):
            raise ScenarioError(f"reference.paper.{name} = {_fmt(val)}: must be finite")
    for i, p in enumerate(ref.waypoints):
        _finite_list(f"reference.waypoints[{i}]", p, length=3)
    _finite_list("reference.waypoint_times", ref.waypoint_times)
    _finite_list("reference.s_range", ref.s_range)

    if ref.problem == "point_stabilization":
        return
    if ref.curve == "paper":
        if not ref.paper.period_factor > 0:
            raise ScenarioError(f"reference.paper.period_factor = "
                                f"{_fmt(ref.paper.period_factor)}: must be > 0")
    if ref.problem == "trajectory_tracking" and ref.curve == "waypoints":
        n = len(ref.waypoints)
        if n < 3:
            raise ScenarioError(
                f"reference.waypoints = {_fmt(ref.waypoints)}: a waypoint trajectory needs "
                f"at least 3 points (cubic spline), got {n}")
        times = ref.waypoint_times
        if len(times) != n:
            raise ScenarioError(
                f"reference.waypoint_times = {_fmt(times)}: needs one time per waypoint "
                f"({n} waypoints, {len(times)} times)")
        dt = np.diff(np.asarray(times, dtype=float))
        if np.any(dt <= 0):
            k = int(np.argmax(dt <= 0)) + 1
            raise ScenarioError(
                f"reference.waypoint_times = {_fmt(times)}: must be strictly increasing "
                f"(waypoint_times[{k}] = {_fmt(times[k])} <= waypoint_times[{k - 1}] = "
                f"{_fmt(times[k - 1])})")
    if ref.problem == "path_following":
        if not (np.isfinite(ref.v_P) and ref.v_P > 0):
            raise ScenarioError(f"reference.v_P = {_fmt(ref.v_P)}: must be > 0")
        if not (np.isfinite(ref.k1) and ref.k1 >= 0):
            raise ScenarioError(f"reference.k1 = {_fmt(ref.k1)}: must be >= 0")
        if ref.curve == "paper":
            s = ref.s_range
            if len(s) != 2 or not s[1] > s[0]:
                raise ScenarioError(f"reference.s_range = {_fmt(s)}: needs [s_min, s_max] "
                                    "with s_min < s_max")
            if ref.paper.a == 0 and ref.paper.b == 0:
                raise ScenarioError(
                    "reference.paper = {a: 0, b: 0}: the path is a single point "
                    "(zero length); a or b must be non-zero")
        else:
            pts = np.asarray(ref.waypoints, dtype=float).reshape(-1, 3)
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else []
            distinct = len(np.unique(pts, axis=0))
            length = float(np.sum(seg))
            if distinct < 2 or not length > 0:
                raise ScenarioError(
                    f"reference.waypoints = {_fmt(ref.waypoints)}: a path needs at least two "
                    f"distinct points (got {distinct} distinct, length {_fmt(length)} m)")


def _reach_error(where, value, z, z_range, extra="") -> ScenarioError:
    return ScenarioError(
        f"{where} = {_fmt(value)}{extra}: z = {_fmt(z)} m is outside the arm's reach "
        f"{z_range[0]:.3f} .. {z_range[1]:.3f} m (end-effector heights over the joint "
        "limits of the model)")


def _check_reach(sc, z_range) -> None:
    ref = sc.reference
    lo, hi = z_range[0] - REACH_TOLERANCE, z_range[1] + REACH_TOLERANCE

    def out(z):
        return not lo <= z <= hi

    if ref.problem == "point_stabilization":
        if out(ref.target[2]):
            raise _reach_error("reference.target", ref.target, ref.target[2], z_range)
        return
    if ref.curve == "waypoints":
        for i, p in enumerate(ref.waypoints):
            if out(p[2]):
                raise _reach_error(f"reference.waypoints[{i}]", p, p[2], z_range)
    elif out(ref.paper.z):
        raise _reach_error("reference.paper.z", ref.paper.z, ref.paper.z, z_range)

    if ref.problem == "trajectory_tracking":
        from drake_mm.pipeline.curves import make_trajectory

        try:
            traj = make_trajectory(ref)
        except ValueError as err:
            raise ScenarioError(f"reference ({ref.curve} trajectory): {err}") from err
        step = max(TRAJECTORY_SAMPLE_PERIOD, sc.duration / 200_000)
        times = np.append(np.arange(0.0, sc.duration, step), sc.duration)
        for t in times:
            h = traj.value(float(t))
            if out(h[2]):
                where = "reference.paper" if ref.curve == "paper" else "reference.waypoints"
                raise _reach_error(f"{where} (trajectory at t = {t:.1f} s)", h, h[2],
                                   z_range)
    else:  # path following
        from drake_mm.pipeline.curves import make_path

        try:
            path = make_path(ref)
        except ValueError as err:
            raise ScenarioError(f"reference ({ref.curve} path): {err}") from err
        n = max(2001, 50 * len(ref.waypoints))
        s = np.linspace(path.s_min, path.s_max, n)
        pts = path.points(s)
        bad = np.flatnonzero((pts[:, 2] < lo) | (pts[:, 2] > hi))
        if bad.size:
            k = int(bad[0])
            where = "reference.paper" if ref.curve == "paper" else "reference.waypoints"
            raise _reach_error(f"{where} (path at s = {s[k]:.3g})", pts[k], pts[k, 2],
                               z_range)


def _check_obstacles(sc, kin) -> None:
    if not sc.obstacles:
        return
    for i, obs in enumerate(sc.obstacles):
        if not np.isfinite(obs.yaw):
            raise ScenarioError(f"obstacles[{i}].yaw = {_fmt(obs.yaw)}: must be finite")
        if not (np.isfinite(obs.appear_time) and obs.appear_time >= 0):
            raise ScenarioError(f"obstacles[{i}].appear_time = {_fmt(obs.appear_time)}: "
                                "must be >= 0")
    shapes, desc = platform_footprint(kin)
    x, y, psi = (float(v) for v in sc.initial_q[:3])
    placed = [place(s, x, y, psi) for s in shapes]
    for i, obs in enumerate(sc.obstacles):
        o = _obstacle_shape(obs)
        if any(overlap(o, p) for p in placed):
            what = (f"cylinder of radius {_fmt(obs.radius)} m" if obs.shape == "cylinder"
                    else f"{_fmt(obs.size[0])} x {_fmt(obs.size[1])} m box, yaw "
                         f"{_fmt(obs.yaw)} rad")
            raise ScenarioError(
                f"obstacles[{i}].position = {_fmt(obs.position)}: the obstacle ({what}) "
                f"overlaps the platform's footprint at the start pose (the model's {desc} "
                f"at x = {_fmt(x)}, y = {_fmt(y)}, psi = {_fmt(psi)} rad, initial_q); "
                "allowed: obstacles clear of the platform at t = 0")


#: The YAML text of the scenarios already checked in this process (a check runs once
#: per distinct scenario, however many callers ask: CLI, station, studies).
_CHECKED: set = set()


def check_scenario(scenario, kinematics=None) -> None:
    """Check ``scenario`` against its robot model before anything is simulated.

    Runs once per distinct scenario content: a scenario whose YAML text was already
    checked in this process passes at once (a changed value is a new text).

    Parameters
    ----------
    scenario : :class:`drake_mm.schema.Scenario`.
    kinematics : a :class:`MobileManipulatorKinematics` of ``scenario.robot.model_url``;
        default: built once per model_url and cached.

    Raises
    ------
    ScenarioError
        Naming the field (dotted path), its value and what is allowed.
    """
    try:
        key = dump_scenario(scenario)
    except Exception:  # noqa: BLE001 - a value yaml cannot write: check it, do not memoise
        key = None
    if key is not None and key in _CHECKED:
        return
    kin = kinematics if kinematics is not None else kinematics_for(scenario.robot.model_url)
    # The existing checks, with the number of arm joints of the model (not the one
    # implied by len(initial_q), which gives misleading size messages).
    try:
        scenario.validate(kin.na)
    except ScenarioError:
        raise
    except ValueError as err:
        # Some of the existing messages print list(np.array) as [np.float64(0.12), ...].
        raise ScenarioError(re.sub(r"np\.float64\(([^()]*)\)", r"\1", str(err))) from err
    _check_periods(scenario)
    _check_chi_true(scenario)
    _check_joint_limits(scenario, kin)
    _check_reference_numbers(scenario)
    _check_reach(scenario, arm_height_range(kin))
    _check_obstacles(scenario, kin)
    if key is not None:
        _CHECKED.add(key)
