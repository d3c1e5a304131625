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
  (:func:`drake_mm.robot.facts.arm_height_range`);
- the start: the end effector no farther from the reference's h_d(0) than
  ``guards.max_error`` (the controller would stop the run at its first sample);
- the adaptation's leakage (eq. 30) no faster than the integrator's steps can follow;
- obstacles: finite yaw, appear_time >= 0, and none overlapping the platform's
  footprint at the start pose (the footprint comes from the platform's collision
  geometry in the model, :func:`platform_footprint`).

- the name: a folder name (letters, digits, ``_ . -``), since the run writes ``OUT/NAME``;
- the simulator: a known integration scheme that runs this diagram, ``start_time`` 0,
  ``accuracy`` > 0, ``target_realtime_rate`` >= 0;
- what the machine can do: every periodic event (``log_period``, ``controller.period``,
  ``sensor.period``, ``guards.check_period``, ``faults.noise.period``) no shorter than
  the plant step, and the memory the run would need
  (:func:`drake_mm.pipeline.budget.estimate_run`: the log's size from
  :mod:`drake_mm.analysis.log_schema`) within what the machine has available.

Every error is a :class:`ScenarioError` (a ValueError) whose message names the field
(``controller.K``, ``reference.target``, ``obstacles[0].position``, ``initial_q[4]``),
the bad value and what is allowed.  The kinematics and the facts derived from the
model (height range, footprint) are built once per ``model_url`` and cached.

