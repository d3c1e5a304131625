"""The stroboscopic view of a run (the paper's Figs. 9, 14, 19, 25).

Snapshots of the robot (the platform as its box, the arm as its chain of points)
along the run in a 3-D panel and a top view, with the desired and actual end-effector
paths and the obstacles; the top view labels each snapshot with its time where the label
touches nothing drawn.

The ``*_figure`` functions take the checked log ``d`` and the ``subtitle`` and return
the figure unwritten (:mod:`drake_mm.analysis.figures`).
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np
from matplotlib.patches import Circle, Polygon
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers "3d")
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from drake_mm.analysis.figures.canvas import decimate_index, figure_title, new_figure

__all__ = ["MIN_FLOOR_RATIO", "MIN_HEIGHT_RATIO", "BOX_ZOOM", "stroboscopic_figure"]


#: The stroboscopic 3-D panel's box (see :func:`stroboscopic_figure`): the narrower floor side at
#: least this fraction of the longer (empty floor added), the height at least this
#: fraction of the longer floor side (z stretched, the factor in the panel's title).
MIN_FLOOR_RATIO = 0.4
MIN_HEIGHT_RATIO = 0.22
#: Zoom of the 3-D box in its panel (matplotlib's default 1 leaves a wide margin), in
#: the long layout (3-D view above the top view) and the compact one (side by side).
BOX_ZOOM = {"long": 1.45, "compact": 1.05}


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


def stroboscopic_figure(d, obstacles, platform_size, z0, n_snap, problem, subtitle):
    """The stroboscopic movement of the mobile manipulator (module docstring).

    Parameters
    ----------
    obstacles, platform_size, z0
        The checked obstacles, the platform's box (length, width, height, m) and the z
        of its bottom (m), as for
        :func:`~drake_mm.analysis.figures.obstacles.drawn_clearance`.
    n_snap : int
        Number of snapshots.
    problem : str
        The motion problem (``"point_stabilization"`` marks the target).
    """
    q, h, h_d, arm = d["q"], d["h"], d["h_d"], d["arm_points"]
    t = d["t"]
    n = t.shape[0]
    idx = np.unique(np.linspace(0, n - 1, max(1, n_snap)).round().astype(int))
    dec = decimate_index(n)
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
        fig = new_figure(12.0, 9.0)
        gs = fig.add_gridspec(2, 1, height_ratios=[1.45, 1.0])
        ax = fig.add_subplot(gs[0, 0], projection="3d")
        ax2 = fig.add_subplot(gs[1, 0])
    else:                  # compact run: side by side
        fig = new_figure(14.0, 6.4)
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
    figure_title(fig, "Stroboscopic movement of the mobile manipulator", subtitle)
    _place_time_labels(fig, ax2, legend, q[idx, :2], [f"{t[i]:.0f} s" for i in idx],
                       colors)
    return fig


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
