"""drake_mm.pipeline.validation.check_scenario: every bad value is rejected before a run, naming
the field and the value; the CLI exits 2 without writing a run."""

import math
import subprocess
import sys

import numpy as np
import pytest

from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.validation import (
    ScenarioError,
    check_scenario,
    kinematics_for,
    platform_footprint,
)
from drake_mm.robot.facts import arm_height_range
from drake_mm.schema import Obstacle, Scenario

EXPERIMENTS = SCENARIOS_DIR  # the packaged scenario files


def base() -> Scenario:
    """The default scenario (trajectory tracking on the paper's curve), valid."""
    return Scenario()


def set_field(sc, path, value):
    """Set a dotted field ("controller.K", "reference.paper.z") on a scenario."""
    *parents, last = path.split(".")
    obj = sc
    for p in parents:
        obj = getattr(obj, p)
    setattr(obj, last, value)
    return sc


def assert_value_in(msg, value):
    assert str(value) in msg or f"{value:g}" in msg, f"{value!r} not in {msg!r}"


def rejected(sc, *needles, kinematics=None) -> str:
    with pytest.raises(ScenarioError) as info:
        check_scenario(sc, kinematics)
    msg = str(info.value)
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    return msg


# ----------------------------------------------------------------------------
# the valid files, the model's facts
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("path", sorted(EXPERIMENTS.glob("*.yaml")), ids=lambda p: p.stem)
def test_paper_experiments_pass(path):
    check_scenario(load_scenario(path))


def test_the_paper_experiment_files_are_there():
    from drake_mm.scenarios import PAPER_EXPERIMENTS

    names = {p.stem for p in EXPERIMENTS.glob("*.yaml")}
    assert len(PAPER_EXPERIMENTS) == 4 and set(PAPER_EXPERIMENTS) <= names


def test_default_scenario_passes_and_scenario_error_is_a_value_error(kinematics):
    check_scenario(base())
    check_scenario(base(), kinematics)
    assert issubclass(ScenarioError, ValueError)


def test_kinematics_is_built_once_per_model_url():
    url = Scenario().robot.model_url
    assert kinematics_for(url) is kinematics_for(url)


def test_height_range_comes_from_the_model(kinematics):
    z_min, z_max = arm_height_range(kinematics)
    # Brute force over the arm's limits with the plant's forward kinematics.
    lo, hi = kinematics.joint_limits()
    zs = [kinematics.h([0, 0, 0, 0, t2, t3])[2]
          for t2 in np.linspace(lo[1], hi[1], 73) for t3 in np.linspace(lo[2], hi[2], 105)]
    assert z_min <= min(zs) + 1e-12 and z_max >= max(zs) - 1e-12
    # The model: shoulder 0.49 m above the floor, l2 + l3 = 0.405 m, and the limits let
    # the arm point straight up and straight down (theta2 = +-pi/2 inside [-1.7, 1.9]).
    shoulder = kinematics.arm_points(np.zeros(6))[1, 2]
    assert shoulder == pytest.approx(0.49)
    assert z_min == pytest.approx(0.49 - 0.405, abs=1e-9)
    assert z_max == pytest.approx(0.49 + 0.405, abs=1e-9)


def test_footprint_comes_from_the_collision_geometry(kinematics):
    shapes, desc = platform_footprint(kinematics)
    assert desc == "0.508 x 0.497 m box"
    (kind, poly), = shapes
    assert kind == "poly"
    assert np.ptp(poly[:, 0]) == pytest.approx(0.508)
    assert np.ptp(poly[:, 1]) == pytest.approx(0.497)


