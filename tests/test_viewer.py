"""The Meshcat page of a run: its camera frames the run, it loads nothing from outside,
it holds the animation, the desired curve, the traces and the scenario's name.

The camera is checked with a pinhole projection written here (Meshcat's default camera:
75 degrees vertical field of view) on points whose places are known: the paper's
trajectory h_d(t) = [0.15 t, sin(pi t / 17), 0.47] m over the 60 s run.
"""

import base64
import math
import re
import struct

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams

from drake_mm.analysis.viewer import (
    DESIRED_PATH,
    EE_TRACE_PATH,
    PLATFORM_TRACE_PATH,
    TARGET_PATH,
    decorate,
    framing_camera,
    static_html,
)
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.run import run_scenario
from drake_mm.pipeline.scenario import load_scenario


def pinhole(points, camera, target, fov_deg=75.0):
    """(x, y) of each point on the image plane of a camera at ``camera`` looking at
    ``target`` with its up vector in the vertical plane, in units of the half-height of
    the image (|y| <= 1 is in view; |x| <= aspect is in view), and the depth."""
    f = np.asarray(target, float) - np.asarray(camera, float)
    f /= np.linalg.norm(f)
    r = np.array([f[1], -f[0], 0.0]) / math.hypot(f[0], f[1])  # horizontal, to the right
    u = np.cross(r, f)
    rel = np.asarray(points, float) - camera
    depth = rel @ f
    scale = depth * math.tan(math.radians(fov_deg) / 2)
    return (rel @ r) / scale, (rel @ u) / scale, depth


def paper_run_points():
    """h_d of the paper's trajectory over 60 s, the platform 0.3 m behind it on the
    floor, and the arm's shoulder 0.49 m above the platform."""
    t = np.linspace(0.0, 60.0, 1201)
    h_d = np.column_stack([0.15 * t, np.sin(np.pi * t / 17), np.full_like(t, 0.47)])
    heading = np.arctan2(np.pi / 17 * np.cos(np.pi * t / 17), 0.15)
    platform = h_d - 0.3 * np.column_stack([np.cos(heading), np.sin(heading), 0 * t])
    platform[:, 2] = 0.0
    shoulder = platform + [0.0, 0.0, 0.49]
    return np.vstack([h_d, platform, shoulder])


def test_the_camera_frames_the_whole_paper_run():
    pts = paper_run_points()
    camera, target = framing_camera(pts, aspect=4 / 3)
    x, y, depth = pinhole(pts, camera, target)
    assert np.all(depth > 0.01)                      # in front of the camera (near plane)
    assert np.all(np.abs(y) <= 1.0) and np.all(np.abs(x) <= 4 / 3)
    # The end of the run (x = 9 m, where the default view showed an empty scene).
    end_x, end_y, _ = pinhole(pts[[1200, 2401, 3602]], camera, target)
    assert np.all(np.abs(end_y) <= 1.0) and np.all(np.abs(end_x) <= 4 / 3)
    # Looking at the middle of the run from 35 degrees above the horizontal, -y side.
    np.testing.assert_allclose(target, [4.35, 0.0, 0.245], atol=0.06)
    view = (camera - target) / np.linalg.norm(camera - target)
    el = math.radians(35.0)
    np.testing.assert_allclose(view, [0.0, -math.cos(el), math.sin(el)], atol=1e-12)
    assert np.linalg.norm(camera - target) < 100.0   # inside Meshcat's far plane


def test_the_framing_distance_is_the_smallest_with_margin_one():
    # A 2 m cube seen straight from the side (elevation ~0): its near face's corners
    # at depth d - 1 must fill the 75-degree view: (d - 1) tan(37.5) = 1.
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    camera, target = framing_camera(cube, aspect=1.0, elevation_deg=1e-9, margin=1.0)
    np.testing.assert_allclose(target, 0.0, atol=1e-12)
    assert np.linalg.norm(camera) == pytest.approx(1.0 + 1.0 / math.tan(math.radians(37.5)))
    x, y, _ = pinhole(cube, camera, target)
    assert max(np.max(np.abs(x)), np.max(np.abs(y))) == pytest.approx(1.0, abs=1e-6)


