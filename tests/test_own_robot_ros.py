"""A user's robot as ROS users ship it (issue: "your own real robot in two minutes").

The robot is generated (``tests/own_robot_urdf.py``): a round base, a torso lift, a
pan-tilt head with a ``package://`` mesh, a 7-joint arm with three continuous roll
joints, a two-finger gripper, no transmissions.  Every expected number is worked out by
hand from the generator's dimensions (link offsets, wheel data, limits), from the
equations (the explicit-step condition on the plant's mass matrix) or measured
independently (a plant's frame poses), never taken from the code under test.
"""

from __future__ import annotations

import math
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import own_robot_urdf as bot  # noqa: E402

from drake_mm.pipeline.scenario import ScenarioError, load_scenario  # noqa: E402
from drake_mm.pipeline.validation import (  # noqa: E402
    check_scenario,
    kinematics_for,
    platform_footprint,
)
from drake_mm.robot.kinematics import MobileManipulatorKinematics  # noqa: E402
from drake_mm.schema import RobotConfig, Scenario  # noqa: E402

OPTIONS = dict(platform_body="base_link", end_effector_frame="tool_link")


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    return bot.write_robot_package(tmp_path_factory.mktemp("ws"))


@pytest.fixture(scope="module")
def kin(urdf):
    return MobileManipulatorKinematics(str(urdf), **OPTIONS,
                                       locked_joints={"torso_lift_joint": 0.2})


# -- 1. package:// -------------------------------------------------------------------
def test_package_xml_above_the_urdf_resolves_the_mesh(kin):
    """The head's collision mesh is package://my_robot_description/meshes/head.obj,
    found through the package.xml two folders above the URDF: the head link collides
    as a 0.12 m cube (the .obj's vertices)."""
    plant, inspector = kin.plant, kin.scene_graph.model_inspector()
    head = plant.GetBodyByName("head_tilt_link")
    (gid,) = plant.GetCollisionGeometriesForBody(head)
    hull = inspector.GetShape(gid).GetConvexHull()
    pts = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
    np.testing.assert_allclose(pts.max(axis=0) - pts.min(axis=0), [0.12] * 3, atol=1e-12)


def _outside_copy(urdf, tmp_path):
    """The URDF alone in a folder with no package.xml above it."""
    lone = tmp_path / "elsewhere" / "robot.urdf"
    lone.parent.mkdir(parents=True)
    lone.write_text(urdf.read_text())
    return lone


def test_unknown_package_is_one_line_naming_the_ways(urdf, tmp_path):
    lone = _outside_copy(urdf, tmp_path)
    with pytest.raises(ValueError) as err:
        MobileManipulatorKinematics(str(lone), **OPTIONS)
    text = str(err.value)
    assert "my_robot_description" in text and "robot.packages" in text
    assert "ROS_PACKAGE_PATH" in text and "\n" not in text


def test_robot_packages_and_ros_package_path(urdf, tmp_path, monkeypatch):
    lone = _outside_copy(urdf, tmp_path)
    folder = urdf.parent.parent
    by_field = MobileManipulatorKinematics(
        str(lone), **OPTIONS, packages={"my_robot_description": str(folder)})
    assert by_field.plant.HasBodyNamed("head_tilt_link")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(folder.parent))
    by_env = MobileManipulatorKinematics(str(lone), **OPTIONS,
                                         locked_joints={"head_tilt_joint": 0.1})
    assert by_env.plant.num_positions() == by_field.plant.num_positions()


def test_scenario_packages_relative_to_the_scenario_file(urdf, tmp_path):
    lone = _outside_copy(urdf, tmp_path)
    (tmp_path / "run.yaml").write_text(
        f"robot:\n  model_url: elsewhere/robot.urdf\n  platform_body: base_link\n"
        f"  end_effector_frame: tool_link\n  packages: {{my_robot_description: "
        f"{Path('..') / urdf.parent.parent.relative_to(tmp_path.parent)}}}\n")
    sc = load_scenario(tmp_path / "run.yaml")
    assert Path(sc.robot.packages["my_robot_description"]) == urdf.parent.parent.resolve()
    assert Path(sc.robot.model_url) == lone.resolve()


