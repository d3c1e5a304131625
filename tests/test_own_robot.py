"""A user's own mobile manipulator: the robot options, the second shipped robot (the
7-DOF Cyton-Alpha-like arm), relative model paths, the manipulability optimum of an arm
of fewer than 3 joints, ``identify`` on any model.

The numbers are worked out by hand from the URDFs (link lengths, mount heights) or by an
independent computation (finite differences, a grid search), never from the code's own
output.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

from drake_mm.scenarios import (
    SCENARIOS_DIR,
    PAPER_EXPERIMENTS,
    experiment_names,
    experiment_path,
)
from drake_mm.pipeline.scenario import ScenarioError, load_scenario
from drake_mm.pipeline.validation import check_scenario, kinematics_for
from drake_mm.robot.kinematics import MobileManipulatorKinematics
from drake_mm.robot.model import models_dir
from drake_mm.schema import RobotConfig, Scenario

CYTON_URL = "package://drake_mm/urdf/cyton7_mobile_manipulator.urdf"
SHIPPED_URDF = models_dir() / "urdf" / "mobile_manipulator.urdf"

# The 7-DOF arm's geometry from its URDF: arm base 0.1 m ahead of the reference point,
# shoulder pitch 0.274 + 0.06 + 0.13 m above the floor; shoulder-elbow 0.07 + 0.10,
# elbow-wrist 0.07 + 0.09, wrist pitch to the tool point 0.03 + 0.05.
MOUNT_X, SHOULDER_Z = 0.1, 0.274 + 0.06 + 0.13
L1, L2, L3 = 0.17, 0.16, 0.08


@pytest.fixture(scope="module")
def cyton():
    return MobileManipulatorKinematics(CYTON_URL, end_effector_frame="tool_center")


def cyton_h_by_hand(q):
    """h of the 7-DOF arm with its roll joints at 0 (a planar pitch chain turned by the
    base yaw theta_1 and the platform's heading)."""
    x, y, psi, t1, t2, _, t4, _, t6, _ = q
    a, b, c = t2, t2 + t4, t2 + t4 + t6          # pitch angles above horizontal
    reach = L1 * np.cos(a) + L2 * np.cos(b) + L3 * np.cos(c)
    z = SHOULDER_Z + L1 * np.sin(a) + L2 * np.sin(b) + L3 * np.sin(c)
    arm = np.array([reach * np.cos(t1), reach * np.sin(t1)])
    px = MOUNT_X + arm[0]
    py = arm[1]
    return np.array([x + np.cos(psi) * px - np.sin(psi) * py,
                     y + np.sin(psi) * px + np.cos(psi) * py, z])


def test_cyton_arm_joints_are_the_chain_never_the_wheels(cyton):
    names = [j.name() for j in cyton.indices.arm_joints]
    assert names == ["shoulder_yaw", "shoulder_pitch", "shoulder_roll", "elbow_pitch",
                     "elbow_roll", "wrist_pitch", "wrist_roll"]
    assert cyton.na == 7 and cyton.nq == 10 and cyton.nv == 9
    # the plant has the four continuous, actuated wheel joints too: 3 + 7 + 4 positions
    assert cyton.plant.num_positions() == 14
    wheels = [cyton.plant.GetJointByName(n) for n in
              ("wheel_front_left", "wheel_front_right", "wheel_rear_left", "wheel_rear_right")]
    assert all(w.num_velocities() == 1 for w in wheels)
    assert cyton.plant.num_actuators() == 11


@pytest.mark.parametrize("q", [
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [1.0, -2.0, 0.7, 0.4, 0.8, 0.0, -1.2, 0.0, -0.5, 0.0],
    [-0.3, 0.5, -2.0, -1.1, -0.4, 0.0, 1.5, 0.0, 0.9, 0.0],
])
def test_cyton_h_matches_the_hand_computation(cyton, q):
    np.testing.assert_allclose(cyton.h(np.array(q, float)), cyton_h_by_hand(q), atol=1e-12)
    if not any(q):
        np.testing.assert_allclose(cyton.h(np.zeros(10)), [0.51, 0.0, 0.464], atol=1e-12)


def test_cyton_J_against_finite_differences(cyton):
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-1, 1, 10)
        J = cyton.J(q)
        T = cyton.T(q)
        eps = 1e-6
        J_fd = np.column_stack([(cyton.h(q + eps * T[:, k]) - cyton.h(q - eps * T[:, k]))
                                / (2 * eps) for k in range(9)])
        np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_end_effector_frame_and_offset_give_the_same_point():
    """h on the shipped arm's forearm link 0.2 m along its x axis is the link
    end_effector (welded there): the option reaches any frame with an offset."""
    default = MobileManipulatorKinematics(str(SHIPPED_URDF))
    forearm = MobileManipulatorKinematics(str(SHIPPED_URDF), end_effector_frame="forearm",
                                          end_effector_offset=(0.2, 0.0, 0.0))
    assert forearm.na == 3
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 6)
        np.testing.assert_allclose(forearm.h(q), default.h(q), atol=1e-12)
        np.testing.assert_allclose(forearm.J(q), default.J(q), atol=1e-12)
    # an offset moves h by the offset turned into the world: at q = 0 along +x
    shifted = MobileManipulatorKinematics(str(SHIPPED_URDF), end_effector_offset=(0.05, 0, 0))
    np.testing.assert_allclose(shifted.h(np.zeros(6)) - default.h(np.zeros(6)),
                               [0.05, 0, 0], atol=1e-12)


