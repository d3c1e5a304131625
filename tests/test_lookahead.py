"""The safety layer's look-ahead (drake_mm/control/laws/lookahead.py), against numbers
worked out independently: the unicycle integrated by solve_ivp, distances by hand."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drake_mm.control.laws.lookahead import (
    arc_clearance,
    arc_poses,
    arm_compensation,
    choose_arc,
    reach_excess,
    reference_miss,
)

FOOTPRINT = (0.0, 0.0, 0.3, 0.25)       # a 0.6 m x 0.5 m box round the reference point


@pytest.mark.parametrize("u, omega", [(0.3, 0.5), (0.2, -1.3), (0.25, 0.0), (0.0, 0.7)])
def test_arc_poses_integrate_eq_1(u, omega):
    # eq. (1) for the platform's reference point: x' = u cos psi, y' = u sin psi,
    # psi' = omega, from (0, 0, 0)
    times = np.array([0.25, 1.0, 2.5])
    sol = solve_ivp(lambda t, s: [u * math.cos(s[2]), u * math.sin(s[2]), omega],
                    (0.0, times[-1]), [0.0, 0.0, 0.0], t_eval=times, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(arc_poses([u], [omega], times)[0], sol.y.T, atol=1e-8)


def test_arc_clearance_by_hand():
    # A point 1 m ahead on the axis: the front face is at x = 0.3, so 0.7 m now; driving
    # at 0.2 m/s for 2 s the face reaches 0.7 m: 0.3 m left.  A point beside the left
    # face (y = 0.25 + 0.2) stays 0.2 m away driving straight.
    poses = arc_poses([0.2], [0.0], np.linspace(0.25, 2.0, 8))
    assert arc_clearance([(1.0, 0.0)], FOOTPRINT, poses)[0] == pytest.approx(0.3)
    assert arc_clearance([(0.1, 0.45)], FOOTPRINT, poses)[0] == pytest.approx(0.2)
    # A diagonal point from the front-left corner (0.3, 0.25): (0.3 + 0.3, 0.25 + 0.4)
    # is 0.5 m from it, at rest
    rest = arc_poses([0.0], [0.0], [1.0])
    assert arc_clearance([(0.6, 0.65)], FOOTPRINT, rest)[0] == pytest.approx(0.5)
    assert arc_clearance(np.zeros((0, 2)), FOOTPRINT, rest)[0] == math.inf


KW = dict(horizon=4.0, clearance=0.08, slack=0.01, u_max=1.0, omega_max=1.0)


def test_a_free_arc_is_left_as_it_is():
    # A wall along the left flank 0.2 m away: driving straight keeps 0.2 m >= 0.08
    wall = [(x, 0.45) for x in np.linspace(-1.0, 2.0, 31)]
    assert choose_arc(wall, FOOTPRINT, 0.2, 0.0, **KW) == (0.2, 0.0, "free")
    assert choose_arc(np.zeros((0, 2)), FOOTPRINT, 0.2, 0.1, **KW) == (0.2, 0.1, "free")


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_an_obstacle_ahead_is_steered_round_at_speed(side):
    # A post 0.6 m ahead of the front face, a little to one side of the axis: driving on
    # at 0.2 m/s for 4 s (0.8 m) would hit it.  The arc kept at full speed turns away
    # from the post's side, and keeps the clearance all along.
    post = [(0.9, side * 0.1)]
    u, w, how = choose_arc(post, FOOTPRINT, 0.2, 0.0, **KW)
    assert how == "steered"
    assert u == pytest.approx(0.2)                     # speed kept: only the turn changes
    assert -side * w > 0.0                             # away from the post
    poses = arc_poses([u], [w], 4.0 * np.arange(1, 9) / 8)
    assert arc_clearance(post, FOOTPRINT, poses)[0] >= 0.08
    # The straight arc (eq. 8's) would have come to 0 (the post is inside the swept box)
    straight = arc_poses([0.2], [0.0], 4.0 * np.arange(1, 9) / 8)
    assert arc_clearance(post, FOOTPRINT, straight)[0] == 0.0


def test_slowing_down_is_the_last_resort():
    # A wall across the way 0.3 m ahead, wider than any turn can get round in the
    # horizon: no arc at speed is admissible; the fastest admissible one is slower.
    wall = [(0.6, y) for y in np.linspace(-3.0, 3.0, 121)]
    u, w, how = choose_arc(wall, FOOTPRINT, 0.2, 0.0, **KW)
    assert how == "steered" and u < 0.2
    poses = arc_poses([u], [w], 4.0 * np.arange(1, 9) / 8)
    assert arc_clearance(wall, FOOTPRINT, poses)[0] >= 0.08


def test_arm_compensation_keeps_the_end_effector_velocity():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(3, 5))                       # a full-rank arm part J_a (3 x 3)
    dv_p = np.array([-0.05, 0.4])
    dq = arm_compensation(J, dv_p)
    # J [dv_p, dq] = 0 up to the damping (1e-4 against singular values of order 1)
    np.testing.assert_allclose(J @ np.concatenate([dv_p, dq]), 0.0, atol=1e-3)
    # ... and it is the solution of J_a dq = -J_p dv_p
    np.testing.assert_allclose(dq, np.linalg.solve(J[:, 2:], -J[:, :2] @ dv_p), atol=1e-3)


def test_once_steered_the_free_arc_needs_the_release_margin():
    # A wall along the left flank 0.09 m away: driving straight keeps 0.09 >= 0.08, free;
    # after a steered evaluation it needs 0.08 + 0.02 = 0.10: steered (away from it)
    wall = [(x, 0.25 + 0.09) for x in np.linspace(-1.0, 2.0, 31)]
    assert choose_arc(wall, FOOTPRINT, 0.2, 0.0, **KW)[2] == "free"
    u, w, how = choose_arc(wall, FOOTPRINT, 0.2, 0.0, release=0.02, **KW)
    assert how == "steered" and u == pytest.approx(0.2)


def test_arm_compensation_is_scaled_into_the_arm_limits():
    # J_a = I, J_p = [[1, 0], [0, 0], [0, 0]]: dv_p = (-2, 0) asks dq = (2, 0, 0); with
    # the first joint at 1.0 rad/s and its limit 1.5 only a quarter fits: (0.5, 0, 0)
    J = np.hstack([[[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]], np.eye(3)])
    free = arm_compensation(J, [-2.0, 0.0])
    np.testing.assert_allclose(free, [2.0, 0.0, 0.0], rtol=1e-3)
    bounded = arm_compensation(J, [-2.0, 0.0], v_arm=[1.0, 0.0, 0.0], limits=[1.5] * 3)
    np.testing.assert_allclose(bounded, [0.5, 0.0, 0.0], rtol=1e-3)
    # within the limits already: unchanged
    np.testing.assert_allclose(arm_compensation(J, [-0.2, 0.0], [0.0] * 3, [1.5] * 3),
                               [0.2, 0.0, 0.0], rtol=1e-3)


def test_reference_miss_by_hand():
    # The platform ends 1 m ahead turned 90 deg left: an end effector held 0.5 m ahead of
    # it ends at (1, 0.5); held 0.5 m to its left, at (0.5, 0)
    end = np.array([[1.0, 0.0, math.pi / 2]])
    assert reference_miss(end, (0.5, 0.0), (1.0, 0.5))[0] == pytest.approx(0.0, abs=1e-12)
    assert reference_miss(end, (0.0, 0.5), (0.5, 0.3))[0] == pytest.approx(0.3)
    assert reference_miss(np.zeros((1, 3)), (0.5, 0.0), (0.5, -0.4))[0] == pytest.approx(0.4)


def test_reach_excess_by_hand():
    # The end effector now 0.5 m from the platform's reference point (a 3-4-5 offset):
    # a target 0.5 m from where the platform ends needs no further reach, one 1 m away
    # 0.5 m more, one nearer none; the platform's heading plays no part
    ends = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 2.0], [0.0, 0.0, 0.0], [1.8, 0.0, 0.0]])
    np.testing.assert_allclose(reach_excess(ends, (0.3, 0.4), (1.5, 0.0)),
                               [0.0, 0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(reach_excess(ends[:1], (0.3, 0.4), (2.0, 0.0)), [0.5])


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_reference_picks_the_side(side):
    # A post dead ahead (0.9, 0): the arcs round it at 0.2 m/s are symmetric, so eq. (8)'s
    # arc's end cannot tell the sides apart.  With the reference at the end effector's
    # place at the end of the arc omega = side 0.5 (one of the 25 turn rates: 2 rad over
    # the 4 s, 0.8 m long), that arc is chosen: its end, by (L1),
    #   x = 0.8 sin(2) / 2 = 0.363719,  y = side 0.8 (1 - cos 2) / 2 = side 0.566459,
    # and the end effector held 0.4 m ahead of the platform ends 0.4 (cos 2, side sin 2)
    # further on: (0.197257, side 0.930178), 0.4 m from the platform as now: both parts
    # of its score are 0.  Eq. (8)'s straight arc would run into the post
    # (test_an_obstacle_ahead_is_steered_round_at_speed); the chosen one keeps 0.08.
    post = [(0.9, 0.0)]
    target = (0.363719 + 0.4 * math.cos(2.0), side * (0.566459 + 0.4 * math.sin(2.0)))
    u, w, how = choose_arc(post, FOOTPRINT, 0.2, 0.0, reference=((0.4, 0.0), target), **KW)
    assert (u, how) == (pytest.approx(0.2), "steered")
    assert w == pytest.approx(side * 0.5)
    poses = arc_poses([u], [w], 4.0 * np.arange(1, 9) / 8)
    assert arc_clearance(post, FOOTPRINT, poses)[0] >= 0.08
    np.testing.assert_allclose(poses[0, -1], [0.363719, side * 0.566459, side * 2.0],
                               atol=1e-6)
    # eq. (8)'s own arc free: the reference changes nothing
    assert choose_arc([(0.9, 2.0)], FOOTPRINT, 0.2, 0.0, reference=((0.4, 0.0), target),
                      **KW) == (0.2, 0.0, "free")


def test_reference_ahead_of_the_scenarios():
    from drake_mm.scenarios import experiment_path
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.station import reference_ahead

    # trajectory tracking: h_d(t + tau) of [0.15 t, sin(pi t / 17)]: at 1 + 7.5 s,
    # (1.275, sin(pi / 2) = 1)
    sc = load_scenario(experiment_path("obstacle_avoidance"))
    ahead = reference_ahead(sc)
    np.testing.assert_allclose(ahead(1.0, 7.5, np.zeros(3)), [1.275, 1.0], atol=1e-12)
    # path following, P(s) = [0.15 s, sin(pi s / 17), 0.47]: the end effector on the
    # crest s = 8.5, where |P'| = 0.15: 1 s at v_P = 0.2 m/s is ds = 0.2 / 0.15
    sc = load_scenario(experiment_path("path_following"))
    assert sc.reference.v_P == 0.2
    ahead = reference_ahead(sc)
    s = 8.5 + 0.2 / 0.15
    np.testing.assert_allclose(ahead(30.0, 1.0, np.array([1.275, 1.0, 0.47])),
                               [0.15 * s, math.sin(math.pi * s / 17.0)], atol=1e-6)
