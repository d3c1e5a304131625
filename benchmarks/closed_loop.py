"""Benchmark: the closed loop against the plant alone, in one process and one run.

Cases, each simulated for the same time (default 60 s), wall time the median of
``--repeats`` runs (figures and Meshcat off):

(0) the bare MultibodyPlant of the robot (same model, step and contact approximation; no
    loops, no encoders, no controller): the floor, ``ratio_to_bare`` is against it;
(a) the robot subsystem (plant + low-level loops + encoders) under a constant v_ref
    (same plant, step and integrator as the experiments), ``ratio_to_robot``;
(b) each of the four paper scenarios in full;
(c) scaling: trajectory tracking for twice the time; obstacle avoidance with ten
    obstacles instead of one.

Per case it prints the wall seconds, the real-time factor and the ratios to (0) and (a),
and,
from one extra instrumented run, the number of calls and the time spent in each of
the Python LeafSystems (C++ blocks are not instrumented).  Then the wall time of one
control cycle (reference + kinematic controller + compensator, called directly
outside the Simulator): median and 99th percentile over 10 000 cycles.

    python benchmarks/closed_loop.py [--duration 60] [--repeats 3] [--json out.json]
"""

import argparse
import json
from collections import Counter
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from robot_alone import bare_plant_once, run_once  # benchmarks/robot_alone.py, beside this script

from drake_mm.analysis.profiling import CLASSES, SystemProfiler
from drake_mm.control.laws.compensation import (
    chi_hat_derivative,
    compensation_law,
    platform_regressor,
    sigma_term,
)
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.collisions import CollisionMonitor
from drake_mm.pipeline.curves import make_trajectory
from drake_mm.pipeline.guards import Watchdog
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import prepare_run, simulate
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import Obstacle

EXPERIMENTS = SCENARIOS_DIR  # the packaged scenario files
PAPER = ["point_stabilization", "trajectory_tracking", "path_following", "obstacle_avoidance"]


def bare_robot(duration: float, scenario) -> float:
    """The robot alone, with the scenario's plant, start and integrator."""
    return run_once(duration, scenario.robot, v_ref=[0.2, 0.1, 0.0, 0.0, 0.0],
                    q0=scenario.initial_q, simulator_config=scenario.simulator)


def bare_plant(duration: float, scenario) -> float:
    """The bare MultibodyPlant of the robot, the scenario's step and start."""
    return bare_plant_once(duration, scenario.robot, q0=scenario.initial_q,
                           simulator_config=scenario.simulator)


def closed_loop(scenario, collision_checks: str = "batched") -> float:
    """Wall seconds of one run of ``scenario`` (``collision_checks`` as for
    :func:`drake_mm.pipeline.simulation.prepare_run`)."""
    _, wall, error = simulate(prepare_run(scenario, collision_checks=collision_checks),
                              progress=False)
    if error:
        raise RuntimeError(f"{scenario.name}: {error}")
    return wall


def interleaved_us_per_ms(names, wall_of, repeats: int, duration: float):
    """Each of ``names`` run ``repeats`` times, interleaved (every name once, then again
    ...), ``wall_of(name)`` giving one run's wall seconds for ``duration`` simulated s:
    (the walls by name, the median wall per simulated millisecond in us by name)."""
    walls = {name: [] for name in names}
    for rep in range(repeats):
        for name in names:
            walls[name].append(wall_of(name))
        print(f"repetition {rep + 1}/{repeats} done", file=sys.stderr, flush=True)
    return walls, {n: 1e3 * statistics.median(w) / duration for n, w in walls.items()}


def ten_obstacles(scenario):
    """The obstacle scenario with nine more obstacles beside the path (ours)."""
    extra = [Obstacle(shape="cylinder" if k % 2 else "box", position=[0.9 * k, 2.4 - 4.8 * (k % 2)],
                      radius=0.15, size=[0.3, 0.3], height=0.25) for k in range(1, 10)]
    scenario.obstacles = list(scenario.obstacles) + extra
    return scenario


def load(name, duration):
    sc = load_scenario(EXPERIMENTS / f"{name}.yaml")
    sc.duration = duration
    return sc


