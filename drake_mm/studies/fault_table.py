"""The fault table: the packaged sweep ``drake_mm/scenarios/sweeps/fault_table.yaml`` and its table in ``docs/reliability.md``.

``drake-mm fault-table --out DIR`` runs that sweep with the sweep engine
(:mod:`drake_mm.studies.sweep`: each fault and each paper scenario under the
compensator modes ``adaptive``, ``fixed`` and ``none``) and writes, besides the
sweep's own outputs, ``DIR/fault_table.md`` (the table of ``docs/reliability.md``) and
``DIR/fault_table.json`` (its rows).  The columns, per run: RMS |h_d - h| over the
second half (the true end-effector error), RMS |v_c - v| of the platform (the velocity
error the compensator exists to reduce) over the run and its second half, and the
peak command |v_ref| / limit.
"""

import sys
from pathlib import Path

from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.schema import MODES

#: The sweep file of the fault table (package data: it runs from an installed wheel).
SWEEP_FILE = SCENARIOS_DIR / "sweeps" / "fault_table.yaml"

#: The table's columns: (results.csv column, header, scale, format).
COLUMNS = (
    ("true_rms_error_second_half_m", "RMS ‖h̃‖, 2nd half (mm)", 1e3, "{:.1f}"),
    ("rms_v_tilde", "RMS ‖ṽ‖, whole run (mm/s)", 1e3, "{:.1f}"),
    ("rms_v_tilde_second_half", "RMS ‖ṽ‖, 2nd half (mm/s)", 1e3, "{:.1f}"),
    ("v_ref_peak_ratio", "peak \\|v_ref\\|/limit", 1.0, "{:.2f}"),
)


def _sweep_file(path=None) -> Path:
    path = Path(path) if path is not None else SWEEP_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"fault-table sweep file not found: {path} (the packaged one is "
            f"{SWEEP_FILE}; give another with --sweep)")
    return path


def case_names(sweep_file=None) -> list[str]:
    """The cases of the fault table, in the table's order."""
    from drake_mm.studies.sweep_spec import load_sweep

    return [c.name for c in load_sweep(_sweep_file(sweep_file)).cases]


def fault_scenario(case: str, mode: str, duration=None, sweep_file=None):
    """The scenario the fault-table sweep runs for ``case`` under compensator ``mode``
    (named ``<case>__<mode>``), optionally with another ``duration`` (s)."""
    from drake_mm.studies.sweep_spec import expand_sweep, load_sweep

    path = _sweep_file(sweep_file)
    for req in expand_sweep(load_sweep(path), path.parent, duration=duration, check=False):
        if req.values.get("case") == case and req.values.get("compensator.mode") == mode:
            sc = req.scenario
            slug = case.replace(" ", "_").replace("%", "pct").replace("+", "")
            sc.name = f"{slug}__{mode}"
            return sc
    raise ValueError(f"fault table: no run for case {case!r} and mode {mode!r} (cases: "
                     f"{case_names(path)}; modes: {list(MODES)})")


def table_metrics(log, scenario) -> dict:
    """The table's numbers of one logged run (the keys of :data:`COLUMNS`)."""
    from drake_mm.analysis.metrics import compute_metrics, true_error_metrics

    m = {**compute_metrics(log, scenario), **true_error_metrics(log)}
    return {key: m[key] for key, *_ in COLUMNS}


