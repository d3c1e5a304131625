"""The fault table: each fault and each paper scenario under the three compensator modes.

``drake-mm fault-table --out DIR`` runs every case of :data:`CASES` with the
compensator ``adaptive``, ``fixed`` (chi_hat held at its initial, wrong value) and
``none`` (v_ref = v_c), and writes ``DIR/fault_table.md`` and ``.json`` with, per
run: RMS |h_d - h| (true end-effector error), RMS |v_c - v| of the platform (the
velocity error the compensator exists to reduce) and the peak command |v_ref| / limit.
"""

import json
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

from drake_mm.schema import MODES

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


def _payload(sc):
    sc.faults.payload.mass = 10.0       # load transportation: +10 kg at 20 s, off at 40 s,
    sc.faults.payload.on_time = 20.0    # carried 0.15 m ahead of the reference point
    sc.faults.payload.off_time = 40.0
    sc.faults.payload.position = [0.15, 0.0, 0.30]


def _error(fraction):
    def apply(sc):
        sc.compensator.initial_error = fraction
    return apply


def _noise(sc):
    na = len(sc.initial_q) - 3
    sc.faults.noise.q_sigma = [0.002, 0.002, 0.002] + [0.002] * na   # 2 mm, 2 mrad
    sc.faults.noise.v_sigma = [0.01, 0.02] + [0.01] * na             # 1 cm/s, 0.02 rad/s
    sc.faults.noise.seed = 1


def _grip(sc):
    sc.robot.lateral_grip = 0.02        # 2 % of m/h: about 45x the nominal slip


def _late_obstacle(sc):
    sc.obstacles[0].appear_time = 4.0   # appears 4 s in, 0.6 m away (normally seen at 1 m)


#: (case name, base experiment, modification) - the values are ours.
CASES = [
    ("point_stabilization", "point_stabilization", None),
    ("trajectory_tracking", "trajectory_tracking", None),
    ("path_following", "path_following", None),
    ("obstacle_avoidance", "obstacle_avoidance", None),
    ("payload +10 kg at 20-40 s", "trajectory_tracking", _payload),
    ("50 % parameter error", "trajectory_tracking", _error(0.5)),
    ("70 % parameter error", "trajectory_tracking", _error(0.7)),
    ("sensor noise", "trajectory_tracking", _noise),
    ("low lateral grip", "trajectory_tracking", _grip),
    ("obstacle appears late", "obstacle_avoidance", _late_obstacle),
]


def make_scenario(case, mode, duration=None):
    from drake_mm.pipeline.scenario import load_scenario

    name, base, modify = case
    sc = load_scenario(EXPERIMENTS / f"{base}.yaml")
    if modify is not None:
        modify(sc)
    sc.compensator.mode = mode
    if duration is not None:
        sc.duration = duration
    sc.name = f"{name.replace(' ', '_').replace('%', 'pct').replace('+', '')}__{mode}"
    return sc


def table_metrics(log, scenario) -> dict:
    """RMS of the true end-effector error (whole run and second half), RMS platform
    velocity error (whole run and second half), peak command |v_ref| / limit."""
    t = log["t"]
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    e = np.linalg.norm(log["h_d"] - log["h"], axis=1)
    v_tilde = np.linalg.norm(log["v_c"][:, :2] - log["v"][:, :2], axis=1)
    limits = np.asarray(scenario.controller.limits, dtype=float)
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))  # noqa: E731
    return {
        "rms_error_m": rms(e),
        "rms_error_second_half_m": rms(e[half]),
        "rms_v_tilde": rms(v_tilde),
        "rms_v_tilde_second_half": rms(v_tilde[half]),
        "peak_command_ratio": float(np.max(np.abs(log["v_ref"]) / limits)),
    }


def _run_one(args):
    case_index, mode, out, duration = args
    from drake_mm.pipeline.run import run_scenario

    sc = make_scenario(CASES[case_index], mode, duration)
    summary = run_scenario(sc, out, figures=False, progress=False)
    log = dict(np.load(Path(out) / sc.name / "log.npz"))
    row = {"case": CASES[case_index][0], "mode": mode, "complete": summary["complete"],
           "stopped_because": summary["stopped_because"], **table_metrics(log, sc)}
    row["min_obstacle_distance_m"] = summary["metrics"].get("min_obstacle_distance_m")
    return row


def markdown(rows) -> str:
    """The table: one line per case, the three modes side by side."""
    by = {(r["case"], r["mode"]): r for r in rows}
    head = ("| case | RMS ‖h̃‖, 2nd half (mm) | RMS ‖ṽ‖, whole run (mm/s) | "
            "RMS ‖ṽ‖, 2nd half (mm/s) | peak \\|v_ref\\|/limit |\n|---|---|---|---|---|")
    lines = [head]
    for name, _, _ in CASES:
        cells = []
        for key, scale, fmt in (("rms_error_second_half_m", 1e3, "{:.1f}"),
                                ("rms_v_tilde", 1e3, "{:.1f}"),
                                ("rms_v_tilde_second_half", 1e3, "{:.1f}"),
                                ("peak_command_ratio", 1, "{:.2f}")):
            vals = []
            for mode in MODES:
                r = by.get((name, mode))
                if r is None:
                    vals.append("–")
                    continue
                text = fmt.format(r[key] * scale)
                if not r["complete"]:
                    text += "†"
                vals.append(text)
            cells.append(" / ".join(vals))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("\nEach cell: adaptive / fixed / none.  † the run stopped early "
                 "(see fault_table.json).")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/fault_table")
    parser.add_argument("--jobs", type=int, default=2, help="parallel runs")
    parser.add_argument("--duration", type=float, default=None,
                        help="override every run's duration (s)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(k, mode, str(out), args.duration) for k in range(len(CASES)) for mode in MODES]
    start = time.perf_counter()
    rows = []
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(max(1, args.jobs)) as pool:
        for i, row in enumerate(pool.imap(_run_one, jobs), 1):
            rows.append(row)
            print(f"[{i}/{len(jobs)}] {row['case']} ({row['mode']}): RMS |h~| "
                  f"{1e3 * row['rms_error_m']:.1f} mm, RMS |v~| {1e3 * row['rms_v_tilde']:.1f} "
                  f"mm/s, peak {row['peak_command_ratio']:.2f}"
                  + ("" if row["complete"] else f"  STOPPED: {row['stopped_because']}"),
                  flush=True)
    text = markdown(rows)
    (out / "fault_table.md").write_text(text)
    (out / "fault_table.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(text)
    print(f"{len(rows)} runs in {time.perf_counter() - start:.0f} s wall -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