def _binary_stl(path, lo, hi):
    """A binary STL of the box [lo, hi] (12 triangles)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = [np.where([i & 1, i & 2, i & 4], hi, lo) for i in range(8)]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for f in faces:
        data += struct.pack("<12fH", 0, 0, 0, *c[f[0]], *c[f[1]], *c[f[2]], 0)
    path.write_bytes(data)


def test_unreadable_collision_mesh_named_or_bounded(tmp_path):
    urdf = bot.write_robot_package(
        tmp_path, gripper_collision=f"package://{bot.PACKAGE}/meshes/gripper.stl")
    _binary_stl(urdf.parent.parent / "meshes" / "gripper.stl", [-0.14, -0.065, -0.035],
                [0.0, 0.065, 0.035])
    with pytest.raises(ValueError) as err:
        MobileManipulatorKinematics(str(urdf), **OPTIONS)
    text = str(err.value)
    assert "gripper.stl" in text and "gripper_link" in text
    assert "robot.unreadable_meshes: bounding_box" in text and "\n" not in text
    boxed = MobileManipulatorKinematics(str(urdf), **OPTIONS,
                                        unreadable_meshes="bounding_box")
    assert [m[0] for m in boxed.layout.replaced_meshes] == ["gripper_link"]
    plant, inspector = boxed.plant, boxed.scene_graph.model_inspector()
    (gid,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("gripper_link"))
    shape = inspector.GetShape(gid)
    np.testing.assert_allclose([shape.width(), shape.depth(), shape.height()],
                               [0.14, 0.13, 0.07], atol=1e-6)
    # its centre where the STL's box is: 0.07 m behind the gripper frame
    np.testing.assert_allclose(inspector.GetPoseInFrame(gid).translation(),
                               [-0.07, 0, 0], atol=1e-6)


# -- 2., 3. locked joints, arm joints of any 1-DOF type ------------------------------------
def test_joints_off_the_arm_locked_and_listed(kin):
    layout = kin.layout
    assert layout.arm_joints == bot.ARM_JOINTS
    assert layout.locked_joints == {"torso_lift_joint": 0.2, "head_pan_joint": 0.0,
                                    "head_tilt_joint": 0.0, "l_gripper_finger_joint": 0.0,
                                    "r_gripper_finger_joint": 0.0}
    assert set(layout.wheels) == set(bot.WHEELS)
    assert layout.added_actuators == bot.ARM_JOINTS      # no <transmission> in the model
    # positions: the planar base, 7 arm joints, 3 free wheels; nothing else moves
    assert kin.plant.num_positions() == 3 + 7 + 3
    assert any("torso_lift_joint = 0.2" in n for n in layout.notes())


@pytest.mark.parametrize("q", [
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [0.3, -0.2, 0.4, 0.5, 0.3, 0.0, -0.9, 0.0, 0.4, 0.0],
    [-1.0, 2.0, -2.5, -1.2, -0.6, 0.0, 1.4, 0.0, -1.1, 0.0],
])
def test_h_with_the_torso_locked_is_the_hand_computation(kin, q):
    np.testing.assert_allclose(kin.h(np.array(q, float)), bot.h_by_hand(q, torso=0.2),
                               atol=1e-12)


def test_the_torso_lift_as_an_arm_joint(urdf):
    """Default arm joints: every 1-DOF joint on the chain, the prismatic torso first; its
    column of J is the vertical (m/s of the slide -> m/s of h)."""
    kin = MobileManipulatorKinematics(str(urdf), **OPTIONS)
    assert kin.layout.arm_joints == ("torso_lift_joint",) + bot.ARM_JOINTS
    q = np.array([0.3, -0.2, 0.4, 0.15, 0.3, 0.5, 0, -0.9, 0, 0.4, 0])
    np.testing.assert_allclose(kin.h(q), bot.h_by_hand(np.delete(q, 3), torso=0.15),
                               atol=1e-12)
    np.testing.assert_allclose(kin.J(q)[:, 2], [0, 0, 1], atol=1e-12)
    assert kin.prismatic_joints() == [0]
    # the slide's theta_d is the middle of its travel; the URDF's 0.1 m/s limit is kept
    assert kin.optimal_arm_configuration()[0][0] == pytest.approx(0.19, abs=1e-12)
    assert kin.joint_velocity_limits()[0] == pytest.approx(0.1)


def test_locked_joint_outside_its_limits_is_named(urdf):
    with pytest.raises(ValueError, match=r"robot.locked_joints.torso_lift_joint = 0.5: "
                                         r"outside the joint's limits \[0, 0.38\]"):
        MobileManipulatorKinematics(str(urdf), **OPTIONS,
                                    locked_joints={"torso_lift_joint": 0.5})
    with pytest.raises(ValueError, match="robot.locked_joints: the model has no moving "
                                         "joint 'neck'"):
        MobileManipulatorKinematics(str(urdf), **OPTIONS, locked_joints={"neck": 0.0})


# -- 4. any platform shape ----------------------------------------------------------------
def test_round_base_footprint_and_scanner_mount(kin):
    from drake_mm.control.systems.range_sensor import default_scanner_mount

    shapes, desc = platform_footprint(kin)
    assert shapes[0][0] == "circle" and shapes[0][2] == pytest.approx(bot.BODY_RADIUS)
    np.testing.assert_allclose(shapes[0][1], [0, 0], atol=1e-12)
    assert "cylinder of radius 0.28" in desc
    box, X = kin.platform_box_geometry()
    # the 32-gon drawn round the circle: corners at r / cos(pi / 32) on the axes
    r = bot.BODY_RADIUS / math.cos(math.pi / 32)
    np.testing.assert_allclose([box.width(), box.depth(), box.height()],
                               [2 * r, 2 * r, bot.BODY_LENGTH], atol=1e-12)
    np.testing.assert_allclose(X.translation(), [0, 0, bot.BODY_Z], atol=1e-12)
    np.testing.assert_allclose(default_scanner_mount(kin), [r, 0, bot.BODY_Z], atol=1e-12)


def test_mesh_platform_footprint_is_its_hull(tmp_path):
    text = bot.robot_urdf().replace(
        f'<cylinder radius="{bot.BODY_RADIUS}" length="{bot.BODY_LENGTH}"/></geometry>'
        '</collision>',
        f'<mesh filename="package://{bot.PACKAGE}/meshes/head.obj" scale="3 2 1"/>'
        '</geometry></collision>')
    urdf = bot.write_robot_package(tmp_path)
    urdf.write_text(text)
    kin = MobileManipulatorKinematics(str(urdf), **OPTIONS)
    ((kind, hull),), desc = platform_footprint(kin)
    assert kind == "poly" and "mesh of 0.36 x 0.24 m" in desc
    np.testing.assert_allclose(np.sort(np.abs(hull), axis=0),
                               [[0.18, 0.12]] * 4, atol=1e-12)


def test_a_platform_without_collision_geometry_refused_by_check_and_run(tmp_path):
    from drake_mm.cli import main

    text = bot.robot_urdf()
    body = text[text.index('<link name="base_link">'):text.index("</link>") + 7]
    urdf = bot.write_robot_package(tmp_path)
    urdf.write_text(text.replace(body, body[:body.index("<collision>")] + "</link>"))
    scenario = tmp_path / "bare.yaml"
    scenario.write_text(f"robot: {{model_url: {urdf}, platform_body: base_link, "
                        "end_effector_frame: tool_link, locked_joints: "
                        "{torso_lift_joint: 0.2}}\nduration: 0.5\n")
    _same_refusal(main, scenario, tmp_path, "has no collision geometry")


def _same_refusal(main, scenario, tmp_path, words):
    import contextlib
    import io

    messages = []
    for extra in (["--check"], ["--out", str(tmp_path / "out"), "--no-figures", "-q"]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            status = main(["run", str(scenario), *extra])
        messages.append((status, err.getvalue().strip()))
    assert messages[0] == messages[1], messages
    assert messages[0][0] == 2 and words in messages[0][1], messages


@pytest.mark.parametrize("robot, words", [
    ("locked_joints: {torso_lift_joint: 0.5}", "outside the joint's limits"),
    ("locked_joints: {neck: 0.0}", "no moving joint 'neck'"),
    ("arm_joints: [shoulder_pan_joint, head_pan_joint]", "not on the chain"),
    ("unreadable_meshes: boxes", "robot.unreadable_meshes"),
    ("packages: {other: /no/such/folder}", "robot.packages.other"),
])
def test_check_and_run_agree_on_every_refusal(urdf, tmp_path, robot, words):
    from drake_mm.cli import main

    scenario = tmp_path / "bad.yaml"
    scenario.write_text(f"robot:\n  model_url: {urdf}\n  platform_body: base_link\n"
                        f"  end_effector_frame: tool_link\n  {robot}\nduration: 0.5\n")
    _same_refusal(main, scenario, tmp_path, words)


# -- 5. stable loops over the workspace -------------------------------------------------
def _explicit_step_gain(kin, kp, theta, h=1e-3):
    """h lambda_max(M^-1 K) of the arm loops at ``theta``, from the plant's mass matrix."""
    plant = kin.plant
    ctx = plant.CreateDefaultContext()
    q = plant.GetPositions(ctx)
    q[kin.indices.q_index[3:]] = theta
    plant.SetPositions(ctx, q)
    arm = kin.indices.qd_index[3:]
    Minv = np.linalg.inv(plant.CalcMassMatrix(ctx))[np.ix_(arm, arm)]
    return h * max(np.linalg.eigvals(Minv @ np.diag(kp)).real)


