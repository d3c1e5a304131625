"""The obstacle-avoidance layout study: success rate, failures, clearance distribution.

A sweep of random obstacle layouts (``drake_mm/scenarios/sweeps/obstacle_layouts.yaml``, run
with ``drake-mm sweep``) gives one row per run in ``results.csv``.  This module judges
each run by the rule below and writes, in the sweep's folder:

- ``avoidance_study.json``: the rule, the success rate overall and per case, every
  failure with its reason;
- ``avoidance_study.md``: the same as a table;
- ``avoidance_clearance.png``: the clearance distribution per case, and the success
  rate per case and per obstacle count;
- ``avoidance_failures.png``: the top view of every failed run, or without a failure of
  the six runs that came closest to an obstacle (platform's path, the end-effector's,
  the obstacles, the platform at its closest approach).

The rule (a run is a success when all hold)
-------------------------------------------
1. it ran to the end (``status`` complete: no guard, no collision stop);
2. no contact: no collision recorded and the clearance ``min_clearance_m`` (the
   platform's collision geometry to the closest obstacle, at the logged poses) > 0;
3. RMS ‖h̃‖ over the last 15 % of the run (``rms_error_last_15pct_m``) <= 10 mm.

Usage::

    drake-mm sweep drake_mm/scenarios/sweeps/obstacle_layouts.yaml --out out/obstacle_layouts
    python -m drake_mm.studies.avoidance_study out/obstacle_layouts
"""

from __future__ import annotations

import math
import re
import sys
import textwrap
from pathlib import Path

import numpy as np

from drake_mm.common.atomic import write_json

__all__ = ["RMS_LIMIT_M", "judge", "study_report", "main"]

#: The success rule's bound on RMS ‖h̃‖ over the last 15 % of a run (m).
RMS_LIMIT_M = 0.010


def _num(row, key, default=math.nan):
    v = row.get(key)
    return default if v is None or v == "" else float(v)


def judge(row: dict) -> list[str]:
    """The reasons a results.csv row fails the rule (empty: a success)."""
    reasons = []
    if row.get("status") != "complete":
        reasons.append(f"{row.get('status')}: {row.get('stopped_because') or ''}".strip())
    collisions = _num(row, "collisions", 0.0)
    clearance = _num(row, "min_clearance_m")
    if collisions > 0 or not clearance > 0:
        reasons.append(f"contact (clearance {clearance * 1e3:.1f} mm"
                       + (f", {int(collisions)} collision(s))" if collisions > 0 else ")"))
    rms = _num(row, "rms_error_last_15pct_m")
    if not rms <= RMS_LIMIT_M:
        reasons.append(f"RMS |h~| last 15 % = {rms * 1e3:.1f} mm > {RMS_LIMIT_M * 1e3:.0f} mm")
    return reasons


def _rate(rows):
    ok = sum(not judge(r) for r in rows)
    return {"runs": len(rows), "successes": ok,
            "rate": ok / len(rows) if rows else math.nan}


def _short(reason: str) -> str:
    """A reason of :func:`judge` short enough for a figure's title."""
    m = re.search(r"touched (obstacle_\d+) .*?at t = ([\d.]+) s \(penetration ([\d.]+) mm\)",
                  reason)
    if m:
        return f"contact with {m.group(1)} at t = {m.group(2)} s ({m.group(3)} mm deep)"
    return reason


def _load_run(run_dir: Path):
    from drake_mm.pipeline.scenario import load_scenario

    log = dict(np.load(run_dir / "log.npz"))
    return log, load_scenario(run_dir / "scenario.yaml")


