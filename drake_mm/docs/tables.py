"""The numbers of each table the docs quote, read from the outputs of the commands
that make them, and the tables (Markdown) written from those numbers: the paper's runs,
the fault table, the error budget, the closed loop's cost, the identified chi and the
exit statuses.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from drake_mm.docs.stamps import DocsError

# --- formatting ------------------------------------------------------------------


def sig(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits, trailing zeros kept (``1.60``, ``0.0910``,
    ``154``)."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    text = f"{x:#.{digits}g}"
    return text[:-1] if text.endswith(".") else text


def _mm(x) -> str:
    return "–" if x is None else f"{sig(1e3 * x)} mm"


# --- the paper's experiments ----------------------------------------------------

#: Names of the paper's four runs, in the table's order.
PAPER_RUNS = ("point_stabilization", "trajectory_tracking", "path_following",
              "obstacle_avoidance")
#: The metrics of summary.json the table reads.
PAPER_METRICS = ("final_error_m", "rms_error_second_half_m", "rms_rho_second_half_m",
                 "command_peak_ratio", "scaling_count",
                 "chi_hat_range_last_10pct", "chi_hat_sign_changes", "chi_hat_final",
                 "slip_max_m_s",
                 "theta_final",
                 "theta_d", "theta1_fraction_of_way", "mean_speed_m_s", "mean_v_hd_m_s",
                 "min_clearance_m", "v_ref_over_firmware_samples")
#: The figures of each run that the docs show (``docs/NAME_WHAT.png``).
PAPER_FIGURES = {
    "point_stabilization": ("stroboscopic", "errors", "platform_commands",
                            "adaptive_parameters"),
    "trajectory_tracking": ("stroboscopic", "errors", "platform_commands",
                            "adaptive_parameters"),
    "path_following": ("stroboscopic", "errors", "rho", "speeds", "platform_commands",
                       "adaptive_parameters"),
    "obstacle_avoidance": ("stroboscopic", "errors", "obstacle", "platform_commands",
                           "adaptive_parameters"),
}


def paper_numbers(out: Path) -> list[dict]:
    """The table's numbers from ``run-paper``'s ``summary_all.json``: per run its
    name, whether it completed, the metrics of :data:`PAPER_METRICS`, the safety
    layer's corrected samples, the contacts and the run's commit and time."""
    summaries = json.loads((out / "summary_all.json").read_text())
    by_name = {s["name"]: s for s in summaries}
    missing = [n for n in PAPER_RUNS if n not in by_name]
    if missing:
        raise DocsError(f"{out / 'summary_all.json'} has no run {missing}")
    rows = []
    for name in PAPER_RUNS:
        s = by_name[name]
        m = s.get("metrics", {})
        versions = s.get("versions") or {}
        rows.append({
            "name": name, "complete": bool(s.get("complete")),
            "metrics": {k: m[k] for k in PAPER_METRICS if k in m},
            "safety_corrected_samples": (s.get("safety_layer") or {}).get(
                "corrected_samples"),
            "collisions": len(s.get("collisions") or []),
            "run_commit": versions.get("git_commit"),
            "run_timestamp": versions.get("timestamp"),
            "chi_true": _chi_true(out / name / "scenario.yaml"),
        })
    return rows


def _chi_true(path: Path):
    """The run's identified chi (``chi_true`` of the scenario it wrote), or None."""
    from pydrake.common.yaml import yaml_load_file

    if not path.is_file():
        return None
    chi = (yaml_load_file(str(path)) or {}).get("chi_true")
    return [float(c) for c in chi] if chi else None


