"""PNG figures of one run's log, in the style of the paper's Figs. 9-28.

Andaluz et al. (2012), section 5, show for every experiment: a stroboscopic
view of the robot (Figs. 9, 14, 19, 25), the end-effector errors
``h_tilde(t)`` (Figs. 10, 15, 26), the platform velocity commands (Figs. 11,
16, 22, 28), the joint velocity commands (Figs. 12, 17, 23, 27) and the
adaptive parameters (Figs. 13, 18, 24); path following adds ``rho(t)``
(Fig. 20) and the desired vs. actual end-effector speed (Fig. 21).

:func:`make_figures` writes these figures from a log dict (the arrays of
``np.load("log.npz")``).  It uses matplotlib's object-oriented API with the
Agg canvas only (no pyplot, no global backend switch, no screen needed), so
it is safe to call from tests, scripts and worker processes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers "3d")
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

__all__ = ["make_figures", "obstacle_patch", "problem_title", "PROBLEMS", "MAX_LINE_POINTS"]

from drake_mm.analysis.log_schema import CHI_UNITS
from drake_mm.common.atomic import atomic_write
from drake_mm.schema import PROBLEMS

#: line plots are decimated (uniform stride) above this many samples
MAX_LINE_POINTS = 4000

#: arrays every log must hold: name -> (trailing shape, None = any width)
_REQUIRED = {
    "t": (),
    "q": (None,),
    "v": (None,),
    "h": (3,),
    "h_d": (3,),
    "h_tilde": (3,),
    "v_c": (None,),
    "v_ref": (None,),
    "chi_hat": (None,),
    "arm_points": (None, 3),
}
#: arrays checked when present (and required by some figures)
_OPTIONAL = {
    "v_hd": (3,),
    "v_obs": (2,),
    "w": (),
    "slip": (),
    "rho": (),
    "s": (),
}

_XYZ_COLORS = ("tab:red", "tab:green", "tab:blue")

#: The stroboscopic 3-D panel's box (see _fig_stroboscopic): the narrower floor side at
#: least this fraction of the longer (empty floor added), the height at least this
#: fraction of the longer floor side (z stretched, the factor in the panel's title).
MIN_FLOOR_RATIO = 0.4
MIN_HEIGHT_RATIO = 0.22
#: Zoom of the 3-D box in its panel (matplotlib's default 1 leaves a wide margin), in
#: the long layout (3-D view above the top view) and the compact one (side by side).
BOX_ZOOM = {"long": 1.45, "compact": 1.05}


# --------------------------------------------------------------------------
# input checking
# --------------------------------------------------------------------------
def _default_platform_box():
    """The platform box of the shipped model (the shared kinematics: read once)."""
    from drake_mm.robot.kinematics import shared_kinematics

    return shared_kinematics().platform_box()


def _check_shape(key: str, arr: np.ndarray, trailing: tuple, n: int | None) -> None:
    if arr.ndim != 1 + len(trailing):
        raise ValueError(
            f"log array {key!r} must have {1 + len(trailing)} dimension(s), "
            f"got shape {arr.shape}"
        )
    if n is not None and arr.shape[0] != n:
        raise ValueError(
            f"log array {key!r} has {arr.shape[0]} samples but 't' has {n}"
        )
    for axis, want in enumerate(trailing, start=1):
        if want is not None and arr.shape[axis] != want:
            raise ValueError(
                f"log array {key!r} must have size {want} along axis {axis}, "
                f"got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"log array {key!r} contains NaN or inf")


def _validate(log: Mapping, problem: str, obstacles: Sequence, limits) -> dict:
    if not isinstance(log, Mapping) and not hasattr(log, "files"):
        raise ValueError("log must be a mapping of array name -> numpy array")
    keys = list(log.files) if hasattr(log, "files") else list(log.keys())
    needed = dict(_REQUIRED)
    if problem == "path_following":
        needed["rho"] = ()
        needed["v_hd"] = (3,)
    if len(obstacles) > 0:
        needed["v_obs"] = (2,)
    missing = [k for k in needed if k not in keys]
    if missing:
        raise ValueError(f"log is missing required array(s): {', '.join(missing)}")

    d: dict[str, np.ndarray] = {}
    for k in keys:
        if k in needed or k in _OPTIONAL:
            try:
                d[k] = np.asarray(log[k], dtype=float)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"log array {k!r} is not numeric: {exc}") from exc

    t = d["t"]
    _check_shape("t", t, (), None)
    n = t.shape[0]
    if n < 2:
        raise ValueError(f"log array 't' needs at least 2 samples, got {n}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("log array 't' must be strictly increasing")
    specs = {**_OPTIONAL, **needed}
    for k, arr in d.items():
        if k != "t":
            _check_shape(k, arr, specs[k], n)

    nq = d["q"].shape[1]
    if nq < 3:
        raise ValueError(f"log array 'q' needs >= 3 columns [x, y, psi, ...], got {nq}")
    na = nq - 3
    for k in ("v", "v_c", "v_ref"):
        if d[k].shape[1] != 2 + na:
            raise ValueError(
                f"log array {k!r} must have 2 + na = {2 + na} columns "
                f"(na = {na} from 'q'), got {d[k].shape[1]}"
            )
    if d["chi_hat"].shape[1] < 1:
        raise ValueError("log array 'chi_hat' has no columns")
    if d["arm_points"].shape[1] < 2:
        raise ValueError("log array 'arm_points' needs at least 2 chain points")

    if limits is not None:
        lim = np.asarray(limits, dtype=float).reshape(-1)
        if lim.shape[0] != 2 + na:
            raise ValueError(
                f"limits must have 2 + na = {2 + na} entries, got {lim.shape[0]}"
            )
        if np.any(~np.isfinite(lim)) or np.any(lim <= 0):
            raise ValueError("limits must be finite and positive")
        d["_limits"] = lim
    return d


def _check_obstacles(obstacles: Sequence) -> list[dict]:
    out = []
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, Mapping):
            raise ValueError(f"obstacles[{i}] must be a dict")
        shape = ob.get("shape")
        try:
            c = np.asarray(ob["center"], dtype=float).reshape(3)
            if shape == "cylinder":
                out.append(dict(shape=shape, center=c, radius=float(ob["radius"]),
                                height=float(ob["height"])))
            elif shape == "box":
                out.append(dict(shape=shape, center=c,
                                size=np.asarray(ob["size"], dtype=float).reshape(3),
                                yaw=float(ob.get("yaw", 0.0))))
            else:
                raise ValueError(f"obstacles[{i}]: unknown shape {shape!r} "
                                 "(expected 'cylinder' or 'box')")
        except (KeyError, TypeError) as exc:
            raise ValueError(f"obstacles[{i}] is malformed: {exc!r}") from exc
    return out


# --------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------
def _new_figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    # Atomic (never a half-written PNG, no temporary file left on a full disk); an
    # OSError is an OutputError naming the file.
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    fig.clear()
    return path


def _decimate_index(n: int) -> slice:
    step = max(1, math.ceil(n / MAX_LINE_POINTS))
    return slice(None, None, step)


def _limit_lines(ax, lim: float | None, data: Sequence[np.ndarray], unit: str) -> None:
    """Dashed +/- limit lines.  When the data stay far inside the limits
    (peak below 40 % of the limit) the y-range is kept on the data, so the
    curves are not squashed, and the legend says the limit is off scale."""
    lo = min(float(np.min(a)) for a in data)
    hi = max(float(np.max(a)) for a in data)
    if lim is None:
        return
    peak = max(abs(lo), abs(hi))
    on_scale = peak >= 0.4 * lim
    label = f"limit ±{lim:g} {unit}" + ("" if on_scale else " (off scale)")
    ax.axhline(lim, color="0.35", ls="--", lw=1.0, label=label)
    ax.axhline(-lim, color="0.35", ls="--", lw=1.0)
    if not on_scale:
        span = max(hi - lo, 1e-3 * lim, 1e-12)
        ax.set_ylim(lo - 0.08 * span, hi + 0.08 * span)


def _platform_box(x: float, y: float, psi: float, size, z0: float) -> np.ndarray:
    """(8, 3) corners of the platform box; first 4 bottom, last 4 top."""
    lx, ly, lz = size
    local = np.array([[lx / 2, ly / 2], [-lx / 2, ly / 2],
                      [-lx / 2, -ly / 2], [lx / 2, -ly / 2]])
    c, s = math.cos(psi), math.sin(psi)
    xy = local @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    bottom = np.column_stack([xy, np.full(4, z0)])
    top = np.column_stack([xy, np.full(4, z0 + lz)])
    return np.vstack([bottom, top])


def _box_faces(corners: np.ndarray) -> list[np.ndarray]:
    b, t = corners[:4], corners[4:]
    faces = [b, t]
    for i in range(4):
        j = (i + 1) % 4
        faces.append(np.array([b[i], b[j], t[j], t[i]]))
    return faces


def _obstacle_box_corners(ob: dict) -> np.ndarray:
    c, (lx, ly, lz) = ob["center"], ob["size"]
    return _platform_box(c[0], c[1], ob["yaw"], (lx, ly, lz), c[2] - lz / 2)


def _obstacle_extent_points(ob: dict) -> np.ndarray:
    c = ob["center"]
    if ob["shape"] == "cylinder":
        r, hh = ob["radius"], ob["height"] / 2
        return np.array([[c[0] - r, c[1] - r, c[2] - hh], [c[0] + r, c[1] + r, c[2] + hh]])
    return _obstacle_box_corners(ob)


def _drawn_clearance(q: np.ndarray, obstacles: list[dict], platform_size, z0: float
                     ) -> np.ndarray:
    """The clearance (:func:`drake_mm.analysis.metrics.platform_clearance`) of a log,
    with the platform as the drawn box and the obstacles as drawn (no model at hand)."""
    from pydrake.geometry import Box, Cylinder
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_mm.analysis.metrics import clearance_from_shapes

    lx, ly, lz = platform_size
    platform = [(Box(lx, ly, lz), RigidTransform([0.0, 0.0, z0 + lz / 2]))]
    shapes = []
    for ob in obstacles:
        if ob["shape"] == "cylinder":
            shapes.append((Cylinder(ob["radius"], ob["height"]), RigidTransform(ob["center"])))
        else:
            shapes.append((Box(*ob["size"]),
                           RigidTransform(RotationMatrix.MakeZRotation(ob["yaw"]), ob["center"])))
    return clearance_from_shapes(q, platform, shapes)


def _check_clearance(clearance, n: int) -> np.ndarray:
    c = np.asarray(clearance, dtype=float)
    if c.shape != (n,):
        raise ValueError(f"clearance must have one value per sample of 't' ({n},), got "
                         f"shape {c.shape}")
    if np.any(np.isnan(c)):
        raise ValueError("clearance contains NaN")
    return c


def problem_title(problem: str, obstacles: Sequence = ()) -> str:
    """The name of a scenario's motion problem as the figures' subtitles give it.

    Parameters
    ----------
    problem : one of :data:`~drake_mm.schema.PROBLEMS`.
    obstacles : the scenario's obstacles; with any, the controller adds the
        obstacle-avoidance terms (eqs. 10-11) to the reference's problem.

    Returns
    -------
    str
        e.g. "trajectory tracking", "trajectory tracking with obstacle avoidance".
    """
    name = problem.replace("_", " ")
    return f"{name} with obstacle avoidance" if len(obstacles) else name


def _title(fig: Figure, what: str, subtitle: str) -> None:
    fig.suptitle(f"{what} — {subtitle}", fontsize=12)


# --------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------
def _fig_stroboscopic(d, obstacles, platform_size, z0, n_snap, problem, subtitle, path, dpi):
    q, h, h_d, arm = d["q"], d["h"], d["h_d"], d["arm_points"]
    t = d["t"]
    n = t.shape[0]
    idx = np.unique(np.linspace(0, n - 1, max(1, n_snap)).round().astype(int))
    dec = _decimate_index(n)
    cmap = matplotlib.colormaps["viridis"]
    colors = [cmap(v) for v in np.linspace(0.0, 0.85, len(idx))]

    # --- extent of everything drawn -> equal-scale limits and layout ------
    boxes = [_platform_box(q[i, 0], q[i, 1], q[i, 2], platform_size, z0) for i in idx]
    ground = np.column_stack([q[:, :2], np.full(n, z0)])
    ext = [h, h_d, arm.reshape(-1, 3), ground] + boxes
    ext += [_obstacle_extent_points(ob) for ob in obstacles]
    pts = np.vstack(ext)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1e-3)
    pad = 0.04 * span.max()
    lo, hi = lo - pad, hi + pad
    span = hi - lo
    # The 3-D box: x and y at one scale, the narrower widened with empty floor to at
    # least MIN_FLOOR_RATIO of the longer (a 9 m run 2 m wide is otherwise a strip);
    # z stretched (named in the panel's title) to at least MIN_HEIGHT_RATIO of the
    # floor's longer side, so the arm's motion shows.
    lo3, hi3 = lo.copy(), hi.copy()
    for a, b in ((0, 1), (1, 0)):
        want = MIN_FLOOR_RATIO * span[b]
        if span[a] < want:
            mid = 0.5 * (lo[a] + hi[a])
            lo3[a], hi3[a] = mid - want / 2, mid + want / 2
    span3 = hi3 - lo3
    z_stretch = max(1.0, MIN_HEIGHT_RATIO * max(span3[0], span3[1]) / span3[2])
    box3 = (span3[0], span3[1], span3[2] * z_stretch)
    elongation = max(span[0], span[1]) / max(min(span[0], span[1]), 1e-9)
    layout = "long" if elongation > 2.0 else "compact"
    if layout == "long":   # long, narrow run: top view below the 3-D view
        fig = _new_figure(12.0, 9.0)
        gs = fig.add_gridspec(2, 1, height_ratios=[1.45, 1.0])
        ax = fig.add_subplot(gs[0, 0], projection="3d")
        ax2 = fig.add_subplot(gs[1, 0])
    else:                  # compact run: side by side
        fig = _new_figure(14.0, 6.4)
        # the empty middle column keeps the 3-D z label clear of the top view
        gs = fig.add_gridspec(1, 3, width_ratios=[1.5, 0.12, 1.0])
        ax = fig.add_subplot(gs[0, 0], projection="3d")
        ax2 = fig.add_subplot(gs[0, 2])

    # --- 3-D panel -------------------------------------------------------
    for k, i in enumerate(idx):
        corners = boxes[k]
        col = colors[k]
        ax.add_collection3d(Poly3DCollection(
            _box_faces(corners), facecolors=[(*col[:3], 0.18)],
            edgecolors=[(*col[:3], 0.9)], linewidths=0.8))
        # heading mark: a line from the box top centre towards the front
        c, s = math.cos(q[i, 2]), math.sin(q[i, 2])
        ztop = z0 + platform_size[2]
        ax.plot([q[i, 0], q[i, 0] + 0.5 * platform_size[0] * c],
                [q[i, 1], q[i, 1] + 0.5 * platform_size[0] * s],
                [ztop, ztop], color=col, lw=1.2)
        p = arm[i]
        if p[0, 2] > ztop:  # the fixed links from the platform's top up to the first joint
            ax.plot([p[0, 0], p[0, 0]], [p[0, 1], p[0, 1]], [ztop, p[0, 2]], color=col,
                    lw=3.2, solid_capstyle="round")
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=col, lw=3.2, solid_capstyle="round")
        ax.scatter(p[:-1, 0], p[:-1, 1], p[:-1, 2], color=col, s=10, depthshade=False)
        ax.scatter([p[-1, 0]], [p[-1, 1]], [p[-1, 2]], color=col, marker="o",
                   s=34, edgecolors="k", linewidths=0.6, depthshade=False,
                   label="end-effector (snapshots)" if k == 0 else None)
    ax.plot(h_d[dec, 0], h_d[dec, 1], h_d[dec, 2], color="tab:red", ls="--", lw=1.5,
            label=r"desired $h_d$")
    ax.plot(h[dec, 0], h[dec, 1], h[dec, 2], color="k", lw=1.2, label=r"actual $h$")
    ax.plot(q[dec, 0], q[dec, 1], np.full(q[dec].shape[0], z0), color="0.45", lw=0.9,
            ls=":", label="platform (x, y)")
    if problem == "point_stabilization":
        ax.scatter([h_d[-1, 0]], [h_d[-1, 1]], [h_d[-1, 2]], marker="*", s=120,
                   color="tab:red", depthshade=False)

    for ob in obstacles:
        c = ob["center"]
        if ob["shape"] == "cylinder":
            th = np.linspace(0, 2 * np.pi, 33)
            zz = np.array([c[2] - ob["height"] / 2, c[2] + ob["height"] / 2])
            TH, ZZ = np.meshgrid(th, zz)
            ax.plot_surface(c[0] + ob["radius"] * np.cos(TH), c[1] + ob["radius"] * np.sin(TH),
                            ZZ, color="tab:orange", alpha=0.35, linewidth=0, shade=False)
            for z in zz:
                ax.plot(c[0] + ob["radius"] * np.cos(th), c[1] + ob["radius"] * np.sin(th),
                        np.full_like(th, z), color="tab:orange", lw=0.9)
        else:
            ax.add_collection3d(Poly3DCollection(
                _box_faces(_obstacle_box_corners(ob)), facecolors=[(1.0, 0.5, 0.05, 0.3)],
                edgecolors=[(0.8, 0.35, 0.0, 0.9)], linewidths=0.8))

    ax.set_xlim(lo3[0], hi3[0])
    ax.set_ylim(lo3[1], hi3[1])
    ax.set_zlim(lo3[2], hi3[2])
    ax.set_box_aspect(box3, zoom=BOX_ZOOM[layout])
    ax.zaxis.set_major_locator(MaxNLocator(4))
    ax.view_init(elev=28, azim=-60)
    # The labels sit further out than matplotlib's default, which puts them on the
    # middle tick labels of the foreshortened 3-D axes.
    ax.set_xlabel("x [m]", labelpad=24)
    ax.set_ylabel("y [m]", labelpad=10)
    ax.set_zlabel("z [m]", labelpad=8)
    ax.set_title(f"3-D view, {len(idx)} snapshots (colour = time, dark → light)"
                 + (f"; height ×{z_stretch:.1f}" if z_stretch > 1.05 else ""))
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)

    # --- top view ----------------------------------------------------------
    for k, i in enumerate(idx):
        corners = boxes[k][:4, :2]
        ax2.add_patch(Polygon(corners, closed=True, fc=(*colors[k][:3], 0.2),
                              ec=colors[k], lw=1.0))
        p = arm[i]
        ax2.plot(p[:, 0], p[:, 1], color=colors[k], lw=2.2)
        ax2.plot(p[-1, 0], p[-1, 1], "o", color=colors[k], mec="k", mew=0.6, ms=5)
    for ob in obstacles:
        c = ob["center"]
        if ob["shape"] == "cylinder":
            ax2.add_patch(Circle(c[:2], ob["radius"], fc=(1.0, 0.5, 0.05, 0.35),
                                 ec="tab:orange"))
        else:
            ax2.add_patch(Polygon(_obstacle_box_corners(ob)[:4, :2], closed=True,
                                  fc=(1.0, 0.5, 0.05, 0.35), ec="tab:orange"))
    ax2.plot(h_d[dec, 0], h_d[dec, 1], color="tab:red", ls="--", lw=1.5, label=r"desired $h_d$")
    ax2.plot(h[dec, 0], h[dec, 1], color="k", lw=1.1, label=r"actual $h$")
    ax2.plot(q[dec, 0], q[dec, 1], color="0.45", ls=":", lw=1.0, label="platform (x, y)")
    if problem == "point_stabilization":
        ax2.plot(h_d[-1, 0], h_d[-1, 1], "*", color="tab:red", ms=11, label="target")
    ax2.set_aspect("equal", adjustable="box")
    ax2.set_xlim(lo[0], hi[0])
    ax2.set_ylim(lo[1], hi[1])
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("y [m]")
    ax2.set_title("top view (x-y)")
    ax2.grid(True, alpha=0.4)
    legend = ax2.legend(loc="best", fontsize=8, framealpha=0.85)
    _title(fig, "Stroboscopic movement of the mobile manipulator", subtitle)
    _place_time_labels(fig, ax2, legend, q[idx, :2], [f"{t[i]:.0f} s" for i in idx],
                       colors)
    return _save(fig, path, dpi)


def _drawn_shapes(ax) -> list:
    """What ``ax`` draws, in display coordinates, for :func:`_blocked`: (path, filled)
    of each patch and line, and (points, radius) of each line's markers."""
    from matplotlib.path import Path as MplPath

    shapes = []
    for patch in ax.patches:
        shapes.append((patch.get_transform().transform_path(patch.get_path()), True))
    for line in ax.lines:
        xy = line.get_transform().transform(line.get_xydata())
        if line.get_marker() not in (None, "None", "", " "):
            shapes.append((xy, 0.5 * line.get_markersize() * ax.figure.dpi / 72.0))
        if line.get_linestyle() not in ("None", "", " ") and len(xy) > 1:
            shapes.append((MplPath(xy), False))
    return shapes