# ----------------------------------------------------------------------------
# gains, limits, periods
# ----------------------------------------------------------------------------
GAINS = [
    ("controller.K", [0.12, -0.12, 0.12]),
    ("controller.L_K", [0.15, 0.15, 0.0]),
    ("controller.D", [0.14, 0.2, 0.02, -0.02, 0.02]),
    ("controller.L_D", [0.0, 1.0, 0.1, 0.1, 0.1]),
    ("controller.W", [1.0, 1.0, -1.0, 1.0, 1.0]),
    ("controller.k_v", [1.0, 0.0, 1.0]),
    ("controller.limits", [1.0, 2.0, 1.5, 1.5, -1.5]),
    ("compensator.H", [33.4, -16.7]),
    ("compensator.K_v", [0.0, 10.0]),
    ("compensator.L_v", [1.0, -2.0]),
    ("compensator.gamma", [2, 2, 2, 0, 2, 2]),
    ("compensator.Gamma", [0.001, -0.001, 0.001, 0.001, 0.001, 0.001]),
]


@pytest.mark.parametrize("field,value", GAINS, ids=[g[0] for g in GAINS])
def test_gain_diagonals_must_be_positive(field, value):
    sc = set_field(base(), field, value)
    bad = [v for v in value if v <= 0][0]
    assert_value_in(rejected(sc, f"{field} = "), float(bad))


def test_gains_with_wrong_size_name_the_field():
    rejected(set_field(base(), "controller.D", [0.14, 0.2, 0.02]), "controller.D",
             "needs 5 values")


def test_gamma_zero_leakage_is_allowed():
    check_scenario(set_field(base(), "compensator.Gamma", [0.0] * 6))


PERIODS = [
    ("controller.period", 0.0), ("controller.period", 120.0),
    ("sensor.period", -0.02), ("sensor.period", 61.0),
    ("log_period", 0.0), ("log_period", 100.0),
    ("robot.time_step", 0.0), ("robot.time_step", 61.0),
    ("simulator.max_step_size", 70.0),
    ("duration", -1.0),
]


@pytest.mark.parametrize("field,value", PERIODS, ids=[f"{f}={v}" for f, v in PERIODS])
def test_periods_positive_and_not_longer_than_the_run(field, value):
    sc = set_field(base(), field, value)
    assert_value_in(rejected(sc, f"{field} = "), value)


def test_sensor_range_must_be_positive():
    rejected(set_field(base(), "sensor.max_range", 0.0), "sensor.max_range = 0")


# ----------------------------------------------------------------------------
# reachability
# ----------------------------------------------------------------------------
def test_point_target_above_the_arm_is_rejected_with_the_range():
    sc = base()
    sc.reference.problem = "point_stabilization"
    sc.reference.target = [3.0, -2.0, 1.5]
    msg = rejected(sc, "reference.target = [3, -2, 1.5]", "z = 1.5 m",
                   "outside the arm's reach 0.085 .. 0.895 m")
    assert "Traceback" not in msg


def test_point_target_below_the_arm_is_rejected():
    sc = base()
    sc.reference.problem = "point_stabilization"
    sc.reference.target = [3.0, -2.0, 0.05]
    rejected(sc, "reference.target", "z = 0.05 m", "0.085 .. 0.895")


def test_point_target_at_the_edge_of_reach_is_accepted():
    sc = base()
    sc.reference.problem = "point_stabilization"
    sc.reference.target = [3.0, -2.0, 0.895]
    sc.initial_q = [2.5, -2.0, 0.0, 0.0, 0.6065, -1.2346]  # within guards.max_error of it
    check_scenario(sc)


def test_paper_trajectory_out_of_reach():
    sc = set_field(base(), "reference.paper.z", 1.2)
    rejected(sc, "reference.paper.z = 1.2", "0.085 .. 0.895")


def waypoint_trajectory(points, times):
    sc = base()
    sc.reference.curve = "waypoints"
    sc.reference.waypoints = points
    sc.reference.waypoint_times = times
    sc.duration = 30.0
    return sc


def test_waypoint_trajectory_with_a_waypoint_out_of_reach():
    sc = waypoint_trajectory([[0, 0, 0.5], [1, 0, 1.0], [2, 0, 0.5]], [0, 10, 20])
    rejected(sc, "reference.waypoints[1] = [1, 0, 1]", "z = 1 m", "0.085 .. 0.895")