def settling_table(rows: list[dict]) -> str:
    """docs/control_quality.md's table of the estimates at the end of the paper's runs.

    Parameters
    ----------
    rows : list of dict
        :func:`paper_numbers`' rows.

    Returns
    -------
    str
        Markdown, one line per run: χ̂_i(T)/χ_i for each i, the largest range of one
        θ̂_i over the last 10 % (relative to its magnitude), its sign changes, RMS ‖h̃‖
        over the second half and the final ‖h̃‖.
    """
    lines = ["| run | θ̂1/θ1 | θ̂2/θ2 | θ̂3/θ3 | θ̂4/θ4 | θ̂5/θ5 | θ̂6/θ6 "
             "| largest range last 10 % | sign changes | RMS ‖h̃‖ 2nd half | final ‖h̃‖ |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        m, chi = row["metrics"], row.get("chi_true")
        final = m["chi_hat_final"]
        ratios = [f"{f / c:.3f}" if chi and c else "–"
                  for f, c in zip(final, chi or [None] * len(final))]
        lines.append("| " + " | ".join(
            [row["name"], *ratios, _worst_range(m["chi_hat_range_last_10pct"]),
             str(m["chi_hat_sign_changes"]), _mm(m.get("rms_error_second_half_m")),
             _mm(m.get("final_error_m"))]) + " |")
    return "\n".join(lines) + "\n"


def _paper_other(row: dict) -> str:
    m = row["metrics"]
    parts = []
    if "theta1_fraction_of_way" in m and m.get("theta_final"):
        goal = m["theta_d"][0]
        goal_text = "π" if abs(goal - math.pi) < 1e-9 else f"{goal:.2f} rad"
        parts.append(f"θ1 = {m['theta_final'][0]:.2f} rad "
                     f"({100 * m['theta1_fraction_of_way']:.0f} % of the way to {goal_text})")
    if "mean_speed_m_s" in m and "mean_v_hd_m_s" in m:
        parts.append(f"mean \\|ḣ\\| {m['mean_speed_m_s']:.3f} vs \\|v_hd\\| "
                     f"{m['mean_v_hd_m_s']:.3f} m/s")
    clearance = m.get("min_clearance_m")
    # summary.json writes an infinite clearance (no obstacle) as a string
    if isinstance(clearance, (int, float)) and math.isfinite(clearance):
        parts.append(f"clearance {1e3 * clearance:.0f} mm")
        n = row.get("safety_corrected_samples")
        if n is not None:
            parts.append("the safety layer corrects no sample" if n == 0 else
                         f"the safety layer corrects {n} samples")
    if m.get("chi_hat_sign_changes"):
        parts.append(f"{m['chi_hat_sign_changes']} sign change(s) of θ̂")
    if row.get("collisions"):
        parts.append(f"{row['collisions']} contact(s)")
    if not row.get("complete"):
        parts.append("INCOMPLETE")
    return "; ".join(parts)


def _worst_range(ranges) -> str:
    """``"0.20 % (θ̂1)"``: the largest of the per-parameter ranges and its parameter."""
    i = max(range(len(ranges)), key=lambda k: ranges[k])
    return f"{100 * ranges[i]:.2f} % (θ̂{i + 1})"


def paper_table(rows: list[dict]) -> str:
    """The README's table of the paper's four runs (Markdown, final newline).

    Parameters
    ----------
    rows : list of dict
        :func:`paper_numbers`' rows (``name``, ``complete``, ``metrics``, ...).

    Returns
    -------
    str
        A header and one line per run: final and second-half RMS ‖h̃‖ (and ρ), peak
        |v_c|/limit, scaled samples, the largest range of one θ̂_i over the last 10 %
        of the run (relative to its magnitude, and which i), max slip, other.
    """
    lines = ["| run | final ‖h̃‖ | RMS ‖h̃‖ 2nd half | RMS ρ 2nd half | peak \\|v_c\\|/limit "
             "| scaled | largest θ̂ range last 10 % | max slip | other |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        m = row["metrics"]
        cells = [row["name"], _mm(m.get("final_error_m")),
                 _mm(m.get("rms_error_second_half_m")), _mm(m.get("rms_rho_second_half_m")),
                 f"{m['command_peak_ratio']:.2f}", str(m["scaling_count"]),
                 _worst_range(m["chi_hat_range_last_10pct"]),
                 f"{1e3 * m['slip_max_m_s']:.2f} mm/s", _paper_other(row)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# --- the fault table --------------------------------------------------------------


def fault_numbers(out: Path) -> dict:
    """The fault table's rows (``fault_table.json`` of ``drake-mm fault-table``) and
    its case order."""
    from drake_mm.studies.fault_table import case_names

    return {"cases": case_names(), "rows": json.loads((out / "fault_table.json").read_text())}


def fault_table(data: dict) -> str:
    """The fault table of ``docs/reliability.md``, as ``drake-mm fault-table`` writes it
    (:func:`drake_mm.studies.fault_table.markdown`)."""
    from drake_mm.studies.fault_table import markdown

    return markdown(data["rows"], data["cases"])


# --- the error budget -------------------------------------------------------------

#: The error budget's rows, in order: (key in budget.json, the row's label).
BUDGET_ROWS = (("ideal", "(a) ideal velocity tracking (eq. 8, solve_ivp)"),
               ("sampled", "(b) + 200 Hz sampled controller"),
               ("none", "(c) + plant and velocity loops, no compensation"),
               ("fixed", "(d) + fixed compensation (30 % wrong χ̂)"),
               ("adaptive", "(e) + adaptive compensation"))


def budget_numbers(out: Path) -> dict:
    """``budget.json`` of ``drake-mm error-budget``: per problem and row, the RMS of the
    error over the second half and the final error (m)."""
    return json.loads((out / "budget.json").read_text())


def budget_table(data: dict) -> str:
    """The error budget's table (docs/control_quality.md): RMS over the second half,
    tracking's ‖h̃‖ and path following's ρ."""
    lines = ["| | tracking ‖h̃‖, RMS 2nd half | path ρ, RMS 2nd half |", "|---|---|---|"]
    for key, label in BUDGET_ROWS:
        cells = [_mm(data[problem][key]["rms_second_half_m"])
                 for problem in ("trajectory_tracking", "path_following")]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# --- the closed loop's cost ----------------------------------------------------------


def closed_loop_numbers(out: Path) -> dict:
    """``closed_loop.json`` of ``benchmarks/closed_loop.py``: per case the wall time, the
    real-time factor, the ratios to the bare plant and to the robot alone, the Python
    blocks' calls; the C++ blocks' costs."""
    return json.loads((out / "closed_loop.json").read_text())


def closed_loop_table(data: dict) -> str:
    """The closed loop's cost per case (docs/performance.md), with the Python blocks'
    callbacks of each paper scenario and the C++ blocks' costs per call."""
    lines = ["| case | simulated s | wall s | real-time factor | × bare plant | × robot alone "
             "| Python callbacks (calls in the run) |", "|---|---:|---:|---:|---:|---:|---|"]
    for case in data["cases"]:
        python = "; ".join(
            f"{name}: " + ", ".join(f"{cb} {n}" for cb, n in st["callbacks"].items())
            for name, st in case.get("python_systems", {}).items()) or "–"
        lines.append(f"| {case['case']} | {case['simulated_s']:g} | {case['wall_s']:.2f} | "
                     f"{case['real_time_factor']:.1f} | {case['ratio_to_bare']:.2f} | "
                     f"{case['ratio_to_robot']:.2f} | {python} |")
    lines += ["", "| C++ block (per call, outside the Simulator) | output µs | "
              "derivatives µs |", "|---|---:|---:|"]
    for label, st in (data.get("cpp_blocks") or {}).items():
        der = "–" if st["derivatives_us"] is None else f"{st['derivatives_us']:g}"
        lines.append(f"| {label} | {st['output_us']:g} | {der} |")
    return "\n".join(lines) + "\n"


# --- identify ---------------------------------------------------------------------

_CHI = re.compile(r"^chi = \[([^\]]*)\]", re.M)
_RESIDUAL = re.compile(r"^rms residual = (\S+) \(u: (\S+) m/s, omega: (\S+) rad/s\)", re.M)


def identify_numbers(out: Path) -> dict:
    """chi and the residuals from ``drake-mm identify``'s output (``identify.txt``)."""
    text = (out / "identify.txt").read_text()
    chi, res = _CHI.search(text), _RESIDUAL.search(text)
    if chi is None or res is None:
        raise DocsError(f"{out / 'identify.txt'}: no 'chi = [...]' and 'rms residual = "
                        "...' lines")
    return {"chi": [float(x) for x in chi.group(1).split(",")],
            "rms_residual": float(res.group(1)), "residual_u_m_s": float(res.group(2)),
            "residual_omega_rad_s": float(res.group(3))}


def _short(x: float) -> str:
    import numpy as np

    return np.format_float_positional(x, precision=5, trim="-")


def identify_text(data: dict) -> str:
    """The identified χ as ``docs/robot.md`` quotes it (two lines, final newline)."""
    chi = ", ".join(_short(x) for x in data["chi"])
    return (f"χ = [θ1 … θ6] = [{chi}],\nRMS residual {data['rms_residual']:.2g} "
            f"(u: {data['residual_u_m_s']:.2g} m/s, ω: "
            f"{data['residual_omega_rad_s']:.2g} rad/s).\n")


# --- exit statuses ----------------------------------------------------------------


def exit_status_numbers(out: Path) -> list[dict]:
    """The exit-status table of :mod:`drake_mm.common.exit_status`, as data."""
    from dataclasses import asdict

    from drake_mm.common.exit_status import EXIT_STATUSES

    return [asdict(s) for s in EXIT_STATUSES]


def _statuses(data):
    from drake_mm.common.exit_status import ExitStatus

    return tuple(ExitStatus(**d) for d in data)


def exit_status_table(data) -> str:
    """The docs' exit-status table (:func:`drake_mm.common.exit_status.markdown_table`)."""
    from drake_mm.common.exit_status import markdown_table

    return markdown_table(_statuses(data))


def exit_status_line(data) -> str:
    """The README's sentence (:func:`drake_mm.common.exit_status.short_line`)."""
    from drake_mm.common.exit_status import short_line

    return short_line(_statuses(data))


def layout_numbers(out: Path) -> dict:
    """``avoidance_study.json`` of :mod:`drake_mm.studies.avoidance_study` on the layout
    sweep (the failures counted, not listed)."""
    report = json.loads((out / "avoidance_study.json").read_text())
    report["failures"] = len(report.get("failures", []))
    return report


def _percent(v: dict) -> str:
    return f"{v['successes']} / {v['runs']} ({100 * v['rate']:.1f} %)"


def layout_table(data: dict) -> str:
    """The layout study's tables (docs/obstacles.md): success per reference and per
    obstacle count, then contacts, stops, the firmware limits and the clearance."""
    lines = ["| reference | runs | successes | rate |", "|---|---:|---:|---:|"]
    for case, v in [*data["per_case"].items(), ("all", data["overall"])]:
        rate = f"{100 * v['rate']:.1f} %"
        lines.append(f"| {case} | {v['runs']} | {v['successes']} | "
                     + (f"**{rate}**" if case == "all" else rate) + " |")
    counts = data.get("per_obstacle_count", {})
    if counts:
        lines += ["", "| obstacles in the layout | " + " | ".join(counts) + " |",
                  "|---|" + "---:|" * len(counts),
                  "| success | " + " | ".join(_percent(v) for v in counts.values()) + " |"]
    c = data.get("clearance_m") or {}
    stopped = {k: v for k, v in data.get("stopped", {}).items() if k != "complete"}
    peak = data.get("v_ref_firmware_peak_ratio")
    lines += ["", f"Runs with a contact: **{data['contacts']}** of {data['overall']['runs']}. "
              f"Stopped before the end: {sum(stopped.values())}"
              + (" (" + ", ".join(f"{v} {k}" for k, v in stopped.items()) + ")"
                 if stopped else "")
              + f". Samples of v_ref beyond the firmware limits: "
              f"{data.get('v_ref_over_firmware_samples', 0)}"
              + (f" (peak {peak:.2f} × as sent)" if peak is not None else "") + "; "
              f"the compensator's demand reached them and was saturated, each sample "
              f"counted as a limit event, in {data.get('runs_with_v_ref_limit_events', 0)} "
              "runs."]
    if c:
        lines[-1] += (f" Clearance over the runs: minimum {1e3 * c['min']:.0f} mm, 5th "
                      f"percentile {1e3 * c['p5']:.0f} mm, median {1e3 * c['median']:.0f} "
                      f"mm, maximum {1e3 * c['max']:.0f} mm.")
    rms = data.get("rms_last_15pct_of_failed_complete_m") or []
    if rms:
        lines[-1] += (f" The {len(rms)} complete runs that failed ended "
                      f"{1e3 * rms[0]:.1f}–{1e3 * rms[-1]:.0f} mm RMS over their last 15 %.")
    return "\n".join(lines)
