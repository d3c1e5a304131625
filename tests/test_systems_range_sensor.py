"""RangeSensor on the robot diagram against hand geometry (box platform vs cylinder)."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_mm.control.systems.range_sensor import RangeSensor, incidence_angle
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


def build(robot, params=RangeSensorParams(), appear_times=None):
    b = DiagramBuilder()
    rob = b.AddSystem(robot.diagram)
    sensor = b.AddSystem(RangeSensor(
        robot.plant.GetCollisionGeometriesForBody(robot.indices.platform_body),
        robot.obstacle_ids, params, appear_times=appear_times))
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
    _, sensor, ctx = build(robot, RangeSensorParams(max_range=1.0))  # d = 1.047 > 1.0
    d, alpha = sample(sensor, ctx)
    assert d == math.inf
    assert alpha == 0.0
    robot2 = make_robot(RobotConfig(), obstacles=[
        Obstacle(shape="cylinder", position=list(CYL_C), radius=CYL_R, height=0.3)])
    _, sensor, ctx = build(robot2, RangeSensorParams(max_range=1.1))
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
    # The schema checks the values (once per run); the block only asserts them.
    with pytest.raises(ValueError, match="sensor.max_range"):
        RangeSensorParams(max_range=0.0).validate()
    with pytest.raises(ValueError, match="sensor.period"):
        RangeSensorParams(period=-1.0).validate()
    with pytest.raises(AssertionError):
        RangeSensor([], [], RangeSensorParams(max_range=0.0))