def _blocked(shapes, box, extra=()) -> bool:
    """Whether the display-space ``box`` touches one of ``shapes`` (see
    :func:`_drawn_shapes`) or one of the ``extra`` boxes."""
    for shape, how in shapes:
        if isinstance(how, bool):
            if shape.intersects_bbox(box, filled=how):
                return True
        elif np.any((shape[:, 0] > box.x0 - how) & (shape[:, 0] < box.x1 + how)
                    & (shape[:, 1] > box.y0 - how) & (shape[:, 1] < box.y1 + how)):
            return True
    return any(box.overlaps(b) for b in extra)


def _place_time_labels(fig, ax, legend, anchors, texts, colors) -> list:
    """Write each snapshot's time next to its platform on the top view, where it
    touches no drawn patch, line, marker, the legend or another label, inside the axes;
    a thin leader line joins a label put further out to its platform.

    The layout is fixed first (a draw) so the search is in final display coordinates;
    the legend is pinned where its ``"best"`` placement put it.  The candidates go out
    in rings from the platform's centre, 16 directions each; when none is free, the one
    at the nearest ring inside the axes is taken.
    """
    from matplotlib.path import Path as MplPath
    from matplotlib.transforms import Bbox

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    legend_box = legend.get_window_extent(renderer)
    legend.set_loc(tuple(ax.transAxes.inverted().transform(legend_box.p0)))
    px = fig.dpi / 72.0
    placed, boxes = [], [legend_box]
    shapes = _drawn_shapes(ax)
    directions = [(math.cos(a), math.sin(a)) for a in
                  np.deg2rad([-90, 90, 0, 180, -45, -135, 45, 135,
                              -67.5, -112.5, 67.5, 112.5, -22.5, -157.5, 22.5, 157.5])]
    for (x, y), text, col in zip(anchors, texts, colors):
        label = ax.text(x, y, text, fontsize=7, color="0.15", ha="center", va="center")
        label.set_in_layout(False)
        w, h = (lambda b: (b.width, b.height))(label.get_window_extent(renderer))
        cx, cy = ax.transData.transform((x, y))
        chosen = fallback = None
        for ring in range(1, 16):
            dist = (6.0 + 7.0 * ring) * px
            for dx, dy in directions:
                bx, by = cx + dx * (dist + 0.5 * w * abs(dx)), cy + dy * (dist + 0.5 * h * abs(dy))
                box = Bbox.from_bounds(bx - w / 2 - px, by - h / 2 - px, w + 2 * px, h + 2 * px)
                if not (frame.x0 <= box.x0 and box.x1 <= frame.x1
                        and frame.y0 <= box.y0 and box.y1 <= frame.y1):
                    continue
                if fallback is None:
                    fallback = (bx, by, box)
                if not _blocked(shapes, box, boxes):
                    chosen = (bx, by, box)
                    break
            if chosen is not None:
                break
        bx, by, box = chosen or fallback or (cx, cy, None)
        label.set_position(ax.transData.inverted().transform((bx, by)))
        if box is not None:
            boxes.append(box)
        placed.append(label)
        if math.hypot(bx - cx, by - cy) > 3.0 * h:   # far out: a leader to its platform
            end = np.array([bx, by]) - np.array([cx, cy])
            end *= 1.0 - 0.5 * h / max(np.linalg.norm(end), 1e-9)
            xy = ax.transData.inverted().transform([(cx, cy), (cx + end[0], cy + end[1])])
            (leader,) = ax.plot(xy[:, 0], xy[:, 1], color=col, lw=0.6, alpha=0.8,
                                gid="leader", zorder=1.5)
            shapes.append((MplPath(leader.get_transform().transform(leader.get_xydata())),
                           False))
    return placed


