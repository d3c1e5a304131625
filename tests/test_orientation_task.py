"""The position-and-orientation task h = [h_pos, h_or]: the tool axis (m = 5) and the
full orientation (m = 6).  Their errors by hand, their Jacobians and the
angular-velocity Jacobian against finite differences, eq. (8) with the extra rows (J v_c
against the saturated error, an identity of eq. 8 worked out by hand), the checks, and
short runs of the packaged scenarios."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from pydrake.math import RollPitchYaw

from drake_mm.control.laws.orientation import FullOrientationTask, ToolAxisTask
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import ScenarioError, load_scenario
from drake_mm.pipeline.validation import check_scenario, kinematics_for
from drake_mm.robot.kinematics import MobileManipulatorKinematics

CYTON_URL = "package://drake_mm/urdf/cyton7_mobile_manipulator.urdf"
DOWN = [0.0, 0.0, -1.0]


@pytest.fixture(scope="module")
def cyton():
    return MobileManipulatorKinematics(CYTON_URL, end_effector_frame="tool_center")


def test_tool_axis_error_by_hand():
    task = ToolAxisTask([1, 0, 0], DOWN)
    # turned +90 deg about y: x goes to -z, the tool points down: no error
    np.testing.assert_allclose(task.h_or(RotationMatrix.MakeYRotation(np.pi / 2).matrix()),
                               [0, 0], atol=1e-15)
    # identity: the tool is horizontal, 90 deg off: |h_or| = sin 90 deg = 1
    assert np.linalg.norm(task.h_or(np.eye(3))) == pytest.approx(1.0)
    # 30 deg short of down: |h_or| = sin 30 deg, alignment cos 30 deg
    R = RotationMatrix.MakeYRotation(np.pi / 2 - np.pi / 6).matrix()
    assert np.linalg.norm(task.h_or(R)) == pytest.approx(0.5)
    assert task.alignment(R) == pytest.approx(np.cos(np.pi / 6))
    with pytest.raises(ValueError, match="target"):
        ToolAxisTask([1, 0, 0], [0, 0, 0])


def _fd_columns(f, q, T, eps=1e-6):
    return np.column_stack([(f(q + eps * T[:, k]) - f(q - eps * T[:, k])) / (2 * eps)
                            for k in range(T.shape[1])])


def test_angular_jacobian_against_finite_differences(cyton):
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-1, 1, cyton.nq)
        R0 = cyton.rotation(q)

        def omega_from(qq):  # R(qq) R0^T = I + [omega dt]x to first order
            S = cyton.rotation(qq) @ R0.T
            return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])

        J_fd = _fd_columns(omega_from, q, cyton.T(q))
        np.testing.assert_allclose(cyton.J_angular(q), J_fd, atol=1e-8)


@pytest.mark.parametrize("axis, target", [([1, 0, 0], DOWN), ([0, 0.6, 0.8], [1, 1, 0])])
def test_tool_axis_jacobian_against_finite_differences(cyton, axis, target):
    task = ToolAxisTask(axis, target)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = rng.uniform(-1, 1, cyton.nq)
        J_or = task.jacobian(cyton.rotation(q), cyton.J_angular(q))
        J_fd = _fd_columns(lambda qq: task.h_or(cyton.rotation(qq)), q, cyton.T(q))
        assert J_or.shape == (2, 9)
        np.testing.assert_allclose(J_or, J_fd, atol=1e-8)


def test_eq8_with_the_orientation_rows(cyton):
    """J v_c = v_hd + L_K tanh(L_K^-1 K h_tilde) for the 5 rows: J J+ = I and J kills
    the null-space term, so this holds for any v0 (no scaling reached here)."""
    sc = load_scenario(experiment_path("cyton7/tool_down"))
    check_scenario(sc)
    p = sc.controller
    ctrl = KinematicController(cyton, p)
    q = np.array(sc.initial_q) + np.r_[0, 0, 0, 0.05, -0.04, 0.03, 0.02, 0.01, -0.05, 0.02]
    h_d = cyton.h(q) + np.array([0.02, -0.01, 0.01])
    v_hd = np.array([0.15, 0.1, 0.0])
    v_c = ctrl.compute(q, h_d, v_hd, np.array([0.05, -0.1]))[0]
    task = ToolAxisTask(p.tool_axis, p.tool_axis_target)
    R = cyton.rotation(q)
    J = np.vstack([cyton.J(q), task.jacobian(R, cyton.J_angular(q))])
    e = np.r_[h_d - cyton.h(q), -task.h_or(R)]
    K, L_K = np.r_[p.K, p.K_or], np.r_[p.L_K, p.L_K_or]
    np.testing.assert_allclose(J @ v_c, np.r_[v_hd, 0, 0] + L_K * np.tanh(K * e / L_K),
                               atol=1e-10)


def test_orientation_task_checks():
    sc = load_scenario(experiment_path("cyton7/tool_down"))
    sc.controller.tool_axis_target = [0.0, 0.0, 1.0]   # up: the start points down
    with pytest.raises(ScenarioError, match="180 deg from controller.tool_axis_target"):
        check_scenario(sc)
    sc.controller.tool_axis_target = [0.0, 0.0, -1.0]
    sc.controller.K_or = [0.5]
    with pytest.raises(ScenarioError, match="controller.K_or"):
        check_scenario(sc)


@pytest.mark.slow
def test_tool_stays_down_while_tracking(tmp_path):
    """20 s of the packaged scenario: the tool axis within 0.1 deg of down in the
    second half (it starts exactly down) while the position error shrinks."""
    from drake_mm.pipeline.run import run_scenario

    sc = load_scenario(experiment_path("cyton7/tool_down"))
    sc.duration = 20.0
    run_scenario(sc, tmp_path, figures=False, progress=False)
    log = np.load(tmp_path / sc.name / "log.npz")
    kin = kinematics_for(sc.robot)
    task = ToolAxisTask(sc.controller.tool_axis, sc.controller.tool_axis_target)
    angle = np.degrees(np.arccos(np.clip(
        [task.alignment(kin.rotation(q)) for q in log["q"]], -1, 1)))
    n = len(angle)
    assert angle[n // 2:].max() < 0.1
    e = np.linalg.norm(log["h_tilde"], axis=1)
    assert e[-1] < 0.5 * e[0]


R_DOWN = RotationMatrix.MakeYRotation(np.pi / 2).matrix()   # x axis down


def test_full_orientation_error_by_hand():
    task = FullOrientationTask(R_DOWN)
    np.testing.assert_allclose(task.error(R_DOWN), 0.0, atol=1e-15)
    # turned 0.3 rad about the world's vertical past R_d: 0.3 rad back about z
    R = RotationMatrix.MakeZRotation(0.3).matrix() @ R_DOWN
    np.testing.assert_allclose(task.error(R), [0, 0, -0.3], atol=1e-12)
    assert task.angle(R) == pytest.approx(0.3)
    # 2.5 rad about x short of it
    R = RotationMatrix.MakeXRotation(-2.5).matrix() @ R_DOWN
    np.testing.assert_allclose(task.error(R), [2.5, 0, 0], atol=1e-12)


@pytest.mark.parametrize("rpy", [[0.0, np.pi / 2, 0.0], [0.4, -0.3, 1.2]])
def test_full_orientation_jacobian_against_finite_differences(cyton, rpy):
    task = FullOrientationTask(RotationMatrix(RollPitchYaw(rpy)).matrix())
    rng = np.random.default_rng(13)
    for _ in range(3):
        q = rng.uniform(-1, 1, cyton.nq)
        if task.angle(cyton.rotation(q)) > 2.8:
            continue
        J_or = task.jacobian(cyton.rotation(q), cyton.J_angular(q))
        # e_dot = 0 - J_or v: the error's finite differences are -J_or
        J_fd = _fd_columns(lambda qq: task.error(cyton.rotation(qq)), q, cyton.T(q))
        np.testing.assert_allclose(-J_or, J_fd, atol=1e-7)


def test_eq8_with_the_full_orientation_rows(cyton):
    sc = load_scenario(experiment_path("cyton7/orientation_full"))
    check_scenario(sc)
    p = sc.controller
    ctrl = KinematicController(cyton, p)
    q = np.array(sc.initial_q) + np.r_[0, 0, 0.1, 0.05, -0.04, 0.03, 0.02, 0.01, -0.05, 0.02]
    h_d = cyton.h(q) + np.array([0.02, -0.01, 0.01])
    v_hd = np.array([0.15, 0.1, 0.0])
    v_c = ctrl.compute(q, h_d, v_hd, np.zeros(2))[0]
    task = FullOrientationTask(RotationMatrix(RollPitchYaw(p.orientation_rpy)).matrix())
    R = cyton.rotation(q)
    J = np.vstack([cyton.J(q), task.jacobian(R, cyton.J_angular(q))])
    e = np.r_[h_d - cyton.h(q), task.error(R)]
    K, L_K = np.r_[p.K, p.K_or], np.r_[p.L_K, p.L_K_or]
    np.testing.assert_allclose(J @ v_c, np.r_[v_hd, 0, 0, 0] + L_K * np.tanh(K * e / L_K),
                               atol=1e-10)


def test_full_orientation_checks():
    sc = load_scenario(experiment_path("cyton7/orientation_full"))
    sc.controller.tool_axis = [1.0, 0.0, 0.0]
    with pytest.raises(ScenarioError, match="not together with controller.tool_axis"):
        check_scenario(sc)
    sc.controller.tool_axis = []
    sc.controller.K_or = [0.5, 0.5]
    with pytest.raises(ScenarioError, match="K_or .*needs 3 finite values"):
        check_scenario(sc)
    paper = load_scenario(experiment_path("trajectory_tracking"))   # 3 arm joints: n = 5
    paper.controller.orientation_rpy = [0.0, 0.0, 0.0]
    with pytest.raises(ScenarioError, match="m = 6 rows, more than the robot's 2 \\+ 3"):
        check_scenario(paper)


@pytest.mark.slow
def test_orientation_held_while_tracking(tmp_path):
    """20 s of cyton7/orientation_full: the platform turns by tens of degrees, the end
    effector's orientation stays within 2.5 deg of R_d (it starts on it; the start, off
    the trajectory, turns the platform fastest) and within 0.5 deg in the second half."""
    from drake_mm.pipeline.run import run_scenario

    sc = load_scenario(experiment_path("cyton7/orientation_full"))
    sc.duration = 20.0
    run_scenario(sc, tmp_path, figures=False, progress=False)
    log = np.load(tmp_path / sc.name / "log.npz")
    kin = kinematics_for(sc.robot)
    task = FullOrientationTask(RotationMatrix(RollPitchYaw(sc.controller.orientation_rpy))
                               .matrix())
    angle = np.degrees([task.angle(kin.rotation(q)) for q in log["q"]])
    assert np.ptp(log["q"][:, 2]) > np.radians(40)   # the platform does turn
    assert angle.max() < 2.5
    assert angle[len(angle) // 2:].max() < 0.5