def control_cycle_times(n: int = 10000) -> dict:
    """Wall time of reference + kinematic controller (eq. 8 with its exact rate, as the
    loop's controller samples it) + compensator, called directly."""
    sc = load("trajectory_tracking", 60.0)
    robot = make_robot(sc.robot)
    traj = make_trajectory(sc.reference)
    controller = KinematicController(robot.kinematics, sc.controller)
    p = sc.compensator
    H, K_v, L_v = (np.asarray(x, float) for x in (p.H, p.K_v, p.L_v))
    gamma, Gamma = np.asarray(p.gamma, float), np.asarray(p.Gamma, float)
    chi_hat = p.initial_chi_hat(sc.chi_true)
    rng = np.random.default_rng(0)
    q = np.array(sc.initial_q, dtype=float)
    v = np.zeros(robot.na + 2)
    v_obs = np.zeros(2)
    T = sc.controller.period
    times = np.empty(n)
    clock = time.perf_counter
    for k in range(n):
        t = k * T
        q[:3] += rng.normal(scale=1e-3, size=3)
        v[:2] = rng.normal(scale=0.1, size=2)
        start = clock()
        h_d, v_hd, a_hd = traj.value(t), traj.derivative(t), traj.acceleration(t)  # ref.
        v_c, h_tilde, w, scaled, damped, v_c_dot = controller.compute_with_rate(
            q, h_d, v_hd, v_obs, a_hd)                                # eq. 8, exact rate
        v_tilde = v_c[:2] - v[:2]                                            # eq. 26
        sigma = sigma_term(v_c_dot[:2], v_tilde, K_v, L_v)                   # eq. 28
        Phi = platform_regressor(v, v_c, sigma)
        v_ref = compensation_law(Phi, chi_hat)                               # eq. 29
        chi_hat = chi_hat + T * chi_hat_derivative(Phi, H, v_tilde, gamma, Gamma,
                                                   chi_hat)                   # eq. 30
        times[k] = clock() - start
        del v_ref, h_tilde, w, scaled, damped
    return {"cycles": n, "median_us": round(1e6 * float(np.median(times)), 1),
            "p99_us": round(1e6 * float(np.percentile(times, 99)), 1)}


