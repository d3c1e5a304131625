"""The tables and statistics of a sweep's results.

This module holds :func:`format_table` (the one-screen table printed at the end: one
line per combination of the design's values, with the medians of the metrics),
:func:`run_table` (the same table with one line per run, for ``drake-mm run`` with
several scenarios) and :func:`field_statistics` (per varied field and value: runs,
success rate and medians, for ``summary.json``).
"""

from __future__ import annotations

import json
import math

from drake_mm.studies.sweep.results import FAILED

__all__ = ["field_statistics", "format_table", "run_table"]

def _value_text(v) -> str:
    from drake_mm.studies.sweep_figures import value_text

    return value_text(v, 4)


def _groups(rows, fields):
    groups: dict = {}
    for row in rows:
        key = tuple(json.dumps(row.get(f), sort_keys=True) for f in fields)
        groups.setdefault(key, []).append(row)
    return groups


def _median(values):
    vals = sorted(v for v in values if isinstance(v, (int, float)) and math.isfinite(v))
    if not vals:
        return None
    n = len(vals)
    return vals[n // 2] if n % 2 else 0.5 * (vals[n // 2 - 1] + vals[n // 2])


def format_table(rows, group_fields, metrics, *, max_rows=40, extra=(),
                 among=("complete",)) -> str:
    """The one-screen table: one line per combination of ``group_fields`` (the
    samples of it aggregated): runs, complete, failed, the median of each metric over
    its runs of status in ``among`` (and of the ``extra`` columns over all its runs);
    at most ``max_rows`` lines."""
    from drake_mm.studies.sweep_figures import metric_label

    groups = _groups(rows, group_fields)
    single = all(len(m) == 1 for m in groups.values())   # one run a line: its status
    heads = [f if f != "run_id" else "run" for f in group_fields]
    heads += ["status"] if single else ["runs", "ok", "failed"]
    heads += [metric_label(m) for m in metrics] + [metric_label(m) for m in extra]
    lines = []
    for members in groups.values():
        first = members[0]
        ok = [r for r in members if r["status"] == "complete"]
        measured = [r for r in members if r["status"] in among]
        failed = sum(r["status"] in FAILED for r in members)
        cells = [_value_text(first.get(f)) for f in group_fields]
        cells += [first["status"]] if single else [str(len(members)), str(len(ok)),
                                                    str(failed)]
        for m in metrics:
            med = _median([r.get(m) for r in measured])
            cells.append("–" if med is None else _metric_text(m, med))
        for m in extra:
            med = _median([r.get(m) for r in members])
            cells.append("–" if med is None else _metric_text(m, med))
        lines.append(cells)
    more = len(lines) - max_rows
    lines = lines[:max_rows]
    widths = [max(len(h), *(len(c[i]) for c in lines)) if lines else len(h)
              for i, h in enumerate(heads)]
    text = ["  ".join(h.ljust(w) for h, w in zip(heads, widths))]
    text += ["  ".join(c.ljust(w) for c, w in zip(cells, widths)) for cells in lines]
    if more > 0:
        text.append(f"... {more} more line(s) in results.csv")
    return "\n".join(text)


def _metric_text(metric: str, value: float) -> str:
    from drake_mm.studies.sweep_figures import metric_scale

    scale, _ = metric_scale(metric)
    return f"{value * scale:.3g}"


def field_statistics(rows, fields, metrics) -> dict:
    """Per varied field and value: runs, complete, success rate, medians of metrics."""
    out = {}
    for f in fields:
        per = {}
        for members in _groups(rows, [f]).values():
            ok = [r for r in members if r["status"] == "complete"]
            per[_value_text(members[0].get(f))] = {
                "runs": len(members), "complete": len(ok),
                "success_rate": round(len(ok) / len(members), 4),
                "median": {m: _median([r.get(m) for r in ok]) for m in metrics}}
        out[f] = per
    return out


def run_table(rows, *, max_rows=40) -> str:
    """The final table of a multi-run command: one line per run (status, errors,
    peak command, wall time, real-time factor)."""
    metrics = ["final_error_m", "rms_error_second_half_m", "command_peak_ratio"]
    return format_table(rows, ["run_id"], metrics, max_rows=max_rows,
                        extra=("wall_s", "real_time_factor"), among=("complete", "stopped"))