def test_waypoint_trajectory_overshooting_between_waypoints():
    # Every waypoint is reachable, the cubic spline between them is not: sampled in time.
    sc = waypoint_trajectory([[0, 0, 0.85], [1, 0, 0.89], [2, 0, 0.2], [3, 0, 0.89]],
                             [0, 1, 2, 3])
    msg = rejected(sc, "reference.waypoints (trajectory at t = ", "outside the arm's reach")
    assert "0.085 .. 0.895" in msg


def test_valid_waypoint_trajectory_passes():
    check_scenario(waypoint_trajectory([[0, 0, 0.5], [1, 0, 0.6], [2, 0, 0.5]], [0, 10, 20]))


def test_paper_path_out_of_reach():
    sc = load_scenario(EXPERIMENTS / "path_following.yaml")
    sc.reference.paper.z = 0.05
    rejected(sc, "reference.paper.z = 0.05", "z = 0.05 m", "0.085 .. 0.895")


def waypoint_path(points):
    sc = load_scenario(EXPERIMENTS / "path_following.yaml")
    sc.reference.curve = "waypoints"
    sc.reference.waypoints = points
    return sc


def test_waypoint_path_out_of_reach():
    rejected(waypoint_path([[0, 0, 0.5], [1, 0, 0.5], [2, 1, 2.0]]),
             "reference.waypoints[2] = [2, 1, 2]", "z = 2 m", "0.085 .. 0.895")


def test_waypoint_path_spline_out_of_reach_between_points():
    # Every waypoint reachable; the spline rises to about 0.965 m between the middle two.
    msg = rejected(waypoint_path([[0, 0, 0.8], [0.05, 0, 0.89], [0.5, 0, 0.89],
                                  [0.55, 0, 0.3]]), "reference.waypoints (path at s = ")
    assert "outside the arm's reach" in msg


# ----------------------------------------------------------------------------
# NaN / inf, malformed paths and trajectories
# ----------------------------------------------------------------------------
def test_nan_in_target():
    sc = base()
    sc.reference.target = [3.0, float("nan"), 0.5]
    rejected(sc, "reference.target", "nan")


def test_nan_in_waypoints():
    sc = waypoint_trajectory([[0, 0, 0.5], [1, float("nan"), 0.5], [2, 0, 0.5]], [0, 1, 2])
    rejected(sc, "reference.waypoints[1] = [1, nan, 0.5]", "finite")


def test_inf_in_waypoints_of_an_unused_curve_is_still_rejected():
    sc = base()
    sc.reference.waypoints = [[0, 0, math.inf]]
    rejected(sc, "reference.waypoints[0]", "inf")


@pytest.mark.parametrize("name", ["a", "b", "period_factor", "z"])
def test_non_finite_paper_curve_parameters(name):
    sc = set_field(base(), f"reference.paper.{name}", float("inf") if name != "b"
                   else float("nan"))
    rejected(sc, f"reference.paper.{name} = ", "finite")


def test_paper_period_factor_must_be_positive():
    rejected(set_field(base(), "reference.paper.period_factor", 0.0),
             "reference.paper.period_factor = 0", "> 0")


def test_nan_in_waypoint_times():
    sc = waypoint_trajectory([[0, 0, 0.5], [1, 0, 0.5], [2, 0, 0.5]], [0, float("nan"), 2])
    rejected(sc, "reference.waypoint_times", "nan")


def test_path_with_a_single_point():
    rejected(waypoint_path([[1, 0, 0.5]]), "reference.waypoints = [[1, 0, 0.5]]",
             "at least two distinct points", "got 1 distinct")


def test_path_with_zero_length():
    rejected(waypoint_path([[1, 0, 0.5], [1, 0, 0.5], [1, 0, 0.5]]), "reference.waypoints",
             "at least two distinct points", "length 0 m")


def test_path_with_no_points():
    rejected(waypoint_path([]), "reference.waypoints = []", "at least two distinct points")


def test_paper_path_of_zero_length():
    sc = load_scenario(EXPERIMENTS / "path_following.yaml")
    sc.reference.paper.a = 0.0
    sc.reference.paper.b = 0.0
    rejected(sc, "reference.paper", "zero length")