@pytest.mark.parametrize("options, words", [
    (dict(end_effector_frame="tool0"), ["robot.end_effector_frame", "'tool0'", "tool_center"]),
    (dict(platform_body="base_link"), ["robot.platform_body", "'base_link'", "platform"]),
    (dict(arm_joints=("shoulder_pitch", "wheel_front_left")),
     ["robot.arm_joints", "wheel_front_left", "not on the chain"]),
    (dict(arm_joints=("elbow_pitch", "shoulder_pitch")), ["robot.arm_joints", "base to tip"]),
    (dict(arm_joints=("no_such_joint",)), ["robot.arm_joints", "no_such_joint"]),
])
def test_a_wrong_robot_option_is_named(options, words):
    opts = dict(end_effector_frame="tool_center", **{k: v for k, v in options.items()
                                                       if k != "end_effector_frame"})
    if "end_effector_frame" in options:
        opts["end_effector_frame"] = options["end_effector_frame"]
    with pytest.raises(ValueError) as err:
        MobileManipulatorKinematics(CYTON_URL, **opts)
    for word in words:
        assert word in str(err.value)


def test_a_chain_joint_left_out_of_the_arm_is_locked_at_its_value():
    """The four chain joints not named are welded (at 0, or at a value given in
    robot.locked_joints); h is then the hand computation's with them at those values."""
    kin = MobileManipulatorKinematics(
        CYTON_URL, end_effector_frame="tool_center",
        arm_joints=("shoulder_yaw", "shoulder_pitch", "elbow_pitch"),
        locked_joints={"wrist_pitch": -0.4})
    assert kin.na == 3 and kin.plant.num_positions() == 3 + 3 + 4   # + the wheels
    assert kin.layout.locked_joints == {"shoulder_roll": 0.0, "elbow_roll": 0.0,
                                        "wrist_pitch": -0.4, "wrist_roll": 0.0}
    assert set(kin.layout.wheels) == {"wheel_front_left", "wheel_front_right",
                                      "wheel_rear_left", "wheel_rear_right"}
    for q in ([0, 0, 0, 0, 0, 0], [0.4, -1.0, 0.3, 0.5, 0.7, -1.1]):
        x, y, psi, t1, t2, t4 = q
        full = [x, y, psi, t1, t2, 0.0, t4, 0.0, -0.4, 0.0]
        np.testing.assert_allclose(kin.h(np.array(q, float)), cyton_h_by_hand(full),
                                   atol=1e-12)


def test_relative_model_url_is_read_from_the_scenario_folder(tmp_path, monkeypatch):
    folder = tmp_path / "my_robot"
    folder.mkdir()
    (folder / "robot.urdf").write_text(SHIPPED_URDF.read_text())
    (folder / "run.yaml").write_text("robot: {model_url: robot.urdf}\nduration: 1.0\n")
    monkeypatch.chdir(tmp_path)   # not the scenario's folder
    sc = load_scenario(folder / "run.yaml")
    assert Path(sc.robot.model_url) == (folder / "robot.urdf").resolve()
    check_scenario(sc)
    assert kinematics_for(sc.robot).na == 3


def test_model_defaults_sized_for_a_seven_joint_arm():
    """A scenario that names only the robot gets the per-joint defaults for 7 joints."""
    sc = Scenario(robot=RobotConfig(model_url=CYTON_URL, end_effector_frame="tool_center"))
    check_scenario(sc)
    c = sc.controller
    assert len(c.theta_d) == 7 and sc.initial_q[3:] == c.theta_d
    assert c.D == [0.14, 0.2] + [0.02] * 7 and c.L_D == [0.7, 1.0] + [0.1] * 7
    assert c.limits == [1.0, 2.0] + [1.5] * 7 and c.k_v == [1.0] * 7 and c.W == [1.0] * 9


def test_cyton_optimum_is_a_local_maximum_of_the_arm_manipulability(cyton):
    theta, w = cyton.optimal_arm_configuration()
    # elbow-up like the paper's: upper arm raised, forearm bent down
    assert theta[1] > 0 and theta[3] < 0
    assert w == pytest.approx(cyton.arm_manipulability(theta), rel=1e-12)
    rng = np.random.default_rng(1)
    for _ in range(30):
        d = rng.normal(size=7)
        d[0] = 0.0
        assert cyton.arm_manipulability(theta + 1e-3 * d / np.linalg.norm(d)) <= w + 1e-12


