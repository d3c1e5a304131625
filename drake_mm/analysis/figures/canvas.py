"""The figures' canvas: a figure on the Agg canvas, its title, its PNG file.

Every figure of :func:`~drake_mm.analysis.figures.make.make_figures` is made by
:func:`new_figure` (matplotlib's object-oriented API with the Agg canvas only: no
pyplot, no global backend switch, no screen needed), titled by :func:`figure_title`
with the run's :func:`problem_title`, and written by :func:`save`.  The line plots share
:func:`decimate_index` (at most :data:`MAX_LINE_POINTS` points a line) and
:func:`headroom` (room for a legend above the curves).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from drake_mm.common.atomic import atomic_write

__all__ = ["MAX_LINE_POINTS", "new_figure", "save", "decimate_index", "headroom",
           "problem_title", "figure_title"]

#: line plots are decimated (uniform stride) above this many samples
MAX_LINE_POINTS = 4000


def new_figure(w: float, h: float) -> Figure:
    """A figure of ``w`` x ``h`` inches with the constrained layout, on an Agg canvas.

    Parameters
    ----------
    w, h : float
        Width and height, inches.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path, dpi: int) -> Path:
    """Write ``fig`` as the PNG file ``path``, then clear it.

    Every figure of :func:`~drake_mm.analysis.figures.make.make_figures` is written
    here.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : pathlib.Path
    dpi : int
        Resolution.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    # Atomic (never a half-written PNG, no temporary file left on a full disk); an
    # OSError is an OutputError naming the file.
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    fig.clear()
    return path


def decimate_index(n: int) -> slice:
    """The uniform stride that keeps at most about :data:`MAX_LINE_POINTS` of ``n``
    samples (a slice of the sample axis)."""
    step = max(1, math.ceil(n / MAX_LINE_POINTS))
    return slice(None, None, step)


def headroom(ax, frac: float = 0.28) -> None:
    """Extend the y-range upward so a top legend does not hide the curves."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + frac * (hi - lo))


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


def figure_title(fig: Figure, what: str, subtitle: str) -> None:
    """Title ``fig`` "``what`` — ``subtitle``"."""
    fig.suptitle(f"{what} — {subtitle}", fontsize=12)
