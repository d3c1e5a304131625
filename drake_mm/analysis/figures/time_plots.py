"""The run's signals against time (the paper's Figs. 10-13, 15-18, 20-24, 26-28).

The end-effector errors, the platform's and the joints' velocity commands, the
adaptive parameters, and for path following the distance to the path and the
end-effector speeds.

The ``*_figure`` functions take the checked log ``d`` and the ``subtitle`` and return
the figure unwritten (:mod:`drake_mm.analysis.figures`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from drake_mm.analysis.figures.canvas import decimate_index, figure_title, headroom, new_figure
from drake_mm.analysis.log_schema import CHI_UNITS

__all__ = ["LOG_SCALE_RATIO", "errors_figure", "platform_figure", "joints_figure", "chi_figure",
           "rho_figure", "speeds_figure"]

_XYZ_COLORS = ("tab:red", "tab:green", "tab:blue")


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


def errors_figure(d, subtitle):
    """The end-effector errors ``h_tilde`` (Figs. 10, 15, 26): components, and the
    norm (on a log axis when it spans decades, :data:`LOG_SCALE_RATIO`)."""
    t, e = d["t"], d["h_tilde"] * 1000.0
    dec = decimate_index(t.shape[0])
    fig = new_figure(9.0, 6.4)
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
    figure_title(fig, "End-effector control errors", subtitle)
    return fig


def platform_figure(d, subtitle):
    """The platform's velocity commands (Figs. 11, 16, 22, 28): ``v_c``, ``v_ref`` and the
    measured ``v``, with the limits."""
    t = d["t"]
    dec = decimate_index(t.shape[0])
    lim = d.get("_limits")
    fig = new_figure(9.0, 6.4)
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
        headroom(ax)
    axs[0].set_title("linear velocity")
    axs[1].set_title("angular velocity")
    axs[1].set_xlabel("time [s]")
    figure_title(fig, "Velocity commands to the mobile platform", subtitle)
    return fig


def joints_figure(d, subtitle):
    """The joints' velocity commands (Figs. 12, 17, 23, 27): ``v_c`` and ``v_ref``, with the
    limits."""
    t = d["t"]
    dec = decimate_index(t.shape[0])
    lim = d.get("_limits")
    na = d["q"].shape[1] - 3
    fig = new_figure(9.0, max(3.0, 2.1 * max(na, 1) + 0.8))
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
            headroom(ax)
        axs[-1].set_xlabel("time [s]")
    figure_title(fig, "Joint velocity commands for the robotic arm", subtitle)
    return fig


def chi_figure(d, subtitle, chi_bounds=None, chi_true=None):
    """The adaptive parameters ``chi_hat`` (Figs. 13, 18, 24), a panel each.

    Parameters
    ----------
    chi_bounds : None or (lower, upper)
        The bound's box: a face is drawn where it lies within a panel's range.
    chi_true : None or (p,)
        The identified chi, drawn dotted.
    """
    t, chi = d["t"], d["chi_hat"]
    dec = decimate_index(t.shape[0])
    p = chi.shape[1]
    ncols = min(3, p)
    nrows = math.ceil(p / ncols)
    fig = new_figure(4.0 * ncols, 2.6 * nrows + 0.6)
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
    figure_title(fig, "Adaptive parameters evolution", subtitle)
    return fig


def rho_figure(d, subtitle):
    """The distance ``rho`` to the path against time (Fig. 20)."""
    t, rho = d["t"], d["rho"] * 1000.0
    dec = decimate_index(t.shape[0])
    fig = new_figure(9.0, 4.0)
    ax = fig.subplots(1, 1)
    ax.plot(t[dec], rho[dec], color="tab:blue", lw=1.3, label=r"$\rho(t)$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$\rho$ [mm]")
    ax.set_ylim(bottom=min(0.0, rho.min()))
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper right")
    ax.set_title("distance between the end-effector and the closest point on the path",
                 fontsize=10)
    figure_title(fig, "Distance to the path", subtitle)
    return fig


def speeds_figure(d, subtitle):
    """The desired and actual end-effector speeds (Fig. 21)."""
    t = d["t"]
    dec = decimate_index(t.shape[0])
    vd = np.linalg.norm(d["v_hd"], axis=1)
    va = np.linalg.norm(np.gradient(d["h"], t, axis=0, edge_order=2 if t.size > 2 else 1),
                        axis=1)
    fig = new_figure(9.0, 4.0)
    ax = fig.subplots(1, 1)
    ax.plot(t[dec], vd[dec], color="tab:red", ls="--", lw=1.5, label=r"desired $|v_{hd}|$")
    ax.plot(t[dec], va[dec], color="k", lw=1.1, label=r"actual $|\dot h|$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [m/s]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper right")
    headroom(ax, 0.15)
    ax.set_title("desired and actual end-effector speed", fontsize=10)
    figure_title(fig, "End-effector velocities", subtitle)
    return fig