def markdown(rows, cases=None) -> str:
    """The table: one line per case, the three modes side by side in each cell.

    ``rows`` are results.csv rows (``case``, ``compensator.mode``, ``status`` and the
    columns of :data:`COLUMNS`); ``cases`` the line order (default: as first met).
    A run that did not complete is marked †; a run with no result is "–".
    """
    by = {(r.get("case"), r.get("compensator.mode")): r for r in rows}
    if cases is None:
        cases = list(dict.fromkeys(r.get("case") for r in rows))
    head = "| case | " + " | ".join(h for _, h, _, _ in COLUMNS) + " |\n|" + \
        "---|" * (len(COLUMNS) + 1)
    lines = [head]
    for name in cases:
        cells = []
        for key, _, scale, fmt in COLUMNS:
            vals = []
            for mode in MODES:
                r = by.get((name, mode))
                value = None if r is None else r.get(key)
                if not isinstance(value, (int, float)):
                    vals.append("–")
                    continue
                text = fmt.format(value * scale)
                if r.get("status") != "complete":
                    text += "†"
                vals.append(text)
            cells.append(" / ".join(vals))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("\nEach cell: adaptive / fixed / none.  † the run did not complete (see "
                 "results.csv: stopped_because).")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """``drake-mm fault-table --out DIR [--workers N | --scheduler ADDRESS]``."""
    import argparse

    from drake_mm.common.atomic import FolderBusy, describe_holder, folder_lock
    from drake_mm.studies.sweep.engine import run_sweep
    from drake_mm.pipeline.stop_signals import signals_interrupt
    from drake_mm.studies.sweep_spec import SweepError

    parser = argparse.ArgumentParser(prog="drake-mm fault-table",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/fault_table")
    parser.add_argument("--workers", "--jobs", type=int, default=None, dest="workers",
                        help="worker processes (default: the core count)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on an existing Dask cluster (tcp://HOST:PORT)")
    parser.add_argument("--duration", type=float, default=None,
                        help="override every run's duration (s)")
    parser.add_argument("--sweep", default=None, help="the sweep file (default: "
                        "the packaged drake_mm/scenarios/sweeps/fault_table.yaml)")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress per run (errors and the table still printed)")
    from drake_mm.studies.sweep_options import add_folder_arguments

    add_folder_arguments(parser)
    args = parser.parse_args(argv)
    from drake_mm.common.arguments import ArgumentError, positive

    if args.workers is not None and args.workers < 1:
        print(f"drake-mm fault-table: --workers = {args.workers}: must be >= 1",
              file=sys.stderr)
        return 2
    try:
        positive("--duration", args.duration)
    except ArgumentError as err:
        print(f"drake-mm fault-table: {err}", file=sys.stderr)
        return 2
    if args.check:
        from drake_mm.studies.sweep.cli import check_sweep

        try:
            return check_sweep(_sweep_file(args.sweep), duration=args.duration,
                               prog="drake-mm fault-table")
        except (SweepError, FileNotFoundError) as err:
            print(f"drake-mm fault-table: error: {err}", file=sys.stderr)
            return 2
    def waiting(holder):
        print(f"drake-mm fault-table: waiting for {args.out}: in use by "
              f"{describe_holder(holder)}", file=sys.stderr, flush=True)

    try:
        path = _sweep_file(args.sweep)
        # The folder locked over the sweep and the table written from its results.
        with folder_lock(args.out, wait=args.wait, on_wait=waiting), signals_interrupt():
            status, _ = run_sweep(path, args.out, workers=args.workers,
                                  scheduler=args.scheduler, duration=args.duration,
                                  progress="off" if args.quiet else None,
                                  force=args.force)
            text = _write_table(Path(args.out), path)
    except (SweepError, FileNotFoundError, FolderBusy) as err:
        print(f"drake-mm fault-table: error: {err}", file=sys.stderr)
        return 2
    print(text)
    return status


def _write_table(out: Path, sweep_file) -> str:
    """fault_table.md and fault_table.json from the sweep's results.csv; the table."""
    from drake_mm.common.atomic import write_json, write_text
    from drake_mm.studies.sweep.results import read_csv

    rows = read_csv(out / "results.csv")
    text = markdown(rows, case_names(sweep_file))
    write_text(out / "fault_table.md", text)
    keep = ["case", "compensator.mode", "status", "stopped_because", "run_id"] + \
        [k for k, *_ in COLUMNS] + ["min_obstacle_distance_m"]
    write_json(out / "fault_table.json", [{k: r.get(k) for k in keep} for r in rows])
    return text


if __name__ == "__main__":
    sys.exit(main())
