"""The error budget's kinematic rows against the closed-form solution of the ideal loop.

With perfect velocity tracking and no limit scaling, eq. (8) gives h_dot = J v_c =
v_hd + L_K tanh(K h_tilde / L_K) (J (I - J+ J) = 0), so each component of h_tilde
obeys x' = -L tanh(K x / L), whose solution, worked out by hand, is
sinh(K x(t) / L) = sinh(K x(0) / L) exp(-K t).
"""

import numpy as np
import pytest

from drake_mm.experiments import experiment_path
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