def test_gains_at_theta_d_alone_diverge_with_the_arm_straight_and_ours_do_not(kin):
    """The issue's divergence: gains from the inertia at theta_d alone (M_ii / tau_arm)
    give an explicit-step gain above 2 with the arm straight; the loops' gains are
    stable there and at theta_d."""
    from drake_mm.robot.subsystem import make_robot

    plant = kin.plant
    theta_d = kin.optimal_arm_configuration()[0]
    ctx = plant.CreateDefaultContext()
    q = plant.GetPositions(ctx)
    q[kin.indices.q_index[3:]] = theta_d
    plant.SetPositions(ctx, q)
    M = plant.CalcMassMatrix(ctx)
    naive = np.array([M[i, i] for i in kin.indices.qd_index[3:]]) / RobotConfig().tau_arm
    straight = np.zeros(7)
    assert _explicit_step_gain(kin, naive, straight) > 2.0
    config = RobotConfig(model_url=kin.model_url, **OPTIONS,
                         locked_joints={"torso_lift_joint": 0.2})
    robot = make_robot(config, kinematics=kin)
    kp = robot.gains.kp[2:]
    for theta in (straight, theta_d, np.array([1.0, -1.0, 2.0, -2.0, 1.0, 1.5, -3.0])):
        assert _explicit_step_gain(kin, kp, theta) <= 1.0 + 1e-9
    report = robot.loop_report
    assert any(report.bounded) and report.explicit_step_gain <= 1.0 + 1e-9
    # a gain bounded only where it had to be: the wrist roll keeps tau_arm at theta_d
    assert report.time_constants[6] == pytest.approx(RobotConfig().tau_arm)