def _top_view(ax, run_dir: Path, row: dict, reasons) -> None:
    from matplotlib.patches import Polygon

    from drake_mm.analysis.figures import obstacle_patch
    from drake_mm.analysis.metrics import platform_clearance
    from drake_mm.common.geometry2d import rectangle
    from drake_mm.robot.kinematics import shared_kinematics

    log, sc = _load_run(run_dir)
    kin = shared_kinematics(sc.robot)
    q = log["q"]
    for obs in sc.obstacles:
        ax.add_patch(obstacle_patch(obs, color="tab:orange", alpha=0.6))
    ax.plot(log["h_d"][:, 0], log["h_d"][:, 1], "r--", lw=1, label="desired $h_d$")
    ax.plot(log["h"][:, 0], log["h"][:, 1], "k-", lw=1, label="actual $h$")
    ax.plot(q[:, 0], q[:, 1], ":", color="tab:blue", lw=1, label="platform (x, y)")
    clearance = platform_clearance(q, kin.platform_collision_shapes(), sc.obstacles)
    k = int(np.nanargmin(clearance))
    box = kin.platform_box()
    if box is not None:
        ax.add_patch(Polygon(rectangle(q[k, :2], box[:2], q[k, 2]), closed=True,
                             fill=False, color="tab:blue", lw=1.5))
    why = "\n".join(textwrap.wrap("; ".join(_short(r) for r in reasons), 60))
    ax.set_title(f"{row['run_id']} ({row.get('case', '')}), closest at t = {log['t'][k]:.1f} s"
                 f"\n{why}", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.tick_params(labelsize=6)


def _failures_figure(failures, runs_dir: Path, path: Path, title: str | None = None):
    from matplotlib.figure import Figure

    n = len(failures)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(4.2 * cols, 2.6 * rows), layout="constrained")
    for i, (row, reasons) in enumerate(failures):
        ax = fig.add_subplot(rows, cols, i + 1)
        _top_view(ax, runs_dir / row["run_id"], row, reasons)
        if i == 0:
            ax.legend(fontsize=6, loc="best")
    fig.suptitle(title or "Failed layouts: top view (platform box at its closest approach)")
    fig.savefig(path, dpi=110)
    return path


def _clearance_figure(rows, cases, path: Path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 3.6), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3)
    data = [[_num(r, "min_clearance_m") * 1e3 for r in rows if r.get("case") == c]
            for c in cases]
    finite = [np.asarray(d)[np.isfinite(d)] for d in data]
    ax1.hist(finite, bins=20, stacked=True, label=cases)
    ax1.axvline(0.0, color="r", lw=1)
    ax1.set_xlabel("clearance: min distance platform-obstacle [mm]")
    ax1.set_ylabel("runs")
    ax1.legend(fontsize=7)
    ax1.set_title("clearance distribution")
    rates = [_rate([r for r in rows if r.get("case") == c])["rate"] * 100 for c in cases]
    ax2.bar(range(len(cases)), rates, color="tab:green")
    ax2.set_xticks(range(len(cases)), cases, fontsize=7)
    ax2.set_ylim(0, 105)
    ax2.axhline(95, color="k", ls="--", lw=1)
    ax2.set_ylabel("success [%]")
    ax2.set_title("success rate per reference")
    counts = sorted({int(_num(r, "obstacles", 0)) for r in rows})
    rates = [_rate([r for r in rows if int(_num(r, "obstacles", 0)) == n])["rate"] * 100
             for n in counts]
    ax3.bar([str(n) for n in counts], rates, color="tab:purple")
    ax3.set_ylim(0, 105)
    ax3.axhline(95, color="k", ls="--", lw=1)
    ax3.set_xlabel("obstacles in the layout")
    ax3.set_ylabel("success [%]")
    ax3.set_title("success rate per obstacle count")
    fig.savefig(path, dpi=110)
    return path


