"""The end of a path and of a trajectory reached smoothly; the references' exact a_hd.

Expected numbers are worked out by hand from the braking profile stated in
drake_mm/control/laws/paths.py (b = sin(pi x / 2) over the last stop_distance metres),
from circle geometry (centripetal acceleration |v|^2 / R) and from the cubic Hermite
polynomial of a rest-to-rest spline; the closed-loop test runs the station on a path
whose end is reached and checks the commands against the robot's limits.
"""

import math

import numpy as np
import pytest
from oracles import ParametricPath, PolylinePath

from drake_mm.control.laws.paths import (
    PaperPath,
    path_following_acceleration,
    path_following_reference,
)
from drake_mm.control.laws.trajectories import (
    ConstantPoint,
    PaperTrajectory,
    PiecewisePolynomialTrajectory,
)

V_P, STOP = 0.2, 0.5
LINE = PolylinePath([[0.0, 0.0, 0.5], [5.0, 0.0, 0.5]])   # 5 m along x, arc length


def speed(s, k1=0.0, h=None):
    h = LINE.point(s) if h is None else h
    return float(np.linalg.norm(path_following_reference(LINE, s, h, V_P, k1, STOP)[1]))


def test_braking_profile_hand_values():
    assert speed(4.0) == pytest.approx(0.2)                      # before the last 0.5 m
    assert speed(4.5) == pytest.approx(0.2)                      # braking starts: b = 1
    assert speed(4.75) == pytest.approx(0.2 * math.sin(math.pi / 4))   # x = 1/2
    assert speed(4.95) == pytest.approx(0.2 * math.sin(math.pi / 20))  # x = 1/10
    assert speed(5.0) == 0.0
    # no jump at the end: 1 mm before it the speed is 0.2 sin(pi/1000)
    assert speed(5.0 - 1e-3) == pytest.approx(0.2 * math.sin(math.pi * 1e-3), rel=1e-9)
    # the k1 reduction still applies: rho = 0.1 m, k1 = 5 -> factor 1/1.5
    h = LINE.point(4.75) + [0.0, 0.1, 0.0]
    assert speed(4.75, 5.0, h) == pytest.approx(0.2 * math.sin(math.pi / 4) / 1.5)


def test_without_stop_distance_the_speed_drops_at_the_end():
    v = path_following_reference(LINE, 5.0 - 1e-9, LINE.point(5.0 - 1e-9), V_P, 0.0, 0.0)[1]
    assert np.linalg.norm(v) == pytest.approx(0.2)