#: An error norm whose smallest value is below this fraction of its largest is drawn
#: on a log axis: on a linear one it would lie within 3 % of the axis height.
LOG_SCALE_RATIO = 1.0 / 30.0
#: Floor of a log error axis (mm): a norm of exactly zero is drawn at it.
_LOG_FLOOR_MM = 1e-4


def _three_digits(value: float) -> str:
    """``value`` to three significant digits without an exponent (1306, 12.2, 0.105)."""
    if not value > 0.0:
        return f"{value:g}"
    return f"{value:.{max(0, 2 - math.floor(math.log10(value)))}f}"


def _spans_decades(norm: np.ndarray) -> bool:
    """Whether a non-negative signal is better read on a log axis (see LOG_SCALE_RATIO)."""
    top = float(np.max(norm))
    return top > 0.0 and max(float(np.min(norm)), _LOG_FLOOR_MM) < LOG_SCALE_RATIO * top


def _log_limits(norm: np.ndarray) -> tuple[float, float]:
    """Log-axis limits with the whole signal inside: a decade below its smallest value
    (floored at _LOG_FLOOR_MM), so the final error stands clear of the axis, and a
    fifth of a decade above its largest."""
    lo = max(float(np.min(norm)), _LOG_FLOOR_MM)
    return lo / 10.0, float(np.max(norm)) * 10 ** 0.2


