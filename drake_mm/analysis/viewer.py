"""The Meshcat page of a run (``meshcat.html``): what it shows besides the robot.

The run records the robot's motion with Drake's ``MeshcatVisualizer`` (the robot and
the obstacles, from the scene graph's illustration geometry); once it has stopped,
:func:`static_html` adds to the scene, from the run's log:

- the desired end-effector trajectory or path ``h_d`` as a red line (for point
  stabilisation, the target as a red ball);
- the trace of the end effector ``h`` (dark blue) and of the platform's reference
  point on the floor (grey);
- a fixed camera that frames the whole run (:func:`framing_camera`): every logged
  position of the platform, the arm and ``h_d`` is in view from start to end, for a
  browser window of 4:3 or wider; the view can still be turned and zoomed with the
  mouse;

and returns Meshcat's standalone page (``Meshcat.StaticHtml``: the viewer's script
and the animation inlined, no network needed) with the scenario's name as its title
and a caption naming the lines.
"""

from __future__ import annotations

import html
import math
import re

import numpy as np
from pydrake.geometry import Rgba, Sphere
from pydrake.math import RigidTransform

__all__ = ["DESIRED_PATH", "EE_TRACE_PATH", "MIN_ASPECT", "PLATFORM_TRACE_PATH", "TARGET_PATH",
           "VIEW_FOV_DEG", "decorate", "framing_camera", "static_html"]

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

#: Colours and widths of the lines (ours).
_DESIRED_RGBA = Rgba(0.85, 0.10, 0.10, 1.0)
_EE_RGBA = Rgba(0.05, 0.15, 0.55, 1.0)
_PLATFORM_RGBA = Rgba(0.40, 0.40, 0.40, 1.0)
_LINE_WIDTH = 3.0
#: Lines keep at most this many vertices (uniform stride; the end point is kept).
MAX_LINE_VERTICES = 3000
#: Height of the platform trace above the floor (m), so the floor grid does not hide it.
_FLOOR_LIFT = 0.005


def framing_camera(points, *, fov_deg: float = VIEW_FOV_DEG, aspect: float = MIN_ASPECT,
                   elevation_deg: float = 30.0, azimuth_deg: float = -90.0,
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


def decorate(meshcat, log, *, problem: str = "trajectory_tracking"):
    """Draw the desired curve, the traces and set the framing camera on ``meshcat``.

    Parameters
    ----------
    meshcat : pydrake.geometry.Meshcat
    log : mapping with ``q`` (N, 3+na), ``h`` (N, 3), ``h_d`` (N, 3) and, if present,
        ``arm_points`` (N, na+1, 3) (the arrays of ``log.npz``); samples with a
        non-finite position (the end of a run stopped by a NaN) are left out.
    problem : the scenario's motion problem; ``"point_stabilization"`` draws the
        target as a ball instead of a line.

    Returns
    -------
    (camera, target) : the camera pose set (see :func:`framing_camera`).

    Raises
    ------
    ValueError
        If an array is missing or misshapen, or no sample is finite.
    """
    q, h, h_d = (_rows(name, log) for name in ("q", "h", "h_d"))
    if not (q.shape[0] == h.shape[0] == h_d.shape[0]):
        raise ValueError(f"log arrays q, h, h_d have {q.shape[0]}, {h.shape[0]}, "
                         f"{h_d.shape[0]} samples: they must have as many")
    # Samples with a non-finite position (the last ones of a run stopped by a NaN) are
    # not positions: they are left out of the lines.
    ok = np.isfinite(q).all(axis=1) & np.isfinite(h).all(axis=1) & np.isfinite(h_d).all(axis=1)
    if not ok.any():
        raise ValueError("log arrays q, h, h_d have no finite sample: nothing to draw")
    q, h, h_d = q[ok], h[ok], h_d[ok]
    floor = np.column_stack([q[:, :2], np.full(q.shape[0], _FLOOR_LIFT)])
    if problem == "point_stabilization":
        meshcat.SetObject(TARGET_PATH, Sphere(0.025), _DESIRED_RGBA)
        meshcat.SetTransform(TARGET_PATH, RigidTransform(h_d[-1]))
    else:
        meshcat.SetLine(DESIRED_PATH, _decimated(h_d).T.copy(), _LINE_WIDTH, _DESIRED_RGBA)
    meshcat.SetLine(EE_TRACE_PATH, _decimated(h).T.copy(), _LINE_WIDTH, _EE_RGBA)
    meshcat.SetLine(PLATFORM_TRACE_PATH, _decimated(floor).T.copy(), _LINE_WIDTH,
                    _PLATFORM_RGBA)
    seen = [floor, h, h_d]
    if "arm_points" in log:
        arm = np.asarray(log["arm_points"], dtype=float)
        if arm.ndim != 3 or arm.shape[2] != 3 or arm.shape[0] != ok.shape[0]:
            raise ValueError(f"log array 'arm_points' must have shape (N, na+1, 3) with N = "
                             f"{ok.shape[0]}, got {arm.shape}")
        arm = arm[ok].reshape(-1, 3)
        seen.append(arm[np.isfinite(arm).all(axis=1)])
    camera, target = framing_camera(np.vstack(seen))
    meshcat.SetCameraPose(camera, target)
    return camera, target


def _caption(title: str, description: str, problem: str) -> str:
    desired = ("target h_d (red ball)" if problem == "point_stabilization"
               else "desired h_d (red)")
    lines = [f"<b>{html.escape(title)}</b>"]
    if description:
        lines.append(html.escape(description))
    lines.append(f"{desired}, end effector h (blue), platform on the floor (grey)")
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