@pytest.mark.parametrize("s_range", [[10.0, 10.0], [5.0, 1.0], [0.0]])
def test_paper_path_s_range(s_range):
    sc = load_scenario(EXPERIMENTS / "path_following.yaml")
    sc.reference.s_range = s_range
    rejected(sc, "reference.s_range = ", "s_min < s_max")


def test_path_speed_must_be_positive():
    sc = load_scenario(EXPERIMENTS / "path_following.yaml")
    sc.reference.v_P = 0.0
    rejected(sc, "reference.v_P = 0", "> 0")


def test_waypoint_times_not_strictly_increasing():
    sc = waypoint_trajectory([[0, 0, 0.5], [1, 0, 0.5], [2, 0, 0.5]], [0, 5, 5])
    rejected(sc, "reference.waypoint_times = [0, 5, 5]", "strictly increasing",
             "waypoint_times[2] = 5")


def test_waypoint_times_not_matching_the_waypoints():
    sc = waypoint_trajectory([[0, 0, 0.5], [1, 0, 0.5], [2, 0, 0.5]], [0, 5])
    rejected(sc, "reference.waypoint_times = [0, 5]", "one time per waypoint",
             "3 waypoints, 2 times")


def test_waypoint_trajectory_needs_three_points():
    sc = waypoint_trajectory([[0, 0, 0.5], [1, 0, 0.5]], [0, 5])
    rejected(sc, "reference.waypoints", "at least 3 points")


# ----------------------------------------------------------------------------
# obstacles at the start pose
# ----------------------------------------------------------------------------
def with_obstacles(*obstacles, q=(0.0, 0.0, 0.0)):
    sc = base()
    sc.initial_q = [*q, 0.0, 0.6065, -1.2346]
    sc.obstacles = list(obstacles)
    return sc


def test_cylinder_on_the_start_pose():
    sc = with_obstacles(Obstacle("cylinder", [0.1, 0.0], radius=0.15))
    rejected(sc, "obstacles[0].position = [0.1, 0]", "overlaps the platform's footprint",
             "0.508 x 0.497 m box")


def test_cylinder_touching_an_edge_from_outside():
    # Half length 0.254 m: a cylinder of radius 0.1 at x = 0.34 overlaps, at 0.36 not.
    rejected(with_obstacles(Obstacle("cylinder", [0.34, 0.0], radius=0.1)),
             "obstacles[0].position")
    check_scenario(with_obstacles(Obstacle("cylinder", [0.36, 0.0], radius=0.1)))


def test_cylinder_near_a_corner_uses_the_circle_not_its_box():
    # Corner at (0.254, 0.2485); the circle's bounding box would overlap, the circle not.
    check_scenario(with_obstacles(Obstacle("cylinder", [0.254 + 0.08, 0.2485 + 0.08],
                                           radius=0.1)))


def test_box_overlap_and_the_second_obstacle_is_named():
    clear = Obstacle("cylinder", [3.0, 3.0], radius=0.15)
    box = Obstacle("box", [0.0, -0.35], size=[0.4, 0.3], yaw=0.3)
    rejected(with_obstacles(clear, box), "obstacles[1].position = [0, -0.35]",
             "0.4 x 0.3 m box")


def test_box_separated_only_on_a_diagonal_axis():
    # A 0.2 m square turned 45 deg (a diamond, half diagonal r) off the platform's corner
    # (0.254, 0.2485): its edge x + y = 2 c - r; the corner has x + y = 0.5025.  For
    # c = 0.33 only the diagonal axis separates them (their x and y extents overlap),
    # for c = 0.31 the edge cuts the corner off.
    r = 0.1 * math.sqrt(2)
    assert 2 * 0.33 - r > 0.5025 > 2 * 0.31 - r and 0.33 - r < 0.254
    check_scenario(with_obstacles(Obstacle("box", [0.33, 0.33], size=[0.2, 0.2],
                                           yaw=math.pi / 4)))
    rejected(with_obstacles(Obstacle("box", [0.31, 0.31], size=[0.2, 0.2],
                                     yaw=math.pi / 4)), "obstacles[0]")


