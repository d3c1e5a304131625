"""RangeSensor on the robot diagram against hand geometry (box platform vs cylinder)."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_mm.control.systems.range_sensor import (
    RangeSensor,
    incidence_angle,
    obstacle_prisms,
    platform_footprint_box,
    scanner_mount,
)
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import Obstacle, RangeSensorParams, RobotConfig

# Platform collision box 0.508 x 0.497 x 0.274 centred on the reference point (x, y).
HALF_L, HALF_W = 0.508 / 2, 0.497 / 2
CYL_C, CYL_R = np.array([1.5, -0.3]), 0.2
Q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.6, -1.2])


@pytest.fixture
def robot():
    # A fresh robot per test: a built robot diagram can sit in only one Diagram.
    return make_robot(RobotConfig(), obstacles=[
        Obstacle(shape="cylinder", position=list(CYL_C), radius=CYL_R, height=0.3)])


def build(robot, params=RangeSensorParams(model="all_round"), appear_times=None):
    b = DiagramBuilder()
    rob = b.AddSystem(robot.diagram)
    sensor = b.AddSystem(RangeSensor(
        params,
        platform_geometry_ids=robot.plant.GetCollisionGeometriesForBody(
            robot.indices.platform_body),
        obstacle_ids=robot.obstacle_ids,
        platform_frame_id=robot.plant.GetBodyFrameIdOrThrow(
            robot.indices.platform_body.index()),
        prisms=obstacle_prisms(robot.scene_graph.model_inspector(), robot.obstacle_ids),
        mount=scanner_mount(params, robot.kinematics),
        footprint=platform_footprint_box(robot.kinematics),
        appear_times=appear_times))
    b.Connect(rob.GetOutputPort("query"), sensor.GetInputPort("query"))
    b.Connect(rob.GetOutputPort("q"), sensor.GetInputPort("q"))
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    robot.set_initial_state(ctx, Q0)
    return diagram, sensor, ctx


def sample(sensor, root_ctx, t=0.0):
    root_ctx.SetTime(t)
    ctx = sensor.GetMyMutableContextFromRoot(root_ctx)
    new = sensor.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()
    ctx.SetDiscreteState(new)
    return (sensor.GetOutputPort("d").Eval(ctx)[0],
            sensor.GetOutputPort("alpha").Eval(ctx)[0])


def hand_distance_and_point():
    # The cylinder's centre (1.5, -0.3) is ahead of the front face (x = 0.254) and
    # beyond the right side (y = -0.2485): the closest point of the box is its front
    # right corner; the heights overlap, so the distance is planar.
    corner = np.array([HALF_L, -HALF_W])
    to_corner = corner - CYL_C
    dist = np.linalg.norm(to_corner)          # sqrt(1.246^2 + 0.0515^2) = 1.247064
    p_obs = CYL_C + CYL_R * to_corner / dist  # closest point on the cylinder
    return dist - CYL_R, p_obs


def test_hand_numbers():
    d, p = hand_distance_and_point()
    assert d == pytest.approx(math.hypot(1.246, 0.0515) - 0.2, abs=1e-12)
    assert d == pytest.approx(1.047064, abs=1e-6)
    # alpha clockwise from the heading: obstacle on the right -> positive.
    assert incidence_angle(p, 0.0, 0.0, 0.0) == pytest.approx(
        math.atan2(-p[1], p[0]), abs=1e-15)
    assert incidence_angle([1.0, -1.0], 0, 0, 0) == pytest.approx(math.pi / 4)
    assert incidence_angle([1.0, 1.0], 0, 0, 0) == pytest.approx(-math.pi / 4)
    # Rotated platform: heading +y, obstacle at +x is on the right.
    assert incidence_angle([1.0, 0.0], 0, 0, math.pi / 2) == pytest.approx(math.pi / 2)


def test_distance_and_angle_to_the_cylinder(robot):
    _, sensor, ctx = build(robot)
    d, alpha = sample(sensor, ctx)
    d_hand, p_obs = hand_distance_and_point()
    assert d == pytest.approx(d_hand, abs=1e-6)
    alpha_hand = math.atan2(-p_obs[1], p_obs[0])  # = 0.2209 rad
    assert alpha > 0
    assert alpha == pytest.approx(alpha_hand, abs=1e-4)


def test_before_the_first_sample_nothing_is_seen(robot):
    _, sensor, ctx = build(robot)
    sctx = sensor.GetMyContextFromRoot(ctx)
    assert sensor.GetOutputPort("d").Eval(sctx)[0] == math.inf
    assert sensor.GetOutputPort("alpha").Eval(sctx)[0] == 0.0


def test_obstacle_beyond_max_range_is_not_seen(robot):
    _, sensor, ctx = build(robot, RangeSensorParams(model="all_round", max_range=1.0))  # d = 1.047 > 1.0
    d, alpha = sample(sensor, ctx)
    assert d == math.inf
    assert alpha == 0.0
    robot2 = make_robot(RobotConfig(), obstacles=[
        Obstacle(shape="cylinder", position=list(CYL_C), radius=CYL_R, height=0.3)])
    _, sensor, ctx = build(robot2, RangeSensorParams(model="all_round", max_range=1.1))
    d, _ = sample(sensor, ctx)
    assert d == pytest.approx(hand_distance_and_point()[0], abs=1e-6)


def test_appear_time_in_the_future_hides_the_obstacle(robot):
    _, sensor, ctx = build(robot, appear_times=[5.0])
    d, alpha = sample(sensor, ctx, t=1.0)
    assert d == math.inf and alpha == 0.0
    d, alpha = sample(sensor, ctx, t=5.0)
    assert d == pytest.approx(hand_distance_and_point()[0], abs=1e-6)
    assert alpha > 0


def test_validation():
    # The schema checks the values (once per run, when the scenario is resolved).
    with pytest.raises(ValueError, match="sensor.max_range"):
        RangeSensorParams(max_range=0.0).validate()
    with pytest.raises(ValueError, match="sensor.period"):
        RangeSensorParams(period=-1.0).validate()
    with pytest.raises(ValueError, match="sensor.model"):
        RangeSensorParams(model="sonar").validate()
    with pytest.raises(ValueError, match="sensor.resolution_deg"):
        RangeSensorParams(field_of_view_deg=10.0, resolution_deg=20.0).validate()
    with pytest.raises(ValueError, match="sensor.field_of_view_deg"):
        RangeSensorParams(field_of_view_deg=400.0).validate()
    with pytest.raises(ValueError, match="sensor.mount"):
        RangeSensorParams(mount=[0.2, 0.0]).validate()
    # The scanner model needs the platform's frame, the obstacles' prisms and a mount.
    with pytest.raises(ValueError, match="platform_frame_id"):
        RangeSensor(RangeSensorParams(model="scanner"))


# -- the forward laser scanner (the default model) ------------------------------------
# Its default mount: the centre of the platform box's front face, (0.254, 0) at the
# box's mid height 0.137 m.
MOUNT = np.array([HALF_L, 0.0])


def scanner_robot(*obstacles):
    return make_robot(RobotConfig(), obstacles=list(obstacles))


def test_default_mount_is_the_front_face_centre(robot):
    mount = scanner_mount(RangeSensorParams(), robot.kinematics)
    assert mount == pytest.approx([0.254, 0.0, 0.137], abs=1e-12)
    assert scanner_mount(RangeSensorParams(mount=[0.1, 0.0, 0.2]), robot.kinematics) == \
        pytest.approx([0.1, 0.0, 0.2])


def test_scanner_reads_distance_and_bearing_of_the_cylinder(robot):
    _, sensor, ctx = build(robot, RangeSensorParams())
    d, alpha = sample(sensor, ctx)
    # d: from the platform's footprint to the closest point the scan sees; the true
    # closest point p_obs (hand numbers above) lies between two rays 0.5 deg (9 mm on
    # the cylinder) apart, and the distance is flat there to 1e-4 m.
    d_hand, p_obs = hand_distance_and_point()
    assert d == pytest.approx(d_hand, abs=1e-4)
    # alpha: that point's bearing from the platform's reference point, clockwise (the
    # all-round model's 0.2209 rad); the seen point is within 9 mm of p_obs, 1.3 m away.
    assert alpha == pytest.approx(incidence_angle(p_obs, 0.0, 0.0, 0.0), abs=0.01)
    assert alpha == pytest.approx(0.2209, abs=0.01)


def test_scanner_does_not_see_behind_but_all_round_does():
    behind = Obstacle(shape="cylinder", position=[-1.2, 0.3], radius=0.2, height=0.3)
    _, sensor, ctx = build(scanner_robot(behind), RangeSensorParams())
    assert sample(sensor, ctx) == (math.inf, 0.0)
    _, sensor, ctx = build(scanner_robot(behind), RangeSensorParams(model="all_round"))
    d, alpha = sample(sensor, ctx)
    # The centre (-1.2, 0.3) is behind the rear face (x = -0.254) and left of the left
    # side (y = 0.2485): the closest box point is the rear-left corner.
    corner = np.array([-HALF_L, HALF_W])
    assert d == pytest.approx(np.linalg.norm(corner - [-1.2, 0.3]) - 0.2, abs=1e-6)
    assert abs(alpha) > math.pi / 2


def test_scanner_misses_an_obstacle_below_its_plane_and_the_nearer_hides_the_farther():
    low = Obstacle(shape="box", position=[1.0, 0.0], size=[0.2, 0.2], height=0.1)
    _, sensor, ctx = build(scanner_robot(low), RangeSensorParams())
    assert sample(sensor, ctx) == (math.inf, 0.0)          # 0.1 m < plane at 0.137 m
    near = Obstacle(shape="box", position=[1.0, 0.0], size=[0.2, 0.6], height=0.3)
    far = Obstacle(shape="cylinder", position=[2.0, 0.0], radius=0.1, height=0.3)
    _, sensor, ctx = build(scanner_robot(far, near), RangeSensorParams())
    d, alpha = sample(sensor, ctx)
    assert d == pytest.approx(1.0 - 0.1 - HALF_L, abs=1e-9)    # the box's face x = 0.9
    assert alpha == pytest.approx(0.0, abs=1e-12)   # of the face's points, the nearest
    # A narrower field of view (20 deg) misses the cylinder of the first test (13.6 deg).
    _, sensor, ctx = build(scanner_robot(Obstacle(
        shape="cylinder", position=list(CYL_C), radius=0.05, height=0.3)),
        RangeSensorParams(field_of_view_deg=20.0))
    assert sample(sensor, ctx) == (math.inf, 0.0)