def test_framing_bad_input_is_named():
    with pytest.raises(ValueError, match="points must have shape"):
        framing_camera(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        framing_camera([[0.0, np.nan, 0.0]])
    with pytest.raises(ValueError, match="fov_deg = 180"):
        framing_camera([[0.0, 0.0, 0.0]], fov_deg=180)
    with pytest.raises(ValueError, match="margin = 0.5"):
        framing_camera([[0.0, 0.0, 0.0]], margin=0.5)
    with pytest.raises(ValueError, match="elevation_deg = 90"):
        framing_camera([[0.0, 0.0, 0.0]], elevation_deg=90)


def _commands(page: str) -> list[bytes]:
    """The msgpack commands the page feeds its viewer (base64 data: URLs)."""
    chunks = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)',
                        page)
    return [base64.b64decode(c) for c in chunks]


def _external_resources(page: str) -> list[str]:
    """http(s) URLs the page would load: script or image sources, stylesheets, imports."""
    found = re.findall(r"<script[^>]*\bsrc\s*=\s*[\"']?(https?:[^\"' >]+)", page, re.IGNORECASE)
    found += re.findall(r"<link[^>]*\bhref\s*=\s*[\"']?(https?:[^\"' >]+)", page, re.IGNORECASE)
    found += re.findall(r"<(?:img|iframe)[^>]*\bsrc\s*=\s*[\"']?(https?:[^\"' >]+)", page, re.IGNORECASE)
    found += re.findall(r"@import\s+(?:url\()?\s*[\"']?(https?:[^\"')\s]+)", page, re.IGNORECASE)
    return found


def test_the_page_detector_finds_external_resources():
    page = ('<html><head><script src="https://cdn.example.org/x.js"></script>'
            "<link rel=stylesheet href='http://example.org/s.css'>"
            "<style>@import url(https://example.org/t.css);</style></head></html>")
    assert len(_external_resources(page)) == 3


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.duration = 2.0
    out = tmp_path_factory.mktemp("viewer")
    summary = run_scenario(sc, out, html=True, figures=False, progress=False)
    assert summary["complete"]
    run_dir = out / sc.name
    return (run_dir / "meshcat.html").read_text(), dict(np.load(run_dir / "log.npz"))


def test_the_page_is_standalone_and_holds_the_animation(short_run):
    page, log = short_run
    assert _external_resources(page) == []
    assert "<title>trajectory_tracking — drake_mm</title>" in page
    assert "Drake MeshCat" not in page
    assert 'id="drake-mm-caption"' in page and "desired h_d (orange, dashed" in page
    commands = _commands(page)
    animations = [c for c in commands if b"set_animation" in c]
    assert len(animations) == 1
    assert b"/drake/visualizer/mobile_manipulator/platform" in animations[0]
    for path in (DESIRED_PATH, EE_TRACE_PATH, PLATFORM_TRACE_PATH):
        assert any(b"set_object" in c and path.encode() in c for c in commands), path
    # The camera: its target (three.js coordinates [x, z, -y]) as msgpack float64s.
    camera, target = decorate(Meshcat(MeshcatParams(host="localhost")), log, animate=False)
    (set_target,) = [c for c in commands if b"set_target" in c]
    for value in (target[0], target[2]):
        assert b"\xcb" + struct.pack(">d", value) in set_target
    cam = [c for c in commands if b"/Cameras/default/rotated/<object>" in c]
    assert any(b"\xcb" + struct.pack(">d", camera[0]) in c for c in cam)


def test_point_stabilization_draws_the_target_and_bad_logs_are_named():
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    t = np.linspace(0.0, 1.0, 5)
    log = {"q": np.column_stack([t, 0 * t, 0 * t, 0 * t, 0 * t, 0 * t]),
           "h": np.column_stack([t + 0.3, 0 * t, 0.5 + 0 * t]),
           "h_d": np.tile([3.0, -2.0, 0.55], (5, 1))}
    page = static_html(meshcat, log, "target <1>", problem="point_stabilization")
    assert "<title>target &lt;1&gt; — drake_mm</title>" in page
    assert any(TARGET_PATH.encode() in c for c in _commands(page))
    assert not any(DESIRED_PATH.encode() in c for c in _commands(page))
    # A run stopped by a NaN: its last sample is left out, the rest drawn.
    log["q"][-1, 0] = np.nan
    camera, target = decorate(meshcat, log, problem="point_stabilization")
    assert np.all(np.isfinite(camera)) and np.all(np.isfinite(target))
    with pytest.raises(ValueError, match="'h_d'"):
        decorate(meshcat, {"q": log["q"], "h": log["h"]})
    with pytest.raises(ValueError, match="no finite sample"):
        decorate(meshcat, {"q": log["q"] * np.nan, "h": log["h"], "h_d": log["h_d"]})
    with pytest.raises(ValueError, match="title"):
        static_html(meshcat, log, "")