def _fig_errors(d, subtitle, path, dpi):
    t, e = d["t"], d["h_tilde"] * 1000.0
    dec = _decimate_index(t.shape[0])
    fig = _new_figure(9.0, 6.4)
    norm_log = _spans_decades(np.linalg.norm(e, axis=1))
    ax1, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[1.4, 1] if norm_log else [2, 1])
    for j, lab in enumerate("xyz"):
        ax1.plot(t[dec], e[dec, j], color=_XYZ_COLORS[j], lw=1.2,
                 label=rf"$\tilde h_{lab}$")
    ax1.axhline(0.0, color="0.2", lw=0.6)
    ax1.set_ylabel("error [mm]")
    ax1.set_title(r"components of $\tilde h = h_d - h$")
    ax1.legend(loc="upper right", fontsize=9, ncols=3)
    ax1.grid(True, alpha=0.4)
    norm = np.linalg.norm(e, axis=1)
    ax2.plot(t[dec], norm[dec], color="k", lw=1.2, label=r"$\|\tilde h\|$")
    ax2.set_ylabel("norm [mm]")
    ax2.set_xlabel("time [s]")
    if _spans_decades(norm):
        ax2.set_yscale("log")
        ax2.set_ylim(_log_limits(norm))
        ax2.grid(True, which="minor", alpha=0.15)
    else:
        ax2.set_ylim(bottom=0.0)
    ax2.legend(loc="upper right", fontsize=9)
    ax2.grid(True, alpha=0.4)
    ax2.set_title(f"final error {_three_digits(norm[-1])} mm, "
                  f"max {_three_digits(norm.max())} mm"
                  + (" (log scale)" if ax2.get_yscale() == "log" else ""), fontsize=9)
    _title(fig, "End-effector control errors", subtitle)
    return _save(fig, path, dpi)


