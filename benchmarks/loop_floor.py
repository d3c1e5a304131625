"""Benchmark: the floor of the shipped loop, its C++ part alone, against the bare plant.

Simulates, in one process, interleaved, each for the same simulated time:

- the bare MultibodyPlant of the robot (the floor of everything, as in closed_loop.py);
- the robot subsystem alone under a constant v_ref (plant, low-level loops, encoders);
- the robot and the shipped dynamic compensator (the trajectory run's: composite
  adaptation with the least-squares gain, the physical bound, the saturation), fed a
  constant v_c and v_c_dot = 0, with no Python block at all: the C++ part of the
  shipped loop at the plant's rate, which no Python optimisation can go below;
- the whole trajectory-tracking run (``prepare_run`` + ``simulate``: every block, the
  safety layer on, the logger, the watchdog).

Prints each case's wall time per simulated millisecond and its ratio to the bare plant
(the median of the ratios of repetitions run side by side), and writes them as JSON.

    python benchmarks/loop_floor.py [--duration 20] [--repeats 3]
        [--json benchmarks/loop_floor_results.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from closed_loop import bare_plant, bare_robot, closed_loop, load  # beside this script
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from robot_alone import timed_advance

from drake_mm.common.law_blocks import set_initial_state
from drake_mm.control.systems.dynamic_compensator import make_dynamic_compensator, robot_terms
from drake_mm.robot.subsystem import make_robot

HERE = Path(__file__).resolve().parent


def robot_and_compensator(duration: float, scenario) -> float:
    """Wall seconds of the robot with the scenario's compensator (C++ blocks only),
    under a constant v_c (the robot alone's v_ref) and v_c_dot = 0."""
    robot = make_robot(scenario.robot)
    na = robot.na
    comp = make_dynamic_compensator(
        scenario.compensator, scenario.compensator.initial_chi_hat(scenario.chi_true), na,
        **robot_terms(scenario.robot, robot.kinematics, scenario.controller.theta_d))
    builder = DiagramBuilder()
    r = builder.AddSystem(robot.diagram)
    c = builder.AddSystem(comp)
    v_c = builder.AddSystem(ConstantVectorSource(np.array([0.2, 0.1] + [0.0] * na)))
    v_c_dot = builder.AddSystem(ConstantVectorSource(np.zeros(2 + na)))
    builder.Connect(v_c.get_output_port(), c.GetInputPort("v_c"))
    builder.Connect(v_c_dot.get_output_port(), c.GetInputPort("v_c_dot"))
    builder.Connect(r.GetOutputPort("v"), c.GetInputPort("v"))
    builder.Connect(r.GetOutputPort("q"), c.GetInputPort("q"))
    builder.Connect(c.GetOutputPort("v_ref"), r.GetInputPort("v_ref"))
    diagram = builder.Build()

    def set_state(root):
        robot.set_initial_state(root, np.asarray(scenario.initial_q, dtype=float))
        set_initial_state(comp, root)

    return timed_advance(diagram, duration, scenario.simulator, set_state)


CASES = {
    "bare MultibodyPlant": bare_plant,
    "robot alone": bare_robot,
    "robot + compensator (C++ only)": robot_and_compensator,
    "trajectory_tracking, whole loop": lambda duration, sc: closed_loop(sc),
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=str(HERE / "loop_floor_results.json"))
    args = parser.parse_args(argv)
    walls = {name: [] for name in CASES}
    for rep in range(args.repeats):
        for name, case in CASES.items():
            walls[name].append(case(args.duration, load("trajectory_tracking", args.duration)))
        print(f"repetition {rep + 1}/{args.repeats} done", file=sys.stderr, flush=True)
    bare = walls["bare MultibodyPlant"]
    rows = {}
    print(f"{args.duration:g} s simulated, {args.repeats} interleaved repetitions")
    print(f"{'case':36s} {'us per sim. ms':>15s} {'x bare plant':>13s}")
    for name, w in walls.items():
        us = 1e3 * statistics.median(w) / args.duration
        ratio = statistics.median(x / b for x, b in zip(w, bare))
        rows[name] = {"walls_s": w, "us_per_ms": round(us, 1), "x_bare": round(ratio, 2)}
        print(f"{name:36s} {us:15.1f} {ratio:13.2f}")
    commit = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=HERE,
                            capture_output=True, text=True).stdout.strip()
    Path(args.json).write_text(json.dumps({
        "commit": commit, "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": platform.platform(), "duration_s": args.duration,
        "repeats": args.repeats, "cases": rows}, indent=1) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