def test_the_shipped_robots_gains_are_not_bounded(kinematics):
    from drake_mm.robot.loop_gains import arm_loop_report

    _, report = arm_loop_report(kinematics, RobotConfig(),
                                kinematics.optimal_arm_configuration()[0])
    assert not any(report.bounded) and report.explicit_step_gain < 0.2


def test_an_unstable_gain_names_the_joint(kin):
    from drake_mm.robot.loop_gains import check_loop_stability, workspace_inverse_inertia
    from drake_mm.robot.low_level_loops import LowLevelGains

    configs, blocks = workspace_inverse_inertia(kin)
    kp = np.ones(9)
    kp[2 + 2] = 1e5                                  # upperarm_roll_joint
    with pytest.raises(ValueError, match="robot.tau_arm: .*mostly on joint "
                                         "'upperarm_roll_joint'"):
        check_loop_stability(LowLevelGains(kp=kp, ki=kp, lateral_damping=1.0), blocks,
                             configs, 1e-3, [j.name() for j in kin.indices.arm_joints])


# -- 6. values the model implies, init-robot ------------------------------------------------
def test_values_the_model_implies(urdf):
    sc = Scenario(robot=RobotConfig(model_url=str(urdf), **OPTIONS,
                                    locked_joints={"torso_lift_joint": 0.2}))
    check_scenario(sc)
    # the smaller of the URDF's limit and the paper's 1.5 rad/s, per joint
    assert sc.controller.limits == [1.0, 2.0, 1.256, 1.454, 1.5, 1.5, 1.5, 1.5, 1.5]
    # the drive wheels: 17.4 rad/s x 0.06 m, turning on the spot over a 0.38 m track
    assert sc.robot.firmware_limits == pytest.approx([17.4 * 0.06, 2 * 17.4 * 0.06 / 0.38])
    # chi: the loops' design time constant of u (0.25 s) and unit gain
    assert sc.chi_true[0] == pytest.approx(RobotConfig().tau_u, rel=0.03)
    assert sc.chi_true[3] == pytest.approx(1.0, rel=0.03)
    kin = kinematics_for(sc.robot)
    theta, _ = kin.optimal_arm_configuration()
    np.testing.assert_allclose(sc.controller.theta_d, theta, atol=0)
    lo, hi = kin.joint_limits()
    assert np.all(theta >= lo) and np.all(theta <= hi)
    # the start: h 0.1 m to the right of h_d(0) = [0, 0, 0.47] (the default trajectory),
    # the platform along x, the arm at theta_d
    np.testing.assert_allclose(kin.h(np.asarray(sc.initial_q))[:2], [0.0, -0.1], atol=1e-9)
    assert sc.initial_q[2] == 0.0 and sc.initial_q[3:] == sc.controller.theta_d


