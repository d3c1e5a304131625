"""Identifying the true chi of the simulated robot (the velocity-input model (3)).

The paper's "30 % error in the model parameters" needs the true parameters of
the robot the controller drives.  As was done on the real Pioneers, chi is
identified by least squares with the compensator's own regressor from the
robot's responses to a rich velocity-reference signal: here the robot subsystem
(plant + low-level loops) is simulated under that signal, arm held still.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_mm.control.laws.identification import (
    excitation_signal,
    identify_platform_chi,
)
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import RobotConfig


def identify_robot_chi(config: RobotConfig | None = None, *, duration: float = 40.0,
                       seed: int = 0, theta=None, sample_period=None,
                       payload=None):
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
    payload : a :class:`drake_mm.faults.PayloadFault` carried during the whole
        experiment (its times are ignored), or None.

    Returns
    -------
    drake_mm.control.laws.identification.PlatformIdentification
        ``chi``, ``rms_residual`` (m/s, rad/s) and ``residual_per_channel``.
    """
    config = config or RobotConfig()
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
    if payload is not None and payload.mass > 0:
        from drake_mm.pipeline.faults import payload_inertia

        body = robot.indices.platform_body
        inertia = body.default_spatial_inertia()
        inertia += payload_inertia(payload.mass, payload.position)
        body.SetSpatialInertiaInBodyFrame(
            robot.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), inertia)
    sim.AdvanceTo(duration)
    log = log_v.FindLog(sim.get_context())
    tv = log.sample_times()
    v = log.data().T
    ref = np.column_stack([np.interp(tv, t, v_ref[:, k]) for k in range(2)])
    return identify_platform_chi(tv, v[:, :2], ref)


def robot_of_scenario(name_or_file):
    """(RobotConfig, theta) of a scenario file or packaged experiment name: its robot and
    the arm posture it holds (``controller.theta_d``, checked against the model)."""
    from pathlib import Path

    from drake_mm.experiments import experiment_path
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.validation import check_scenario

    path = Path(name_or_file)
    if not path.exists() and not path.suffix:
        path = experiment_path(str(name_or_file))
    scenario = load_scenario(path)
    check_scenario(scenario)
    return scenario.robot, np.asarray(scenario.controller.theta_d, dtype=float)


def main(argv=None):  # pragma: no cover - a command-line helper
    import argparse

    parser = argparse.ArgumentParser(description="Identify chi of the simulated robot")
    parser.add_argument("--duration", type=float, default=40.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--payload-mass", type=float, default=0.0,
                        help="kg carried on the platform during the experiment")
    parser.add_argument("--payload-position", type=float, nargs=3, default=[0.15, 0.0, 0.3])
    parser.add_argument("--scenario", default=None, metavar="FILE_OR_NAME",
                        help="identify the robot of this scenario (its robot section: "
                             "model and options; the arm held at its controller.theta_d); "
                             "default: the shipped 3-DOF robot at its manipulability optimum")
    args = parser.parse_args(argv)
    from drake_mm.schema import PayloadFault

    config, theta = robot_of_scenario(args.scenario) if args.scenario else (None, None)
    res = identify_robot_chi(config, duration=args.duration, seed=args.seed, theta=theta,
                             payload=PayloadFault(mass=args.payload_mass,
                                                  position=args.payload_position))
    if args.scenario:
        print(f"robot of {args.scenario}: {config.model_url}")
    print("chi =", np.array2string(res.chi, precision=5, separator=", "))
    print(f"rms residual = {res.rms_residual:.5f} (u: {res.residual_per_channel[0]:.5f} m/s, "
          f"omega: {res.residual_per_channel[1]:.5f} rad/s)")


if __name__ == "__main__":  # pragma: no cover
    main()