def study_report(sweep_dir, *, figures: bool = True) -> dict:
    """Judge every run of a layout sweep and write the report (see the module docstring).

    Returns the report (what ``avoidance_study.json`` holds).
    """
    from drake_mm.studies.sweep.results import read_csv

    sweep_dir = Path(sweep_dir)
    rows = read_csv(sweep_dir / "results.csv")
    if not rows:
        raise ValueError(f"{sweep_dir / 'results.csv'}: no runs")
    cases = list(dict.fromkeys(r.get("case") or "" for r in rows))
    failures = [(r, why) for r in rows if (why := judge(r))]
    clear = np.array([_num(r, "min_clearance_m") for r in rows])
    peaks = [p for r in rows if math.isfinite(p := _num(r, "v_ref_firmware_peak_ratio"))]
    finite = clear[np.isfinite(clear)]
    report = {
        "rule": {"complete": True, "contact": "none (no collision, clearance > 0)",
                 "rms_error_last_15pct_m": f"<= {RMS_LIMIT_M}"},
        "overall": _rate(rows),
        "contacts": sum(_num(r, "collisions", 0.0) > 0 or not _num(r, "min_clearance_m") > 0
                        for r in rows),
        "blocked": [{"run_id": r["run_id"], "case": r.get("case"),
                     "t": _num(r, "blocked_t")} for r in rows if r.get("status") == "blocked"],
        "per_case": {c: _rate([r for r in rows if (r.get("case") or "") == c])
                     for c in cases},
        "per_obstacle_count": {str(n): _rate([r for r in rows
                                              if int(_num(r, "obstacles", 0)) == n])
                               for n in sorted({int(_num(r, "obstacles", 0))
                                                for r in rows})},
        "stopped": {status: sum(r.get("status") == status for r in rows)
                    for status in sorted({r.get("status") or "" for r in rows})},
        "v_ref_over_firmware_samples": int(sum(_num(r, "v_ref_over_firmware_samples", 0.0)
                                               for r in rows)),
        "runs_with_v_ref_limit_events": sum(bool(_num(r, "v_ref_limit_events", 0.0))
                                            for r in rows),
        "v_ref_firmware_peak_ratio": max(peaks) if peaks else None,
        "rms_last_15pct_of_failed_complete_m": sorted(
            _num(r, "rms_error_last_15pct_m") for r, _ in failures
            if r.get("status") == "complete"),
        "clearance_m": ({"min": float(finite.min()), "median": float(np.median(finite)),
                         "p5": float(np.percentile(finite, 5)), "max": float(finite.max())}
                        if len(finite) else {}),
        "failures": [{"run_id": r["run_id"], "case": r.get("case"),
                      "obstacles": r.get("obstacles"), "reasons": why} for r, why in failures],
    }
    write_json(sweep_dir / "avoidance_study.json", report, indent=1)   # standard JSON
    lines = ["| reference | runs | successes | rate |", "|---|---:|---:|---:|"]
    for c, v in [*report["per_case"].items(), ("all", report["overall"])]:
        lines.append(f"| {c} | {v['runs']} | {v['successes']} | {100 * v['rate']:.1f} % |")
    lines += ["", f"Runs with a contact: {report['contacts']}; stopped blocked by the safety "
              f"layer: {len(report['blocked'])}."]
    if failures:
        lines += ["", "| failed run | reference | obstacles | why |", "|---|---|---:|---|"]
        lines += [f"| {r['run_id']} | {r.get('case')} | {r.get('obstacles')} | "
                  f"{'; '.join(why)} |" for r, why in failures]
    (sweep_dir / "avoidance_study.md").write_text("\n".join(lines) + "\n")
    if figures:
        _clearance_figure(rows, cases, sweep_dir / "avoidance_clearance.png")
        if failures:
            _failures_figure(failures[:12], sweep_dir / "runs",
                             sweep_dir / "avoidance_failures.png")
        else:   # no failure: the runs that came closest, where the layer worked hardest
            closest = sorted((r for r in rows if math.isfinite(_num(r, "min_clearance_m"))),
                             key=lambda r: _num(r, "min_clearance_m"))[:6]
            _failures_figure([(r, [f"clearance {1e3 * _num(r, 'min_clearance_m'):.0f} mm"])
                              for r in closest], sweep_dir / "runs",
                             sweep_dir / "avoidance_failures.png",
                             title="No failed layout: the six closest approaches, top view "
                                   "(platform box at its closest approach)")
    return report


def main(argv=None) -> int:
    """``python -m drake_mm.studies.avoidance_study SWEEP_DIR [--min-rate R]
    [--no-figures]``: print
    the rates; exit status 1 when ``--min-rate`` is given and the success rate is below
    it (a gate), else 0 (the rate is the study's result, not an error)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m drake_mm.studies.avoidance_study",
                                     description="the layout study's report")
    parser.add_argument("sweep_dir")
    parser.add_argument("--min-rate", type=float, default=None,
                        help="exit 1 below this success rate (0-1)")
    parser.add_argument("--no-figures", action="store_true", help="the report only")
    args = parser.parse_args(argv)
    report = study_report(args.sweep_dir, figures=not args.no_figures)
    print((Path(args.sweep_dir) / "avoidance_study.md").read_text())
    if args.min_rate is not None and report["overall"]["rate"] < args.min_rate:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