def test_chi_identified_once_per_model(urdf, monkeypatch):
    import drake_mm.robot.identification as ident

    sc = Scenario(robot=RobotConfig(model_url=str(urdf), **OPTIONS,
                                    locked_joints={"torso_lift_joint": 0.2}))
    check_scenario(sc)                              # identified (or cached) here
    monkeypatch.setattr(ident, "identify_robot_chi",
                        lambda *a, **k: pytest.fail("identified again"))
    again = Scenario(robot=RobotConfig(model_url=str(urdf), **OPTIONS,
                                       locked_joints={"torso_lift_joint": 0.2}),
                     duration=30.0)
    check_scenario(again)
    assert again.chi_true == sc.chi_true


@pytest.fixture(scope="module")
def written(urdf, tmp_path_factory):
    import contextlib
    import io

    from drake_mm.cli import main

    folder = tmp_path_factory.mktemp("init")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(["init-robot", str(urdf), "--platform", "base_link",
                       "--end-effector", "tool_link", "--out", str(folder)])
    assert status == 0
    return folder, out.getvalue()


def test_init_robot_writes_the_four_files_and_says_what_it_decided(written, urdf):
    folder, printed = written
    names = ["point_stabilization", "trajectory_tracking", "path_following",
             "obstacle_avoidance"]
    assert sorted(p.stem for p in folder.glob("*.yaml")) == sorted(names)
    assert "locked joints (held at their value): head_pan_joint = 0" in printed
    assert "torso_lift_joint" in printed.splitlines()[0]        # an arm joint by default
    assert "robot.firmware_limits: the wheels' limits" in printed
    tt = load_scenario(folder / "trajectory_tracking.yaml")
    text = (folder / "trajectory_tracking.yaml").read_text()
    assert "# model: the model's manipulability optimum" in text
    assert "# paper" in text and "# ours" in text
    check_scenario(tt)
    kin = kinematics_for(tt.robot)
    # the start: h 0.1 m to the right of h_d(0) = (0, 0, z) with the platform along x
    h0 = kin.h(np.asarray(tt.initial_q))
    np.testing.assert_allclose(h0[:2], [0.0, -0.1], atol=1e-9)
    # the height: the arm's at theta_d, 0.02 m lower (the paper's 0.47 against its 0.49)
    z_opt = kin.h(np.concatenate([[0, 0, 0], tt.controller.theta_d]))[2]
    paper = kinematics_for(RobotConfig()).h(np.asarray(Scenario().initial_q))[2]
    assert tt.reference.paper.z == pytest.approx(z_opt + 0.47 - paper, abs=1e-12)
    assert tt.initial_q[3 + 0] == pytest.approx(0.19)      # the torso mid-travel
    ps = load_scenario(folder / "point_stabilization.yaml")
    assert ps.initial_q[:3] == [0.0, -0.5, 0.0] and ps.initial_q[4:] == [0.0] * 7