def _two_joint_urdf(tmp_path):
    """The shipped robot with theta3 welded at 0: a 2-DOF arm (yaw + pitch)."""
    text = SHIPPED_URDF.read_text()
    start = text.index('<joint name="theta3" type="revolute">')
    end = text.index("</transmission>", start) + len("</transmission>")
    weld = ('<joint name="theta3" type="fixed">\n    <parent link="upper_arm"/>'
            '<child link="forearm"/>\n    <origin xyz="0.205 0 0"/>\n  </joint>')
    path = tmp_path / "two_joint.urdf"
    path.write_text(text[:start] + weld + text[end:])
    return path


def test_an_arm_of_two_joints_uses_the_whole_robot_manipulability(tmp_path):
    kin = MobileManipulatorKinematics(str(_two_joint_urdf(tmp_path)))
    assert kin.na == 2 and kin.manipulability_measure() == "whole robot"
    with pytest.warns(UserWarning, match="no manipulability of its own"):
        theta, w = kin.optimal_arm_configuration()
    # a grid search over the pitch joint of w = sqrt(det(J J^T)) of the whole robot
    lo, hi = kin.joint_limits()
    grid = np.linspace(lo[1], hi[1], 2001)
    ws = [kin.manipulability(np.array([0, 0, 0, 0.0, t])) for t in grid]
    assert w == pytest.approx(max(ws), rel=1e-5)
    assert w > 0.01
    # the same arguments again: kept, no second warning needed to say it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kin.optimal_arm_configuration()


def test_the_robots_experiments_are_packaged_beside_the_papers():
    names = experiment_names()
    for name in PAPER_EXPERIMENTS:
        assert name in names and f"cyton7/{name}" in names
        assert experiment_path(f"cyton7/{name}").parent == SCENARIOS_DIR / "cyton7"
    for bad in ("cyton7/../trajectory_tracking", "other/trajectory_tracking", "cyton7/"):
        with pytest.raises(FileNotFoundError):
            experiment_path(bad)


@pytest.mark.parametrize("name", PAPER_EXPERIMENTS)
def test_cyton_scenarios_are_valid_and_their_theta_d_is_the_optimum(name, cyton):
    sc = load_scenario(experiment_path(f"cyton7/{name}"))
    check_scenario(sc)
    theta, _ = cyton.optimal_arm_configuration()
    first = 1 if name == "point_stabilization" else 0   # theta_1d = pi there (paper)
    # (the wrist roll turns about the tool axis: h does not depend on it, the optimum
    # is flat along it)
    np.testing.assert_allclose(sc.controller.theta_d[first:], theta[first:], atol=5e-4)
    assert len(sc.controller.D) == 9


@pytest.mark.slow
def test_identify_reproduces_the_chi_true_of_every_shipped_scenario():
    """``drake-mm identify --scenario FILE`` (its function, 40 s of excitation) on each
    shipped robot gives the chi_true written in that robot's scenario files."""
    from drake_mm.studies.identify import identify_robot_chi, robot_of_scenario

    for folder, prefix in ((SCENARIOS_DIR, ""), (SCENARIOS_DIR / "cyton7", "cyton7/")):
        config, theta = robot_of_scenario(f"{prefix}trajectory_tracking")
        chi = identify_robot_chi(config, theta=theta).chi
        for path in sorted(folder.glob("*.yaml")):
            written = np.asarray(load_scenario(path).chi_true)
            # theta_1, theta_2, theta_4, theta_6 (time constants, gains ~1): 0.5 %;
            # theta_3, theta_5 (small, from the arm's mass ahead of the point): 5e-4
            big = [0, 1, 3, 5]
            np.testing.assert_allclose(written[big], chi[big], rtol=5e-3, err_msg=str(path))
            np.testing.assert_allclose(written[[2, 4]], chi[[2, 4]], atol=5e-4,
                                       err_msg=str(path))


def test_package_data_carries_the_second_robot():
    """pyproject's package-data globs cover the new model and its scenario files (what a
    wheel installs; tests/test_install.py installs one)."""
    import fnmatch
    import tomllib

    root = Path(__file__).resolve().parents[1]
    data = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]
    needed = {"drake_mm": ["models/urdf/cyton7_mobile_manipulator.urdf"],
              "drake_mm.scenarios": [f"cyton7/{p.name}" for p in
                                       (SCENARIOS_DIR / "cyton7").glob("*.yaml")]}
    assert len(needed["drake_mm.scenarios"]) >= 4
    for package, files in needed.items():
        for name in files:
            assert any(fnmatch.fnmatch(name, g) for g in data[package]), (package, name)


def test_the_long_arm_keeps_the_gravity_feedforward_block(cyton):
    # 7 joints > GRAVITY_IN_LAW_MAX_JOINTS: Drake's InverseDynamics block feeds tau_g.
    from drake_mm.robot.subsystem import make_robot

    robot = make_robot(RobotConfig(model_url=CYTON_URL, end_effector_frame="tool_center"),
                       kinematics=cyton)
    loops = robot.diagram.GetSubsystemByName("low_level_velocity_loops")
    assert robot.diagram.HasSubsystemNamed("arm_gravity_feedforward")
    assert loops.GetInputPort("tau_g").size() == 7
