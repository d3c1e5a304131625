"""The Meshcat page of a run (``meshcat.html``): what it shows besides the robot.

The run records the robot's motion with Drake's ``MeshcatVisualizer`` (the robot and
the obstacles, from the scene graph's illustration geometry); once it has stopped,
:func:`static_html` adds to the scene, from the run's log:

- the desired end-effector trajectory or path ``h_d`` as an orange dashed line drawn
  1 cm above where it is, so the end effector's trace does not hide it (for point
  stabilisation, the target as an orange ball);
- the trace of the end effector ``h`` (blue) and of the platform's reference point on
  the floor (grey), which grow with the animation: each is cut into pieces
  (:data:`TRACE_PIECES` at most) that the recording makes visible from the time of
  their first sample on;
- a fixed camera (:func:`start_camera`) 35 degrees above the floor that frames the
  robot at the start, at least a third of the window's width; when the whole run
  fits in view with the robot that large, the whole run (:func:`framing_camera`);
  the view can still be turned and zoomed with the mouse;

and returns Meshcat's standalone page (``Meshcat.StaticHtml``: the viewer's script
and the animation inlined, no network needed) with the scenario's name as its title
and a caption naming the lines.  Blue #0072B2 and orange #E69F00 are a pair told apart
with every common colour-vision deficiency (Okabe and Ito).

The Meshcat the run records into is made by :func:`recording_meshcat`, without Drake's
server line: Drake's ``Meshcat`` starts a server and logs ``Meshcat listening for
connections at http://localhost:PORT`` (through the Python logger ``drake``), but a run
with ``--html`` only records the animation into ``meshcat.html``, a page that plays on
its own, and its server goes when the command ends, so that line would point the reader
at a page that is gone.  :func:`recording_meshcat` drops it and prints where the
recording goes.
"""

from __future__ import annotations

import contextlib
import html
import logging
import math
import re
import sys

import numpy as np
from pydrake.geometry import Rgba, Sphere
from pydrake.math import RigidTransform

__all__ = ["DESIRED_PATH", "EE_TRACE_PATH", "MIN_ASPECT", "PLATFORM_TRACE_PATH", "TARGET_PATH",
           "SERVER_LINE", "TRACE_PIECES", "VIEW_ASPECT", "VIEW_ELEVATION_DEG",
           "VIEW_FOV_DEG", "decorate", "framing_camera", "recording_meshcat",
           "robot_width_fraction", "start_camera", "static_html", "trace_pieces",
           "without_server_line"]

#: Vertical field of view of Meshcat's default perspective camera (degrees).
VIEW_FOV_DEG = 75.0
#: Narrowest window (width / height) the framing camera keeps everything in (ours: a
#: landscape 4:3 window or wider; in a narrower one the ends of a long run may be cut).
MIN_ASPECT = 4.0 / 3.0
#: Meshcat paths of the run's decorations.
DESIRED_PATH = "/drake_mm/desired"
EE_TRACE_PATH = "/drake_mm/end_effector_trace"
PLATFORM_TRACE_PATH = "/drake_mm/platform_trace"
TARGET_PATH = "/drake_mm/target"

#: The window the start camera is made for (width / height: 1280 x 800).
VIEW_ASPECT = 1.6
#: The cameras' elevation above the floor (degrees).
VIEW_ELEVATION_DEG = 35.0
#: The robot's width in the start view, as a fraction of the window's width.
ROBOT_WIDTH_FRACTION = 0.45
#: The most pieces a growing trace is cut into (one appears per piece's first sample).
TRACE_PIECES = 200

#: Colours and widths of the lines (ours): Okabe-Ito blue and orange.
_DESIRED_RGBA = Rgba(0xE6 / 255, 0x9F / 255, 0x00 / 255, 1.0)
_EE_RGBA = Rgba(0x00 / 255, 0x72 / 255, 0xB2 / 255, 1.0)
_PLATFORM_RGBA = Rgba(0.40, 0.40, 0.40, 1.0)
#: Height (m) h_d is drawn above itself, so h, drawn where it is, does not cover it.
DESIRED_LIFT = 0.01
#: Dashes of the h_d line: drawn and gap lengths along it (m).
_DASH, _GAP = 0.04, 0.025
_LINE_WIDTH = 3.0
#: Lines keep at most this many vertices (uniform stride; the end point is kept).
MAX_LINE_VERTICES = 3000
#: Height of the platform trace above the floor (m), so the floor grid does not hide it.
_FLOOR_LIFT = 0.005