def test_footprint_is_placed_at_initial_q_and_rotated_by_psi():
    obs = Obstacle("cylinder", [2.0, 1.0 + 0.33], radius=0.1)
    # Platform at (2, 1) heading along x: half width 0.2485 + 0.1 > 0.33 -> overlap.
    rejected(with_obstacles(obs, q=(2.0, 1.0, 0.0)), "obstacles[0]", "x = 2, y = 1")
    # Heading along y: half length 0.254 + 0.1 > 0.33 -> overlap as well ...
    rejected(with_obstacles(obs, q=(2.0, 1.0, math.pi / 2)), "obstacles[0]")
    # 0.352 away: clear heading along x (0.2485 + 0.1), hit heading along y (0.254 + 0.1).
    obs2 = Obstacle("cylinder", [2.0, 1.0 + 0.352], radius=0.1)
    check_scenario(with_obstacles(obs2, q=(2.0, 1.0, 0.0)))
    rejected(with_obstacles(obs2, q=(2.0, 1.0, math.pi / 2)), "obstacles[0]", "psi = 1.5708")


def test_obstacle_appear_time_and_yaw():
    o = Obstacle("box", [3.0, 3.0], appear_time=-1.0)
    rejected(with_obstacles(o), "obstacles[0].appear_time = -1")
    o = Obstacle("box", [3.0, 3.0], yaw=float("nan"))
    rejected(with_obstacles(o), "obstacles[0].yaw = nan")


# ----------------------------------------------------------------------------
# initial state and the true parameters
# ----------------------------------------------------------------------------
def test_initial_q_outside_the_joint_limits():
    sc = base()
    sc.initial_q = [0.0, 0.0, 0.0, 0.0, 2.5, -1.2346]
    rejected(sc, "initial_q[4] = 2.5", "joint theta2", "[-1.7, 1.9] rad")


def test_initial_q_yaw_joint_outside_its_limits():
    sc = base()
    sc.initial_q = [0.0, 0.0, 0.0, -4.0, 0.6, -1.2]
    rejected(sc, "initial_q[3] = -4", "joint theta1", "[-3.5, 3.5]")


def test_theta_d_outside_the_joint_limits():
    sc = set_field(base(), "controller.theta_d", [0.0, 0.6, -3.0])
    rejected(sc, "controller.theta_d[2] = -3", "joint theta3", "[-2.6, 2.6]")


def test_initial_q_with_nan():
    sc = base()
    sc.initial_q = [0.0, float("nan"), 0.0, 0.0, 0.6, -1.2]
    rejected(sc, "initial_q = [0.0, nan", "finite")


def test_initial_q_of_the_wrong_size_is_checked_against_the_model():
    sc = base()
    sc.initial_q = [0.0, 0.0, 0.0, 0.0, 0.6]
    rejected(sc, "initial_q", "needs 6 finite values")


@pytest.mark.parametrize("k,value", [(0, 0.0), (1, -0.2)])
def test_chi_true_time_constants_must_be_positive(k, value):
    sc = base()
    sc.chi_true = list(sc.chi_true)
    sc.chi_true[k] = value
    rejected(sc, f"chi_true[{k}] = {value:g}", f"theta_{k + 1}", "must be > 0")


# ----------------------------------------------------------------------------
# a start the controller would stop at once; a leakage the integrator cannot follow
# ----------------------------------------------------------------------------
def test_start_farther_from_the_target_than_max_error():
    from closed_form import h_closed_form

    sc = base()
    sc.reference.problem = "point_stabilization"  # target [3, -2, 0.55]
    e = np.linalg.norm(np.array([3.0, -2.0, 0.55]) - h_closed_form(sc.initial_q))
    assert 3.0 < e < 3.5  # about 3.26 m from the default start
    rejected(sc, "initial_q = [0, 0, 0, 0, 0.6065, -1.2346]", f"{e:.6g} m from the reference",
             "guards.max_error = 3 m", "stop at t = 0")
    sc.guards.max_error = 3.5
    check_scenario(sc)


