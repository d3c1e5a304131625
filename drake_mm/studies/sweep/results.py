"""A sweep's records and rows: ``result.json`` per run and ``results.csv``.

This module holds the names of a sweep's per-run files (:data:`RUNS_DIR`,
:data:`RECORD`), the statuses a run can end with (:data:`STATUSES`, :data:`FAILED`),
the results.csv row of a run (:func:`row_from_result` from what a worker sent back,
:func:`failed_row` for a run with no result), :func:`read_record` (a run's
``result.json``) and the CSV file itself (:func:`csv_columns`, :func:`write_csv`,
:func:`read_csv`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
from pathlib import Path

from drake_mm.common.atomic import write_text
from drake_mm.studies.sweep_spec import RunRequest

__all__ = [
    "FAILED",
    "RECORD",
    "RUNS_DIR",
    "STATUSES",
    "base_row",
    "csv_columns",
    "failed_row",
    "read_csv",
    "read_record",
    "row_from_result",
    "write_csv",
]

#: Sub-folder of a sweep's output holding one folder per run.
RUNS_DIR = "runs"
#: Per-run record of a finished run (its key, status and results.csv row).
RECORD = "result.json"
#: Status of a run in results.csv: ran to the end; stopped early (a guard, a
#: divergence); stopped by the safety layer; raised an exception; its process died on
#: both tries (e.g. a pydrake abort); refused by the validation; the Dask worker
#: running it died on both tries.
STATUSES = ("complete", "stopped", "blocked", "error", "crashed", "invalid",
            "worker_lost")
#: The statuses counted as failed (a run that produced no result).
FAILED = ("error", "crashed", "invalid", "worker_lost")


def _flatten_metrics(metrics: dict) -> dict:
    out = {}
    for name, value in metrics.items():
        if isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                out[f"{name}[{i}]"] = v
        elif isinstance(value, (int, float, bool)) or value is None:
            out[name] = value
        else:
            out[name] = str(value)
    return out


def base_row(req: RunRequest) -> dict:
    """The columns a run's row has whatever its outcome: index, run_id, the varied
    values."""
    return {"index": req.index, "run_id": req.run_id, **req.values}


def row_from_result(req: RunRequest, result: dict, attempts: int) -> dict:
    """The row of a run from what :func:`~drake_mm.studies.sweep.worker.execute_isolated`
    sent back (``attempts``: the workers it was sent to)."""
    row = base_row(req)
    if result["outcome"] == "ran":
        s = result["summary"]
        status = ("complete" if s["complete"] else
                  "blocked" if s.get("blocked") else "stopped")
        row.update(status=status, complete=bool(s["complete"]),
                   stopped_because=s["stopped_because"] or "")
    else:
        row.update(status="error", complete=False, stopped_because=result["reason"])
    if result["outcome"] == "crashed":
        row.update(status="crashed")
    row.update(attempts=attempts, worker=result["worker"], worker_pid=result["worker_pid"],
               worker_rss_mb=result["worker_rss_mb"], run_rss_mb=result.get("run_rss_mb"),
               tries=result["tries"], wall_s=result["wall_s"])
    if result["outcome"] == "ran":
        s = result["summary"]
        row.update(simulated_s=s["simulated_s"], sim_wall_s=s["wall_s"],
                   real_time_factor=s["real_time_factor"])
        row.update(_flatten_metrics(s["metrics"]))
        row.update(result["run_metrics"])
        # Contacts with obstacles and commands beyond the limits (summary.json has the
        # details: drake_mm.pipeline.collisions, drake_mm.pipeline.limit_events).
        row["collisions"] = len(s.get("collisions") or [])
        # Stopped by the safety layer (drake_mm.control.systems.safety_layer): when.
        row["blocked_t"] = (s.get("blocked") or {}).get("t")
        for name in ("v_ref", "v_c"):
            row[f"{name}_limit_events"] = (s.get(f"{name}_limit_events") or {}).get("count")
    row["key"] = req.key
    return row


def failed_row(req: RunRequest, status: str, reason: str, attempts: int) -> dict:
    """The row of a run without a result (``status``: invalid, error, worker_lost,
    not_run), ``reason`` as its stopped_because."""
    return {**base_row(req), "status": status, "complete": False,
            "stopped_because": reason, "attempts": attempts, "key": req.key}


def read_record(run_dir: Path):
    """The record (``result.json``) of the run in ``run_dir``, or None (none, or
    unreadable)."""
    try:
        return json.loads((run_dir / RECORD).read_text())
    except (OSError, ValueError):
        return None


_FIRST = ["index", "run_id"]
_STATUS = ["status", "complete", "stopped_because", "attempts", "tries", "worker",
           "worker_pid", "worker_rss_mb", "run_rss_mb", "wall_s", "simulated_s",
           "sim_wall_s", "real_time_factor"]


def csv_columns(rows, value_fields) -> list[str]:
    """Column order: index, run_id, the varied values, the status columns, the metrics
    (in the order first met), key."""
    cols = _FIRST + list(value_fields) + _STATUS
    for row in rows:
        for k in row:
            if k not in cols and k != "key":
                cols.append(k)
    return cols + ["key"]


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(path, rows, value_fields) -> None:
    """``results.csv``: one row per run (lists as JSON, missing values empty)."""
    cols = csv_columns(rows, value_fields)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in cols])
    write_text(Path(path), buf.getvalue())


def read_csv(path) -> list[dict]:
    """Rows of a results.csv, numbers as floats/ints, JSON lists decoded, '' as None."""
    def parse(text):
        if text == "":
            return None
        if text in ("True", "False"):
            return text == "True"
        if text[:1] in "[{":
            with contextlib.suppress(ValueError):
                return json.loads(text)
        for conv in (int, float):
            with contextlib.suppress(ValueError):
                return conv(text)
        return text

    with open(path, newline="") as f:
        return [{k: parse(v) for k, v in row.items()} for row in csv.DictReader(f)]