def framing_camera(points, *, fov_deg: float = VIEW_FOV_DEG, aspect: float = MIN_ASPECT,
                   elevation_deg: float = VIEW_ELEVATION_DEG, azimuth_deg: float = -90.0,
                   margin: float = 1.05):
    """A camera position and target (Drake's z-up world frame) that keep ``points`` in view.

    The camera looks at the centre of the points' bounding box from the direction
    given by ``azimuth_deg`` (about z, from +x; -90: from the -y side) and
    ``elevation_deg`` (above the horizontal), with the up vector as close to +z as
    possible (as ``Meshcat.SetCameraPose`` orients it).  Its distance is the smallest
    at which every corner of the bounding box lies inside the pinhole frustum of
    vertical field of view ``fov_deg`` and width/height ``aspect``, times ``margin``.

    Parameters
    ----------
    points : array_like, shape (N, 3), N >= 1, finite.
    fov_deg : vertical field of view (degrees), in (0, 180).
    aspect : width / height of the window it must fit, > 0.
    elevation_deg : in (-90, 90).
    azimuth_deg : any angle.
    margin : >= 1.

    Returns
    -------
    (camera, target) : two ndarrays of shape (3,).

    Raises
    ------
    ValueError
        Naming the argument, for a bad value.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1:
        raise ValueError(f"points must have shape (N, 3) with N >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite (NaN or inf in the log?)")
    if not 0.0 < fov_deg < 180.0:
        raise ValueError(f"fov_deg = {fov_deg}: must be in (0, 180)")
    if not aspect > 0.0:
        raise ValueError(f"aspect = {aspect}: must be > 0")
    if not -90.0 < elevation_deg < 90.0:
        raise ValueError(f"elevation_deg = {elevation_deg}: must be in (-90, 90)")
    if not margin >= 1.0:
        raise ValueError(f"margin = {margin}: must be >= 1")
    lo, hi = p.min(axis=0), p.max(axis=0)
    target = 0.5 * (lo + hi)
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    # Unit vector from the target towards the camera; the camera looks along -back.
    back = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    forward = -back
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = math.tan(math.radians(fov_deg) / 2)
    tan_h = tan_v * aspect
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - target
    # A corner c is in view from the camera at target + d back when its depth
    # d - c.forward is at least |c.right| / tan_h and |c.up| / tan_v.
    depth = corners @ forward
    need = np.maximum(np.abs(corners @ right) / tan_h, np.abs(corners @ up) / tan_v) + depth
    distance = margin * max(float(need.max()), 0.5)  # 0.5 m: a single point still has a view
    return target + distance * back, target


def _image_xy(points, camera, target, fov_deg: float = VIEW_FOV_DEG):
    """Pinhole image coordinates of ``points`` seen from ``camera`` looking at
    ``target`` (up vector towards +z), in half-heights of the image: in view where
    |y| <= 1 and |x| <= the window's aspect; and the depth of each point."""
    f = np.asarray(target, float) - np.asarray(camera, float)
    f /= np.linalg.norm(f)
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    rel = np.asarray(points, float) - camera
    depth = rel @ f
    scale = depth * math.tan(math.radians(fov_deg) / 2)
    return rel @ right / scale, rel @ up / scale, depth


def robot_width_fraction(points, camera, target, *, aspect: float = VIEW_ASPECT,
                         fov_deg: float = VIEW_FOV_DEG) -> float:
    """The fraction of a window's width (width / height ``aspect``) that ``points``
    (the robot) span, seen from ``camera`` looking at ``target``."""
    x, _, _ = _image_xy(points, camera, target, fov_deg)
    return float(np.ptp(x)) / (2.0 * aspect)