def cpp_block_costs(n: int = 20000) -> dict:
    """us per call of the C++ blocks that run at plant rate, outside the Simulator.

    Inside a run each is called about twice (outputs) and once (derivatives) per plant
    step; the Simulator's own overhead per call is not included.
    """
    from drake_mm.control.systems.dynamic_compensator import (
        make_dynamic_compensator,
        robot_terms,
    )
    from drake_mm.common.law_blocks import default_context
    from drake_mm.control.systems.impedance_filter import make_impedance_filter
    from drake_mm.robot.low_level_loops import make_arm_gravity_feedforward

    sc = load("trajectory_tracking", 60.0)
    robot = make_robot(sc.robot)
    comp = make_dynamic_compensator(sc.compensator,
                                    sc.compensator.initial_chi_hat(sc.chi_true), 3,
                                    **robot_terms(sc.robot, robot.kinematics,
                                                  sc.controller.theta_d))
    z_inv = make_impedance_filter(sc.obstacle_avoidance).GetSubsystemByName(
        "impedance_filter_law")
    loops = robot.diagram.GetSubsystemByName("low_level_velocity_loops")
    pi_loops = loops.GetSubsystemByName("low_level_velocity_loops_law")
    # the block a long arm's loops read (the 3-joint arm has its gravity in the loops' law)
    gravity = make_arm_gravity_feedforward(robot.kinematics)
    rng = np.random.default_rng(0)
    out = {}
    for name, system in (("adaptive compensator", comp), ("impedance filter", z_inv),
                         ("PI loops and grip", pi_loops), ("gravity feed-forward", gravity)):
        kinds = Counter(type(s).__name__
                        for s in getattr(system, "GetSystems", lambda: [system])())
        # the C++ systems the law became
        label = f"{name} ({' + '.join(f'{n} {k}' if n > 1 else k for k, n in kinds.items())})"
        ctx = default_context(system) if hasattr(system, "block") else \
            system.CreateDefaultContext()
        for i in range(system.num_input_ports()):
            system.get_input_port(i).FixValue(ctx, rng.uniform(-0.5, 0.5,
                                                               system.get_input_port(i).size()))
        output = system.AllocateOutput()
        start = time.perf_counter()
        for _ in range(n):
            ctx.SetTime(ctx.get_time() + 1e-6)  # a new time: nothing cached is reused
            system.CalcOutput(ctx, output)
        t_out = (time.perf_counter() - start) / n
        t_der = None
        if ctx.num_continuous_states():
            derivatives = system.AllocateTimeDerivatives()
            start = time.perf_counter()
            for _ in range(n):
                ctx.SetTime(ctx.get_time() + 1e-6)
                system.CalcTimeDerivatives(ctx, derivatives)
            t_der = (time.perf_counter() - start) / n
        out[label] = {"output_us": round(1e6 * t_out, 2),
                      "derivatives_us": None if t_der is None else round(1e6 * t_der, 2)}
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", default=None, help="write the results here")
    parser.add_argument("--no-profile", action="store_true",
                        help="wall times only: no instrumented run, control cycle or "
                             "per-block costs")
    args = parser.parse_args(argv)
    D, R = args.duration, args.repeats
    base_sc = load("trajectory_tracking", D)
    cases = [("(0) bare MultibodyPlant", None, lambda: bare_plant(D, base_sc), D),
             ("(a) robot alone, constant v_ref", None, lambda: bare_robot(D, base_sc), D)]
    cases += [(f"(b) {n}", lambda n=n: load(n, D), None, D) for n in PAPER]
    cases += [("(c) trajectory_tracking, 2x time", lambda: load("trajectory_tracking", 2 * D),
               None, 2 * D),
              ("(c) obstacle_avoidance, 10 obstacles",
               lambda: ten_obstacles(load("obstacle_avoidance", D)), None, D)]
    # Repetitions are interleaved (every case once, then again ...): a slow spell of the
    # shared machine then spreads over all cases instead of spoiling one case's median.
    walls = {label: [] for label, *_ in cases}
    for rep in range(R):
        for label, make, direct, _ in cases:
            walls[label].append(direct() if direct else closed_loop(make()))
        print(f"repetition {rep + 1}/{R} done", file=sys.stderr, flush=True)
    print(f"{'case':42s} {'sim s':>6s} {'wall s':>8s} {'RTF':>6s} {'x (0)':>6s} {'x (a)':>6s}",
          flush=True)
    rows = []
    for label, make, direct, simulated in cases:
        wall = statistics.median(walls[label])
        # Ratios from the repetitions run side by side (same round), then the median:
        # robust to the machine slowing down for a while.
        ratio = statistics.median(w / b for w, b in zip(walls[label], walls[cases[0][0]]))
        to_robot = statistics.median(w / b for w, b in zip(walls[label], walls[cases[1][0]]))
        row = {"case": label, "simulated_s": simulated, "wall_s": wall, "walls": walls[label],
               "real_time_factor": simulated / wall, "ratio_to_bare": ratio,
               "ratio_to_robot": to_robot}
        print(f"{label:42s} {simulated:6.0f} {wall:8.3f} {row['real_time_factor']:6.1f} "
              f"{row['ratio_to_bare']:6.2f} {to_robot:6.2f}", flush=True)
        if make is not None and not args.no_profile:
            with SystemProfiler(CLASSES + (CollisionMonitor, Watchdog)) as prof:
                closed_loop(make())
            row["python_systems"] = prof.table()
            for name, st in row["python_systems"].items():
                each = ", ".join(f"{k} {n}" for k, n in st["callbacks"].items())
                print(f"      {name:28s} {st['calls']:8d} calls {st['seconds']:8.3f} s "
                      f"({st['us_per_call']:.1f} us/call; {each})", flush=True)
            ctrl = row["python_systems"].get("KinematicController")
            if ctrl:
                samples = ctrl["callbacks"].get("_Update", 0)
                row["controller_us_per_sample"] = round(1e6 * ctrl["seconds"] / samples, 1)
                print(f"      kinematic controller: {samples} samples, "
                      f"{row['controller_us_per_sample']} us per sample (all its callbacks)",
                      flush=True)
        rows.append(row)

    by = {r["case"]: r for r in rows}

    def paired(a, b):
        return statistics.median(x / y for x, y in zip(by[a]["walls"], by[b]["walls"]))

    linear = paired("(c) trajectory_tracking, 2x time", "(b) trajectory_tracking")
    obstacles = paired("(c) obstacle_avoidance, 10 obstacles", "(b) obstacle_avoidance")
    cycle = cpp = None
    if not args.no_profile:
        cycle = control_cycle_times()
        cpp = cpp_block_costs()
        print("\nC++ blocks at plant rate (per call from Python, outside the Simulator):")
        for label, st in cpp.items():
            der = ("" if st["derivatives_us"] is None
                   else f", derivatives {st['derivatives_us']} us")
            print(f"      {label:42s} output {st['output_us']} us{der}")
    print(f"\ntwice the simulated time costs {linear:.2f} x   (target <= 2.1)")
    print(f"ten obstacles instead of one cost {obstacles:.2f} x   (target <= 1.2)")
    if cycle:
        print(f"one control cycle (reference + kinematic controller + compensator), "
              f"{cycle['cycles']} cycles: median {cycle['median_us']} us, "
              f"p99 {cycle['p99_us']} us   (target median <= 200 us)")
    worst = max(by[f"(b) {n}"]["ratio_to_bare"] for n in PAPER)
    rtf = min(by[f"(b) {n}"]["real_time_factor"] for n in PAPER)
    robot = by["(a) robot alone, constant v_ref"]["ratio_to_bare"]
    print(f"robot subsystem: {robot:.2f} x the bare plant (target <= 1.5)")
    print(f"paper scenarios: worst ratio to the bare plant {worst:.2f} x (target <= 4.0), "
          f"lowest real-time factor {rtf:.1f}")
    result = {
        "machine": {"machine": platform.machine(), "cpus": os.cpu_count(),
                    "python": platform.python_version(), "platform": platform.platform()},
        "duration_s": D, "repeats": R, "cases": rows, "twice_time_ratio": linear,
        "ten_obstacles_ratio": obstacles, "control_cycle": cycle, "cpp_blocks": cpp,
        "worst_ratio_to_bare": worst, "lowest_real_time_factor": rtf,
        "robot_ratio_to_bare": robot,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