def test_init_robot_runs_all_four_problems(written, tmp_path):
    """Every problem on the generated robot: tracking RMS over the second half <= 5 mm,
    point stabilisation from the arm straight to within 5 mm, no contact; the locked
    joints where they were locked (welded: the head's pose on the torso is the hand
    computation's)."""
    from drake_mm.pipeline.run import run_scenario

    folder, _ = written
    for name in ("point_stabilization", "trajectory_tracking", "path_following",
                 "obstacle_avoidance"):
        sc = load_scenario(folder / f"{name}.yaml")
        summary = run_scenario(sc, tmp_path, figures=False, progress=False)
        m = summary["metrics"]
        assert summary["complete"] and not summary["collisions"], (name, summary)
        if name == "point_stabilization":
            assert m["final_error_m"] <= 5e-3, (name, m)
        else:
            assert m["rms_error_second_half_m"] <= 5e-3, (name, m)
        assert summary["robot"]["locked_joints"]["head_tilt_joint"] == 0.0


def test_locked_joints_stay_at_their_values_during_a_run(urdf, tmp_path):
    """The head locked at pan 0.4, tilt -0.3 and a finger at 0.02 m: after 3 s of
    tracking the head's orientation on the torso is R_z(0.4) R_y(-0.3) to 1e-9 and the
    finger 0.015 + 0.02 m from the gripper's axis."""
    from pydrake.math import RollPitchYaw, RotationMatrix

    from drake_mm.pipeline.simulation import prepare_run, simulate

    sc = Scenario(duration=3.0, robot=RobotConfig(
        model_url=str(urdf), **OPTIONS,
        locked_joints={"torso_lift_joint": 0.2, "head_pan_joint": 0.4,
                       "head_tilt_joint": -0.3, "l_gripper_finger_joint": 0.02}))
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    assert error is None
    plant = run.station.robot.plant
    pc = plant.GetMyContextFromRoot(context)
    X = plant.CalcRelativeTransform(pc, plant.GetFrameByName("torso_lift_link"),
                                    plant.GetFrameByName("head_tilt_link"))
    expected = RotationMatrix.MakeZRotation(0.4) @ RotationMatrix.MakeYRotation(-0.3)
    np.testing.assert_allclose(X.rotation().matrix(), expected.matrix(), atol=1e-9)
    np.testing.assert_allclose(X.translation(), [0.05 + math.cos(0.4) * 0.14,
                                                 math.sin(0.4) * 0.14, 0.65 + 0.06],
                               atol=1e-9)
    F = plant.CalcRelativeTransform(pc, plant.GetFrameByName("gripper_link"),
                                    plant.GetFrameByName("l_gripper_finger_link"))
    np.testing.assert_allclose(F.translation(), [0, 0.035, 0], atol=1e-9)
    assert RollPitchYaw(F.rotation()).vector() == pytest.approx([0, 0, 0], abs=1e-12)


