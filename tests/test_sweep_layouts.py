"""Random obstacle layouts: the documented rule, checked against a track and
clearances computed here (the paper's trajectory formula, the hand-derived arm
geometry of tests/closed_form.py, point-to-shape distances by dense sampling)."""

import itertools
import math

import numpy as np
import pytest
from closed_form import h_closed_form

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.validation import check_scenario
from drake_mm.studies.layouts import LayoutError, ObstacleLayout, obstacle_layout


@pytest.fixture(scope="module")
def tracking():
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.duration = 40.0
    return sc


def _track(sc):
    """h(q0) then h_d(t) = [0.15 t, sin(pi t / 17)] for t in [0, T], densely."""
    h0 = h_closed_form(np.asarray(sc.initial_q))[:2]
    t = np.linspace(0.0, sc.duration, 20001)
    curve = np.stack([0.15 * t, np.sin(math.pi * t / 17.0)], axis=1)
    lead = h0 + np.linspace(0, 1, 200)[:, None] * (curve[0] - h0)
    return np.vstack([lead, curve])


def _clearance(points, obs):
    """Smallest distance from the points to the obstacle's footprint (0 inside)."""
    if obs.shape == "cylinder":
        return float(np.min(np.linalg.norm(points - obs.position, axis=1)) - obs.radius)
    c, s = math.cos(obs.yaw), math.sin(obs.yaw)
    local = (points - obs.position) @ np.array([[c, -s], [s, c]])  # into the box frame
    half = np.asarray(obs.size) / 2
    outside = np.maximum(np.abs(local) - half, 0.0)
    return float(np.min(np.linalg.norm(outside, axis=1)))


def _boundary(obs, n=800):
    """Points on the obstacle's footprint boundary."""
    if obs.shape == "cylinder":
        a = np.linspace(0, 2 * math.pi, n)
        return np.asarray(obs.position) + obs.radius * np.stack([np.cos(a), np.sin(a)], 1)
    hx, hy = np.asarray(obs.size) / 2
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]])
    pts = np.vstack([c0 + np.linspace(0, 1, n // 4)[:, None] * (c1 - c0)
                     for c0, c1 in itertools.pairwise(corners)])
    c, s = math.cos(obs.yaw), math.sin(obs.yaw)
    return np.asarray(obs.position) + pts @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_layout_keeps_the_margin_from_the_track_and_the_platform(tracking, seed):
    params = ObstacleLayout()
    obstacles = obstacle_layout(tracking, params, np.random.default_rng(seed))
    assert params.count[0] <= len(obstacles) <= params.count[1]
    track = _track(tracking)
    for obs in obstacles:
        assert obs.shape in ("cylinder", "box")
        assert obs.height == 0.25
        assert _clearance(track, obs) >= params.margin - 0.011  # 2 cm resampling: <= 1 cm
        if obs.shape == "cylinder":
            assert 0.08 <= obs.radius <= 0.2
        else:
            assert all(0.15 <= s <= 0.4 for s in obs.size)
    # Two obstacles are at least the margin apart (boundary of one to the other).
    for i, a in enumerate(obstacles):
        for b in obstacles[i + 1:]:
            assert _clearance(_boundary(a), b) >= params.margin - 0.005
    # The validation's own footprint check of the start pose accepts the layout.
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.duration = tracking.duration
    sc.obstacles = obstacles
    check_scenario(sc)


def test_the_same_seed_gives_the_same_layout(tracking):
    a = obstacle_layout(tracking, ObstacleLayout(), np.random.default_rng(42))
    b = obstacle_layout(tracking, ObstacleLayout(), np.random.default_rng(42))
    c = obstacle_layout(tracking, ObstacleLayout(), np.random.default_rng(43))
    assert a == b
    assert a != c


def test_alternating_sides(tracking):
    params = ObstacleLayout(count=[4, 4], shapes=["cylinder"], sides="alternate")
    obstacles = obstacle_layout(tracking, params, np.random.default_rng(3))
    # The side of each obstacle from the trajectory's direction where it is closest.
    track = _track(tracking)
    sides = []
    for obs in obstacles:
        i = int(np.argmin(np.linalg.norm(track - obs.position, axis=1)))
        i = min(max(i, 1), len(track) - 1)
        d = track[i] - track[i - 1]
        r = np.asarray(obs.position) - track[i]
        sides.append(np.sign(d[0] * r[1] - d[1] * r[0]))
    assert all(sides[k] == -sides[k + 1] for k in range(3)), sides
    right = obstacle_layout(tracking, ObstacleLayout(count=[3, 3], sides="right"),
                            np.random.default_rng(3))
    for obs in right:
        i = int(np.argmin(np.linalg.norm(track - obs.position, axis=1)))
        d = track[i] - track[i - 1]
        r = np.asarray(obs.position) - track[i]
        assert d[0] * r[1] - d[1] * r[0] < 0


def test_impossible_rule_is_a_layout_error(tracking):
    params = ObstacleLayout(lateral_offset=[0.05, 0.1], margin=0.3, max_tries=20)
    with pytest.raises(LayoutError, match="no layout in 20 tries"):
        obstacle_layout(tracking, params, np.random.default_rng(0))


@pytest.mark.parametrize("field, value, words", [
    ("count", [0, 2], ["count"]),
    ("count", [3, 2], ["count"]),
    ("radius", [0.2, 0.1], ["radius"]),
    ("shapes", ["sphere"], ["shapes", "sphere"]),
    ("sides", "up", ["sides", "'up'"]),
    ("along", [0.5, 1.5], ["along"]),
    ("margin", -1.0, ["margin"]),
])
def test_bad_parameters_are_named(tracking, field, value, words):
    params = ObstacleLayout(**{field: value})
    with pytest.raises(LayoutError) as err:
        obstacle_layout(tracking, params, np.random.default_rng(0))
    for w in words:
        assert w in str(err.value)


def test_path_following_track_covers_what_the_reference_can_reach():
    sc = load_scenario(experiment_path("path_following"))
    sc.duration = 20.0   # v_P = 0.2 m/s: at most 4 m along the path
    from drake_mm.studies.layouts import ground_track

    track = ground_track(sc)
    length = float(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1)))
    h0 = h_closed_form(np.asarray(sc.initial_q))[:2]
    lead = float(np.linalg.norm(track[1:] - h0, axis=1).min())
    assert lead < 0.03
    # the lead-in from h(q0) to the path, then 4 m of path (within the 2 cm sampling)
    lead_in = float(np.linalg.norm(track[0] - h0))
    assert lead_in == pytest.approx(0.0, abs=1e-9)
    assert 4.0 - 0.05 <= length - _lead_length(track) <= 4.0 + 0.05