def test_braking_acceleration_hand_value():
    # straight line, x = 1/2: v = 0.2 sin(pi/4), dv/dt = -v_P (pi / (2 d_b)) cos(pi x/2) v
    a = path_following_acceleration(LINE, 4.75, 0.0, V_P, 0.0, STOP)
    v = 0.2 * math.sin(math.pi / 4)
    expected = -0.2 * (math.pi / (2 * STOP)) * math.cos(math.pi / 4) * v
    np.testing.assert_allclose(a, [expected, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(path_following_acceleration(LINE, 3.0, 0.0, V_P, 0.0, STOP),
                               0.0, atol=1e-15)
    np.testing.assert_allclose(path_following_acceleration(LINE, 5.0, 0.0, V_P, 0.0, STOP),
                               0.0, atol=1e-15)


def test_circle_acceleration_is_centripetal():
    # circle of radius 2 m, parameter = angle (|P'| = 2, not arc length)
    R = 2.0
    circle = ParametricPath(lambda s: [R * math.cos(s), R * math.sin(s), 0.4],
                            lambda s: [-R * math.sin(s), R * math.cos(s), 0.0],
                            (0.0, 6.0),
                            lambda s: [-R * math.cos(s), -R * math.sin(s), 0.0])
    s, rho, k1 = 1.0, 0.05, 5.0
    V = V_P / (1 + k1 * rho)
    a = path_following_acceleration(circle, s, rho, V_P, k1, STOP)
    centre_dir = -np.array([math.cos(s), math.sin(s), 0.0])
    np.testing.assert_allclose(a, V ** 2 / R * centre_dir, atol=1e-12)


def test_the_braking_reference_stops_without_a_jump():
    # the point h moving on an arc-length path at v_hd: speed falls continuously to ~0
    path = LINE
    s, dt = 3.0, 0.01
    speeds = []
    for _ in range(3000):
        h = path.point(s)
        v = path_following_reference(path, s, h, V_P, 5.0, STOP)[1]
        speeds.append(np.linalg.norm(v))
        s += dt * np.linalg.norm(v) / np.linalg.norm(path.tangent(s))
    speeds = np.array(speeds)
    accel = np.abs(np.diff(speeds)) / dt
    assert accel.max() <= math.pi * V_P ** 2 / (4 * STOP) * 1.01   # the stated bound
    assert speeds[-1] < 1e-3 and path.s_max - s < 0.01
    assert accel.max() > 0.9 * math.pi * V_P ** 2 / (4 * STOP)    # the bound is reached


def test_paper_path_brakes_over_its_last_half_metre():
    path = PaperPath(s_range=(0.0, 10.0))
    span = STOP / np.linalg.norm(path.tangent(10.0))               # 0.5 m at the end's speed
    v = lambda s: np.linalg.norm(path_following_reference(path, s, path.point(s), V_P, 5.0,
                                                          STOP)[1])
    assert v(10.0 - span - 1e-9) == pytest.approx(0.2)
    assert v(10.0 - span / 2) == pytest.approx(0.2 * math.sin(math.pi / 4))


def test_rest_to_rest_spline_hand_values():
    # two waypoints, zero end velocities: p(t) = p0 + (p1 - p0)(3 t^2 - 2 t^3) on [0, 1]
    p0, p1 = np.array([0.0, 0.0, 0.5]), np.array([1.0, -2.0, 0.5])
    tr = PiecewisePolynomialTrajectory.from_waypoints([0.0, 1.0], [p0, p1], ends="rest")
    for t in (0.0, 0.25, 0.5, 1.0):
        np.testing.assert_allclose(tr.value(t), p0 + (p1 - p0) * (3 * t**2 - 2 * t**3),
                                   atol=1e-12)
        np.testing.assert_allclose(tr.derivative(t), (p1 - p0) * (6 * t - 6 * t**2),
                                   atol=1e-12)
        np.testing.assert_allclose(tr.acceleration(t), (p1 - p0) * (6 - 12 * t), atol=1e-10)
    np.testing.assert_allclose(tr.derivative(1.0 + 1e-9), 0.0)   # held after the end
    np.testing.assert_allclose(tr.acceleration(2.0), 0.0)
    with pytest.raises(ValueError, match="ends must be"):
        PiecewisePolynomialTrajectory.from_waypoints([0.0, 1.0], [p0, p1], ends="free")


def test_paper_trajectory_and_point_accelerations():
    tr = PaperTrajectory()
    w = math.pi / 17
    np.testing.assert_allclose(tr.acceleration(4.0), [0.0, -w * w * math.sin(4 * w), 0.0],
                               atol=1e-15)
    np.testing.assert_array_equal(ConstantPoint([1.0, 2.0, 0.5]).acceleration(3.0), 0.0)


def test_a_path_run_to_its_end_keeps_the_commands_within_the_limits(tmp_path):
    # path of 12 units of s (x to 1.8 m): its end is reached at about 12 s of 20
    from drake_mm.scenarios import experiment_path
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate

    sc = load_scenario(experiment_path("path_following"))
    sc.reference.s_range = [0.0, 12.0]
    sc.duration, sc.log_period = 20.0, 0.01
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    assert error is None
    log = collect_log(run, context)
    assert log["s"][-1] == pytest.approx(12.0, abs=0.05)            # the end was reached
    limits = np.asarray(sc.controller.limits)
    assert np.max(np.abs(log["v_c"]) / limits) <= 1.0
    assert np.max(np.abs(log["v_ref"]) / limits) <= 1.0
    assert np.max(np.abs(log["v_ref"][:, :2]) / log["firmware_limits"][:2]) <= 1.0
    # from 5 s on (the start's transient over) through the end of the path, the platform's
    # command changes by less than 0.2 m/s^2, 0.5 rad/s^2 between samples
    late = log["t"][1:] > 5.0
    rate = np.abs(np.diff(log["v_ref"][:, :2], axis=0)) / np.diff(log["t"])[:, None]
    assert rate[late, 0].max() < 0.2 and rate[late, 1].max() < 0.5
    assert np.linalg.norm(log["v"][-1, :2]) < 0.01                 # at rest at the end