def test_unbounded_gains_refused_at_check_naming_the_joint(urdf, monkeypatch):
    """With the gains at theta_d alone (no workspace bound) the build-time condition
    refuses the scenario, naming the joint and the tau_arm that would do."""
    import drake_mm.robot.loop_gains as lg

    monkeypatch.setattr(lg, "stable_arm_gains", lambda design, blocks, h: design)
    sc = Scenario(duration=7.0, robot=RobotConfig(model_url=str(urdf), **OPTIONS,
                                                  locked_joints={"torso_lift_joint": 0.2}))
    with pytest.raises(ScenarioError, match=r"robot.tau_arm: the arm's velocity loops would "
                                            r"diverge: .* mostly on joint '\w+_joint' .*"
                                            r"raise robot.tau_arm above [0-9.]+ s"):
        check_scenario(sc)


def test_a_diverging_run_names_the_fastest_channel(written, tmp_path):
    """The issue's run: point stabilisation from the arm straight with gains from theta_d
    alone (the build's check bypassed): the run stops and names the joint whose loop
    ran away (in a child process: a NaN in the plant would end it)."""
    import subprocess

    folder, _ = written
    code = (
        "import sys\n"
        "import drake_mm.robot.loop_gains as lg\n"
        "lg.stable_arm_gains = lambda design, blocks, h: design\n"
        "lg.check_loop_stability = lambda *a, **k: 0.0\n"
        "from drake_mm.pipeline.scenario import load_scenario\n"
        "from drake_mm.pipeline.simulation import prepare_run, simulate\n"
        "sc = load_scenario(sys.argv[1]); sc.duration = 1.0\n"
        "print(simulate(prepare_run(sc), progress=False)[2])\n")
    done = subprocess.run([sys.executable, "-c", code,
                           str(folder / "point_stabilization.yaml")],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, (done.stdout[-2000:], done.stderr[-2000:])
    lines = [x for x in done.stdout.splitlines() if x.startswith("simulation stopped")]
    assert lines, (done.stdout[-2000:], done.stderr[-2000:])
    assert "fastest channel: joint " in lines[-1] and "x its limit" in lines[-1], lines


def test_a_mimic_finger_is_locked_where_its_leader_puts_it(tmp_path):
    """r_gripper_finger_joint mimics the left finger (multiplier 0.5, offset 0.01 m): with
    the left locked at 0.02 m the right is at 0.5 * 0.02 + 0.01 = 0.02 m, in the
    kinematics' plant and in the robot's discrete (SAP) plant, which had the parser's
    coupler constraint."""
    from drake_mm.robot.subsystem import make_robot

    urdf = bot.write_robot_package(tmp_path)
    urdf.write_text(urdf.read_text().replace(
        '<child link="r_gripper_finger_link"/>',
        '<child link="r_gripper_finger_link"/><mimic joint="l_gripper_finger_joint" '
        'multiplier="0.5" offset="0.01"/>'))
    config = RobotConfig(model_url=str(urdf), **OPTIONS, locked_joints={
        "torso_lift_joint": 0.2, "l_gripper_finger_joint": 0.02})
    robot = make_robot(config)
    for plant, layout in ((robot.kinematics.plant, robot.kinematics.layout),
                          (robot.plant, robot.indices.layout)):
        assert layout.locked_joints["r_gripper_finger_joint"] == pytest.approx(0.02)
        ctx = plant.CreateDefaultContext()
        F = plant.CalcRelativeTransform(ctx, plant.GetFrameByName("gripper_link"),
                                        plant.GetFrameByName("r_gripper_finger_link"))
        np.testing.assert_allclose(F.translation(), [0, -0.015 - 0.02, 0], atol=1e-12)