def _lead_length(track):
    """Length of the straight lead-in (from h(q0) to the first point of the path)."""
    d = np.diff(track, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    k = 1
    while k < len(heading) and abs(heading[k] - heading[0]) < 1e-9:
        k += 1
    return float(np.sum(np.linalg.norm(d[:k], axis=1)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_five_obstacles_keep_the_spacing_along_the_track(tracking, seed):
    # 5 obstacles 1.0 m apart: positions along the track (arc length of the nearest
    # point of the dense track computed here) at least 1 m apart, every draw
    params = ObstacleLayout(count=[5, 5], spacing=1.0, along=[0.05, 0.95],
                            edge_offset=[0.1, 0.5], margin=0.05)
    obstacles = obstacle_layout(tracking, params, np.random.default_rng(seed))
    track = _track(tracking)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(track, axis=0), axis=1))])
    s = sorted(arc[int(np.argmin(np.linalg.norm(track - o.position, axis=1)))]
               for o in obstacles)
    assert len(obstacles) == 5
    # (the nearest track point of a box beside a bend can sit a few cm off its base point)
    assert np.min(np.diff(s)) > 1.0 - 0.05, s


def test_obstacles_that_cannot_fit_are_a_layout_error(tracking):
    # The 40 s track is 7.96 m long (6 m along x and the sine's bends, by quadrature)
    # plus the lead-in from h(q0): 10 obstacles 1 m apart need 9 m
    params = ObstacleLayout(count=[10, 10], spacing=1.0, along=[0.0, 1.0])
    with pytest.raises(LayoutError, match="10 obstacles .* 1 m apart do not fit"):
        obstacle_layout(tracking, params, np.random.default_rng(0))
