"""The error budget of trajectory tracking and path following: where ‖h̃‖ comes from.

The same scenario is run five ways, each adding one thing to the previous one:

(a) ``ideal``: eq. (8) in continuous time on the kinematic model, perfect velocity
    tracking (``q_dot = T(q) v_c``), integrated by SciPy's ``solve_ivp`` (DOP853);
    path following carries ``s`` as a state, ``s_dot`` from the closest-point
    condition ``(P - h) . P' = 0``;
(b) ``sampled``: the same with the controller sampled every ``controller.period`` and
    its command held (the kinematic model integrated exactly over each period);
(c) ``plant, no compensation``: the Drake station (plant, low-level velocity loops),
    ``compensator.mode = none`` (v_ref = v_c);
(d) ``fixed compensation``: ``mode = fixed`` (eq. 27 with chi_hat held at its wrong
    initial value);
(e) ``adaptive compensation``: ``mode = adaptive`` (eqs. 27-30), the scenario as given.

Rows (a) and (b) call the loop's own :class:`KinematicController.compute` and
reference functions; rows (c)-(e) are ordinary runs
(:func:`drake_mm.pipeline.simulation.simulate`).  The error is RMS ‖h̃‖ over the second
half for trajectory tracking and RMS ρ over the second half for path following.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path as FilePath

import numpy as np
from scipy.integrate import solve_ivp

from drake_mm.analysis.metrics import rms, second_half
from drake_mm.common.atomic import write_json
from drake_mm.control.laws.paths import (
    closest_point_global,
    closest_point_local,
    path_following_reference,
)
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.pipeline.curves import make_path, make_trajectory
from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate
from drake_mm.pipeline.validation import kinematics_for

#: The rows of the budget, in order.
ROWS = ("ideal", "sampled", "none", "fixed", "adaptive")
ROW_LABELS = {
    "ideal": "(a) ideal velocity tracking, continuous eq. (8)",
    "sampled": "(b) + sampled controller",
    "none": "(c) + plant and velocity loops, no compensation",
    "fixed": "(d) + fixed compensation (30 % wrong chi_hat)",
    "adaptive": "(e) + adaptive compensation",
}


@dataclasses.dataclass
class BudgetRow:
    """One row: the times and the error signal (‖h̃‖, or ρ for path following)."""

    name: str
    t: np.ndarray
    error: np.ndarray

    def rms_second_half(self) -> float:
        return rms(self.error[second_half(self.t)])

    def final(self) -> float:
        return float(self.error[-1])


def _path_s_dot(path, s, h, h_dot):
    """ds/dt keeping (P(s) - h) . P'(s) = 0: (P' . h_dot) / (|P'|^2 - (h - P) . P'');
    0 at an end of the path while the closest point stays there."""
    p, d1, d2 = path._eval(min(max(s, path.s_min), path.s_max))
    den = float(d1 @ d1 + (p - h) @ d2)
    s_dot = float(d1 @ h_dot) / den
    g = float((p - h) @ d1)  # f'(s)/2: > 0 at s_min means the closest point is the start
    if s <= path.s_min and (g > 0.0 or s_dot < 0.0):
        return 0.0
    if s >= path.s_max and (g < 0.0 or s_dot > 0.0):
        return 0.0
    return s_dot


def ideal_row(scenario, sampled: bool, step: float = 0.01) -> BudgetRow:
    """Rows (a) (``sampled`` False) and (b): the kinematic closed loop alone."""
    kin = kinematics_for(scenario.robot.model_url)
    ctrl = KinematicController(kin, scenario.controller)
    q0 = np.asarray(scenario.initial_q, dtype=float)
    T_end = float(scenario.duration)
    ref = scenario.reference
    no_obs = np.zeros(2)
    path = make_path(ref) if ref.problem == "path_following" else None
    traj = None if path else make_trajectory(ref)

    def references(t, q, s):
        h = kin.h(q)
        if path is None:
            return traj.value(t), traj.derivative(t), h
        h_d, v_hd, _ = path_following_reference(path, s, h, ref.v_P, ref.k1)
        return h_d, v_hd, h

    times = np.arange(0.0, T_end + 1e-9, step)
    if not sampled:
        n = len(q0)

        def f(t, x):
            q, s = x[:n], x[n]
            h_d, v_hd, h = references(t, q, s)
            v_c = ctrl.compute(q, h_d, v_hd, no_obs)[0]
            q_dot = kin.T(q) @ v_c
            s_dot = 0.0 if path is None else _path_s_dot(path, s, h, kin.J(q) @ v_c)
            return np.concatenate([q_dot, [s_dot]])

        s0 = closest_point_global(path, kin.h(q0)) if path else 0.0
        sol = solve_ivp(f, (0.0, T_end), np.concatenate([q0, [s0]]), method="DOP853",
                        rtol=1e-9, atol=1e-11, t_eval=times)
        err = [np.linalg.norm(references(t, x[:n], x[n])[0] - kin.h(x[:n]))
               for t, x in zip(sol.t, sol.y.T)]
        return BudgetRow("ideal", sol.t, np.asarray(err))
    period = float(scenario.controller.period)
    q = q0.copy()
    s = closest_point_global(path, kin.h(q0)) if path else 0.0
    ts, err = [], []
    k = 0
    while k * period <= T_end + 1e-9:
        t = k * period
        h = kin.h(q)
        if path is not None and k:
            s = closest_point_local(path, h, s, 1.0, 2.0)
        h_d, v_hd, _ = references(t, q, s)
        v_c = ctrl.compute(q, h_d, v_hd, no_obs)[0]
        ts.append(t)
        err.append(np.linalg.norm(h_d - h))
        q = _advance(q, v_c, period)
        k += 1
    return BudgetRow("sampled", np.asarray(ts), np.asarray(err))


def _advance(q, v_c, dt):
    """The kinematic model q_dot = T(q) v_c over dt with v_c held (exact: an arc)."""
    u, w = v_c[0], v_c[1]
    x, y, psi = q[:3]
    if abs(w) > 1e-12:
        x += u / w * (np.sin(psi + w * dt) - np.sin(psi))
        y -= u / w * (np.cos(psi + w * dt) - np.cos(psi))
    else:
        x += u * dt * np.cos(psi)
        y += u * dt * np.sin(psi)
    return np.concatenate([[x, y, psi + w * dt], q[3:] + v_c[2:] * dt])


def plant_row(scenario, mode: str, log_period: float = 0.01) -> BudgetRow:
    """Rows (c)-(e): the station with ``compensator.mode = mode``."""
    sc = copy.deepcopy(scenario)
    sc.compensator.mode = mode
    sc.log_period = log_period
    run = prepare_run(sc)
    context, _, error = simulate(run, progress=False)
    if error:
        raise RuntimeError(f"error budget, row {mode}: {error}")
    log = collect_log(run, context)
    e = log["rho"] if "rho" in log else np.linalg.norm(log["h_tilde"], axis=1)
    return BudgetRow(mode, np.asarray(log["t"]), np.asarray(e))


def error_budget(scenario) -> list[BudgetRow]:
    """The five rows of :data:`ROWS` for ``scenario`` (trajectory tracking or path)."""
    if scenario.reference.problem not in ("trajectory_tracking", "path_following"):
        raise ValueError(f"reference.problem = {scenario.reference.problem!r}: the error "
                         "budget is for trajectory_tracking or path_following")
    return [ideal_row(scenario, False), ideal_row(scenario, True),
            *(plant_row(scenario, m) for m in ("none", "fixed", "adaptive"))]


def budget_table(budgets: dict) -> str:
    """Markdown table: one row per budget row, a column pair per scenario (mm)."""
    names = list(budgets)
    head = "| row | " + " | ".join(f"{n}: RMS 2nd half (mm) | {n}: final (mm)"
                                   for n in names) + " |"
    lines = [head, "|" + "---|" * (1 + 2 * len(names))]
    for i, key in enumerate(ROWS):
        cells = []
        for n in names:
            r = budgets[n][i]
            cells += [f"{1e3 * r.rms_second_half():.3g}", f"{1e3 * r.final():.3g}"]
        lines.append(f"| {ROW_LABELS[key]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: How each row is drawn (colour-blind-safe Okabe-Ito colours): (a) wide and pale,
#: (b) dashed over it, so the two stay apart where the sampling changes nothing.
ROW_STYLES = {
    "ideal": dict(color="#000000", ls="-", lw=3.2, alpha=0.3),
    "sampled": dict(color="#0072B2", ls=(0, (5, 2)), lw=1.4),
    "none": dict(color="#E69F00", ls="-", lw=1.2),
    "fixed": dict(color="#D55E00", ls="-.", lw=1.2),
    "adaptive": dict(color="#009E73", ls="-", lw=1.6),
}


def budget_plot(budgets: dict):
    """The budget figure: per scenario, ‖h̃‖(t) (ρ(t) for path following) of every row
    on a log axis, its legend below the axes (clear of the curves).

    Parameters
    ----------
    budgets : ``{scenario name: [BudgetRow, ...]}`` in :data:`ROWS` order.

    Returns
    -------
    matplotlib.figure.Figure (Agg canvas, drawn by ``savefig``).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5 * len(budgets), 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(budgets), squeeze=False)[0]
    for ax, (name, rows) in zip(axes, budgets.items()):
        for r in rows:
            ax.semilogy(r.t, np.maximum(r.error, 1e-7) * 1e3, **ROW_STYLES[r.name],
                        label=f"{ROW_LABELS[r.name]} ({1e3 * r.rms_second_half():.2g} mm)")
        ax.axvline(0.5 * rows[0].t[-1], color="0.6", ls=":", lw=0.8)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("ρ [mm]" if name == "path_following" else "‖h̃‖ [mm]")
        ax.set_title(f"{name}: error budget\n(RMS over the second half in brackets)",
                     fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.14),
                  ncols=1, frameon=False)
    return fig


