"""Identifying chi of a simulated robot (the velocity-input model (3) of its platform).

The paper's "30 % error in the model parameters" needs the true parameters of the
robot the controller drives.  As was done on the real Pioneers, chi is identified by
least squares with the compensator's own regressor from the robot's responses to a rich
velocity-reference signal: the robot subsystem (plant + low-level loops) is simulated
under that signal, arm held still (:func:`identify_robot_chi`).  For a user's model
whose scenario gives no ``chi_true``, :func:`identified_chi` does this once per model
and keeps the result in a cache folder (:func:`cache_folder`), keyed by the model
file's bytes, the robot options and this package's version.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_mm.control.laws.identification import (
    excitation_signal,
    identify_platform_chi,
)
from drake_mm.schema import RobotConfig

__all__ = ["identify_robot_chi", "identified_chi", "cache_folder", "IDENTIFY_DURATION"]

#: s of excitation of the identification of a model's chi (as ``drake-mm identify``).
IDENTIFY_DURATION = 40.0


def identify_robot_chi(config: RobotConfig | None = None, *, duration: float = 40.0,
                       seed: int = 0, theta=None, sample_period=None,
                       added_platform_inertia=None):
    """Identify chi = [theta_1 ... theta_6] of the simulated robot's platform.

    Parameters
    ----------
    config : the robot (defaults if None): any model, with its options.
    duration : s of excitation.
    seed : seed of the excitation signal.
    theta : (na,) arm configuration held during the experiment; default the model's
        manipulability optimum (``optimal_arm_configuration``, the posture the
        controller holds the arm in: for the shipped 3-DOF arm 0.6068, -1.2310, next to
        the paper's theta_d).
    sample_period : logging period (default: the plant step).
    added_platform_inertia : a ``SpatialInertia`` added to the platform's (a payload
        carried during the whole experiment), or None.

    Returns
    -------
    drake_mm.control.laws.identification.PlatformIdentification
        ``chi``, ``rms_residual`` (m/s, rad/s) and ``residual_per_channel``.
    """
    config = config or RobotConfig()
    from drake_mm.robot.subsystem import make_robot

    robot = make_robot(config)
    dt = sample_period or config.time_step
    t = np.arange(0.0, duration + dt / 2, dt)
    sig = excitation_signal(t, seed)  # (N, 2): [u_ref, omega_ref]
    u_ref, w_ref = sig[:, 0], sig[:, 1]
    na = robot.na
    v_ref = np.zeros((len(t), 2 + na))
    v_ref[:, 0], v_ref[:, 1] = u_ref, w_ref
    builder = DiagramBuilder()
    r = builder.AddSystem(robot.diagram)
    src = builder.AddNamedSystem(
        "excitation", TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, v_ref.T)))
    builder.Connect(src.get_output_port(), r.GetInputPort("v_ref"))
    log_v = LogVectorOutput(r.GetOutputPort("v"), builder, dt)
    diagram = builder.Build()
    sim = Simulator(diagram)
    if theta is None:
        theta = robot.kinematics.optimal_arm_configuration()[0]
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (na,):
        raise ValueError(f"theta = {theta.tolist()}: needs {na} values (the model "
                         f"{config.model_url!r} has {na} arm joints)")
    q0 = np.zeros(3 + na)
    q0[3:] = theta
    robot.set_initial_state(sim.get_mutable_context(), q0)
    if added_platform_inertia is not None:
        body = robot.indices.platform_body
        inertia = body.default_spatial_inertia()
        inertia += added_platform_inertia
        body.SetSpatialInertiaInBodyFrame(
            robot.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), inertia)
    sim.AdvanceTo(duration)
    log = log_v.FindLog(sim.get_context())
    tv = log.sample_times()
    v = log.data().T
    ref = np.column_stack([np.interp(tv, t, v_ref[:, k]) for k in range(2)])
    return identify_platform_chi(tv, v[:, :2], ref)


def cache_folder() -> Path:
    """Where identified chi are kept: ``$DRAKE_MM_CACHE``, else
    ``$XDG_CACHE_HOME/drake_mm``, else ``~/.cache/drake_mm``; a ``chi`` folder in it."""
    root = os.environ.get("DRAKE_MM_CACHE")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = str(Path(xdg) / "drake_mm") if xdg else str(Path.home() / ".cache" / "drake_mm")
    return Path(root) / "chi"


def _model_bytes(config: RobotConfig, kinematics) -> bytes:
    """The model file's bytes (the URL's text where it is not a readable file)."""
    from drake_mm.robot.packages import model_file_of

    path = model_file_of(config.model_url)
    if path is not None and path.is_file():
        return path.read_bytes()
    return config.model_url.encode()


def identified_chi(config: RobotConfig, kinematics, theta) -> tuple:
    """(chi, source): chi of ``config``'s robot with the arm held at ``theta``, from the
    cache or identified now (:func:`identify_robot_chi`, :data:`IDENTIFY_DURATION` s,
    seed 0) and kept; source names the cache file."""
    from pydrake.common.yaml import yaml_dump_typed

    from drake_mm import __version__

    theta = [round(float(x), 12) for x in theta]
    digest = hashlib.sha256()
    for part in (_model_bytes(config, kinematics), yaml_dump_typed(config).encode(),
                 json.dumps(theta).encode(), __version__.encode(),
                 str(IDENTIFY_DURATION).encode()):
        digest.update(hashlib.sha256(part).digest())
    path = cache_folder() / f"{digest.hexdigest()[:32]}.json"
    try:
        data = json.loads(path.read_text())
        chi = [float(x) for x in data["chi"]]
        if len(chi) == 6 and all(np.isfinite(chi)):
            return chi, str(path)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    result = identify_robot_chi(config, duration=IDENTIFY_DURATION, theta=theta)
    chi = [float(x) for x in result.chi]
    try:
        from drake_mm.common.atomic import OutputError, write_text

        path.parent.mkdir(parents=True, exist_ok=True)
        write_text(path, json.dumps({"chi": chi, "rms_residual": float(
            result.rms_residual), "model_url": config.model_url, "theta": theta}) + "\n")
    except (OSError, OutputError):
        pass  # a cache that cannot be written: identified again next time
    return chi, str(path)