def _fig_platform(d, subtitle, path, dpi):
    t = d["t"]
    dec = _decimate_index(t.shape[0])
    lim = d.get("_limits")
    fig = _new_figure(9.0, 6.4)
    axs = fig.subplots(2, 1, sharex=True)
    names = [("u", "linear velocity", "m/s"), (r"\omega", "angular velocity", "rad/s")]
    for j, (sym, what, unit) in enumerate(names):
        ax = axs[j]
        ax.plot(t[dec], d["v_c"][dec, j], color="tab:blue", lw=1.3, label=rf"${sym}_c$ (kinematic)")
        ax.plot(t[dec], d["v_ref"][dec, j], color="tab:orange", lw=1.1,
                label=rf"${sym}_{{ref}}$ (dyn. comp.)")
        ax.plot(t[dec], d["v"][dec, j], color="k", lw=0.9, ls="-.", label=rf"${sym}$ (measured)")
        _limit_lines(ax, None if lim is None else lim[j],
                     [d["v_c"][:, j], d["v_ref"][:, j], d["v"][:, j]], unit)
        ax.set_ylabel(f"{what} [{unit}]")
        ax.grid(True, alpha=0.4)
        ax.legend(loc="upper right", fontsize=8, ncols=4, framealpha=0.85)
        _headroom(ax)
    axs[0].set_title("linear velocity")
    axs[1].set_title("angular velocity")
    axs[1].set_xlabel("time [s]")
    _title(fig, "Velocity commands to the mobile platform", subtitle)
    return _save(fig, path, dpi)


