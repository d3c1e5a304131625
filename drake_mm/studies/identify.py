"""Identifying the true chi of the simulated robot (the velocity-input model (3)).

The paper's "30 % error in the model parameters" needs the true parameters of
the robot the controller drives.  As was done on the real Pioneers, chi is
identified by least squares with the compensator's own regressor from the
robot's responses to a rich velocity-reference signal: here the robot subsystem
(plant + low-level loops) is simulated under that signal, arm held still
(:mod:`drake_mm.robot.identification`); this module is its command line.
"""

from __future__ import annotations

import numpy as np

from drake_mm.robot.identification import identify_robot_chi as identify
from drake_mm.schema import RobotConfig


def identify_robot_chi(config: RobotConfig | None = None, *, duration: float = 40.0,
                       seed: int = 0, theta=None, sample_period=None,
                       payload=None):
    """:func:`drake_mm.robot.identification.identify_robot_chi`, with ``payload`` a
    :class:`drake_mm.schema.PayloadFault` carried during the whole experiment (its times
    are ignored), or None."""
    added = None
    if payload is not None and payload.mass > 0:
        from drake_mm.pipeline.faults import payload_inertia

        added = payload_inertia(payload.mass, payload.position)
    return identify(config, duration=duration, seed=seed, theta=theta,
                    sample_period=sample_period, added_platform_inertia=added)


def robot_of_scenario(name_or_file):
    """(RobotConfig, theta) of a scenario file or packaged experiment name: its robot and
    the arm posture it holds (``controller.theta_d``, checked against the model)."""
    from pathlib import Path

    from drake_mm.scenarios import experiment_path
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.resolve import resolve

    path = Path(name_or_file)
    if not path.exists() and not path.suffix:
        path = experiment_path(str(name_or_file))
    scenario = resolve(load_scenario(path)).scenario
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
    import sys

    from drake_mm.common.arguments import ArgumentError, check_arguments, non_negative, positive
    from drake_mm.schema import PayloadFault

    try:
        check_arguments(args, [("duration", positive), ("seed", non_negative),
                               ("payload_mass", non_negative)])
        config, theta = robot_of_scenario(args.scenario) if args.scenario else (None, None)
    except (ArgumentError, ValueError, FileNotFoundError) as err:
        print("drake-mm identify: " + " ".join(str(err).split()), file=sys.stderr)
        return 2
    res = identify_robot_chi(config, duration=args.duration, seed=args.seed, theta=theta,
                             payload=PayloadFault(mass=args.payload_mass,
                                                  position=args.payload_position))
    if args.scenario:
        print(f"robot of {args.scenario}: {config.model_url}")
    print("chi =", np.array2string(res.chi, precision=5, separator=", "))
    print(f"rms residual = {res.rms_residual:.5f} (u: {res.residual_per_channel[0]:.5f} m/s, "
          f"omega: {res.residual_per_channel[1]:.5f} rad/s)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