def test_start_farther_from_the_trajectory_than_max_error():
    from closed_form import h_closed_form

    sc = base()  # the paper's trajectory: h_d(0) = [0, 0, 0.47]
    sc.initial_q = [-3.5, 0.0, 0.0, 0.0, 0.6065, -1.2346]
    e = np.linalg.norm(np.array([0.0, 0.0, 0.47]) - h_closed_form(sc.initial_q))
    rejected(sc, f"{e:.6g} m from the reference h_d(0) = [0, 0, 0.47]")


def test_start_farther_from_the_path_than_max_error():
    sc = load_scenario(EXPERIMENTS / "path_following.yaml")
    # The paper's path keeps |y| <= b = 1: from y = 5 it is at least 4 m away.
    sc.initial_q = [0.0, 5.0, 0.0, 0.0, 0.6065, -1.2346]
    msg = rejected(sc, "initial_q = [0, 5, ", "guards.max_error = 3 m")
    e = float(msg.split(" m from the reference")[0].rsplit(" ", 1)[-1])
    assert e >= 4.0


@pytest.mark.parametrize("Gamma,ok", [(5e16, False), (2500.0, False), (1900.0, True)])
def test_leakage_faster_than_the_integrator_steps(Gamma, ok):
    # chi_hat' = -(Gamma / gamma) chi_hat with gamma = 2 and explicit Euler at 1 ms:
    # (Gamma / 2) * 1e-3 = 2.5e13, 1.25 (refused) and 0.95 (accepted).
    sc = base()
    sc.compensator.Gamma = [1e-3, 1e-3, 1e-3, Gamma, 1e-3, 1e-3]
    if ok:
        check_scenario(sc)
    else:
        rejected(sc, f"compensator.Gamma[3] = {Gamma:g}", f"decays at {Gamma / 2:g} 1/s",
                 "simulator.max_step_size = 0.001 s")
        sc.simulator.integration_scheme = "implicit_euler"  # stable on a decaying mode
        check_scenario(sc)


# ----------------------------------------------------------------------------
# the CLI: exit 2, the field named, nothing run
# ----------------------------------------------------------------------------
CLI_CASES = {
    "negative_gain": ("controller:\n  K: [0.12, -0.12, 0.12]\n", "controller.K"),
    "target_out_of_reach": (
        "reference:\n  problem: point_stabilization\n  target: [3.0, -2.0, 1.5]\n",
        "reference.target = [3, -2, 1.5]"),
    "obstacle_on_start": (
        "obstacles:\n  - {shape: cylinder, position: [0.1, 0.0], radius: 0.15}\n",
        "obstacles[0].position"),
    "joint_limit": ("initial_q: [0.0, 0.0, 0.0, 0.0, 2.5, -1.2]\n", "initial_q[4]"),
    "waypoint_times": (
        "reference:\n  curve: waypoints\n  waypoints: [[0, 0, 0.5], [1, 0, 0.5], [2, 0, 0.5]]\n"
        "  waypoint_times: [0, 5, 4]\n", "reference.waypoint_times"),
    "single_point_path": (
        "reference:\n  problem: path_following\n  curve: waypoints\n"
        "  waypoints: [[0, 0, 0.5]]\n", "reference.waypoints"),
    "chi_true": ("chi_true: [0.25, 0.0, 0.001, 1.0, 0.013, 1.0]\n", "chi_true[1]"),
    "nan_waypoint": (
        "reference:\n  curve: waypoints\n  waypoints: [[0, 0, .nan], [1, 0, 0.5], [2, 0, 0.5]]\n"
        "  waypoint_times: [0, 1, 2]\n", "reference.waypoints[0]"),
    "time_step": ("duration: 0.5\nlog_period: 0.05\nrobot: {time_step: 1.0}\n",
                  "robot.time_step"),
}


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_cli_exits_2_names_the_field_and_runs_nothing(tmp_path, case):
    text, field = CLI_CASES[case]
    f = tmp_path / f"{case}.yaml"
    f.write_text(f"name: {case}\nduration: 5.0\n" + text if not text.startswith("duration")
                 else f"name: {case}\n" + text)
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run", str(f), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    assert field in res.stderr
    assert not list(out.rglob("log.npz")) if out.exists() else True
    assert not (out / case).exists()