def budget_figure(budgets: dict, path) -> None:
    """Write :func:`budget_plot` of ``budgets`` to ``path`` (PNG)."""
    budget_plot(budgets).savefig(path, dpi=110)


def run_error_budget(scenarios: dict, out_dir) -> dict:
    """Budgets of ``{name: Scenario}``; writes budget.md, budget.json, error_budget.png."""
    out = FilePath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    budgets = {name: error_budget(sc) for name, sc in scenarios.items()}
    table = budget_table(budgets)
    (out / "budget.md").write_text(table + "\n")
    data = {name: {r.name: {"rms_second_half_m": r.rms_second_half(), "final_m": r.final()}
                   for r in rows} for name, rows in budgets.items()}
    write_json(out / "budget.json", data)  # standard JSON (no NaN / Infinity)
    budget_figure(budgets, out / "error_budget.png")
    return data


def main(out_dir="out/error_budget", duration=None) -> int:
    """``drake-mm error-budget``: the budget of the packaged trajectory-tracking and
    path-following scenarios; prints the table."""
    from drake_mm.scenarios import experiment_path
    from drake_mm.pipeline.scenario import load_scenario

    scenarios = {}
    for name in ("trajectory_tracking", "path_following"):
        sc = load_scenario(experiment_path(name))
        if duration is not None:
            sc.duration = float(duration)
        scenarios[name] = sc
    run_error_budget(scenarios, out_dir)
    print((FilePath(out_dir) / "budget.md").read_text(), end="")
    return 0