What a run costs the machine is estimated in :mod:`drake_mm.pipeline.budget`; the checks
of a batch of runs before it runs (the files, the names, the output folder) are
:mod:`drake_mm.pipeline.batch_checks`; the facts computed from the model alone (the
height range, the URDF's inertias) :mod:`drake_mm.robot.facts`; the values a scenario
left at its defaults takes from the model, filled in before the checks,
:mod:`drake_mm.pipeline.model_defaults`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from drake_mm.common.geometry2d import overlap, place, rectangle
from drake_mm.pipeline.budget import _check_event_periods, _check_memory, _fmt, estimate_run
from drake_mm.pipeline.model_defaults import fill_model_defaults
from drake_mm.pipeline.scenario import ScenarioError
from drake_mm.robot.facts import arm_height_range, model_inertials
from drake_mm.robot.facts import platform_footprint as facts_footprint
from drake_mm.robot.kinematics import shared_kinematics

__all__ = [
    "ScenarioError",
    "check_scenario",
    "check_physics",
    "kinematics_for",
    "platform_footprint",
    "null_space_kept",
    "null_space_avoidance_warning",
    "TRAJECTORY_SAMPLE_PERIOD",
]

#: Time step (s) at which a trajectory reference is sampled for the reach check.
TRAJECTORY_SAMPLE_PERIOD = 0.1
#: Tolerance (m) of the reach check.
REACH_TOLERANCE = 1e-6
#: m, the floor's height: the platform stands on it; nothing of the task is below it.
FLOOR_Z = 0.0


#: Implicit integration schemes (stable on any decaying mode).
IMPLICIT_SCHEMES = ("implicit_euler", "radau1", "radau3", "velocity_implicit_euler")
#: Integration schemes that cannot run this diagram ("cenic" needs a subsystem named
#: "plant").
UNSUPPORTED_SCHEMES = ("cenic",)
#: A run's name is a folder name.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")


# ----------------------------------------------------------------------------
# facts from the model (cached per model_url)
# ----------------------------------------------------------------------------
def kinematics_for(model_url):
    """The shared :class:`MobileManipulatorKinematics` of ``model_url`` (a URL, or a
    :class:`~drake_mm.schema.RobotConfig` with its model options; built once per
    process, :func:`~drake_mm.robot.kinematics.shared_kinematics`); a model that cannot
    be loaded is a :class:`ScenarioError` naming ``robot.model_url``, a model option
    that does not fit the model one naming that option."""
    url = model_url if isinstance(model_url, str) else model_url.model_url
    try:
        return shared_kinematics(model_url)
    except ValueError as err:
        text = str(err)
        if text.startswith("robot."):  # names the option and what the model has
            raise ScenarioError(text) from err
        raise ScenarioError(
            f"robot.model_url = {url!r}: cannot load the robot model ({err})") from err
    except (RuntimeError, FileNotFoundError, OSError) as err:
        raise ScenarioError(
            f"robot.model_url = {url!r}: cannot load the robot model ({err})"
        ) from err


def platform_footprint(kin):
    """The platform's footprint of :func:`drake_mm.robot.facts.platform_footprint`; a
    platform without collision geometry is a :class:`ScenarioError` naming
    ``robot.model_url``."""
    try:
        return facts_footprint(kin)
    except ValueError as err:
        raise ScenarioError(f"robot.model_url = {kin.model_url!r}: {err}") from err


def _check_robot_build(sc, kin) -> None:
    """What building the robot computes from the model, computed here by the same
    functions, so that a check and a run refuse the same scenarios: the platform's
    footprint (the range sensor, the safety layer) and the low-level loops' gains with
    their explicit-step stability over the workspace
    (:func:`drake_mm.robot.loop_gains.arm_loop_report`)."""
    from drake_mm.robot.loop_gains import arm_loop_report

    platform_footprint(kin)
    try:
        arm_loop_report(kin, sc.robot, kin.optimal_arm_configuration()[0])
    except ValueError as err:
        raise ScenarioError(str(err)) from err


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


def _check_name(sc) -> None:
    if not (isinstance(sc.name, str) and NAME_PATTERN.fullmatch(sc.name)):
        raise ScenarioError(
            f"name = {sc.name!r}: the run writes OUT/NAME, so the name must be a folder "
            "name: 1-100 letters, digits, '_', '.' or '-', starting with a letter or digit")


def _check_simulator(sc) -> None:
    from pydrake.systems.analysis import GetIntegrationSchemes

    cfg = sc.simulator
    schemes = [s for s in GetIntegrationSchemes() if s not in UNSUPPORTED_SCHEMES]
    if cfg.integration_scheme not in schemes:
        why = (" (it needs a subsystem named 'plant', which this diagram does not have)"
               if cfg.integration_scheme in UNSUPPORTED_SCHEMES else "")
        raise ScenarioError(f"simulator.integration_scheme = {cfg.integration_scheme!r}"
                            f"{why}: allowed {', '.join(schemes)}")
    if cfg.start_time != 0:
        raise ScenarioError(f"simulator.start_time = {_fmt(cfg.start_time)}: must be 0 (a "
                            "run, its reference and its events start at t = 0)")
    if not (np.isfinite(cfg.accuracy) and cfg.accuracy > 0):
        raise ScenarioError(f"simulator.accuracy = {_fmt(cfg.accuracy)}: must be > 0")
    if not (np.isfinite(cfg.target_realtime_rate) and cfg.target_realtime_rate >= 0):
        raise ScenarioError(f"simulator.target_realtime_rate = "
                            f"{_fmt(cfg.target_realtime_rate)}: must be >= 0 (0: as fast "
                            "as possible)")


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
    margin = sc.controller.joint_limit_margin
    if margin > 0:
        for k in range(kin.na):
            if 2 * margin >= hi[k] - lo[k]:
                raise ScenarioError(
                    f"controller.joint_limit_margin = {_fmt(margin)}: leaves no room for "
                    f"joint {joints[k].name()} (limits [{_fmt(lo[k])}, {_fmt(hi[k])}] rad)")
            val = sc.controller.theta_d[k]
            if not lo[k] + margin <= val <= hi[k] - margin:
                raise ScenarioError(
                    f"controller.theta_d[{k}] = {_fmt(val)} (joint {joints[k].name()}): "
                    f"inside the joint-limit band (controller.joint_limit_margin = "
                    f"{_fmt(margin)} rad of its limits [{_fmt(lo[k])}, {_fmt(hi[k])}]): "
                    "the pull to theta_d would fight the limit term")


def _check_tool_axis(sc, kin) -> None:
    """The orientation task's error is unambiguous where the tool axis is less than 90 deg
    from its target (ToolAxisTask): the start must be there."""
    ctrl = sc.controller
    if ctrl.orientation_rpy:
        from pydrake.math import RollPitchYaw, RotationMatrix

        from drake_mm.control.laws.orientation import FullOrientationTask

        task = FullOrientationTask(RotationMatrix(RollPitchYaw(ctrl.orientation_rpy)).matrix())
        angle = task.angle(kin.rotation(np.asarray(sc.initial_q, dtype=float)))
        if not angle < math.radians(170):
            raise ScenarioError(
                f"controller.orientation_rpy = {_fmt(ctrl.orientation_rpy)}: at initial_q "
                f"the end effector is {math.degrees(angle):.0f} deg from it; the orientation "
                "error is defined below 170 deg: start the arm closer")
    if not ctrl.tool_axis:
        return
    from drake_mm.control.laws.orientation import ToolAxisTask

    task = ToolAxisTask(ctrl.tool_axis, ctrl.tool_axis_target)
    cos = task.alignment(kin.rotation(np.asarray(sc.initial_q, dtype=float)))
    if not cos > 0.05:
        raise ScenarioError(
            f"controller.tool_axis = {_fmt(ctrl.tool_axis)}: at initial_q it is "
            f"{math.degrees(math.acos(max(-1.0, min(1.0, cos)))):.0f} deg from "
            f"controller.tool_axis_target = {_fmt(ctrl.tool_axis_target)}; the orientation "
            "error is defined for less than 87 deg: start the arm closer")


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
    if z < FLOOR_Z:
        return ScenarioError(
            f"{where} = {_fmt(value)}{extra}: z = {_fmt(z)} m is below the floor "
            f"(z = {FLOOR_Z:g} m, where the platform stands)")
    return ScenarioError(
        f"{where} = {_fmt(value)}{extra}: z = {_fmt(z)} m is outside the arm's reach "
        f"{z_range[0]:.3f} .. {z_range[1]:.3f} m (end-effector heights over the joint "
        "limits of the model)")


def _check_reach(sc, z_range) -> None:
    ref = sc.reference
    # Within the arm's reach, and never below the floor (an arm that can point down may
    # reach below z = 0 by its joint limits alone).
    lo = max(z_range[0], FLOOR_Z) - REACH_TOLERANCE
    hi = z_range[1] + REACH_TOLERANCE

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


def check_physics(sc, kin) -> None:
    """What no robot can do: waypoint times closer than the controller's period (the
    spline between them would ask km and 1e13 x the limits), an arm pose whose end
    effector starts below the floor, and a model whose bodies have a negative or
    non-finite mass or an inertia no rigid body can have."""
    ref = sc.reference
    if ref.problem == "trajectory_tracking" and ref.curve == "waypoints" and \
            len(ref.waypoint_times) > 1:
        dt = np.diff(np.asarray(ref.waypoint_times, dtype=float))
        k = int(np.argmin(dt))
        if dt[k] < sc.controller.period:
            raise ScenarioError(
                f"reference.waypoint_times = {_fmt(ref.waypoint_times)}: waypoint_times"
                f"[{k + 1}] - waypoint_times[{k}] = {_fmt(dt[k])} s is shorter than the "
                f"controller's period {_fmt(sc.controller.period)} s (controller.period)")
    h0 = kin.h_and_J(np.asarray(sc.initial_q, dtype=float))[0]
    if h0[2] < FLOOR_Z - REACH_TOLERANCE:
        raise ScenarioError(
            f"initial_q = {_fmt(sc.initial_q)}: the end effector starts at z = "
            f"{_fmt(float(h0[2]))} m, below the floor (z = {FLOOR_Z:g} m)")


def _check_links_above_floor(sc, kin) -> None:
    """Every link's frame of the model at the start pose on or above the floor (a
    mount or an arm pose that puts a link under the platform's floor)."""
    origins = getattr(kin, "link_origins", None)
    if origins is None:
        return
    for name, p in origins(np.asarray(sc.initial_q, dtype=float)):
        if not p[2] >= FLOOR_Z - REACH_TOLERANCE:
            raise ScenarioError(
                f"robot.model_url = {sc.robot.model_url}: link {name!r} starts at z = "
                f"{_fmt(float(p[2]))} m, below the floor (z = {FLOOR_Z:g} m), at "
                f"initial_q = {_fmt(sc.initial_q)} (its frame's origin: the joint "
                "<origin> that places it, or the arm pose)")


def _urdf_text(sc):
    """The text of the scenario's URDF model file, or None (another format, or a file
    the parser will report itself)."""
    from drake_mm.robot.model import make_parser
    from pydrake.multibody.plant import MultibodyPlant

    url = sc.robot.model_url
    try:
        parser = make_parser(MultibodyPlant(0.0), url, sc.robot.packages)
        path = Path(parser.package_map().ResolveUrl(url) if "://" in url else url)
        return path.read_text() if path.suffix.lower() == ".urdf" else None
    except (OSError, RuntimeError, ValueError):
        return None


def _check_model_file(sc) -> None:
    """A URDF model as written, before Drake sees it: its joint limits (Drake's parser
    stops on a lower limit above the upper one with a bare assertion) ordered, finite
    where given, velocity limits > 0 and effort limits >= 0; its links' masses and inertias
    (:func:`_check_inertials`)."""
    import xml.etree.ElementTree as ET

    text = _urdf_text(sc)
    if text is None:
        return
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise ScenarioError(f"robot.model_url = {sc.robot.model_url}: not valid XML "
                            f"({err})") from err
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is None:
            continue
        where = f"robot.model_url = {sc.robot.model_url}: joint {joint.get('name')!r}"
        try:
            values = {k: float(limit.get(k)) for k in ("lower", "upper", "velocity",
                                                       "effort") if limit.get(k) is not None}
        except ValueError:
            raise ScenarioError(f"{where}: its <limit> has a value that is not a number "
                                f"({dict(limit.attrib)})") from None
        lo, hi = values.get("lower", -math.inf), values.get("upper", math.inf)
        if joint.get("type") in ("revolute", "prismatic") and lo > hi:
            raise ScenarioError(f"{where}: lower limit {_fmt(lo)} is above its upper limit "
                                f"{_fmt(hi)}")
        if "velocity" in values and not (math.isfinite(values["velocity"])
                                         and values["velocity"] > 0):
            raise ScenarioError(f"{where}: velocity limit {_fmt(values['velocity'])} must "
                                "be finite and > 0")
        if "effort" in values and not (math.isfinite(values["effort"])
                                       and values["effort"] >= 0):
            raise ScenarioError(f"{where}: effort limit {_fmt(values['effort'])} must be "
                                "finite and >= 0")
    _check_inertials(sc, root)


def _check_inertials(sc, root) -> None:
    """A URDF model's links (its parsed XML root): the mass of a link's <inertial>
    finite and > 0, its rotational inertia finite and positive definite, the principal
    moments obeying the triangle inequality (what a rigid body has)."""
    url = sc.robot.model_url
    try:
        inertials = list(model_inertials(root))
    except ValueError:                     # not a number: Drake's parser reports it
        return
    for link, mass, inertia in inertials:
        where = f"robot.model_url = {url}: link {link!r}"
        if not (math.isfinite(mass) and mass > 0):
            raise ScenarioError(f"{where} has mass {_fmt(mass)} kg: must be finite and > 0 "
                                "(a link without mass has no <inertial>)")
        if not np.all(np.isfinite(inertia)):
            raise ScenarioError(f"{where}: its inertia has a non-finite entry")
        moments = np.linalg.eigvalsh(inertia)
        tol = 1e-9 * max(1e-12, float(np.max(np.abs(moments))))
        a, b, c = moments
        if a <= tol or a + b < c - tol:
            raise ScenarioError(
                f"{where}: its inertia (principal moments {_fmt(list(moments))} kg m^2) is "
                "not one a rigid body can have (moments > 0, the two smaller summing to "
                "at least the largest)")


def _check_initial_error(sc, kin) -> None:
    """The controller stops a run whose |h_tilde| exceeds guards.max_error, at its first
    sample too: refuse a start that far from the reference (h_d(0): the target, the
    trajectory at t = 0, or the closest point of the path, as the path reference takes
    it at its first sample)."""
    from drake_mm.control.laws.paths import closest_point_global
    from drake_mm.pipeline.curves import make_path, make_trajectory

    ref = sc.reference
    with np.errstate(all="ignore"):
        h0 = np.asarray(kin.h(np.asarray(sc.initial_q, dtype=float)), dtype=float)
        try:
            if ref.problem == "path_following":
                path = make_path(ref)
                h_d0 = path.point(closest_point_global(path, h0))
            else:
                h_d0 = np.asarray(make_trajectory(ref).value(0.0), dtype=float)
        except (ValueError, ArithmeticError):
            return  # the reference's own checks report on it
        e = float(np.linalg.norm(np.asarray(h_d0, dtype=float) - h0))  # inf on overflow
    limit = sc.guards.max_error
    if not e <= limit:
        raise ScenarioError(
            f"initial_q = {_fmt(sc.initial_q)}: the end effector starts at h = {_fmt(h0)} "
            f"m, {_fmt(e)} m from the reference h_d(0) = {_fmt(h_d0)} m, more than "
            f"guards.max_error = {_fmt(limit)} m: the run would stop at t = 0 (start "
            "closer to the reference, or raise guards.max_error)")


def _check_leakage(sc) -> None:
    """The leakage of eq. 30 alone, chi_hat' = -(Gamma / gamma) chi_hat, is integrated
    by the simulator with steps up to simulator.max_step_size: an explicit scheme
    diverges for (Gamma / gamma) h > 2 (explicit Euler); refused past 1 (ours)."""
    cfg = sc.simulator
    if cfg.integration_scheme in IMPLICIT_SCHEMES or sc.compensator.mode != "adaptive":
        return
    comp = sc.compensator
    rate = np.asarray(comp.Gamma, dtype=float) / np.asarray(comp.gamma, dtype=float)
    k = int(np.argmax(rate))
    if rate[k] * cfg.max_step_size > 1.0:
        raise ScenarioError(
            f"compensator.Gamma[{k}] = {_fmt(comp.Gamma[k])}: with compensator.gamma[{k}] = "
            f"{_fmt(comp.gamma[k])} the leakage of eq. 30 decays at {_fmt(rate[k])} 1/s, "
            f"too fast for the {cfg.integration_scheme} steps of simulator.max_step_size = "
            f"{_fmt(cfg.max_step_size)} s (the integration would diverge); allowed: "
            "Gamma / gamma * max_step_size <= 1")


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


def check_scenario(scenario, kinematics=None):
    """Fill in the model's values (:func:`~drake_mm.pipeline.model_defaults.fill_model_defaults`)
    and check ``scenario`` against its robot model, in place.

    A run resolves its scenario through :func:`drake_mm.pipeline.resolve.resolve`,
    which calls this on a copy once; the blocks built from it check nothing again.

    Parameters
    ----------
    scenario : :class:`drake_mm.schema.Scenario`.
    kinematics : a :class:`MobileManipulatorKinematics` of ``scenario.robot.model_url``;
        default: built once per model_url and cached.

    Returns
    -------
    The run's :class:`~drake_mm.pipeline.budget.RunEstimate` (the memory check's).

    Raises
    ------
    ScenarioError
        Naming the field (dotted path), its value and what is allowed.
    """
    _check_model_file(scenario)
    if kinematics is None:
        try:
            kin = kinematics_for(scenario.robot)
        except RuntimeError as err:       # Drake's own refusal of the model
            first = " ".join(str(err).split())[:400]
            raise ScenarioError(f"robot.model_url = {scenario.robot.model_url}: Drake "
                                f"cannot load the model: {first}") from err
    else:
        kin = kinematics
    fill_model_defaults(scenario, kin)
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
    _check_name(scenario)
    _check_simulator(scenario)
    est = estimate_run(scenario, kin.na)
    _check_event_periods(scenario, est)
    _check_memory(scenario, est)
    _check_chi_true(scenario)
    _check_joint_limits(scenario, kin)
    _check_tool_axis(scenario, kin)
    _check_links_above_floor(scenario, kin)
    _check_reference_numbers(scenario)
    _check_reach(scenario, arm_height_range(kin))
    check_physics(scenario, kin)
    _check_initial_error(scenario, kin)
    _check_leakage(scenario)
    _check_obstacles(scenario, kin)
    _check_robot_build(scenario, kin)
    return est


#: Below this fraction of a unit omega_obs kept by eq. (8)'s null-space projector, the
#: paper's avoidance (eqs. 10-12) is reported as ineffective (ours).
NULL_SPACE_KEPT_MIN = 0.1


def null_space_kept(scenario, kinematics) -> tuple[float, float]:
    """The fractions of a unit u_obs and of a unit omega_obs that eq. (8)'s null-space
    projector ``I - J+ J`` (J+ of eq. 7 with the scenario's W) keeps in their own
    channels at the start pose: ``((P e_u)_u, (P e_omega)_omega)``.

    v0 of eq. (12) is [-u_obs, omega_obs, ...]; a W that makes the arm dear makes the
    projector cancel the platform part of v0 (the platform then makes up for any end-
    effector motion v0 would cause), so the avoidance of eqs. (10)-(12) does nothing.
    """
    J = kinematics.J(np.asarray(scenario.initial_q, dtype=float))
    W_inv = np.diag(1.0 / np.asarray(scenario.controller.W, dtype=float))
    J_plus = W_inv @ J.T @ np.linalg.inv(J @ W_inv @ J.T)                    # eq. 7
    P = np.eye(J.shape[1]) - J_plus @ J
    return float(P[0, 0]), float(P[1, 1])


def null_space_avoidance_warning(scenario, kinematics) -> str | None:
    """A warning when the scenario has obstacles and its W makes the null-space
    avoidance (eqs. 10-12) ineffective (:func:`null_space_kept` below
    :data:`NULL_SPACE_KEPT_MIN`), else None."""
    if not scenario.obstacles:
        return None
    kept_u, kept_w = null_space_kept(scenario, kinematics)
    # The turn is what takes the platform round (u_obs moves the end effector along the
    # heading, so little of it is ever kept: 1 % with W = I at the paper's start).
    if kept_w >= NULL_SPACE_KEPT_MIN:
        return None
    guard = ("the safety layer still keeps the platform from touching them" + (
        " and its look-ahead steers it round" if scenario.safety.lookahead else
        ", but it can only slow it down") if scenario.safety.enabled
        else "and the safety layer is off")
    return (f"controller.W = {list(scenario.controller.W)} makes the null-space avoidance "
            f"of eqs. (10)-(12) ineffective: at the start pose the projector keeps "
            f"{100 * kept_u:.0f} % of u_obs and {100 * kept_w:.0f} % of omega_obs "
            f"({guard}); W = [1, 1, 1, ...] lets the platform go round")
