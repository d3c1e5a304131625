"""Figures of a sweep: for each varied field, the main metrics and the success rate.

:func:`sweep_figures` writes ``sweep_<field>.png`` for each varied field: one panel
per main metric (a box per value when the field takes few values or is not a number, its
medians joined by a line, else a scatter of the metric against the value; a log axis
for a metric spanning more than :data:`LOG_RATIO`) and one panel of the success rate
(complete runs / runs) per value (per bin of a continuous field).  With ``group_by``
(e.g. ``compensator.mode``) the boxes, points and bars of each group are drawn side
by side in their own colour.  Metrics are taken from the complete runs only.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

__all__ = ["CATEGORICAL_MAX", "metric_label", "metric_scale", "sweep_figures"]

#: A numeric field with at most this many distinct values is drawn as boxes per value.
CATEGORICAL_MAX = 12
#: Bins of the success rate of a continuous field.
SUCCESS_BINS = 8
#: A metric spanning more than this ratio (max / min, all > 0) gets a log axis.
LOG_RATIO = 30.0

# metric -> (label, unit, scale to that unit)
_LABELS = {
    "rms_error_second_half_m": ("RMS ‖h̃‖, 2nd half", "mm", 1e3),
    "final_error_m": ("final ‖h̃‖", "mm", 1e3),
    "max_error_m": ("max ‖h̃‖", "mm", 1e3),
    "true_rms_error_m": ("RMS ‖h_d − h‖", "mm", 1e3),
    "true_rms_error_second_half_m": ("RMS ‖h_d − h‖, 2nd half", "mm", 1e3),
    "rms_rho_second_half_m": ("RMS ρ, 2nd half", "mm", 1e3),
    "rms_v_tilde": ("RMS ‖ṽ‖", "mm/s", 1e3),
    "rms_v_tilde_second_half": ("RMS ‖ṽ‖, 2nd half", "mm/s", 1e3),
    "v_ref_peak_ratio": ("peak |v_ref|/limit", "", 1.0),
    "command_peak_ratio": ("peak |v_c|/limit", "", 1.0),
    "slip_max_m_s": ("max slip", "mm/s", 1e3),
    "min_obstacle_distance_m": ("min obstacle distance", "mm", 1e3),
    "chi_hat_relative_change_last_10pct": ("χ̂ change, last 10 %", "", 1.0),
    "chi_hat_worst_range_last_10pct": ("worst θ̂ᵢ range, last 10 %", "%", 100.0),
    "wall_s": ("wall time", "s", 1.0),
    "real_time_factor": ("real-time factor", "", 1.0),
}


def metric_scale(metric: str) -> tuple[float, str]:
    """(scale, unit) a metric is shown in (metres as mm, m/s as mm/s)."""
    if metric in _LABELS:
        return _LABELS[metric][2], _LABELS[metric][1]
    if metric.endswith("_m"):
        return 1e3, "mm"
    return 1.0, ""


def metric_label(metric: str) -> str:
    """The label of a metric with its unit (axes, table headers)."""
    label = _LABELS.get(metric, (metric, None, None))[0]
    _, unit = metric_scale(metric)
    return f"{label} ({unit})" if unit else label


def _slug(field: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", field).strip("_")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _key(v):
    return json.dumps(v, sort_keys=True)


def value_text(v, digits: int = 3) -> str:
    """A varied value as short text: floats to ``digits`` significant digits, lists in []."""
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, list):
        return "[" + ", ".join(value_text(x, digits) for x in v) + "]"
    return str(v)


def _order(values):
    """Distinct values in a stable order: numbers sorted, others as first met."""
    distinct = {}
    for v in values:
        distinct.setdefault(_key(v), v)
    vals = list(distinct.values())
    if all(_is_number(v) for v in vals):
        vals.sort()
    return vals


def sweep_figures(rows, fields, metrics, out_dir, *, group_by=None) -> list[Path]:
    """Write ``sweep_<field>.png`` for each varied field; returns the paths.

    Parameters
    ----------
    rows : results.csv rows (dicts) of the runs that ran.
    fields : the varied fields (columns of the rows).
    metrics : the main metrics to draw (columns of the rows).
    out_dir : folder of the PNGs.
    group_by : a field whose values are drawn side by side in colours (or None).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out_dir = Path(out_dir)
    groups = _order([r.get(group_by) for r in rows]) if group_by else [None]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    paths = []
    for field in fields:
        values = _order([r.get(field) for r in rows])
        numeric = all(_is_number(v) for v in values)
        categorical = not numeric or len(values) <= CATEGORICAL_MAX
        own_groups = [None] if field == group_by else groups
        n_panels = len(metrics) + 1
        fig, axes = plt.subplots(1, n_panels, figsize=(3.6 * n_panels, 3.4), squeeze=False)
        axes = axes[0]
        width = 0.8 / len(own_groups)
        for gi, g in enumerate(own_groups):
            members = [r for r in rows if g is None or _key(r.get(group_by)) == _key(g)]
            colour = colours[gi % len(colours)]
            label = None if g is None else value_text(g)
            for ax, metric in zip(axes, metrics):
                scale, _ = metric_scale(metric)
                ok = [r for r in members if r.get("status") == "complete"
                      and _is_number(r.get(metric))]
                if categorical:
                    data, pos = [], []
                    for i, v in enumerate(values):
                        ys = [r[metric] * scale for r in ok if _key(r.get(field)) == _key(v)]
                        if ys:
                            data.append(ys)
                            pos.append(i + (gi - (len(own_groups) - 1) / 2) * width)
                    if data:
                        line = {"color": colour, "linewidth": 1.0}
                        ax.boxplot(data, positions=pos, widths=width * 0.85,
                                   patch_artist=True, manage_ticks=False,
                                   boxprops={"facecolor": colour, "alpha": 0.45,
                                             "edgecolor": colour},
                                   whiskerprops=line, capprops=line,
                                   medianprops={"color": colour, "linewidth": 1.5},
                                   flierprops={"marker": ".", "markersize": 3,
                                               "markerfacecolor": colour,
                                               "markeredgecolor": colour})
                        # the medians joined: the trend across the values
                        ax.plot(pos, [float(np.median(d)) for d in data], "-o", ms=3,
                                lw=1.0, color=colour)
                    ax.plot([], [], "-o", ms=3, color=colour, label=label)
                else:
                    ax.plot([r[field] for r in ok], [r[metric] * scale for r in ok], "o",
                            ms=3, color=colour, alpha=0.7, label=label)
            ax = axes[-1]
            if categorical:
                rates = []
                for v in values:
                    sel = [r for r in members if _key(r.get(field)) == _key(v)]
                    rates.append(np.nan if not sel else
                                 sum(r.get("status") == "complete" for r in sel) / len(sel))
                pos = np.arange(len(values)) + (gi - (len(own_groups) - 1) / 2) * width
                ax.bar(pos, rates, width=width * 0.9, color=colour, alpha=0.7, label=label)
            else:
                xs = np.array([r[field] for r in members if _is_number(r.get(field))])
                ok = np.array([r.get("status") == "complete" for r in members
                               if _is_number(r.get(field))])
                edges = np.linspace(min(values), max(values), SUCCESS_BINS + 1)
                idx = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0,
                              SUCCESS_BINS - 1)
                rates = [ok[idx == b].mean() if np.any(idx == b) else np.nan
                         for b in range(SUCCESS_BINS)]
                centres = 0.5 * (edges[:-1] + edges[1:])
                ax.step(centres, rates, where="mid", color=colour, label=label)
        for ax, metric in zip(axes, metrics):
            ax.set_ylabel(metric_label(metric))
            scale, _ = metric_scale(metric)
            ys = [r[metric] * scale for r in rows if r.get("status") == "complete"
                  and _is_number(r.get(metric))]
            if ys and min(ys) > 0 and max(ys) / min(ys) > LOG_RATIO:
                ax.set_yscale("log")
        axes[-1].set_ylabel("success rate (complete / runs)")
        axes[-1].set_ylim(0, 1.05)
        for ax in axes:
            ax.set_xlabel(field)
            ax.grid(True, alpha=0.3)
            if categorical:
                ax.set_xticks(range(len(values)))
                ax.set_xticklabels([value_text(v) for v in values],
                                   rotation=30 if len(values) > 5 or not numeric else 0,
                                   ha="right" if len(values) > 5 or not numeric else "center",
                                   fontsize=8)
        if own_groups != [None]:
            axes[0].legend(title=group_by, fontsize=8, title_fontsize=8)
        n_runs = len(rows)
        fig.suptitle(f"{field}: {n_runs} runs" + (f", by {group_by}" if own_groups != [None]
                                                  else ""), fontsize=10)
        fig.tight_layout()
        path = out_dir / f"sweep_{_slug(field)}.png"
        tmp = path.with_name(path.name + ".tmp.png")
        fig.savefig(tmp, dpi=110)
        plt.close(fig)
        tmp.replace(path)
        paths.append(path)
    return paths
