"""Benchmark: what each piece around the plant costs per plant step, in one run.

Diagrams built by hand around the robot subsystem (no controller), each simulated for
the same time with the experiments' plant step and integrator; µs per plant step, the
median of ``--repeats`` interleaved repetitions:

- ``bare plant``: the bare MultibodyPlant of the robot (actuation held at zero);
- ``robot``: the robot subsystem (plant + low-level loops + encoders) under a constant
  v_ref;
- ``+ compensator``: the dynamic compensator (C++, the trajectory-tracking file's
  parameters) between a constant v_c and the robot;
- ``+ v_ref sink``: and the 1 ms logger of v_ref (the limit events);
- ``+ impedance filter``: and the impedance filter fed d, alpha held at 50 Hz by a
  ZeroOrderHold, as the range sensor holds its reading;
- ``+ trajectory reference``: and the trajectory reference (a C++ system of time) with
  nothing reading it: every C++ block of the trajectory-tracking loop, no Python system.
  Its ratio to the bare plant is printed: the floor of the full closed loop as built
  here (the Python blocks, controller, range sensor and watchdog, come on top);
- ``robot + N empty Python systems``: LeafSystems written in Python with one output that
  nothing reads: the Simulator's cost of a Python system merely being in the diagram.

    python benchmarks/framework_costs.py [--duration 10] [--repeats 3] [--json FILE]
"""

import argparse
import json
import platform
import statistics
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, ZeroOrderHold
# benchmarks/robot_alone.py, beside this script
from robot_alone import bare_plant_once, timed_advance

from drake_mm.common.law_blocks import set_initial_state
from drake_mm.control.systems.dynamic_compensator import make_dynamic_compensator, robot_terms
from drake_mm.control.systems.impedance_filter import make_impedance_filter
from drake_mm.control.systems.references import make_trajectory_reference
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.curves import make_trajectory
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.robot.subsystem import make_robot


class EmptyPythonSystem(LeafSystem):
    """One output port that nothing reads."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("y", 1, lambda context, out: out.SetFromVector([0.0]),
                                     prerequisites_of_calc={self.nothing_ticket()})


def simulate(sc, duration, *, compensator=False, sink=False, impedance=False, reference=False,
             empty=0):
    builder = DiagramBuilder()
    robot = make_robot(sc.robot)
    r = builder.AddSystem(robot.diagram)
    v_c = builder.AddSystem(ConstantVectorSource(np.array([0.2, 0.1, 0.0, 0.0, 0.0])))
    if compensator:
        comp = builder.AddSystem(make_dynamic_compensator(
            sc.compensator, sc.compensator.initial_chi_hat(sc.chi_true), robot.na,
            **robot_terms(sc.robot, robot.kinematics, sc.controller.theta_d)))
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(2 + robot.na)))
        builder.Connect(v_c.get_output_port(), comp.GetInputPort("v_c"))
        builder.Connect(zero.get_output_port(), comp.GetInputPort("v_c_dot"))
        builder.Connect(r.GetOutputPort("v"), comp.GetInputPort("v"))
        builder.Connect(r.GetOutputPort("q"), comp.GetInputPort("q"))
        builder.Connect(comp.GetOutputPort("v_ref"), r.GetInputPort("v_ref"))
        if sink:
            LogVectorOutput(comp.GetOutputPort("v_ref"), builder, sc.robot.time_step)
    else:
        builder.Connect(v_c.get_output_port(), r.GetInputPort("v_ref"))
    if impedance:
        f = builder.AddSystem(make_impedance_filter(sc.obstacle_avoidance))
        for name, value in (("d", 10.0), ("alpha", 0.0)):
            source = builder.AddSystem(ConstantVectorSource(np.array([value])))
            hold = builder.AddSystem(ZeroOrderHold(sc.sensor.period, 1))
            builder.Connect(source.get_output_port(), hold.get_input_port())
            builder.Connect(hold.get_output_port(), f.GetInputPort(name))
    if reference:
        builder.AddSystem(make_trajectory_reference(make_trajectory(sc.reference)))
    for _ in range(empty):
        builder.AddSystem(EmptyPythonSystem())
    diagram = builder.Build()

    def set_state(root):
        robot.set_initial_state(root, np.asarray(sc.initial_q, dtype=float))
        if compensator:
            set_initial_state(diagram.GetSubsystemByName("dynamic_compensator"), root)

    return timed_advance(diagram, duration, sc.simulator, set_state)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    sc = load_scenario(SCENARIOS_DIR / "trajectory_tracking.yaml")
    D = args.duration
    cases = {
        "bare plant": lambda: bare_plant_once(D, sc.robot, q0=sc.initial_q,
                                              simulator_config=sc.simulator),
        "robot": lambda: simulate(sc, D),
        "+ compensator": lambda: simulate(sc, D, compensator=True),
        "+ v_ref sink": lambda: simulate(sc, D, compensator=True, sink=True),
        "+ impedance filter": lambda: simulate(sc, D, compensator=True, sink=True,
                                               impedance=True),
        "+ trajectory reference": lambda: simulate(sc, D, compensator=True, sink=True,
                                                   impedance=True, reference=True),
        "robot + 1 empty Python system": lambda: simulate(sc, D, empty=1),
        "robot + 4 empty Python systems": lambda: simulate(sc, D, empty=4),
    }
    walls = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, run in cases.items():
            walls[name].append(run())
    steps = D / sc.robot.time_step
    rows = []
    print(f"{'case':34s} {'us/step':>8s}")
    for name in cases:
        us = 1e6 * statistics.median(walls[name]) / steps
        rows.append({"case": name, "us_per_plant_step": round(us, 2),
                     "walls": walls[name]})
        print(f"{name:34s} {us:8.1f}", flush=True)
    us = {row["case"]: row["us_per_plant_step"] for row in rows}
    floor = us["+ trajectory reference"] / us["bare plant"]
    print(f"every C++ block of the loop, no Python system: {floor:.2f} x the bare plant "
          f"(the floor of the full closed loop as built; its target: <= 2.0 x)")
    result = {"machine": f"{platform.machine()}, Python {platform.python_version()}",
              "duration_s": D, "repeats": args.repeats, "cases": rows,
              "cpp_blocks_ratio_to_bare": round(floor, 3)}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
