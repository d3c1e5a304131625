"""PNG figures of one run's log, in the style of the paper's Figs. 9-28.

Andaluz et al. (2012), section 5, show for every experiment: a stroboscopic
view of the robot (Figs. 9, 14, 19, 25), the end-effector errors
``h_tilde(t)`` (Figs. 10, 15, 26), the platform velocity commands (Figs. 11,
16, 22, 28), the joint velocity commands (Figs. 12, 17, 23, 27) and the
adaptive parameters (Figs. 13, 18, 24); path following adds ``rho(t)``
(Fig. 20) and the desired vs. actual end-effector speed (Fig. 21).

:func:`~drake_mm.analysis.figures.make.make_figures` writes these figures from a log
dict (the arrays of ``np.load("log.npz")``).  It uses matplotlib's object-oriented API
with the Agg canvas only (no pyplot, no global backend switch, no screen needed), so
it is safe to call from tests, scripts and worker processes.

Modules: :mod:`~drake_mm.analysis.figures.make` (the log checked, every figure
written), :mod:`~drake_mm.analysis.figures.canvas` (a figure's canvas, title and
file), :mod:`~drake_mm.analysis.figures.stroboscopic` (the stroboscopic view),
:mod:`~drake_mm.analysis.figures.time_plots` (the signals against time) and
:mod:`~drake_mm.analysis.figures.obstacles` (the obstacle and safety-layer figures).

Each ``*_figure`` function takes ``d``, the log's arrays as
:func:`~drake_mm.analysis.figures.make.make_figures` checked them (floats; under
``"_limits"`` the command limits, when given), and ``subtitle``, the figure's subtitle
(:func:`~drake_mm.analysis.figures.canvas.problem_title`), and returns the
``matplotlib.figure.Figure``, not yet written
(:func:`~drake_mm.analysis.figures.canvas.save` writes it).
"""

from drake_mm.analysis.figures.canvas import MAX_LINE_POINTS, problem_title
from drake_mm.analysis.figures.make import make_figures
from drake_mm.analysis.figures.obstacles import obstacle_patch
from drake_mm.schema import PROBLEMS

__all__ = ["make_figures", "obstacle_patch", "problem_title", "PROBLEMS", "MAX_LINE_POINTS"]
