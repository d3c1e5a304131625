"""The safety layer (ours): the damper rows by hand, the QP against the closed form, the
scan memory, the stop when no command is safe, the paper's obstacle-free runs unchanged,
and a row of obstacles beside a straight line passed without contact."""

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from drake_mm.control.laws.safety import (
    closed_form_command,
    damper_bound,
    footprint_closest,
    perimeter_bins,
    platform_damper_rows,
    project_one,
    reduce_rows,
)
from drake_mm.control.laws.scan_memory import ScanMemory, scan_points_body, world_to_body
from drake_mm.control.systems.safety_layer import RECOVERY_BLEND, SafetyQP
from drake_mm.scenarios import experiment_path as scenario_path
from drake_mm.pipeline.collisions import EXIT_BLOCKED, batch_exit_status
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import collect_log, prepare_run, run_events, simulate
from drake_mm.schema import Obstacle

FOOTPRINT = (0.0, 0.0, 0.254, 0.25)      # cx, cy, half length, half width (m)
D_I, D_S, XI = 0.35, 0.05, 0.15
LIMITS = np.array([1.0, 2.0, 1.5, 1.5, 1.5])


# -- (S1), (S3) by hand -----------------------------------------------------------------
def test_damper_bound_by_hand():
    # -xi (d - d_s) / (d_i - d_s) with d_i = 0.35, d_s = 0.05, xi = 0.15:
    np.testing.assert_allclose(damper_bound([0.35, 0.2, 0.05, 0.02], D_I, D_S, XI),
                               [-0.15, -0.075, 0.0, 0.015], atol=1e-15)