# ----------------------------------------------------------------------------
# the start camera, the growing traces, h_d beside h
# ----------------------------------------------------------------------------
from drake_mm.analysis.viewer import (  # noqa: E402
    DESIRED_LIFT,
    VIEW_ASPECT,
    robot_width_fraction,
    start_camera,
    trace_pieces,
)

#: The shipped platform (length, width, height, z of its bottom) and the paper's arm at
#: the start: the robot's points at t = 0 of the paper's trajectory.
BOX = (0.508, 0.497, 0.274, 0.0)


def paper_robot_at_start():
    lx, ly, lz, z0 = BOX
    box = [[x, y, z] for x in (-lx / 2, lx / 2) for y in (-ly / 2, ly / 2) for z in (z0, z0 + lz)]
    arm = [[0.1, 0.0, lz], [0.1, 0.0, lz + 0.12], [0.34, 0.0, 0.57], [0.45, 0.0, 0.43]]
    return np.array(box + arm) + [-0.35, -0.1, 0.0]


def elevation_deg(camera, target):
    d = np.asarray(camera) - np.asarray(target)
    return math.degrees(math.atan2(d[2], math.hypot(d[0], d[1])))


def test_the_start_camera_is_35_degrees_up_and_the_robot_a_third_of_the_view_wide():
    robot = paper_robot_at_start()
    run = np.vstack([paper_run_points(), robot])
    camera, target = start_camera(robot, run)
    assert elevation_deg(camera, target) == pytest.approx(35.0, abs=1e-9)
    # 1280 x 800 window: the robot at least a third of its width, and whole in view
    # (also in a narrower 4:3 window).
    assert robot_width_fraction(robot, camera, target, aspect=1280 / 800) >= 1 / 3
    x, y, depth = pinhole(robot, camera, target)
    assert np.all(depth > 0.05) and np.all(np.abs(y) <= 1.0) and np.all(np.abs(x) <= 4 / 3)
    # Seen from where the whole 9 m run fits, it would be about 50 px of 1280.
    whole, whole_target = framing_camera(run)
    assert robot_width_fraction(robot, whole, whole_target) * 1280 < 120


def test_a_run_that_fits_with_the_robot_large_is_framed_whole():
    robot = paper_robot_at_start()
    run = np.vstack([robot, robot + [0.02, 0.01, 0.0]])   # a 2 cm move
    camera, target = start_camera(robot, run)
    assert elevation_deg(camera, target) == pytest.approx(35.0, abs=1e-9)
    whole = framing_camera(run, aspect=4 / 3)
    np.testing.assert_allclose(camera, whole[0]) and np.testing.assert_allclose(target, whole[1])
    x, y, _ = pinhole(run, camera, target)
    assert np.all(np.abs(y) <= 1.0) and np.all(np.abs(x) <= 4 / 3)
    assert robot_width_fraction(robot, camera, target, aspect=VIEW_ASPECT) >= 0.45
    # A 30 cm move does not fit with the robot that wide: the robot is framed.
    camera, target = start_camera(robot, np.vstack([robot, robot + [0.3, 0.1, 0.0]]))
    assert robot_width_fraction(robot, camera, target) == pytest.approx(0.45, abs=0.005)


class RecordingMeshcat:
    """What decorate asks of a Meshcat, recorded: objects, lines, the recording's
    visibility key frames (64 frames per second, as Drake's), the camera."""

    def __init__(self):
        self.lines, self.segments, self.visible, self.published = {}, {}, {}, 0
        self.camera = None

    # the recording
    def get_mutable_recording(self):
        return self

    def frame(self, t):
        return int(round(64.0 * t))

    def SetProperty(self, frame, path, prop, value):
        assert prop == "visible"
        self.visible.setdefault(path, []).append((frame, value))

    def PublishRecording(self):
        self.published += 1

    # the scene
    def SetLine(self, path, vertices, width, rgba):
        self.lines[path] = (np.asarray(vertices), rgba)

    def SetLineSegments(self, path, start, end, width, rgba):
        self.segments[path] = (np.asarray(start), np.asarray(end), rgba)

    def SetObject(self, *args):
        pass

    def SetTransform(self, *args):
        pass

    def Delete(self, path):
        for store in (self.lines, self.visible):
            for key in [k for k in store if k.startswith(path)]:
                del store[key]

    def SetCameraPose(self, camera, target):
        self.camera = (np.asarray(camera), np.asarray(target))


