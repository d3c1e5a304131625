"""Metrics of a run, computed from its log (the numbers in summary.json).

The clearance
-------------
The *clearance* of a run is the smallest geometric distance between the platform's
collision geometry (from the robot model) and an obstacle over the run: at every
logged pose q = [x, y, psi, ...] the platform's collision shapes are placed at
(x, y, psi) and the signed distance of each to each obstacle is computed (negative:
they overlap, by that depth): in closed form where all are vertical boxes and
cylinders (:mod:`drake_mm.robot.prisms`: the platform's box and every obstacle of a
scenario), by Drake's scene graph otherwise.  :func:`platform_clearance` gives
it per sample; ``summary.json`` holds its minimum as ``min_clearance_m`` and the
obstacle figure draws the series.  In a run, ``min_clearance_m`` also takes in the
collision monitor's checks of the same signed distance between the logged samples
(:mod:`drake_mm.pipeline.collisions`, every ``guards.collision_check_period``), so
``min_clearance_m > guards.collision_tolerance`` exactly when no contact is reported.  The range sensor's reading ``d`` (the same
distance, sampled at the sensor's period, ``inf`` beyond its range, 0 on contact)
is reported apart as ``min_obstacle_distance_m``.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import (
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix

from drake_mm.robot.obstacles import obstacle_pose, obstacle_shape
from drake_mm.robot.prisms import prism, prism_distances


def platform_clearance(q, platform_shapes, obstacles) -> np.ndarray:
    """The clearance at each logged pose: signed distance (m) from the platform's
    collision geometry to the closest obstacle.

    Parameters
    ----------
    q : array_like, shape (N, 3 + na)
        Logged configurations; only x, y, psi (the platform's pose on the floor) are
        used.
    platform_shapes : list of (pydrake Shape, RigidTransform X_PG)
        The platform's collision geometry in its body frame
        (:meth:`~drake_mm.robot.kinematics.MobileManipulatorKinematics.platform_collision_shapes`).
    obstacles : list of :class:`~drake_mm.schema.Obstacle`
        Placed as in the simulation (:func:`drake_mm.robot.obstacles.obstacle_pose`),
        whatever their ``appear_time`` (that only hides them from the sensor).

    Returns
    -------
    ndarray, shape (N,)
        The minimum over platform shapes and obstacles of the signed distance
        (negative where they overlap); ``inf`` everywhere without obstacles; NaN at
        a sample whose pose is not finite (a run stopped by a NaN).

    Raises
    ------
    ValueError
        If ``q`` is not (N, >= 3), or there are obstacles but no platform collision
        shapes.
    """
    return clearance_from_shapes(
        q, platform_shapes, [(obstacle_shape(o), obstacle_pose(o)) for o in obstacles])


def clearance_from_shapes(q, platform_shapes, obstacle_shapes) -> np.ndarray:
    """:func:`platform_clearance` with the obstacles as ``(pydrake Shape, X_WO)`` pairs
    (their poses in the world)."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] < 3:
        raise ValueError(f"q must have shape (N, 3 + na), got {q.shape}")
    obstacle_shapes = list(obstacle_shapes)
    if not obstacle_shapes:
        return np.full(q.shape[0], np.inf)
    platform_shapes = list(platform_shapes)
    if not platform_shapes:
        raise ValueError("platform_shapes is empty: the platform has no collision "
                         "geometry to measure the clearance from")
    mine = [prism(shape, X) for shape, X in platform_shapes]
    theirs = [prism(shape, X) for shape, X in obstacle_shapes]
    if all(p is not None and p.kind == "box" for p in mine) and None not in theirs:
        # vertical prisms: in closed form (drake_mm.robot.prisms), NaN where not finite
        finite = np.all(np.isfinite(q[:, :3]), axis=1)
        out = np.full(q.shape[0], np.nan)
        x, y, psi = q[finite, 0], q[finite, 1], q[finite, 2]
        out[finite] = np.min([prism_distances(p, x, y, psi, 0.0, theirs).min(axis=1)
                              for p in mine], axis=0)
        return out
    scene = SceneGraph()
    source = scene.RegisterSource("clearance")
    frame = scene.RegisterFrame(source, GeometryFrame("platform"))

    def instance(X, shape, name):
        g = GeometryInstance(X, shape.Clone(), name)
        g.set_proximity_properties(ProximityProperties())
        return g

    platform_ids = [scene.RegisterGeometry(source, frame, instance(X, shape, f"platform_{i}"))
                    for i, (shape, X) in enumerate(platform_shapes)]
    obstacle_ids = [scene.RegisterAnchoredGeometry(source, instance(X, shape, f"obstacle_{i}"))
                    for i, (shape, X) in enumerate(obstacle_shapes)]
    context = scene.CreateDefaultContext()
    pose_port, query_port = scene.get_source_pose_port(source), scene.get_query_output_port()
    out = np.full(q.shape[0], np.nan)  # NaN where the pose is not finite
    for k, (x, y, psi) in enumerate(q[:, :3]):
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
            continue
        poses = FramePoseVector()
        poses.set_value(frame, RigidTransform(RotationMatrix.MakeZRotation(psi), [x, y, 0.0]))
        pose_port.FixValue(context, poses)
        query = query_port.Eval(context)
        out[k] = min(query.ComputeSignedDistancePairClosestPoints(p, o).distance
                     for p in platform_ids for o in obstacle_ids)
    return out


def _model_platform_shapes(model_url) -> list:
    """The platform's collision shapes of ``model_url`` (the shared kinematics: the
    model is read once per process)."""
    from drake_mm.robot.kinematics import shared_kinematics

    return shared_kinematics(model_url).platform_collision_shapes()


def second_half(t):
    """The mask of the samples in the second half of the times ``t`` (the metrics' RMS
    window)."""
    return t >= t[0] + 0.5 * (t[-1] - t[0])


def rms(x) -> float:
    """The root mean square of ``x`` (NaN for no sample)."""
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def chi_hat_settling(chi, k90) -> dict:
    """How far each theta_hat_i still moves over the samples from ``k90`` on, relative
    to its final magnitude, and how many change sign during the run."""
    last = chi[k90:]
    spread = (last.max(axis=0) - last.min(axis=0)) / np.maximum(np.abs(chi[-1]), 1e-300)
    crossed = np.any(np.sign(chi) != np.sign(chi[0]), axis=0)
    return {"chi_hat_range_last_10pct": [float(x) for x in spread],
            "chi_hat_worst_range_last_10pct": float(spread.max()),
            "chi_hat_sign_changes": int(crossed.sum())}


def compute_metrics(log: dict, scenario, *, clearance=None, platform_shapes=None) -> dict:
    """Errors, limits, chi_hat settling, slip and clearance of a logged run.

    Parameters
    ----------
    log : the run's log (the arrays of ``log.npz``).
    scenario : the :class:`~drake_mm.schema.Scenario` that was run.
    clearance : (N,) :func:`platform_clearance` of the log, if already computed.
    platform_shapes : the platform's collision geometry, for computing it here
        (default: read from ``scenario.robot.model_url``, once per model in the
        process, only when there are obstacles and no ``clearance``).

    Keys (SI units: m, m/s, rad)
    ----------------------------
    final_error_m, max_error_m, rms_error_second_half_m : of |h_tilde|.
    rms_error_last_15pct_m : of |h_tilde| over the last 15 % of the run.
    rms_rho_second_half_m : path following only.
    command_peak_ratio : max over samples and channels of |v_c| / limit (<= 1 inside).
    v_ref_peak_ratio : the same for the compensated command v_ref.
    scaling_count, damped_count : samples where the command was scaled to the limits /
        the damped inverse was used.
    chi_hat_final, chi_hat_relative_change_last_10pct : ||chi(T) - chi(0.9 T)|| / ||chi(T)||.
    chi_hat_range_last_10pct : (6,) per parameter, (max - min) of theta_hat_i over the last
        10 % of the run over |theta_hat_i(T)|; chi_hat_worst_range_last_10pct its largest.
    chi_hat_sign_changes : how many parameters were logged, at some sample, with a sign
        other than their initial estimate's.
    slip_max_m_s, slip_bound_excess_m_s : max |slip| and max(|slip| - (1 % |u| + 2 mm/s)).
    rms_v_tilde : RMS of ||v_c - v|| over the platform channels.
    theta_final, theta_d : arm configuration reached and asked.
    min_clearance_m : the clearance (see the module docstring): smallest signed distance
        between the platform's collision geometry and an obstacle at the logged poses
        (inf: no obstacle).
    min_obstacle_distance_m : the range sensor's smallest reading d of that distance
        (sampled at its period; inf: no obstacle in range).
    v_ref_over_firmware_samples : logged samples where v_ref asked for more than the
        robot's firmware executes (it clamps them), and v_ref_firmware_peak_ratio.
    """
    t = np.asarray(log["t"])
    if len(t) < 2:
        return {"error": "fewer than two samples logged"}
    e = np.linalg.norm(log["h_tilde"], axis=1)
    half = second_half(t)
    limits = np.asarray(scenario.controller.limits, dtype=float)
    v_c, v_ref, v = log["v_c"], log["v_ref"], log["v"]
    chi = log["chi_hat"]
    k90 = np.searchsorted(t, t[0] + 0.9 * (t[-1] - t[0]))
    slip = np.abs(log["slip"])
    u = np.abs(v[:, 0])
    theta = log["q"][-1, 3:]
    theta_d = np.asarray(scenario.controller.theta_d, dtype=float)
    m = {
        "final_error_m": float(e[-1]),
        "max_error_m": float(e.max()),
        "rms_error_second_half_m": rms(e[half]),
        "rms_error_last_15pct_m": rms(e[t >= t[0] + 0.85 * (t[-1] - t[0])]),
        "command_peak_ratio": float(np.max(np.abs(v_c) / limits)),
        "v_ref_peak_ratio": float(np.max(np.abs(v_ref) / limits)),
        "scaling_count": int(np.max(log["scaling_count"])),
        "damped_count": int(np.max(log["damped_count"])),
        "chi_hat_initial": [float(x) for x in chi[0]],
        "chi_hat_final": [float(x) for x in chi[-1]],
        "chi_hat_relative_change_last_10pct": float(
            np.linalg.norm(chi[-1] - chi[k90]) / max(np.linalg.norm(chi[-1]), 1e-12)),
        **chi_hat_settling(chi, k90),
        "rms_v_tilde": rms(np.linalg.norm(v_c[:, :2] - v[:, :2], axis=1)),
        "slip_max_m_s": float(slip.max()),
        "slip_bound_excess_m_s": float(np.max(slip - (0.01 * u + 0.002))),
        "theta_final": [float(x) for x in theta],
        "theta_d": [float(x) for x in theta_d],
        "min_obstacle_distance_m": float(np.min(log["d"])) if "d" in log else float("inf"),
    }
    if clearance is None:
        if scenario.obstacles and platform_shapes is None:
            platform_shapes = _model_platform_shapes(scenario.robot)
        clearance = platform_clearance(log["q"], platform_shapes or [], scenario.obstacles)
    clearance = np.asarray(clearance, dtype=float)
    if clearance.shape != t.shape:
        raise ValueError(f"clearance must have one value per logged sample {t.shape}, got "
                         f"shape {clearance.shape}")
    finite = ~np.isnan(clearance)  # NaN: a pose that is not finite (a stopped run)
    m["min_clearance_m"] = float(np.min(clearance[finite])) if finite.any() else float("nan")
    ratio = np.abs(v_ref) / np.asarray(log["firmware_limits"], dtype=float)
    m["v_ref_over_firmware_samples"] = int(np.sum(np.max(ratio, axis=1) > 1.0))
    m["v_ref_firmware_peak_ratio"] = float(np.max(ratio))
    if scenario.reference.problem == "point_stabilization" and len(theta):
        start = log["q"][0, 3]
        m["theta1_fraction_of_way"] = float((theta[0] - start) / (theta_d[0] - start)) \
            if theta_d[0] != start else 1.0
    if "rho" in log:
        m["rms_rho_second_half_m"] = rms(np.asarray(log["rho"])[half])
        hdot = np.gradient(log["h"], t, axis=0)
        m["mean_speed_m_s"] = float(np.mean(np.linalg.norm(hdot, axis=1)[half]))
        m["mean_v_hd_m_s"] = float(np.mean(np.linalg.norm(log["v_hd"], axis=1)[half]))
    return m


def true_error_metrics(log: dict) -> dict:
    """The true errors of a run, from its log (a sweep adds them to the run's metrics).

    Keys
    ----
    true_rms_error_m, true_rms_error_second_half_m : RMS of |h_d - h| (the true
        end-effector error, h from the plant) over the run and its second half.
    rms_v_tilde_second_half : RMS of |v_c - v| of the platform over the second half.
    """
    t = np.asarray(log["t"])
    if len(t) < 2:
        return {}
    half = second_half(t)
    e = np.linalg.norm(log["h_d"] - log["h"], axis=1)
    v_tilde = np.linalg.norm(log["v_c"][:, :2] - log["v"][:, :2], axis=1)
    return {"true_rms_error_m": rms(e), "true_rms_error_second_half_m": rms(e[half]),
            "rms_v_tilde_second_half": rms(v_tilde[half])}
