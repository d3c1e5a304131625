"""The error budget's kinematic rows against the closed-form solution of the ideal loop.

With perfect velocity tracking and no limit scaling, eq. (8) gives h_dot = J v_c =
v_hd + L_K tanh(K h_tilde / L_K) (J (I - J+ J) = 0), so each component of h_tilde
obeys x' = -L tanh(K x / L), whose solution, worked out by hand, is
sinh(K x(t) / L) = sinh(K x(0) / L) exp(-K t).
"""

import numpy as np
import pytest

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.curves import make_trajectory
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.validation import kinematics_for
from drake_mm.studies.error_budget import budget_table, ideal_row, BudgetRow, ROWS


@pytest.fixture(scope="module")
def scenario():
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.duration = 10.0
    return sc


def closed_form_error(sc, t):
    kin = kinematics_for(sc.robot.model_url)
    x0 = make_trajectory(sc.reference).value(0.0) - kin.h(np.asarray(sc.initial_q, float))
    K, L = np.asarray(sc.controller.K), np.asarray(sc.controller.L_K)
    x = L / K * np.arcsinh(np.sinh(K * x0 / L)[None, :] * np.exp(-np.outer(t, K)))
    return np.linalg.norm(x, axis=1)


def test_ideal_row_is_the_closed_form(scenario):
    row = ideal_row(scenario, sampled=False)
    np.testing.assert_allclose(row.error, closed_form_error(scenario, row.t), rtol=1e-6)
    assert row.error[0] == pytest.approx(0.12343519, abs=1e-6)   # the paper start: 123 mm


def test_sampled_row_tends_to_the_ideal_one_as_the_period_shrinks(scenario):
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.duration, sc.controller.period = 10.0, 0.001
    fine = ideal_row(sc, sampled=True)
    exact = closed_form_error(sc, fine.t)
    sc.controller.period = 0.01
    coarse = ideal_row(sc, sampled=True)
    d_fine = np.max(np.abs(fine.error - exact))
    d_coarse = np.max(np.abs(coarse.error - closed_form_error(sc, coarse.t)))
    assert d_fine < 2e-4 and d_fine < 0.3 * d_coarse   # sampling error ~ period


def test_table_has_a_row_per_budget_entry():
    t = np.linspace(0.0, 2.0, 5)
    rows = [BudgetRow(name, t, np.full(5, 0.001 * (i + 1))) for i, name in enumerate(ROWS)]
    table = budget_table({"trajectory_tracking": rows})
    lines = table.splitlines()
    assert len(lines) == 2 + len(ROWS)
    assert "| (c) + plant and velocity loops, no compensation | 3 | 3 |" in table


def _drawn_budget():
    """The budget figure of made-up rows where (a) and (b) are the same curve and (d)
    rises to the top right corner, where a legend inside the axes would sit."""
    from drake_mm.studies.error_budget import budget_plot

    t = np.linspace(0.0, 60.0, 601)
    curves = {"ideal": 120 * np.exp(-t / 8), "sampled": 120 * np.exp(-t / 8),
              "none": 20 + 0 * t, "fixed": 5 + 100 * t / 60, "adaptive": 2 + 0 * t}
    rows = [BudgetRow(k, t, 1e-3 * curves[k]) for k in ROWS]
    fig = budget_plot({"trajectory_tracking": rows, "path_following": rows})
    fig.canvas.draw()
    return fig


def test_the_budget_figure_keeps_every_curve_apart_and_its_legend_off_them():
    from matplotlib.path import Path as MplPath

    fig = _drawn_budget()
    for ax in fig.axes:
        lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("(")]
        assert [ln.get_label()[:3] for ln in lines] == ["(a)", "(b)", "(c)", "(d)", "(e)"]
        # Each curve drawn differently (colour, dash pattern or width): (a) and (b),
        # equal here, stay apart: (b) dashed and narrower over a wide (a).
        looks = {(ln.get_color(), str(ln.get_linestyle()), ln.get_linewidth()) for ln in lines}
        assert len(looks) == 5
        a, b = lines[0], lines[1]
        assert a.get_linewidth() >= 2 * b.get_linewidth() and b.get_linestyle() == "--"
        # The legend outside the axes: it touches neither the axes nor any curve.
        legend = ax.get_legend().get_window_extent()
        assert not legend.overlaps(ax.get_window_extent())
        for ln in lines:
            xy = ln.get_transform().transform(ln.get_xydata())
            assert not MplPath(xy).intersects_bbox(legend, filled=False), ln.get_label()
        # Inside the figure, clear of the other panel's legend.
        assert fig.bbox.x0 <= legend.x0 and legend.x1 <= fig.bbox.x1
        assert fig.bbox.y0 <= legend.y0
    one, two = (ax.get_legend().get_window_extent() for ax in fig.axes)
    assert not one.overlaps(two)
    assert all("[mm]" in ax.get_ylabel() and ax.get_xlabel() == "time [s]" for ax in fig.axes)