def _headroom(ax, frac: float = 0.28) -> None:
    """Extend the y-range upward so a top legend does not hide the curves."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + frac * (hi - lo))


def _fig_joints(d, subtitle, path, dpi):
    t = d["t"]
    dec = _decimate_index(t.shape[0])
    lim = d.get("_limits")
    na = d["q"].shape[1] - 3
    fig = _new_figure(9.0, max(3.0, 2.1 * max(na, 1) + 0.8))
    if na == 0:
        ax = fig.subplots(1, 1)
        ax.text(0.5, 0.5, "no arm joints in this log", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_axis_off()
    else:
        axs = np.atleast_1d(fig.subplots(na, 1, sharex=True))
        for j in range(na):
            ax = axs[j]
            c = 2 + j
            ax.plot(t[dec], d["v_c"][dec, c], color="tab:blue", lw=1.3,
                    label=rf"$\dot\theta_{{{j + 1},c}}$")
            ax.plot(t[dec], d["v_ref"][dec, c], color="tab:orange", lw=0.9, ls="--",
                    label=rf"$\dot\theta_{{{j + 1},ref}}$")
            _limit_lines(ax, None if lim is None else lim[c],
                         [d["v_c"][:, c], d["v_ref"][:, c]], "rad/s")
            ax.set_ylabel(rf"$\dot\theta_{j + 1}$ [rad/s]")
            ax.grid(True, alpha=0.4)
            ax.legend(loc="upper right", fontsize=8, ncols=3, framealpha=0.85)
            _headroom(ax)
        axs[-1].set_xlabel("time [s]")
    _title(fig, "Joint velocity commands for the robotic arm", subtitle)
    return _save(fig, path, dpi)


def _fig_chi(d, subtitle, path, dpi, chi_bounds=None, chi_true=None):
    t, chi = d["t"], d["chi_hat"]
    dec = _decimate_index(t.shape[0])
    p = chi.shape[1]
    ncols = min(3, p)
    nrows = math.ceil(p / ncols)
    fig = _new_figure(4.0 * ncols, 2.6 * nrows + 0.6)
    axs = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True)).reshape(-1)
    for j in range(p):
        ax = axs[j]
        ax.plot(t[dec], chi[dec, j], color="tab:purple", lw=1.3, label=r"$\hat\chi$")
        title = rf"$\hat\chi_{{{j + 1}}}$: {chi[0, j]:.3g} → {chi[-1, j]:.3g}"
        if chi_true is not None:   # the identified value, as the paper's Figs. 16 and 25
            ax.axhline(chi_true[j], color="black", ls=":", lw=1.2, label="χ identified")
            title += f" (χ {chi_true[j]:.3g})"
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(rf"$\hat\chi_{{{j + 1}}}$ [{CHI_UNITS[j] if j < len(CHI_UNITS) else '-'}]")
        ax.grid(True, alpha=0.4)
        # tiny drifts should not look like huge swings: give a minimum span
        lo, hi = chi[:, j].min(), chi[:, j].max()
        if chi_true is not None:
            lo, hi = min(lo, chi_true[j]), max(hi, chi_true[j])
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        half = max(half * 1.1, 0.02 * max(abs(mid), 1e-9), 1e-9)
        ax.set_ylim(mid - half, mid + half)
        if chi_bounds is not None:  # the projection's faces that the estimate came near
            drawn = False
            for face in (chi_bounds[0][j], chi_bounds[1][j]):
                if np.isfinite(face) and mid - half <= face <= mid + half:
                    ax.axhline(face, color="0.35", ls="--", lw=0.9,
                               label=None if drawn else "bound (compensator.bound)")
                    drawn = True
        if chi_bounds is not None or chi_true is not None:
            ax.legend(loc="best", fontsize=8)
        if j >= p - ncols:
            ax.set_xlabel("time [s]")
    for ax in axs[p:]:
        ax.set_axis_off()
    _title(fig, "Adaptive parameters evolution", subtitle)
    return _save(fig, path, dpi)


def _fig_rho(d, subtitle, path, dpi):
    t, rho = d["t"], d["rho"] * 1000.0
    dec = _decimate_index(t.shape[0])
    fig = _new_figure(9.0, 4.0)
    ax = fig.subplots(1, 1)
    ax.plot(t[dec], rho[dec], color="tab:blue", lw=1.3, label=r"$\rho(t)$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$\rho$ [mm]")
    ax.set_ylim(bottom=min(0.0, rho.min()))
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper right")
    ax.set_title("distance between the end-effector and the closest point on the path",
                 fontsize=10)
    _title(fig, "Distance to the path", subtitle)
    return _save(fig, path, dpi)


def _fig_speeds(d, subtitle, path, dpi):
    t = d["t"]
    dec = _decimate_index(t.shape[0])
    vd = np.linalg.norm(d["v_hd"], axis=1)
    va = np.linalg.norm(np.gradient(d["h"], t, axis=0, edge_order=2 if t.size > 2 else 1),
                        axis=1)
    fig = _new_figure(9.0, 4.0)
    ax = fig.subplots(1, 1)
    ax.plot(t[dec], vd[dec], color="tab:red", ls="--", lw=1.5, label=r"desired $|v_{hd}|$")
    ax.plot(t[dec], va[dec], color="k", lw=1.1, label=r"actual $|\dot h|$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [m/s]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper right")
    _headroom(ax, 0.15)
    ax.set_title("desired and actual end-effector speed", fontsize=10)
    _title(fig, "End-effector velocities", subtitle)
    return _save(fig, path, dpi)


def _fig_obstacle(d, clearance, sensed, subtitle, path, dpi):
    t = d["t"]
    dec = _decimate_index(t.shape[0])
    fig = _new_figure(9.0, 7.0)
    axs = fig.subplots(3, 1, sharex=True)
    ax = axs[0]
    k = int(np.argmin(clearance))
    ax.plot(t[dec], clearance[dec], color="tab:blue", lw=1.4,
            label="clearance (from the poses and the model's geometry)")
    if sensed is not None and np.isfinite(sensed).any():
        ax.plot(t[dec], np.where(np.isfinite(sensed), sensed, np.nan)[dec], color="0.3",
                ls="--", lw=1.0, label="range sensor's reading d")
    ax.plot([t[k]], [clearance[k]], "o", color="tab:red", ms=5,
            label=f"minimum {clearance[k]:.3f} m at {t[k]:.1f} s")
    ax.axhline(0.0, color="0.2", lw=0.6)
    ax.set_ylabel("clearance [m]")
    title = "smallest distance, platform's collision geometry → obstacles"
    bottom, top = min(0.0, float(np.min(clearance))), float(np.max(clearance))
    if sensed is not None and np.isfinite(sensed).any():
        # Far from every obstacle the curve says little: keep the scale on the part the
        # sensor sees (its readings), the rest off scale.
        seen_top = max(1.0, 1.25 * float(np.max(sensed[np.isfinite(sensed)])))
        if seen_top < top:
            top = seen_top
            title += f" (above {top:.2g} m off scale)"
    ax.set_title(title, fontsize=10)
    ax.set_ylim(bottom, 1.05 * max(top, bottom + 1e-3))
    ax.grid(True, alpha=0.4)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    for j, (sym, unit) in enumerate([(r"u_{obs}", "m/s"), (r"\omega_{obs}", "rad/s")]):
        ax = axs[1 + j]
        ax.plot(t[dec], d["v_obs"][dec, j], color="tab:brown", lw=1.3, label=rf"${sym}$")
        ax.axhline(0.0, color="0.2", lw=0.6)
        ax.set_ylabel(rf"${sym}$ [{unit}]")
        ax.grid(True, alpha=0.4)
        ax.legend(loc="upper right", fontsize=9)
        _headroom(ax, 0.2)
    axs[1].set_title("obstacle-avoidance velocity terms", fontsize=10)
    axs[2].set_xlabel("time [s]")
    _title(fig, "Obstacle avoidance", subtitle)
    return _save(fig, path, dpi)


def _fig_safety(d, log, obstacles, platform_size, safety_distance, blocked, subtitle,
                path, dpi):
    """The safety layer (ours): a top view (obstacles, the platform's and the end
    effector's paths, the platform where it came closest or where it was stopped, the
    blocking point) and, against time, the clearance it saw with d_s, and the forward
    and turn commands before (v_c) and after (v_s) it."""
    from drake_mm.common.geometry2d import rectangle

    t, q = d["t"], d["q"]
    status = np.asarray(log["safety"], dtype=float)
    v_c, v_s = np.asarray(log["v_c"], dtype=float), np.asarray(log["v_s"], dtype=float)
    dec = _decimate_index(t.shape[0])
    fig = _new_figure(10.0, 9.5)
    grid = fig.add_gridspec(4, 1, height_ratios=[1.4, 1.0, 1.0, 1.0])
    top = fig.add_subplot(grid[0])
    for ob in obstacles:
        c = ob["center"]
        if ob["shape"] == "cylinder":
            top.add_patch(Circle(c[:2], ob["radius"], color="tab:orange", alpha=0.6))
        else:
            top.add_patch(Polygon(rectangle(c[:2], ob["size"][:2], ob.get("yaw", 0.0)),
                                  closed=True, color="tab:orange", alpha=0.6))
    top.plot(d["h_d"][:, 0], d["h_d"][:, 1], "r--", lw=1, label="desired $h_d$")
    top.plot(d["h"][:, 0], d["h"][:, 1], "k-", lw=1, label="actual $h$")
    top.plot(q[:, 0], q[:, 1], ":", color="tab:blue", lw=1.2, label="platform (x, y)")
    seen = np.where(np.isfinite(status[:, 1]), status[:, 1], np.inf)
    k = len(t) - 1 if blocked else int(np.argmin(seen))
    top.add_patch(Polygon(rectangle(q[k, :2], platform_size[:2], q[k, 2]), closed=True,
                          fill=False, color="tab:blue", lw=1.5,
                          label=("platform where stopped" if blocked else
                                 f"platform at the closest point seen ({t[k]:.1f} s)")))
    if blocked and blocked.get("point") is not None:
        top.plot(*blocked["point"], "x", color="tab:red", ms=9, mew=2,
                 label=f"blocking point, {1e3 * blocked['clearance_m']:.0f} mm away")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.grid(True, alpha=0.4)
    top.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7)
    top.set_title("top view", fontsize=10)
    axs = [fig.add_subplot(grid[1])]
    axs += [fig.add_subplot(grid[i], sharex=axs[0]) for i in (2, 3)]
    ax = axs[0]
    ax.plot(t[dec], np.where(np.isfinite(seen), seen, np.nan)[dec], color="tab:blue",
            lw=1.3, label="closest obstacle point seen")
    ax.axhline(safety_distance, color="tab:red", ls="--", lw=1,
               label=f"safety distance $d_s$ = {safety_distance:g} m")
    ax.set_ylabel("distance [m]")
    ax.set_ylim(0.0, max(0.5, 1.1 * safety_distance))
    ax.set_xlim(t[0], t[-1])
    ax.legend(loc="upper right", fontsize=7)
    corrected = np.diff(status[:, 2], prepend=status[0, 2]) > 0
    for j, (ax, sym, unit) in enumerate(zip(axs[1:], ("u", r"\omega"), ("m/s", "rad/s"))):
        ax.plot(t[dec], v_c[dec, j], color="0.5", lw=1.0, label=rf"${sym}_c$ (eq. 8)")
        ax.plot(t[dec], v_s[dec, j], color="tab:green", lw=1.2,
                label=rf"${sym}_s$ (safety layer)")
        ax.set_ylabel(rf"${sym}$ [{unit}]")
        ax.legend(loc="upper right", fontsize=7)
    for ax in axs:
        ax.grid(True, alpha=0.4)
        if corrected.any():
            ax.fill_between(t, 0, 1, where=corrected, transform=ax.get_xaxis_transform(),
                            color="tab:green", alpha=0.12, lw=0)
        if blocked:
            ax.axvline(blocked["t"], color="tab:red", lw=1)
    axs[0].set_title("shaded: samples the layer corrected"
                     + (f"; red: blocked at {blocked['t']:.2f} s" if blocked else ""),
                     fontsize=9)
    axs[2].set_xlabel("time [s]")
    _title(fig, "Safety layer: stopped, blocked" if blocked else "Safety layer", subtitle)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------
def obstacle_patch(obs, grow: float = 0.0, **style):
    """A matplotlib patch of an :class:`~drake_mm.schema.Obstacle` seen from above, grown
    by ``grow`` metres (a circle for a cylinder, a rectangle for a box)."""
    from drake_mm.common.geometry2d import rectangle

    if obs.shape == "cylinder":
        return Circle(obs.position, obs.radius + grow, **style)
    size = [obs.size[0] + 2 * grow, obs.size[1] + 2 * grow]
    return Polygon(rectangle(obs.position, size, obs.yaw), closed=True, **style)


def make_figures(
    log: Mapping,
    out_dir,
    name: str,
    *,
    platform_size=None,
    platform_height_offset: float = 0.0,
    obstacles=(),
    clearance=None,
    limits=None,
    problem: str = "trajectory_tracking",
    n_snapshots: int = 8,
    dpi: int = 110,
    chi_bounds=None,
    chi_true=None,
    safety_distance: float | None = None,
    blocked: dict | None = None,
) -> list[Path]:
    """Write the paper-style figures of one run as PNG files.

    Parameters
    ----------
    log : mapping of str -> array (e.g. the result of ``np.load("log.npz")``)
        N samples of ``t, q, v, h, h_d, h_tilde, v_c, v_ref, chi_hat,
        arm_points`` (always required); ``v_hd`` and ``rho`` (required for
        path following); ``v_obs`` (required when ``obstacles`` is given);
        ``w, slip, s`` are checked if present.
    out_dir : path-like, created if needed.
    name : file-name prefix; files are ``f"{name}_<what>.png"``.
    platform_size : (length, width, height) of the platform box [m];
        length is along the heading psi.  Default: the box of the shipped model's
        platform (``MobileManipulatorKinematics.platform_box``).
    platform_height_offset : z of the bottom of the platform box [m].
    obstacles : sequence of dicts
        ``{"shape": "cylinder", "center": [x, y, z_center], "radius": r, "height": h}``
        or ``{"shape": "box", "center": [...], "size": [lx, ly, lz], "yaw": yaw}``.
    clearance : None or (N,) the clearance of the run (the smallest distance from the
        platform's collision geometry to an obstacle at each sample,
        :func:`drake_mm.analysis.metrics.platform_clearance`, the ``min_clearance_m``
        of summary.json), drawn in the obstacle figure.  Default, with obstacles:
        computed from the drawn platform box and obstacles.  The log's range-sensor
        reading ``d``, if present, is drawn beside it.
    limits : None or (2 + na,) positive command limits per channel of ``v``;
        drawn as dashed +/- lines on the command plots.
    problem : "point_stabilization" | "trajectory_tracking" | "path_following".
    n_snapshots : number of robot poses in the stroboscopic view.
    dpi : PNG resolution.
    chi_bounds : None or (lower, upper), each of the log's chi_hat width, the box of
        the compensator's bound (``compensator.bound.box``; +-inf where a parameter is
        not bounded): a face is drawn, dashed, on a chi_hat panel when it lies within
        the panel's range (the estimate came near it).
    chi_true : None or the identified chi (the log's chi_hat width), drawn dotted on
        each chi_hat panel.
    safety_distance : m, d_s of the safety layer: with the log's ``safety`` and ``v_s``
        (the layer on) and obstacles, the safety figure (``safety``) is drawn too.
    blocked : summary.json's ``blocked`` (the layer stopped the robot), shown in it.

    Returns
    -------
    list of pathlib.Path, in the order: stroboscopic, errors,
    platform_commands, joint_commands, adaptive_parameters, [rho, speeds],
    [obstacle], [safety].

    Raises
    ------
    ValueError
        on an unknown problem, a missing or malformed log array (the message
        names the array), mismatched sample counts, bad limits or obstacles.
    """
    if problem not in PROBLEMS:
        raise ValueError(f"problem must be one of {PROBLEMS}, got {problem!r}")
    bounds = None
    if chi_bounds is not None:
        width = np.shape(log["chi_hat"])[-1] if "chi_hat" in log else None
        bounds = tuple(np.asarray(b, dtype=float).reshape(-1) for b in chi_bounds)
        if (len(bounds) != 2 or any(b.shape != (width,) for b in bounds)
                or np.isnan(np.concatenate(bounds)).any() or np.any(bounds[0] > bounds[1])):
            raise ValueError(f"chi_bounds must be (lower, upper) of {width} values each, "
                             f"lower <= upper, got {chi_bounds!r}")
    true_chi = None
    if chi_true is not None:
        true_chi = np.asarray(chi_true, dtype=float).reshape(-1)
        width = np.shape(log["chi_hat"])[-1] if "chi_hat" in log else None
        if true_chi.shape != (width,) or not np.isfinite(true_chi).all():
            raise ValueError(f"chi_true must be {width} finite values, got {chi_true!r}")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\"):
        raise ValueError(f"name must be a non-empty file-name prefix, got {name!r}")
    n_snapshots = int(n_snapshots)
    if n_snapshots < 1:
        raise ValueError("n_snapshots must be >= 1")
    if platform_size is None:
        platform_size = _default_platform_box()[:3]
    psize = np.asarray(platform_size, dtype=float).reshape(-1)
    if psize.shape != (3,) or np.any(psize <= 0):
        raise ValueError(f"platform_size must be 3 positive numbers, got {platform_size!r}")
    obstacles = _check_obstacles(list(obstacles or ()))
    d = _validate(log, problem, obstacles, limits)
    z0 = float(platform_height_offset)
    sensed = None
    if obstacles:
        n = d["t"].shape[0]
        clearance = _check_clearance(
            _drawn_clearance(d["q"], obstacles, tuple(psize), z0) if clearance is None
            else clearance, n)
        if "d" in (log.files if hasattr(log, "files") else log):
            sensed = np.asarray(log["d"], dtype=float).reshape(-1)
            if sensed.shape != (n,) or np.any(np.isnan(sensed)):
                raise ValueError(f"log array 'd' must have shape ({n},) and no NaN, got "
                                 f"shape {sensed.shape}")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def p(what: str) -> Path:
        return out / f"{name}_{what}.png"

    subtitle = problem_title(problem, obstacles)
    paths = [
        _fig_stroboscopic(d, obstacles, tuple(psize), z0, n_snapshots, problem, subtitle,
                          p("stroboscopic"), dpi),
        _fig_errors(d, subtitle, p("errors"), dpi),
        _fig_platform(d, subtitle, p("platform_commands"), dpi),
        _fig_joints(d, subtitle, p("joint_commands"), dpi),
        _fig_chi(d, subtitle, p("adaptive_parameters"), dpi, bounds, true_chi),
    ]
    if problem == "path_following":
        paths.append(_fig_rho(d, subtitle, p("rho"), dpi))
        paths.append(_fig_speeds(d, subtitle, p("speeds"), dpi))
    if obstacles:
        paths.append(_fig_obstacle(d, clearance, sensed, subtitle, p("obstacle"), dpi))
    keys = log.files if hasattr(log, "files") else log
    if obstacles and safety_distance is not None and "safety" in keys and "v_s" in keys:
        paths.append(_fig_safety(d, log, obstacles, tuple(psize), float(safety_distance),
                                 blocked, subtitle, p("safety"), dpi))
    return paths
