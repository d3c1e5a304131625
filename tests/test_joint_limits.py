"""The joint-limit term of ours in v0 (eq. 12): its potential and gradient (against
finite differences and hand values), the secondary task with it on and off, its place
in the controller's eq. (8) (against a pseudo-inverse computed here by numpy), and the
checks of its options."""

import numpy as np
import pytest

from drake_mm.control.laws.kinematic_control import (
    SecondaryTask,
    joint_limit_gradient,
    joint_limit_potential,
)
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import ScenarioError, load_scenario
from drake_mm.pipeline.validation import check_scenario
from drake_mm.schema import KinematicControllerParams

LO = np.array([-3.5, -1.7, -2.6])
HI = np.array([3.5, 1.9, 2.6])


def test_potential_by_hand():
    # theta_3 = -2.5 is 0.2 inside a 0.3 band at the lower limit: P = 0.2^2 / 2
    assert joint_limit_potential([0.0, 0.0, -2.5], LO, HI, 0.3) == pytest.approx(0.02)
    # theta_2 = 1.8 is 0.2 into the band at its upper limit (1.9 - 0.3 = 1.6)
    assert joint_limit_potential([0.0, 1.8, -2.5], LO, HI, 0.3) == pytest.approx(0.04)
    assert joint_limit_potential([0.0, 0.6, -1.2], LO, HI, 0.3) == 0.0
    np.testing.assert_allclose(joint_limit_gradient([0.0, 1.8, -2.5], LO, HI, 0.3),
                               [0.0, 0.2, -0.2], atol=1e-15)


def test_gradient_against_finite_differences():
    rng = np.random.default_rng(7)
    eps = 1e-7
    for _ in range(200):
        theta = rng.uniform(LO - 0.2, HI + 0.2)
        margin = rng.uniform(0.05, 0.6)
        g = joint_limit_gradient(theta, LO, HI, margin)
        fd = np.array([(joint_limit_potential(theta + eps * e, LO, HI, margin)
                        - joint_limit_potential(theta - eps * e, LO, HI, margin)) / (2 * eps)
                       for e in np.eye(3)])
        np.testing.assert_allclose(g, fd, atol=1e-6)


def test_infinite_limits_give_no_term():
    g = joint_limit_gradient([100.0, -100.0], [-np.inf, -np.inf], [np.inf, np.inf], 0.5)
    np.testing.assert_array_equal(g, [0.0, 0.0])


def test_secondary_task_off_is_eq_12_and_on_adds_the_push():
    theta_d, k_v = np.array([0.0, 0.6065, -1.2346]), np.array([1.0, 1.0, 1.0])
    theta = np.array([0.1, 1.8, -2.5])
    off = SecondaryTask(theta_d, k_v)(theta, 0.2, -0.3)
    np.testing.assert_allclose(off, [-0.2, -0.3, -0.1, 0.6065 - 1.8, -1.2346 + 2.5])
    on = SecondaryTask(theta_d, k_v, joint_limits=(LO, HI), limit_margin=0.3,
                       limit_gain=10.0)(theta, 0.2, -0.3)
    np.testing.assert_allclose(on - off, [0, 0, 0, -10 * 0.2, 10 * 0.2], atol=1e-12)
    # far from every limit the term is zero: the same as eq. (12)
    np.testing.assert_allclose(
        SecondaryTask(theta_d, k_v, joint_limits=(LO, HI), limit_margin=0.3)(theta_d, 0, 0),
        SecondaryTask(theta_d, k_v)(theta_d, 0, 0))


def test_secondary_task_refuses_bad_options():
    with pytest.raises(ValueError, match="joint_limits"):
        SecondaryTask([0.0], [1.0], limit_margin=0.1)
    with pytest.raises(ValueError, match="limit_margin"):
        SecondaryTask([0.0], [1.0], joint_limits=([-1.0], [1.0]), limit_margin=-0.1)
    with pytest.raises(ValueError, match="limit_gain"):
        SecondaryTask([0.0], [1.0], joint_limits=([-1.0], [1.0]), limit_margin=0.1,
                      limit_gain=0.0)


def test_the_controller_adds_the_term_in_the_null_space(kinematics):
    """v_c(on) - v_c(off) = (I - J+ J) L_D [tanh(D v0_on / L_D) - tanh(D v0_off / L_D)],
    J+ of eq. (7) with W = I computed here by numpy (no limit scaling is reached)."""
    q = np.array([0.3, -0.2, 0.4, 0.1, 1.75, -2.45])
    h_d = kinematics.h(q) + np.array([0.01, -0.01, 0.005])
    v_hd = np.zeros(3)
    off_p = KinematicControllerParams()
    on_p = KinematicControllerParams(joint_limit_margin=0.3, joint_limit_gain=10.0)
    v_off = KinematicController(kinematics, off_p).compute(q, h_d, v_hd, np.zeros(2))[0]
    v_on = KinematicController(kinematics, on_p).compute(q, h_d, v_hd, np.zeros(2))[0]
    J = kinematics.J(q)
    P = np.eye(5) - np.linalg.pinv(J) @ J
    theta, theta_d = q[3:], np.array(off_p.theta_d)
    v0_off = np.r_[0.0, 0.0, theta_d - theta]
    push = -10.0 * np.array([0.0, 1.75 - 1.6, -(-2.6 + 0.3 + 2.45)])
    v0_on = v0_off + np.r_[0.0, 0.0, push]
    D, L_D = np.array(off_p.D), np.array(off_p.L_D)
    expected = P @ (L_D * (np.tanh(D * v0_on / L_D) - np.tanh(D * v0_off / L_D)))
    np.testing.assert_allclose(v_on - v_off, expected, atol=1e-12)
    assert np.linalg.norm(expected) > 1e-4   # the term does something here


def test_scenario_checks_of_the_margin():
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.controller.joint_limit_margin = 1.9       # theta_2 range 3.6 rad: no room
    with pytest.raises(ScenarioError, match="joint_limit_margin = 1.9: leaves no room"):
        check_scenario(sc)
    sc.controller.joint_limit_margin = 0.3
    sc.controller.theta_d = [0.0, 1.7, -1.2346]  # 0.2 from theta_2's upper limit 1.9
    with pytest.raises(ScenarioError, match=r"controller.theta_d\[1\] = 1.7 .*band"):
        check_scenario(sc)
    sc.controller.joint_limit_margin = -0.1
    sc.controller.theta_d = [0.0, 0.6065, -1.2346]
    with pytest.raises(ScenarioError, match="joint_limit_margin"):
        check_scenario(sc)


@pytest.mark.slow
def test_the_term_keeps_the_elbow_off_the_limit_it_hits_without(tmp_path):
    """drake_mm/scenarios/joint_limits.yaml, 25 s: with today's eq. (12) theta_3 reaches its
    limit -2.6 rad (at about 16 s); with the term (margin 0.4 rad) it stays more than
    0.2 rad from it."""
    import copy
    from pathlib import Path

    from drake_mm.pipeline.run import run_scenario

    base = load_scenario(Path(__file__).resolve().parents[1] / "drake_mm"
                         / "scenarios" / "joint_limits.yaml")
    closest = {}
    for margin in (0.0, 0.4):
        sc = copy.deepcopy(base)
        sc.duration, sc.name = 25.0, f"jl_{margin}"
        sc.controller.joint_limit_margin = margin
        run_scenario(sc, tmp_path, figures=False, progress=False)
        theta_3 = np.load(tmp_path / sc.name / "log.npz")["q"][:, 5]
        closest[margin] = float(theta_3.min() - LO[2])
    assert closest[0.0] < 0.01
    assert closest[0.4] > 0.2
