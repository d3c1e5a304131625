"""The figures of the obstacles: the clearance and avoidance terms, the safety layer.

The obstacle figure (the clearance from the platform's collision geometry to the
obstacles, the range sensor's reading, the avoidance velocities of eqs. 10-11), the
safety layer's figure (ours), and :func:`obstacle_patch`, an obstacle seen from above.

The ``*_figure`` functions take the checked log ``d`` and the ``subtitle`` and return
the figure unwritten (:mod:`drake_mm.analysis.figures`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Circle, Polygon

from drake_mm.analysis.figures.canvas import decimate_index, figure_title, headroom, new_figure

__all__ = ["drawn_clearance", "obstacle_figure", "safety_figure", "obstacle_patch"]


def drawn_clearance(q: np.ndarray, obstacles: list[dict], platform_size, z0: float
                    ) -> np.ndarray:
    """The clearance (:func:`drake_mm.analysis.metrics.platform_clearance`) of a log,
    with the platform as the drawn box and the obstacles as drawn (no model at hand).

    Parameters
    ----------
    q : (N, 3 + na) the log's configurations.
    obstacles : list of dict
        The obstacles as checked (``shape``, ``center`` and ``radius``, ``height`` or
        ``size``, ``yaw``).
    platform_size : (3,) length, width, height of the platform's box, m.
    z0 : float
        m, z of the bottom of the platform's box.

    Returns
    -------
    ndarray, shape (N,)
        m, the smallest distance from the box to an obstacle at each sample.
    """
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


def obstacle_figure(d, clearance, sensed, subtitle):
    """Obstacle avoidance: the clearance, with the sensor's reading, and the avoidance
    velocity terms ``u_obs``, ``omega_obs`` (eqs. 10-11) against time.

    Parameters
    ----------
    clearance : (N,) m, the clearance of the run (e.g. :func:`drawn_clearance`).
    sensed : None or (N,) m, the range sensor's reading ``d`` (inf: nothing seen).
    """
    t = d["t"]
    dec = decimate_index(t.shape[0])
    fig = new_figure(9.0, 7.0)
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
        headroom(ax, 0.2)
    axs[1].set_title("obstacle-avoidance velocity terms", fontsize=10)
    axs[2].set_xlabel("time [s]")
    figure_title(fig, "Obstacle avoidance", subtitle)
    return fig


def safety_figure(d, log, obstacles, platform_size, safety_distance, blocked, subtitle):
    """The safety layer (ours): a top view (obstacles, the platform's and the end
    effector's paths, the platform where it came closest or where it was stopped, the
    blocking point) and, against time, the clearance it saw with d_s, and the forward
    and turn commands before (v_c) and after (v_s) it.

    Parameters
    ----------
    log : mapping
        The log itself, for its ``safety``, ``v_c`` and ``v_s`` arrays.
    obstacles : list of dict
        The obstacles as checked (``shape``, ``center`` and ``radius``, ``height`` or
        ``size``, ``yaw``).
    platform_size : (3,) length, width, height of the platform's box, m.
    safety_distance : float
        m, the layer's ``d_s``.
    blocked : None or dict
        summary.json's ``blocked`` (``t``, ``point``, ``clearance_m``).
    """
    from drake_mm.common.geometry2d import rectangle

    t, q = d["t"], d["q"]
    status = np.asarray(log["safety"], dtype=float)
    v_c, v_s = np.asarray(log["v_c"], dtype=float), np.asarray(log["v_s"], dtype=float)
    dec = decimate_index(t.shape[0])
    fig = new_figure(10.0, 9.5)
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
    figure_title(fig, "Safety layer: stopped, blocked" if blocked else "Safety layer", subtitle)
    return fig


def obstacle_patch(obs, grow: float = 0.0, **style):
    """A matplotlib patch of an :class:`~drake_mm.schema.Obstacle` seen from above, grown
    by ``grow`` metres (a circle for a cylinder, a rectangle for a box).

    Parameters
    ----------
    obs : :class:`~drake_mm.schema.Obstacle`
    grow : float
        m, added to the radius, or to each side of the box.
    **style
        matplotlib patch keywords.

    Returns
    -------
    matplotlib.patches.Circle or matplotlib.patches.Polygon
    """
    from drake_mm.common.geometry2d import rectangle

    if obs.shape == "cylinder":
        return Circle(obs.position, obs.radius + grow, **style)
    size = [obs.size[0] + 2 * grow, obs.size[1] + 2 * grow]
    return Polygon(rectangle(obs.position, size, obs.yaw), closed=True, **style)
