"""Benchmark: the robot subsystem alone under a constant v_ref.

Prints the wall time and real-time factor of simulating the plant, the low-level
velocity loops and the sensors for a given simulated time (default 60 s).  This
is the baseline the full closed loop is measured against.

    python benchmarks/robot_alone.py [--duration 60] [--repeats 3]
                                     [--implementation symbolic|python|both]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_mm.common.law_blocks import IMPLEMENTATIONS
from drake_mm.robot.kinematics import MobileManipulatorKinematics
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import RobotConfig, Scenario


def timed_advance(diagram, duration: float, simulator_config, set_state) -> float:
    """Wall seconds of ``Simulator.AdvanceTo(duration)`` on ``diagram`` (the build and
    ``Initialize`` not timed): ``simulator_config`` (default: the experiments') applied,
    ``set_state(root_context)`` called before ``Initialize``."""
    sim = Simulator(diagram)
    ApplySimulatorConfig(simulator_config or Scenario().simulator, sim)
    set_state(sim.get_mutable_context())
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(duration)
    return time.perf_counter() - start


def bare_plant_once(duration: float, config: RobotConfig, q0=(0, 0, 0, 0, 0.6065, -1.2346),
                    simulator_config=None) -> float:
    """Wall seconds of ``duration`` simulated seconds of the bare MultibodyPlant of the
    robot (the same model, step, contact approximation and plant configuration,
    :func:`~drake_mm.robot.subsystem.robot_plant_config`; no loops, no encoders, no
    controller; actuation held at zero): the floor of every closed loop here."""
    from pydrake.multibody.plant import AddMultibodyPlant

    from drake_mm.robot.kinematics import MobileManipulatorKinematics, load_options
    from drake_mm.robot.model import add_mobile_manipulator, finalize_indices
    from drake_mm.robot.subsystem import robot_plant_config

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(robot_plant_config(config), builder)
    options = MobileManipulatorKinematics(config.model_url, **config.model_options()).options
    base, instance, layout = add_mobile_manipulator(plant, config.model_url, base_damping=(
        config.rolling_resistance, config.rolling_resistance, config.yaw_friction),
        **load_options(options))
    plant.Finalize()
    indices = finalize_indices(plant, base, instance, layout,
                               end_effector_frame=config.end_effector_frame,
                               platform_body=config.platform_body)

    def set_state(root):
        context = plant.GetMyMutableContextFromRoot(root)
        plant.get_actuation_input_port().FixValue(context,
                                                  np.zeros(plant.num_actuated_dofs()))
        q_full = plant.GetPositions(context).copy()
        q_full[indices.q_index] = np.asarray(q0, dtype=float)
        plant.SetPositions(context, q_full)

    return timed_advance(builder.Build(), duration, simulator_config, set_state)


def run_once(duration: float, config: RobotConfig, v_ref=(0.5, 0.3, 0.1, 0.0, 0.0),
             q0=(0, 0, 0, 0, 0.6065, -1.2346), simulator_config=None, *,
             implementation: str = "symbolic", kinematics=None) -> float:
    """Wall seconds of ``duration`` simulated seconds of the robot under a constant v_ref.

    ``simulator_config`` defaults to the experiments' (the scenario's default);
    ``implementation`` of the robot's loops and encoders ("symbolic" or "python");
    ``kinematics`` a shared MobileManipulatorKinematics of the model (or None).
    """
    robot = make_robot(config, implementation=implementation, kinematics=kinematics)
    builder = DiagramBuilder()
    r = builder.AddSystem(robot.diagram)
    src = builder.AddSystem(ConstantVectorSource(np.asarray(v_ref, dtype=float)))
    builder.Connect(src.get_output_port(), r.GetInputPort("v_ref"))
    return timed_advance(builder.Build(), duration, simulator_config, lambda root: (
        robot.set_initial_state(root, np.asarray(q0, dtype=float))))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--implementation", choices=(*IMPLEMENTATIONS, "both"),
                        default="both", help="of the loops and encoders (default both)")
    parser.add_argument("--json", help="also write the figures (a list, one entry per "
                        "implementation) to this JSON file")
    args = parser.parse_args(argv)
    config = RobotConfig()
    kinematics = MobileManipulatorKinematics(config.model_url)
    implementations = (IMPLEMENTATIONS if args.implementation == "both"
                       else (args.implementation,))
    print(f"robot alone: {args.duration:.0f} s simulated, plant step "
          f"{config.time_step * 1e3:.1f} ms")
    results = []
    for implementation in implementations:
        walls = [run_once(args.duration, config, implementation=implementation,
                          kinematics=kinematics) for _ in range(args.repeats)]
        wall = float(np.median(walls))
        result = {
            "case": "robot alone, constant v_ref",
            "implementation": implementation,
            "simulated_s": args.duration,
            "plant_time_step_s": config.time_step,
            "wall_s_median": round(wall, 3),
            "wall_s_all": [round(w, 3) for w in walls],
            "real_time_factor": round(args.duration / wall, 2),
            "us_per_plant_step": round(1e6 * wall / (args.duration / config.time_step), 2),
            "machine": f"{platform.machine()}, {platform.python_implementation()} "
                       f"{platform.python_version()}",
        }
        print(f"  {implementation:8s} wall (median of {args.repeats}): {wall:.3f} s   "
              f"real-time factor: {result['real_time_factor']:.1f}   per plant step: "
              f"{result['us_per_plant_step']:.1f} us", flush=True)
        results.append(result)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return results


if __name__ == "__main__":
    main()
