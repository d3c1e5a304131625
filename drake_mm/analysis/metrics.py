"""Metrics of a run, computed from its log (the numbers in summary.json)."""

from __future__ import annotations

import numpy as np


def _second_half(t):
    return t >= t[0] + 0.5 * (t[-1] - t[0])


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def compute_metrics(log: dict, scenario) -> dict:
    """Errors, limits, chi_hat settling and slip of a logged run.

    Keys (SI units: m, m/s, rad)
    ----------------------------
    final_error_m, max_error_m, rms_error_second_half_m : of |h_tilde|.
    rms_rho_second_half_m : path following only.
    command_peak_ratio : max over samples and channels of |v_c| / limit (<= 1 inside).
    v_ref_peak_ratio : the same for the compensated command v_ref.
    scaling_count, damped_count : samples where the command was scaled to the limits /
        the damped inverse was used.
    chi_hat_final, chi_hat_relative_change_last_10pct : ||chi(T) - chi(0.9 T)|| / ||chi(T)||.
    slip_max_m_s, slip_bound_excess_m_s : max |slip| and max(|slip| - (1 % |u| + 2 mm/s)).
    rms_v_tilde : RMS of ||v_c - v|| over the platform channels.
    theta_final, theta_d : arm configuration reached and asked.
    min_obstacle_distance_m : smallest sensed platform-obstacle distance (inf: none seen).
    v_ref_over_firmware_samples : logged samples where v_ref asked for more than the
        robot's firmware executes (it clamps them), and v_ref_firmware_peak_ratio.
    """
    t = np.asarray(log["t"])
    if len(t) < 2:
        return {"error": "fewer than two samples logged"}
    e = np.linalg.norm(log["h_tilde"], axis=1)
    half = _second_half(t)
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
        "rms_error_second_half_m": _rms(e[half]),
        "command_peak_ratio": float(np.max(np.abs(v_c) / limits)),
        "v_ref_peak_ratio": float(np.max(np.abs(v_ref) / limits)),
        "scaling_count": int(np.max(log["scaling_count"])),
        "damped_count": int(np.max(log["damped_count"])),
        "chi_hat_initial": [float(x) for x in chi[0]],
        "chi_hat_final": [float(x) for x in chi[-1]],
        "chi_hat_relative_change_last_10pct": float(
            np.linalg.norm(chi[-1] - chi[k90]) / max(np.linalg.norm(chi[-1]), 1e-12)),
        "rms_v_tilde": _rms(np.linalg.norm(v_c[:, :2] - v[:, :2], axis=1)),
        "slip_max_m_s": float(slip.max()),
        "slip_bound_excess_m_s": float(np.max(slip - (0.01 * u + 0.002))),
        "theta_final": [float(x) for x in theta],
        "theta_d": [float(x) for x in theta_d],
        "min_obstacle_distance_m": float(np.min(log["d"])) if "d" in log else float("inf"),
    }
    ratio = np.abs(v_ref) / np.asarray(log["firmware_limits"], dtype=float)
    m["v_ref_over_firmware_samples"] = int(np.sum(np.max(ratio, axis=1) > 1.0))
    m["v_ref_firmware_peak_ratio"] = float(np.max(ratio))
    if scenario.reference.problem == "point_stabilization" and len(theta):
        start = log["q"][0, 3]
        m["theta1_fraction_of_way"] = float((theta[0] - start) / (theta_d[0] - start)) \
            if theta_d[0] != start else 1.0
    if "rho" in log:
        m["rms_rho_second_half_m"] = _rms(np.asarray(log["rho"])[half])
        hdot = np.gradient(log["h"], t, axis=0)
        m["mean_speed_m_s"] = float(np.mean(np.linalg.norm(hdot, axis=1)[half]))
        m["mean_v_hd_m_s"] = float(np.mean(np.linalg.norm(log["v_hd"], axis=1)[half]))
    return m