def _paper_log(n=1201):
    t = np.linspace(0.0, 60.0, n)
    h_d = np.column_stack([0.15 * t, np.sin(np.pi * t / 17), np.full_like(t, 0.47)])
    h = h_d + 0.002
    q = np.column_stack([h_d[:, 0] - 0.3, h_d[:, 1], 0 * t, 0 * t, 0 * t, 0 * t])
    return {"t": t, "q": q, "h": h, "h_d": h_d}


def _visible_at(m, path, frame):
    """The pieces of the trace at ``path`` shown at ``frame`` (their last key frame at
    or before it says True)."""
    shown = []
    for piece, keys in m.visible.items():
        if piece.startswith(path + "/"):
            before = [v for f, v in sorted(keys) if f <= frame]
            if before and before[-1]:
                shown.append(piece)
    return sorted(shown)


def test_the_traces_grow_with_the_animation():
    log = _paper_log()
    m = RecordingMeshcat()
    decorate(m, log, problem="trajectory_tracking")
    assert m.published == 1
    pieces = trace_pieces(len(log["t"]), log["t"])
    for path, points in ((EE_TRACE_PATH, log["h"]), (PLATFORM_TRACE_PATH, log["q"][:, :2])):
        drawn = sorted(k for k in m.lines if k.startswith(path + "/"))
        assert len(drawn) == len(pieces) >= 100
        # Together the pieces are the whole trace, each ending where the next begins.
        for (first, last, _), key in zip(pieces, drawn):
            vertices = m.lines[key][0]
            np.testing.assert_allclose(vertices[:2, 0], points[first, :2])
            np.testing.assert_allclose(vertices[:2, -1], points[last, :2])
        # The number of trace points shown at frame k: from the first piece at 0 to the
        # whole trace at the end, growing with k, and never ahead of the robot (a
        # piece shown at frame k starts at a sample of time <= k / 64).
        sizes = {key: last - first for (first, last, _), key in zip(pieces, drawn)}
        frames = np.arange(0, 64 * 60 + 1, 16)
        shown = [sum(sizes[p] for p in _visible_at(m, path, f)) + 1 for f in frames]
        assert shown[0] <= 1 + pieces[0][1] and shown[-1] == len(log["t"])
        assert np.all(np.diff(shown) >= 0) and len(set(shown)) > 100
        for f in frames[::20]:
            for p in _visible_at(m, path, f):
                assert pieces[drawn.index(p)][2] <= f / 64 + 1e-9


def test_h_d_is_dashed_orange_above_a_blue_h():
    log = _paper_log()
    m = RecordingMeshcat()
    decorate(m, log, problem="trajectory_tracking", animate=False)
    start, end, rgba = m.segments[DESIRED_PATH]
    assert (round(rgba.r() * 255), round(rgba.g() * 255), round(rgba.b() * 255)) == (0xE6, 0x9F, 0)
    # Dashed: the drawn segments cover 50 to 75 % of the curve's length.
    drawn = np.linalg.norm(end - start, axis=0).sum()
    length = np.linalg.norm(np.diff(log["h_d"], axis=0), axis=1).sum()
    assert 0.5 * length < drawn < 0.75 * length
    # Lifted by DESIRED_LIFT over h_d (h, 2 mm away, no longer on top of it).
    assert np.allclose(start[2], 0.47 + DESIRED_LIFT) and DESIRED_LIFT >= 0.005
    ee = [v for k, v in m.lines.items() if k.startswith(EE_TRACE_PATH + "/")]
    r, g, b = (round(c * 255) for c in (ee[0][1].r(), ee[0][1].g(), ee[0][1].b()))
    assert (r, g, b) == (0x00, 0x72, 0xB2)
    assert np.allclose(ee[0][0][2], 0.472)   # h itself where it is
    assert m.visible == {}                  # drawn whole without the animation