@pytest.mark.parametrize("point, row, bound", [
    # ahead, on the heading, 0.2 m from the front face: closest (0.254, 0), n = (-1, 0):
    # d_dot = -u >= -0.075 (u <= 0.075 m/s).
    ((0.454, 0.0), [-1.0, 0.0], -0.075),
    # abeam on the left, 0.2 m from the left face at x = 0.1: closest (0.1, 0.25),
    # n = (0, -1); the point's velocity [u - 0.25 omega, 0.1 omega]: d_dot = -0.1 omega.
    ((0.1, 0.45), [0.0, -0.1], -0.075),
    # behind, 0.2 m from the back face at y = 0.1: closest (-0.254, 0.1), n = (1, 0);
    # velocity [u - 0.1 omega, -0.254 omega]: d_dot = u - 0.1 omega.
    ((-0.454, 0.1), [1.0, -0.1], -0.075),
    # off the front-left corner by (0.12, 0.16) (d = 0.2): n = (-0.6, -0.8), corner
    # velocity [u - 0.25 omega, 0.254 omega]: d_dot = -0.6 u + (0.15 - 0.2032) omega.
    ((0.374, 0.41), [-0.6, 0.15 - 0.2032], -0.075),
])
def test_damper_rows_by_hand(point, row, bound):
    A, b, d, closest, index = platform_damper_rows([point], FOOTPRINT, 5, D_I, D_S, XI)
    np.testing.assert_allclose(d, [0.2], atol=1e-12)
    np.testing.assert_allclose(A, [row + [0.0, 0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(b, [bound], atol=1e-12)
    assert index.tolist() == [0]


def test_damper_row_is_the_distance_rate():
    """a v = d/dt of the footprint's distance to a fixed world point, by a central
    difference of the platform's motion q_dot = T(q) v (eq. 1)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, psi = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)
        o_W = np.array([x, y]) + rng.uniform(0.3, 0.5) * np.array(
            [math.cos(a := rng.uniform(-np.pi, np.pi)), math.sin(a)])
        v = np.concatenate([rng.uniform(-0.5, 0.5, 2), np.zeros(3)])

        def distance(t):
            pose = (x + t * v[0] * math.cos(psi), y + t * v[0] * math.sin(psi),
                    psi + t * v[1])
            return footprint_closest(world_to_body([o_W], *pose), FOOTPRINT)[1][0]

        A, _, d, _, _ = platform_damper_rows(world_to_body([o_W], x, y, psi), FOOTPRINT,
                                             5, 1.0, D_S, XI)
        h = 1e-6
        assert A[0] @ v == pytest.approx((distance(h) - distance(-h)) / (2 * h), abs=1e-7)


def test_points_beyond_the_influence_distance_give_no_row():
    A, b, d, _, index = platform_damper_rows([(0.7, 0.0), (0.0, 0.9), (0.454, 0.0)],
                                             FOOTPRINT, 5, D_I, D_S, XI)
    assert index.tolist() == [2] and A.shape == (1, 5)


def test_perimeter_bins_and_reduction():
    # One point per side (front, left, back, right) and a second, farther, on the front.
    closest = np.array([[0.254, 0.0], [0.0, 0.25], [-0.254, 0.0], [0.0, -0.25],
                        [0.254, 0.01]])
    bins = perimeter_bins(closest, FOOTPRINT, 4)     # 4 arcs of 2.008/4 = 0.502 m
    # s: front 0.25, left 0.5 + 0.254, back 1.008 + 0.25, right 1.508 + 0.254; the
    # second front point 0.26.
    assert bins.tolist() == [0, 1, 2, 3, 0]
    assert sorted(reduce_rows(bins, [0.2, 0.1, 0.1, 0.1, 0.15]).tolist()) == [1, 2, 3, 4]


# -- (S2): the QP against the closed-form projection ------------------------------------
def test_one_active_constraint_qp_equals_the_projection():
    M = np.diag([1.0, 2.0, 1.0, 1.0, 1.0])
    v_c = np.array([-0.2, 0.3, 0.1, 0.0, -0.1])
    a, b = np.array([1.0, -0.1, 0, 0, 0]), -0.075
    # By hand: gap = b - a v_c = -0.075 + 0.23 = 0.155; M^-1 a = [1, -0.05, 0, 0, 0];
    # a M^-1 a = 1.005: v = v_c + [1, -0.05, 0, 0, 0] 0.155 / 1.005.
    expected = v_c + np.array([1.0, -0.05, 0, 0, 0]) * 0.155 / 1.005
    np.testing.assert_allclose(project_one(v_c, a, b, M), expected, atol=1e-15)
    A = a[None, :]
    np.testing.assert_allclose(closed_form_command(v_c, A, np.array([b]), M, LIMITS),
                               expected, atol=1e-15)
    for solver in ("clarabel", "osqp"):
        v, status = SafetyQP(5, 4, LIMITS, solver).solve(v_c, A, np.array([b]), M)
        assert status == "solved"
        np.testing.assert_allclose(v, expected, atol=2e-4 if solver == "osqp" else 1e-7)


def test_two_active_constraints_go_to_the_qp():
    """Front and left damper both active: the one-row projections each break the other
    row, so the closed form declines and the QP holds both (KKT by hand: the two rows
    with equality)."""
    M = np.eye(5)
    A = np.array([[-1.0, 0, 0, 0, 0], [0.0, -0.1, 0, 0, 0]])
    b = np.array([-0.075, -0.075])
    v_c = np.array([0.15, 0.9, 0.0, 0.0, 0.0])
    assert closed_form_command(v_c, A, b, M, LIMITS) is None or np.all(A @ closed_form_command(
        v_c, A, b, M, LIMITS) >= b - 1e-9)
    v, status = SafetyQP(5, 4, LIMITS).solve(v_c, A, b, M)
    # Separable here: u = min(0.15, 0.075), omega = min(0.9, 0.75).
    np.testing.assert_allclose(v, [0.075, 0.75, 0, 0, 0], atol=1e-7)


def test_infeasible_constraints_are_reported():
    """Obstacle points inside d_s ahead and behind: the front wants u <= -0.015, the back
    u >= 0.015 (by hand from (S1) with d = 0.02): no command, and the QP says so."""
    A, b, *_ = platform_damper_rows([(0.274, 0.0), (-0.274, 0.0)], FOOTPRINT, 5,
                                    D_I, D_S, XI)
    np.testing.assert_allclose(b, [0.015, 0.015], atol=1e-12)
    v, status = SafetyQP(5, 4, LIMITS).solve(np.zeros(5), A, b, np.eye(5))
    assert v is None and "Infeasible" in status


# -- the scan memory ----------------------------------------------------------------------
def test_scan_memory_merges_cells_and_forgets():
    memory = ScanMemory(cell=0.1, memory=2.0, radius=3.0)
    memory.add([(1.01, 0.01), (1.05, 0.05), (2.0, 0.0)], t=0.0)   # the first two: 1 cell
    assert len(memory.points) == 2
    memory.add([(1.02, 0.02)], t=1.0)                             # same cell: the newest
    np.testing.assert_allclose(sorted(memory.seen), [0.0, 1.0])
    far = memory.forget(2.5, 0.0, 0.0)                            # (2, 0) is 2.5 s old
    np.testing.assert_allclose(memory.points, [(1.02, 0.02)])
    np.testing.assert_allclose(far, [math.sqrt(1.02**2 + 0.02**2)])   # kept ones' distances
    far = memory.forget(2.5, 5.0, 0.0)                            # 3.98 m away
    assert len(memory.points) == 0 and far.shape == (0,)
    near = ScanMemory(cell=0.1, memory=2.0, radius=3.0, near=0.5)
    near.add([(0.3, 0.0), (1.0, 0.0)], t=0.0)
    near.forget(10.0, 0.0, 0.0)           # both old; (0.3, 0) within 0.5 m: kept
    np.testing.assert_allclose(near.points, [(0.3, 0.0)])


def test_scan_points_in_the_platform_frame():
    pts = scan_points_body([1.0, np.inf, 2.0], np.array([0.0, 0.5, math.pi / 2]),
                           np.array([0.254, 0.0, 0.2]))
    np.testing.assert_allclose(pts, [(1.254, 0.0), (0.254, 2.0)], atol=1e-15)


# -- in the loop ----------------------------------------------------------------------------
def _run(sc):
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    return run, collect_log(run, context), error, run_events(run)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["point_stabilization", "trajectory_tracking",
                                  "path_following"])
def test_obstacle_free_paper_runs_equal_with_the_layer_on_and_off(name):
    logs = {}
    for on in (False, True):
        sc = load_scenario(scenario_path(name))
        sc.duration, sc.safety.enabled = 20.0, on
        _, logs[on], error, _ = _run(sc)
        assert error is None
    for key in ("q", "h", "v_c", "v_ref", "chi_hat"):
        np.testing.assert_allclose(logs[True][key], logs[False][key], rtol=0, atol=1e-9,
                                   err_msg=key)
    assert np.all(logs[True]["v_s"] == logs[True]["v_c"])


def _straight_line_row():
    """The obstacle run's file on a straight line h_d = [0.15 t, 0, 0.47] with three
    cylinders (r = 0.1 m) whose near edge is 0.32 m beside it, sides alternating: the
    platform (half width 0.25 m) must leave the line for each."""
    sc = load_scenario(scenario_path("obstacle_avoidance"))
    sc.reference.paper.b = 0.0
    sc.initial_q[0], sc.initial_q[1] = -0.43, 0.0
    sc.obstacles = [Obstacle(shape="cylinder", position=[x, s * 0.42], radius=0.1,
                             height=0.25) for x, s in ((1.5, 1), (3.5, -1), (5.5, 1))]
    sc.duration = 60.0
    return sc


@pytest.mark.slow
def test_a_row_of_three_obstacles_is_passed_without_contact():
    run, log, error, events = _run(_straight_line_row())
    assert error is None and events["collisions"] == [] and events["blocked"] is None
    # The layer acted, and the closest obstacle point stayed beyond d_s but for the
    # velocity loop's lag (the platform's collision box vs the true obstacles:
    # the collision monitor's smallest signed distance).
    assert events["safety_layer"]["corrected_samples"] > 0
    assert run.collision_monitor.min_distance > 0.02
    assert log["q"][-1, 0] > 5.6                       # past the last obstacle
    # The look-ahead steered the platform round each obstacle at speed, twice d_s
    # clear, while the arm kept the end effector on its line (without the look-ahead
    # the dampers slow the platform: 39 mm clear, the end effector 0.16 m behind at the
    # third obstacle and 12 mm off at 60 s).
    assert events["safety_layer"]["steered_samples"] > 0
    assert run.collision_monitor.min_distance > 2 * run.scenario.safety.safety_distance
    e = np.linalg.norm(log["h_tilde"], axis=1)
    assert e.max() < 0.05 and e[-1] < 0.002


@pytest.mark.slow
def test_a_wall_across_the_way_stops_the_robot_blocked():
    """Point stabilisation to a target beyond a wall the scanner sees: the layer holds
    the platform short of it; after two recoveries (backing up and turning) and 2 s
    more at rest the robot is stopped, the run reports ``blocked`` (exit status 5) and
    there is no contact."""
    sc = load_scenario(Path(__file__).resolve().parents[1] / "drake_mm"
                       / "scenarios" / "blocked_platform.yaml")
    sc.obstacles[0].appear_time = 0.0                  # the scanner sees the wall
    sc.duration = 40.0
    run, log, error, events = _run(sc)
    assert events["collisions"] == []
    blocked = events["blocked"]
    assert blocked is not None and "held at rest" in blocked["reason"]
    assert error is not None and "blocked" in error
    # The blocking point is on the wall's near face x = 0.95; its distance from the
    # footprint (+-0.254, +-0.2485) at the reported pose, by hand: the point in the
    # platform's frame, then its distance outside the rectangle.  (The look-ahead first
    # turns the platform along the wall, towards its end, so the nearest side is not
    # always the front.)
    x, y, psi = blocked["platform_pose"]
    px, py = blocked["point"]
    bx = math.cos(psi) * (px - x) + math.sin(psi) * (py - y)
    by = -math.sin(psi) * (px - x) + math.cos(psi) * (py - y)
    expected = math.hypot(max(abs(bx) - 0.254, 0.0), max(abs(by) - 0.2485, 0.0))
    assert blocked["clearance_m"] == pytest.approx(expected, abs=2e-3)
    assert blocked["clearance_m"] > 0.02
    assert run.collision_monitor.min_distance > 0.02
    assert blocked["point"][0] == pytest.approx(0.95, abs=0.02)
    assert log["t"][-1] == pytest.approx(blocked["t"] + sc.safety.stop_time, abs=0.06)
    assert batch_exit_status([{"blocked": blocked, "collisions": []}],
                             all_complete=False) == EXIT_BLOCKED


@pytest.mark.slow
def test_a_gap_narrower_than_the_platform_ends_blocked_without_contact():
    """drake_mm/scenarios/narrow_gap.yaml: a 6 m wall across the line with a 0.45 m gap (the
    platform is 0.497 m wide).  The look-ahead finds no arc through the gap and steers
    along the wall; the task is held back from then on, and 10 s (safety.stall_time)
    later the robot is stopped, blocked, without contact."""
    sc = load_scenario(Path(__file__).resolve().parents[1] / "drake_mm"
                       / "scenarios" / "narrow_gap.yaml")
    run, log, error, events = _run(sc)
    blocked = events["blocked"]
    assert events["collisions"] == [] and run.collision_monitor.min_distance > 0.02
    assert blocked is not None and error is not None and "blocked" in error
    assert f"held the task back for {sc.safety.stall_time:g} s" in blocked["reason"]
    # stopped before the gap: the platform's reference point short of the wall's face
    # (x = 1.8) by at least half its length
    assert blocked["platform_pose"][0] < 1.8 - 0.25
    assert blocked["t"] > sc.safety.stall_time


@pytest.mark.slow
def test_scene_graph_source_stops_when_no_command_is_safe():
    """The platform starts 2 cm from a box ahead and 2 cm from one behind (inside d_s
    both; the scene-graph source sees behind too): no command moves it away from both,
    so the distances are held (the platform at rest), the recoveries cannot move it, and
    the robot is stopped, blocked, without contact."""
    sc = copy.deepcopy(load_scenario(scenario_path("obstacle_avoidance")))
    sc.safety.source = "scene_graph"
    sc.initial_q[:3] = [0.0, 0.0, 0.0]
    sc.obstacles = [Obstacle(shape="box", position=[0.254 + 0.02 + 0.05, 0.0],
                             size=[0.1, 1.0], height=0.25),
                    Obstacle(shape="box", position=[-0.254 - 0.02 - 0.05, 0.0],
                             size=[0.1, 1.0], height=0.25)]
    sc.duration = 15.0
    # (The look-ahead would move the arm on alone while the platform is held, which
    # shifts the hold's start; the timing below is the dampers' and recoveries'.)
    sc.safety.lookahead = False
    run, log, error, events = _run(sc)
    blocked = events["blocked"]
    assert blocked is not None and "held at rest" in blocked["reason"]
    # Held 1 s, then a recovery of 1.5 s and its 0.5 s hand-back (backing up and turning
    # are both held by the dampers here), twice; then held 2 s more: blocked at
    # 2 (1 + 1.5 + 0.5) + 2 = 8 s.
    p = sc.safety
    assert events["safety_layer"]["recoveries"] == p.max_recoveries == 2
    assert blocked["t"] == pytest.approx(p.max_recoveries * (
        p.recovery_after + p.recovery_time + RECOVERY_BLEND) + p.blocked_after, abs=0.05)
    assert blocked["clearance_m"] == pytest.approx(0.02, abs=2e-3)
    assert events["collisions"] == []
    assert np.max(np.abs(log["q"][:, 0])) < 2e-3          # held where it stood


def test_inside_the_safety_distance_the_distances_are_held():
    """A wall along the left flank 4.9 cm away (inside d_s = 5 cm here): front and back
    points ask omega of opposite signs (no command moves a unicycle sideways); the
    layer then holds the distances (d_dot >= 0): driving straight along the wall."""
    from drake_mm.control.systems.safety_layer import SafetyFilter
    from drake_mm.robot.kinematics import shared_kinematics
    from drake_mm.schema import SafetyParams

    kin = shared_kinematics()
    filt = SafetyFilter(SafetyParams(influence_distance=D_I, safety_distance=D_S,
                                     approach_speed=XI), kin, [1.0] * 5, LIMITS, 0.01,
                        footprint=FOOTPRINT, angles=np.zeros(1), mount=np.zeros(3))
    wall = [(x, 0.25 + 0.049) for x in np.linspace(-0.25, 0.25, 11)]
    A, b, d, _, _ = platform_damper_rows(wall, FOOTPRINT, 5, D_I, D_S, XI)
    assert np.all(b > 0)
    assert SafetyQP(5, 16, LIMITS).solve(np.zeros(5), A, b, np.eye(5))[0] is None
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346])
    v_c = np.array([0.15, 0.3, 0.0, 0.0, 0.0])        # forward, turning into the wall
    v, how = filt.command(v_c, q, A, b, d)
    assert how == "held"
    np.testing.assert_allclose(v[:2], [0.15, 0.0], atol=1e-6)   # straight on, no turn


def test_the_arm_takes_up_the_platform_correction():
    """safety.arm_takes_up (ours): the wall of the test above holds the platform's turn
    (omega 0.3 -> 0); the arm's yaw joint turns instead, so the end effector keeps the
    velocity eq. (8) asked for.  Checked by a central difference of the forward
    kinematics along the unicycle (x' = u, y' = 0, psi' = omega at psi = 0), not by J."""
    from drake_mm.control.systems.safety_layer import SafetyFilter
    from drake_mm.robot.kinematics import shared_kinematics
    from drake_mm.schema import SafetyParams

    kin = shared_kinematics()
    wall = [(x, 0.25 + 0.049) for x in np.linspace(-0.25, 0.25, 11)]
    A, b, d, _, _ = platform_damper_rows(wall, FOOTPRINT, 5, D_I, D_S, XI)
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346])
    v_c = np.array([0.15, 0.3, 0.0, 0.0, 0.0])

    def ee_velocity(v, dt=1e-6):
        qdot = np.concatenate([[v[0], 0.0, v[1]], v[2:]])
        return (kin.h_and_J(q + dt * qdot)[0] - kin.h_and_J(q - dt * qdot)[0]) / (2 * dt)

    for takes_up in (False, True):
        filt = SafetyFilter(SafetyParams(influence_distance=D_I, safety_distance=D_S,
                                         approach_speed=XI, arm_takes_up=takes_up),
                            kin, [1.0] * 5, LIMITS, 0.01, footprint=FOOTPRINT,
                            angles=np.zeros(1), mount=np.zeros(3))
        v, how = filt.command(v_c, q, A, b, d)
        assert how == "held"
        np.testing.assert_allclose(v[:2], [0.15, 0.0], atol=1e-6)   # the platform's
        if takes_up:
            # the yaw joint alone: the end effector 0.43 m ahead of the platform's
            # reference point moves sideways at 0.3 x 0.43 m/s less; the arm gives it
            np.testing.assert_allclose(ee_velocity(v), ee_velocity(v_c), atol=1e-3)
            assert v[2] > 0.3 and abs(v[3]) < 1e-9 and abs(v[4]) < 1e-9
        else:
            np.testing.assert_allclose(v[2:], 0.0, atol=1e-9)         # arm unchanged
            assert abs(ee_velocity(v)[1] - ee_velocity(v_c)[1]) > 0.1