def _robot_points(q0, arm0, platform_box) -> np.ndarray:
    """The robot at its first sample: the platform box's corners (``platform_box`` =
    length, width, height, z of its bottom; None: its floor point only) and the arm's
    chain points."""
    pts = [np.array([[q0[0], q0[1], 0.0]])]
    if platform_box is not None:
        lx, ly, lz, z0 = (float(v) for v in platform_box)
        c, s = math.cos(q0[2]), math.sin(q0[2])
        for dx in (-lx / 2, lx / 2):
            for dy in (-ly / 2, ly / 2):
                xy = [q0[0] + c * dx - s * dy, q0[1] + s * dx + c * dy]
                pts.append(np.array([[*xy, z0], [*xy, z0 + lz]]))
    if arm0 is not None:
        pts.append(arm0[np.isfinite(arm0).all(axis=1)])
    return np.vstack(pts)


def start_camera(robot, run, *, aspect: float = VIEW_ASPECT,
                 elevation_deg: float = VIEW_ELEVATION_DEG,
                 fraction: float = ROBOT_WIDTH_FRACTION):
    """The camera of the page: ``elevation_deg`` above the floor, the robot at the
    start (``robot``, points) at least ``fraction`` of the window's width.

    The whole run (``run``, points; :func:`framing_camera`) when it fits in view with
    the robot that wide; otherwise a camera looking at the robot's centre from the
    distance at which it spans ``fraction`` of the width (the rest of the run is seen
    by turning or zooming out).

    Returns
    -------
    (camera, target) : two ndarrays of shape (3,).
    """
    robot = np.asarray(robot, float)
    camera, target = framing_camera(run, aspect=min(aspect, MIN_ASPECT),
                                    elevation_deg=elevation_deg)
    if robot_width_fraction(robot, camera, target, aspect=aspect) >= fraction:
        return camera, target
    near, near_target = framing_camera(robot, aspect=aspect, elevation_deg=elevation_deg)
    back = near - near_target
    # The width fraction scales about as 1 / distance: two corrections land on it.
    distance = np.linalg.norm(back)
    for _ in range(3):
        got = robot_width_fraction(robot, near_target + back / np.linalg.norm(back) * distance,
                                   near_target, aspect=aspect)
        distance *= got / fraction
    return near_target + back / np.linalg.norm(back) * distance, near_target


def trace_pieces(n: int, t, pieces: int = TRACE_PIECES) -> list[tuple[int, int, float]]:
    """How a trace of ``n`` samples at times ``t`` is cut to grow: (first, last, time)
    of each piece, consecutive pieces sharing their end sample (the line stays whole),
    ``time`` the time of the piece's first sample, from which it is shown."""
    if n < 2:
        return [(0, max(n - 1, 0), float(t[0]) if n else 0.0)]
    edges = np.unique(np.linspace(0, n - 1, min(pieces, n - 1) + 1).round().astype(int))
    return [(int(a), int(b), float(t[a])) for a, b in zip(edges[:-1], edges[1:])]


def _dashes(points: np.ndarray):
    """(start, end) columns of the dashes of a dashed line along ``points`` (3, M) each."""
    seg = np.diff(points, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(seg, axis=1))])
    if s[-1] <= 0.0:
        return points[:1].T.copy(), points[:1].T.copy()
    period = _DASH + _GAP
    starts = np.arange(0.0, s[-1], period)
    ends = np.minimum(starts + _DASH, s[-1])
    # Each dash as short straight pieces following the curve (about 1 cm each).
    a, b = [], []
    for s0, s1 in zip(starts, ends):
        k = max(1, int(math.ceil((s1 - s0) / 0.01)))
        u = np.linspace(s0, s1, k + 1)
        p = np.column_stack([np.interp(u, s, points[:, i]) for i in range(3)])
        a.append(p[:-1])
        b.append(p[1:])
    return np.vstack(a).T.copy(), np.vstack(b).T.copy()


def _decimated(points: np.ndarray) -> np.ndarray:
    n = points.shape[0]
    step = max(1, math.ceil(n / MAX_LINE_VERTICES))
    idx = np.arange(0, n, step)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return points[idx]


