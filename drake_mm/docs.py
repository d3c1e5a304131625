"""Regenerating the numbers and figures the documentation quotes.

``python -m drake_mm.docs`` reruns what each table and figure of ``README.md`` and
``docs/*.md`` comes from and rewrites them.  Each :class:`Artifact` of
:data:`ARTIFACTS` names the commands that make it, the files it copies into ``docs/``
and the tables it writes between markers (``<!-- NAME:begin -->`` …
``<!-- NAME:end -->``) of a page.  Every artifact leaves ``docs/numbers/NAME.json``:
its stamp (the git commit, the date and the commands), the files it wrote and the
numbers of its tables; the tables are written from that JSON only, so no number in the
pages is typed by hand, and ``tests/test_docs_numbers.py`` checks that the pages agree
with it.  The PNG figures carry the stamp as text chunks (``Source``, ``Creation
Time``, ``Comment``), the SVG figures as a comment.

Usage::

    python -m drake_mm.docs --list                       # the artifacts, their times
    python -m drake_mm.docs                              # every artifact (long)
    python -m drake_mm.docs --only paper,fault-table     # some of them
    python -m drake_mm.docs --tables                     # the tables from docs/numbers/
    python -m drake_mm.docs --only diagram --docs-root /tmp/copy --duration 1  # a trial

Exit status: 0 done; 1 a command failed (that artifact's files and tables are left as
they were; the others are written); 2 bad arguments.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import re
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

#: The checkout the package lives in (README.md, docs/, experiments/).
CHECKOUT = Path(__file__).resolve().parents[1]
#: Where the stamped JSON of each artifact goes, under the checkout.
NUMBERS_DIR = Path("docs") / "numbers"
#: Placeholders of the command templates: the interpreter, the artifact's output
#: folder, the checkout, and ``--duration S`` (only with ``--duration``, else nothing).
PYTHON, OUT, DURATION = "{python}", "{out}", "{duration}"
#: The keys every stamp holds.
STAMP_KEYS = ("commit", "dirty", "date", "command", "commands", "reused")


class DocsError(RuntimeError):
    """A command of an artifact failed, or its outputs are not what it should write."""


@dataclass(frozen=True)
class Table:
    """A block of a page written between ``<!-- marker:begin -->`` and ``<!-- marker:end -->``.

    Attributes
    ----------
    page : str
        The page, relative to the checkout (``README.md``, ``docs/reliability.md``).
    marker : str
        The marker's name.
    render : callable
        ``render(data) -> str``: the block's Markdown from the artifact's stamped data.
    """

    page: str
    marker: str
    render: Callable[[object], str]


@dataclass(frozen=True)
class Artifact:
    """Something the docs quote, and how to make it again.

    Attributes
    ----------
    name : str
        ``--only`` name; also the output folder ``ROOT/name`` and ``docs/numbers/name.json``.
    what : str
        What the docs show of it (for ``--list``).
    commands : tuple of tuple of str
        The commands, as argv templates (:data:`PYTHON`, :data:`OUT`, :data:`DURATION`),
        run one after the other in the checkout.
    estimate_s : float
        Wall time of the commands on an idle 2-core machine (s).
    copies : tuple of (str, str)
        ``(file under the output folder, file under the checkout)``: the figures.
    numbers : callable or None
        ``numbers(out_folder) -> data``: the numbers of the tables (JSON-able).
    tables : tuple of Table
        The blocks written from those numbers.
    exit_statuses : tuple of int
        The commands' exit statuses that mean they did their job (0; 5 also where a
        run is shown blocked by the safety layer, as the narrow gap is).
    """

    name: str
    what: str
    commands: tuple = ()
    estimate_s: float = 0.0
    copies: tuple = ()
    numbers: Callable[[Path], object] | None = None
    tables: tuple = field(default=())
    exit_statuses: tuple = (0,)


# --- the stamp ---------------------------------------------------------------------


def _git(checkout: Path, *args) -> str | None:
    try:
        res = subprocess.run(["git", *args], cwd=checkout, capture_output=True, text=True,
                             timeout=30, check=False, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


def make_stamp(commands, *, checkout: Path = CHECKOUT, reused: bool = False,
               command: str | None = None) -> dict:
    """What made an artifact: the commit, whether the code differed from it, the date.

    Parameters
    ----------
    commands : list of str
        The commands run (shell-quoted text).
    checkout : Path
        The git checkout whose commit is recorded (the package's).
    reused : bool
        True when the outputs were already there (``--reuse``) and nothing was run.
    command : str, optional
        The ``python -m drake_mm.docs ...`` command line (default: this process's).

    Returns
    -------
    dict
        ``commit`` (None outside a checkout), ``dirty`` (tracked files of the package,
        the experiments or pyproject.toml changed since that commit), ``date`` (ISO
        8601, local time with offset), ``command``, ``commands``, ``reused``.
    """
    commit = _git(checkout, "rev-parse", "HEAD")
    status = _git(checkout, "status", "--porcelain", "--untracked-files=no", "--",
                  "drake_mm", "experiments", "pyproject.toml")
    if command is None:
        command = shlex.join([Path(sys.executable).name, "-m", "drake_mm.docs",
                              *sys.argv[1:]])
    return {"commit": commit, "dirty": bool(status) if status is not None else None,
            "date": datetime.datetime.now(datetime.timezone.utc).astimezone()
            .isoformat(timespec="seconds"),
            "command": command, "commands": list(commands), "reused": reused}


def stamp_text(stamp: dict) -> str:
    """One line naming the stamp: ``commit 1a2b3c4d5e6f (dirty), 2026-...; python -m ...``."""
    commit = (stamp.get("commit") or "unknown")[:12]
    dirty = " + uncommitted changes" if stamp.get("dirty") else ""
    return f"commit {commit}{dirty}, {stamp.get('date')}; {stamp.get('command')}"


def stamp_png(path: Path, stamp: dict) -> None:
    """Write the stamp into a PNG's text chunks (``Source``, ``Creation Time``,
    ``Comment``); the pixels are unchanged."""
    from PIL import Image, PngImagePlugin

    info = PngImagePlugin.PngInfo()
    with Image.open(path) as im:
        im.load()
        for key, value in im.info.items():
            if isinstance(value, str) and key not in ("Source", "Creation Time", "Comment"):
                info.add_text(key, value)
        info.add_text("Source", f"drake_mm commit {stamp.get('commit')}"
                      + (" + uncommitted changes" if stamp.get("dirty") else ""))
        info.add_text("Creation Time", str(stamp.get("date")))
        info.add_text("Comment", "; ".join(stamp.get("commands") or [])
                      + f" (regenerated by {stamp.get('command')})")
        tmp = path.with_name(path.name + ".tmp")
        extra = {"dpi": im.info["dpi"]} if "dpi" in im.info else {}
        im.save(tmp, format="PNG", pnginfo=info, **extra)
    tmp.replace(path)


def stamp_svg(path: Path, stamp: dict) -> None:
    """Put the stamp in a ``<metadata>`` element first inside an SVG's ``<svg>``."""
    from xml.sax.saxutils import escape

    text = path.read_text()
    start = text.find("<svg")
    end = text.find(">", start)
    if start < 0 or end < 0:
        raise DocsError(f"{path}: no <svg> element")
    meta = f"\n<metadata>drake_mm: {escape(stamp_text(stamp))}</metadata>"
    path.write_text(text[:end + 1] + meta + text[end + 1:])


# --- blocks between markers -------------------------------------------------------


def markers(marker: str) -> tuple[str, str]:
    """The begin and end lines of a block: ``<!-- marker:begin -->``, ``<!-- marker:end -->``."""
    return f"<!-- {marker}:begin -->", f"<!-- {marker}:end -->"


def replace_block(text: str, marker: str, body: str) -> str:
    """``text`` with the lines between the two marker lines replaced by ``body``.

    Parameters
    ----------
    text : str
        The page.
    marker : str
        The block's name (see :func:`markers`); each marker line must occur once.
    body : str
        The new block (a final newline is added if missing).

    Returns
    -------
    str
        The page with the marker lines kept and everything between them ``body``.

    Raises
    ------
    ValueError
        A marker line missing, repeated, or the end before the begin.
    """
    begin, end = markers(marker)
    lines = text.splitlines(keepends=True)
    where = {m: [i for i, line in enumerate(lines) if line.strip() == m] for m in (begin, end)}
    for m, found in where.items():
        if len(found) != 1:
            raise ValueError(f"{m!r} occurs {len(found)} times (once expected)")
    i, j = where[begin][0], where[end][0]
    if j < i:
        raise ValueError(f"{end!r} comes before {begin!r}")
    if body and not body.endswith("\n"):
        body += "\n"
    return "".join(lines[:i + 1]) + body + "".join(lines[j:])


def read_block(text: str, marker: str) -> str:
    """What lies between the two marker lines (see :func:`replace_block`)."""
    begin, end = markers(marker)
    lines = text.splitlines(keepends=True)
    i = [k for k, line in enumerate(lines) if line.strip() == begin]
    j = [k for k, line in enumerate(lines) if line.strip() == end]
    if len(i) != 1 or len(j) != 1 or j[0] < i[0]:
        raise ValueError(f"no single block {marker!r} in the text")
    return "".join(lines[i[0] + 1:j[0]])


def block_body(stamp: dict, name: str, table_text: str) -> str:
    """A generated block: a comment naming its source and stamp, then the table."""
    return (f"<!-- generated from {NUMBERS_DIR.as_posix()}/{name}.json "
            f"({stamp_text(stamp)}): edit the source, not this block -->\n" + table_text)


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


# --- the registry's own table ------------------------------------------------------


def _template_text(template) -> str:
    """A command template as a reader types it: ``drake-mm ...`` or ``python ...``, the
    output folder as ``OUT``, without the trial's ``--duration``."""
    tokens = [t.replace(OUT, "OUT") for t in template if t != DURATION]
    if tuple(template[:3]) == _DRAKE_MM:
        tokens = ["drake-mm", *tokens[3:]]
    return shlex.join(["python" if t == PYTHON else t for t in tokens])


def registry_numbers(out: Path) -> list[dict]:
    """Every artifact of :data:`ARTIFACTS`: name, estimated time, what, commands, files."""
    return [{"name": a.name, "estimate_s": a.estimate_s, "what": a.what,
             "commands": [_template_text(c) for c in a.commands],
             "files": [dst for _, dst in a.copies] + [f"{t.page} ({t.marker})"
                                                     for t in a.tables]}
            for a in ARTIFACTS]


def registry_table(data: list[dict]) -> str:
    """The table of docs/regenerating.md: one row per artifact (Markdown)."""
    def code(text):
        return "`" + text.replace("|", "\\|") + "`"

    lines = ["| artifact | idle 2-core time | what | commands |", "|---|---|---|---|"]
    for a in data:
        commands = "; ".join(code(c) for c in a["commands"]) or "none"
        lines.append(f"| `{a['name']}` | {_minutes(a['estimate_s'])} | "
                     f"{a['what'].replace('|', '/')} | {commands} |")
    total = sum(a["estimate_s"] for a in data)
    lines.append(f"| all | {_minutes(total)} | | |")
    return "\n".join(lines) + "\n"


# --- the registry -----------------------------------------------------------------

_DRAKE_MM = (PYTHON, "-m", "drake_mm")


def _run(*args) -> tuple:
    return (*_DRAKE_MM, *args)


def _figures(folder: str, names) -> tuple:
    return tuple((f"{folder}{n}.png", f"docs/{n}.png") for n in names)


#: Every artifact the docs quote, in the order ``python -m drake_mm.docs`` makes them.
ARTIFACTS = (
    Artifact("artifact-list", "this table of the artifacts (docs/regenerating.md), from "
             "drake_mm/docs.py", (), 0.0, numbers=registry_numbers,
             tables=(Table("docs/regenerating.md", "artifact-list", registry_table),)),
    Artifact("exit-status", "the exit-status table (docs/reliability.md) and the README's "
             "sentence, from drake_mm/common/exit_status.py", (), 0.0,
             numbers=exit_status_numbers,
             tables=(Table("docs/reliability.md", "exit-status", exit_status_table),
                     Table("README.md", "exit-status", exit_status_line))),
    Artifact("diagram", "the Fig. 4 block diagram (docs/fig4_diagram.svg, .png) of the "
             "obstacle run (0.1 s: the diagram does not depend on the run's length)",
             (_run("run", "obstacle_avoidance", "--duration", "0.1", "--no-figures", "-q",
                   "--out", OUT),
              ("dot", "-Tpng", "-Gdpi=80", f"{OUT}/obstacle_avoidance/diagram.dot", "-o",
               f"{OUT}/fig4_diagram.png")), 8.0,
             copies=(("obstacle_avoidance/diagram.svg", "docs/fig4_diagram.svg"),
                     ("fig4_diagram.png", "docs/fig4_diagram.png"))),
    Artifact("paper", "the README's table of the paper's four runs, their figures "
             "(docs/RUN_*.png) and Theorem 2's (docs/theorem2_*.png)",
             (_run("run-paper", "--out", OUT, DURATION),
              (PYTHON, "experiments/theorem2.py", OUT, "--docs", f"{OUT}/theorem2")), 45.0,
             copies=tuple(c for name, whats in PAPER_FIGURES.items() for c in _figures(
                 f"{name}/", [f"{name}_{w}" for w in whats]))
             + _figures("theorem2/", [f"theorem2_{n}" for n in PAPER_RUNS]),
             numbers=paper_numbers, tables=(Table("README.md", "paper-metrics",
                                                  paper_table),
                                            Table("docs/control_quality.md", "settling",
                                                  settling_table))),
    Artifact("identify", "the identified chi of the simulated robot (docs/robot.md)",
             (_run("identify", DURATION),), 15.0, numbers=identify_numbers,
             tables=(Table("docs/robot.md", "identify", identify_text),)),
    Artifact("fault-table", "the fault table (docs/reliability.md): 10 cases x 3 "
             "compensator modes, 30 runs of 60-90 s",
             (_run("fault-table", "--out", OUT, "-q", DURATION),), 420.0,
             numbers=fault_numbers,
             tables=(Table("docs/reliability.md", "fault-table", fault_table),)),
    Artifact("error-budget", "the error budget's table and figure (docs/control_quality.md, "
             "docs/error_budget.png)",
             (_run("error-budget", "--out", OUT, DURATION),), 120.0,
             copies=(("error_budget.png", "docs/error_budget.png"),),
             numbers=budget_numbers,
             tables=(Table("docs/control_quality.md", "error-budget", budget_table),)),
    Artifact("obstacle-runs", "the slalom, the path with obstacles and the narrow gap "
             "(docs/obstacle_slalom_*, path_following_obstacles_*, narrow_gap_safety.png)",
             (_run("run", "obstacle_slalom", "path_following_obstacles",
                   "experiments/narrow_gap.yaml", "-q", "--out", OUT, DURATION),), 60.0,
             copies=_figures("obstacle_slalom/", [f"obstacle_slalom_{w}" for w in
                                                 ("obstacle", "safety", "stroboscopic")])
             + _figures("path_following_obstacles/", [
                 f"path_following_obstacles_{w}" for w in ("obstacle", "safety",
                                                           "stroboscopic")])
             + _figures("narrow_gap/", ["narrow_gap_safety"]),
             exit_statuses=(0, 5)),
    Artifact("sensor-models", "the obstacle run under both sensor models "
             "(docs/sensor_models.png)",
             ((PYTHON, "experiments/sensor_models.py", "--out", OUT, DURATION),), 30.0,
             copies=_figures("", ["sensor_models"])),
    Artifact("joint-limits", "joint limits in the null space (docs/joint_limits.png)",
             ((PYTHON, "experiments/joint_limits.py", "--out", OUT, "--figure",
               f"{OUT}/joint_limits.png", DURATION),), 30.0,
             copies=_figures("", ["joint_limits"])),
    Artifact("excited-adaptation", "chi_hat under an exciting reference, paper's law and "
             "composite (docs/excited_adaptation.png)",
             ((PYTHON, "experiments/excited_adaptation.py", "--out", OUT, "--figure",
               f"{OUT}/excited_adaptation.png", DURATION),), 30.0,
             copies=_figures("", ["excited_adaptation"])),
    Artifact("blocked-platform", "the platform blocked by a wall, both update laws "
             "(docs/blocked_platform.png)",
             ((PYTHON, "experiments/blocked_platform.py", "--out", OUT, "--figure",
               f"{OUT}/blocked_platform.png", DURATION),), 30.0,
             copies=_figures("", ["blocked_platform"])),
    Artifact("sweep-initial-error", "initial parameter error x compensator mode "
             "(docs/sweep_initial_error.png)",
             (_run("sweep", "experiments/sweeps/initial_error.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 600.0,
             copies=(("sweep_compensator_initial_error.png",
                      "docs/sweep_initial_error.png"),)),
    Artifact("sweep-tuning", "the first tuning sweep, K_v x gamma x Gamma "
             "(docs/sweep_compensator_tuning.png)",
             (_run("sweep", "experiments/sweeps/compensator_tuning.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 150.0,
             copies=(("sweep_compensator_gamma.png", "docs/sweep_compensator_tuning.png"),)),
    Artifact("sweep-tuning-2", "the second tuning sweep, gamma of theta_1,2 x K_v x period "
             "(docs/sweep_compensator_tuning_2.png)",
             (_run("sweep", "experiments/sweeps/compensator_tuning_2.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 80.0,
             copies=(("sweep_compensator_gamma.png",
                      "docs/sweep_compensator_tuning_2.png"),)),
    Artifact("sweep-tuning-5", "the fifth tuning sweep, gamma of theta_3, theta_5 with the "
             "least-squares composite gain on the four paper runs "
             "(docs/sweep_compensator_tuning_5.png)",
             (_run("sweep", "experiments/sweeps/compensator_tuning_5.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 420.0,
             copies=(("sweep_compensator_gamma.png",
                      "docs/sweep_compensator_tuning_5.png"),)),
    Artifact("closed-loop", "the closed loop's cost against the bare plant, per case "
             "(docs/performance.md), benchmarks/closed_loop.py",
             ((PYTHON, "benchmarks/closed_loop.py", "--repeats", "3", "--json",
               f"{OUT}/closed_loop.json", DURATION),), 780.0,
             numbers=closed_loop_numbers,
             tables=(Table("docs/performance.md", "closed-loop", closed_loop_table),)),
    Artifact("layout-study", "the obstacle layout study, 210 runs of 60 s "
             "(docs/avoidance_clearance.png, avoidance_failures.png)",
             (_run("sweep", "experiments/sweeps/obstacle_layouts.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),
              (PYTHON, "-m", "drake_mm.studies.avoidance_study", OUT)), 1500.0,
             copies=_figures("", ["avoidance_clearance", "avoidance_failures"])),
)

#: The artifacts by name.
BY_NAME = {a.name: a for a in ARTIFACTS}


# --- running ----------------------------------------------------------------------


def expand(template, out: Path, duration: float | None) -> list[str]:
    """A command template as argv: the placeholders filled, :data:`DURATION` dropped
    or made ``--duration S``."""
    argv = []
    for token in template:
        if token == DURATION:
            if duration is not None:
                argv += ["--duration", repr(float(duration))]
            continue
        argv.append(token.replace(PYTHON, sys.executable).replace(OUT, str(out)))
    return argv


def _shown(argv) -> str:
    """A command as the stamp records it: the interpreter as ``python``."""
    return shlex.join(["python" if a == sys.executable else a for a in argv])


def numbers_path(docs_root: Path, artifact: Artifact) -> Path:
    """``docs/numbers/NAME.json`` under ``docs_root``."""
    return docs_root / NUMBERS_DIR / f"{artifact.name}.json"


def write_tables(artifact: Artifact, docs_root: Path) -> list[Path]:
    """Rewrite the artifact's blocks from its stamped JSON; the pages written."""
    record = json.loads(numbers_path(docs_root, artifact).read_text())
    written = []
    for table in artifact.tables:
        page = docs_root / table.page
        text = page.read_text()
        new = replace_block(text, table.marker, block_body(
            record["stamp"], artifact.name, table.render(record["data"])))
        if new != text:
            page.write_text(new)
        written.append(page)
    return written


#: The file that marks an output folder as made by this module (so it may be emptied).
SCRATCH_MARK = ".drake_mm_docs"


def _fresh_folder(out: Path) -> None:
    """An empty ``out``: a sweep would resume from old results and a stale file could
    be copied, so each artifact starts from nothing.  Only a folder this module made
    (holding :data:`SCRATCH_MARK`) or an empty one is emptied."""
    if out.exists():
        if any(out.iterdir()) and not (out / SCRATCH_MARK).is_file():
            raise DocsError(f"{out} holds files not made by python -m drake_mm.docs: give "
                            "another --out, or remove it")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    (out / SCRATCH_MARK).write_text("made by python -m drake_mm.docs; emptied at each run\n")


def make_artifact(artifact: Artifact, out_root: Path, docs_root: Path, *,
                  duration: float | None = None, reuse: bool = False,
                  checkout: Path = CHECKOUT, log=print) -> dict:
    """Run an artifact's commands and write its files, JSON and tables.

    Parameters
    ----------
    artifact : Artifact
        What to make.
    out_root : Path
        Its commands write into ``out_root / artifact.name``.
    docs_root : Path
        The tree whose ``README.md`` and ``docs/`` are rewritten.
    duration : float, optional
        ``--duration S`` for the commands that take it (a trial, not for the docs).
    reuse : bool
        Take the outputs already in ``out_root / artifact.name``; run nothing.
    checkout : Path
        Where the commands run and whose commit is stamped.
    log : callable
        Progress lines.

    Returns
    -------
    dict
        The stamped record written to ``docs/numbers/NAME.json``.

    Raises
    ------
    DocsError
        A command failed or an output is missing; nothing of the artifact is written.
    """
    out = out_root / artifact.name
    argvs = [expand(c, out, duration) for c in artifact.commands]
    if not reuse:
        _fresh_folder(out)
    for argv in ([] if reuse else argvs):
        log(f"  $ {_shown(argv)}")
        start = time.perf_counter()
        stdout = (out / f"{artifact.name}.txt").open("w") if artifact.name == "identify" \
            else None
        try:
            res = subprocess.run(argv, cwd=checkout, stdout=stdout, check=False,
                                 stdin=subprocess.DEVNULL)
        except OSError as err:
            raise DocsError(f"{artifact.name}: cannot run {argv[0]}: {err}") from err
        finally:
            if stdout is not None:
                stdout.close()
        log(f"    exit {res.returncode} in {time.perf_counter() - start:.1f} s")
        if res.returncode not in artifact.exit_statuses:
            raise DocsError(f"{artifact.name}: `{_shown(argv)}` exited with status "
                            f"{res.returncode}")
    missing = [src for src, _ in artifact.copies if not (out / src).is_file()]
    if missing:
        raise DocsError(f"{artifact.name}: the commands did not write {missing} in {out}")
    data = artifact.numbers(out) if artifact.numbers is not None else None
    stamp = make_stamp([_shown(a) for a in argvs], checkout=checkout, reused=reuse)
    record = {"artifact": artifact.name, "what": artifact.what, "stamp": stamp,
              "files": [dst for _, dst in artifact.copies]
              + [t.page for t in artifact.tables], "data": data}
    for src, dst in artifact.copies:
        target = docs_root / dst
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".tmp")
        shutil.copyfile(out / src, tmp)
        if dst.endswith(".png"):
            stamp_png(tmp, stamp)
        elif dst.endswith(".svg"):
            stamp_svg(tmp, stamp)
        tmp.replace(target)
    path = numbers_path(docs_root, artifact)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, ensure_ascii=False, allow_nan=False)
                    + "\n")
    write_tables(artifact, docs_root)
    return record


def select(only: str | None) -> list[Artifact]:
    """The artifacts named in ``only`` (comma-separated, registry order), or all."""
    if not only:
        return list(ARTIFACTS)
    names = [n.strip() for n in only.split(",") if n.strip()]
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        raise ValueError(f"unknown artifact(s) {unknown}; known: {', '.join(BY_NAME)}")
    return [a for a in ARTIFACTS if a.name in names]


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def listing(artifacts) -> str:
    """``--list``: one line per artifact, its estimated time and what it is."""
    lines = [f"{a.name:<20} {_minutes(a.estimate_s):>7}  {a.what}" for a in artifacts]
    total = sum(a.estimate_s for a in artifacts)
    lines.append(f"{'total':<20} {_minutes(total):>7}  (idle 2-core machine)")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m drake_mm.docs``; the exit status (0, 1 a command failed, 2 bad
    arguments)."""
    parser = argparse.ArgumentParser(
        prog="python -m drake_mm.docs",
        description="Rerun what each table and figure of README.md and docs/ comes from "
                    "and rewrite them, stamped with the commit and the date.")
    parser.add_argument("--list", action="store_true",
                        help="list the artifacts and their estimated times")
    parser.add_argument("--only", default=None, metavar="A,B",
                        help="only these artifacts (default: all; see --list)")
    parser.add_argument("--out", default="out/docs", metavar="ROOT",
                        help="where the commands write (ROOT/ARTIFACT; default out/docs)")
    parser.add_argument("--docs-root", default=None, metavar="DIR",
                        help="the tree whose README.md and docs/ are rewritten "
                             "(default: the checkout of the package)")
    parser.add_argument("--reuse", action="store_true",
                        help="take the outputs already in ROOT/ARTIFACT, run nothing")
    parser.add_argument("--tables", action="store_true",
                        help="only rewrite the tables from docs/numbers/*.json")
    parser.add_argument("--duration", type=float, default=None,
                        help="a shorter run for a trial (only with --docs-root: the "
                             "numbers are not the docs')")
    args = parser.parse_args(argv)
    try:
        artifacts = select(args.only)
    except ValueError as err:
        print(f"drake_mm.docs: {err}", file=sys.stderr)
        return 2
    if args.list:
        print(listing(artifacts))
        return 0
    docs_root = Path(args.docs_root).resolve() if args.docs_root else CHECKOUT
    if not (docs_root / "README.md").is_file() or not (docs_root / "docs").is_dir():
        print(f"drake_mm.docs: {docs_root} has no README.md and docs/ (run it from a "
              "checkout, or give --docs-root)", file=sys.stderr)
        return 2
    if args.duration is not None and (args.docs_root is None or not args.duration > 0):
        print("drake_mm.docs: --duration needs --docs-root (a trial copy) and a value > 0",
              file=sys.stderr)
        return 2
    if args.tables:
        for a in artifacts:
            if a.tables:
                for page in write_tables(a, docs_root):
                    print(f"{a.name}: {page}")
        return 0
    out_root = Path(args.out).resolve()
    print(f"{len(artifacts)} artifact(s), about {_minutes(sum(a.estimate_s for a in artifacts))}"
          f" on an idle 2-core machine -> {out_root}; docs in {docs_root}", flush=True)
    status = 0
    for i, a in enumerate(artifacts, 1):
        print(f"[{i}/{len(artifacts)}] {a.name}: {a.what}", flush=True)
        start = time.perf_counter()
        try:
            record = make_artifact(a, out_root, docs_root, duration=args.duration,
                                   reuse=args.reuse,
                                   log=lambda line: print(line, flush=True))
        except (DocsError, OSError, ValueError, KeyError) as err:
            print(f"drake_mm.docs: {err} (its docs left as they were)", file=sys.stderr,
                  flush=True)
            status = 1
            continue
        print(f"  wrote {', '.join(record['files'])} and {numbers_path(Path(), a)} in "
              f"{time.perf_counter() - start:.1f} s", flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