def _rows(name: str, log) -> np.ndarray:
    """The first three columns of the log array ``name``, shape (N, 3)."""
    if name not in log:
        raise ValueError(f"log is missing the array {name!r} the viewer draws")
    a = np.asarray(log[name], dtype=float)
    if a.ndim != 2 or a.shape[1] < 3:
        raise ValueError(f"log array {name!r} must have shape (N, >= 3), got {a.shape}")
    return a[:, :3]


def decorate(meshcat, log, *, problem: str = "trajectory_tracking", platform_box=None,
             animate: bool = True):
    """Draw the desired curve and the traces, and set the camera, on ``meshcat``.

    Parameters
    ----------
    meshcat : pydrake.geometry.Meshcat
    log : mapping with ``t`` (N,) (if absent: one sample per index), ``q`` (N, 3+na),
        ``h`` (N, 3), ``h_d`` (N, 3) and, if present, ``arm_points`` (N, na+1, 3)
        (the arrays of ``log.npz``); samples with a non-finite position (the end of a
        run stopped by a NaN) are left out.
    problem : the scenario's motion problem; ``"point_stabilization"`` draws the
        target as a ball instead of a line.
    platform_box : (length, width, height, z of the bottom) of the platform (m), for
        the start camera; default: the shipped model's.
    animate : make the traces grow in ``meshcat``'s recording (each piece shown from
        its first sample's time on) and publish the recording again; off, the traces
        are drawn whole.

    Returns
    -------
    (camera, target) : the camera pose set (see :func:`start_camera`).

    Raises
    ------
    ValueError
        If an array is missing or misshapen, or no sample is finite.
    """
    q, h, h_d = (_rows(name, log) for name in ("q", "h", "h_d"))
    if not (q.shape[0] == h.shape[0] == h_d.shape[0]):
        raise ValueError(f"log arrays q, h, h_d have {q.shape[0]}, {h.shape[0]}, "
                         f"{h_d.shape[0]} samples: they must have as many")
    t = (np.asarray(log["t"], dtype=float).reshape(-1) if "t" in log
         else np.arange(q.shape[0], dtype=float))
    if t.shape[0] != q.shape[0]:
        raise ValueError(f"log array 't' has {t.shape[0]} samples, q has {q.shape[0]}")
    # Samples with a non-finite position (the last ones of a run stopped by a NaN) are
    # not positions: they are left out of the lines.
    ok = np.isfinite(q).all(axis=1) & np.isfinite(h).all(axis=1) & np.isfinite(h_d).all(axis=1)
    if not ok.any():
        raise ValueError("log arrays q, h, h_d have no finite sample: nothing to draw")
    arm = None
    if "arm_points" in log:
        arm = np.asarray(log["arm_points"], dtype=float)
        if arm.ndim != 3 or arm.shape[2] != 3 or arm.shape[0] != ok.shape[0]:
            raise ValueError(f"log array 'arm_points' must have shape (N, na+1, 3) with N = "
                             f"{ok.shape[0]}, got {arm.shape}")
        arm = arm[ok]
    q, h, h_d, t = q[ok], h[ok], h_d[ok], t[ok]
    floor = np.column_stack([q[:, :2], np.full(q.shape[0], _FLOOR_LIFT)])
    if problem == "point_stabilization":
        meshcat.SetObject(TARGET_PATH, Sphere(0.025), _DESIRED_RGBA)
        meshcat.SetTransform(TARGET_PATH, RigidTransform(h_d[-1]))
    else:
        start, end = _dashes(_decimated(h_d + [0.0, 0.0, DESIRED_LIFT]))
        meshcat.SetLineSegments(DESIRED_PATH, start, end, _LINE_WIDTH, _DESIRED_RGBA)
    recording = meshcat.get_mutable_recording() if animate else None
    for path, points, rgba in ((EE_TRACE_PATH, h, _EE_RGBA),
                               (PLATFORM_TRACE_PATH, floor, _PLATFORM_RGBA)):
        meshcat.Delete(path)
        for k, (first, last, shown_from) in enumerate(trace_pieces(points.shape[0], t)):
            piece = f"{path}/{k:03d}"
            meshcat.SetLine(piece, _decimated(points[first:last + 1]).T.copy(), _LINE_WIDTH,
                            rgba)
            if recording is not None:
                frame = recording.frame(shown_from)
                if frame > recording.frame(float(t[0])):
                    recording.SetProperty(recording.frame(float(t[0])), piece, "visible",
                                          False)
                recording.SetProperty(frame, piece, "visible", True)
    if recording is not None:
        meshcat.PublishRecording()
    seen = [floor, h, h_d]
    if arm is not None:
        flat = arm.reshape(-1, 3)
        seen.append(flat[np.isfinite(flat).all(axis=1)])
    if platform_box is None:
        from drake_mm.robot.kinematics import shared_kinematics

        platform_box = shared_kinematics().platform_box()
    robot = _robot_points(q[0], None if arm is None else arm[0], platform_box)
    camera, target = start_camera(robot, np.vstack(seen + [robot]))
    meshcat.SetCameraPose(camera, target)
    return camera, target


def _caption(title: str, description: str, problem: str) -> str:
    desired = ("target h_d (orange ball)" if problem == "point_stabilization"
               else "desired h_d (orange, dashed, drawn 1 cm above)")
    lines = [f"<b>{html.escape(title)}</b>"]
    if description:
        lines.append(html.escape(description))
    lines.append(f"{desired}, end effector h (blue), platform on the floor (grey); "
                 "the traces grow with the animation")
    return ('<div id="drake-mm-caption" style="position: fixed; top: 8px; left: 8px; '
            'z-index: 10; padding: 4px 8px; font: 13px sans-serif; color: #222; '
            'background: rgba(255, 255, 255, 0.75); border-radius: 4px;">'
            + "<br>".join(lines) + "</div>")


def static_html(meshcat, log, title: str, *, description: str = "",
                problem: str = "trajectory_tracking") -> str:
    """The standalone page of a finished recording, decorated (see the module docstring).

    Call it after ``StopRecording()`` and ``PublishRecording()``.

    Parameters
    ----------
    meshcat : pydrake.geometry.Meshcat holding the run's recording.
    log : the run's log (see :func:`decorate`).
    title : the page's title (the scenario's name).
    description : one line under the title in the caption.
    problem : the scenario's motion problem.

    Returns
    -------
    str : the HTML page.
    """
    if not isinstance(title, str) or not title:
        raise ValueError(f"title must be a non-empty string, got {title!r}")
    decorate(meshcat, log, problem=problem)
    page = meshcat.StaticHtml()
    head = f"<title>{html.escape(title)} — drake_mm</title>"
    page, n = re.subn(r"<title>.*?</title>", lambda _: head, page, count=1, flags=re.DOTALL)
    if n == 0:
        page = page.replace("<head>", "<head>\n  " + head, 1)
    body = re.search(r"<body[^>]*>", page)
    if body is None:
        raise ValueError("Meshcat's page has no <body>: cannot add the caption")
    return (page[:body.end()] + "\n  " + _caption(title, description, problem)
            + page[body.end():])


#: The start of Drake's line when a Meshcat starts its server.
SERVER_LINE = "Meshcat listening for connections"


class _DropServerLine(logging.Filter):
    """Drops the ``drake`` logger's server line, keeps every other record."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.getMessage()).startswith(SERVER_LINE)


@contextlib.contextmanager
def without_server_line():
    """Within the block, Drake's ``Meshcat listening ...`` line is not logged."""
    logger = logging.getLogger("drake")
    drop = _DropServerLine()
    logger.addFilter(drop)
    try:
        yield
    finally:
        logger.removeFilter(drop)


def recording_meshcat(page, *, announce: bool = True, stream=None):
    """A Meshcat for recording a run into ``page``, without Drake's server line.

    Parameters
    ----------
    page : path-like
        Where the run's ``meshcat.html`` will be once the run is in place (named in
        the line printed instead of Drake's).
    announce : bool
        Print that line (False: print nothing, as a quiet run).
    stream : file-like, optional
        Where that line goes (default: ``sys.stdout``).

    Returns
    -------
    pydrake.geometry.Meshcat
        On localhost, at the first free port from 7000.
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    with without_server_line():
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    if announce:
        print(f"recording the animation into {page} (written at the end of the run; "
              "open the file, no server needed)", file=stream or sys.stdout, flush=True)
    return meshcat
