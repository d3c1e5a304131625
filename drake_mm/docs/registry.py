"""The registry of what the docs quote (:data:`ARTIFACTS`): each artifact's commands,
the figures it copies, the tables it writes, and the table of the registry itself
(docs/regenerating.md).
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from drake_mm.docs.tables import (PAPER_FIGURES, PAPER_RUNS, budget_numbers, budget_table,
                                  closed_loop_numbers, closed_loop_table,
                                  exit_status_line, exit_status_numbers, exit_status_table,
                                  fault_numbers, fault_table, identify_numbers,
                                  layout_numbers, layout_table,
                                  identify_text, paper_numbers, paper_table, settling_table)

#: Placeholders of the command templates: the interpreter, the artifact's output
#: folder, the checkout, and ``--duration S`` (only with ``--duration``, else nothing).
PYTHON, OUT, DURATION = "{python}", "{out}", "{duration}"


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


def minutes(seconds: float) -> str:
    """A duration as the listing and the table give it: ``45 s``, ``7 min``."""
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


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
        lines.append(f"| `{a['name']}` | {minutes(a['estimate_s'])} | "
                     f"{a['what'].replace('|', '/')} | {commands} |")
    total = sum(a["estimate_s"] for a in data)
    lines.append(f"| all | {minutes(total)} | | |")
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
             "drake_mm/docs/registry.py", (), 0.0, numbers=registry_numbers,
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
                   "drake_mm/scenarios/narrow_gap.yaml", "-q", "--out", OUT, DURATION),), 60.0,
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
             (_run("sweep", "drake_mm/scenarios/sweeps/initial_error.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 600.0,
             copies=(("sweep_compensator_initial_error.png",
                      "docs/sweep_initial_error.png"),)),
    Artifact("sweep-tuning", "the first tuning sweep, K_v x gamma x Gamma "
             "(docs/sweep_compensator_tuning.png)",
             (_run("sweep", "drake_mm/scenarios/sweeps/compensator_tuning.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 150.0,
             copies=(("sweep_compensator_gamma.png", "docs/sweep_compensator_tuning.png"),)),
    Artifact("sweep-tuning-2", "the second tuning sweep, gamma of theta_1,2 x K_v x period "
             "(docs/sweep_compensator_tuning_2.png)",
             (_run("sweep", "drake_mm/scenarios/sweeps/compensator_tuning_2.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),), 80.0,
             copies=(("sweep_compensator_gamma.png",
                      "docs/sweep_compensator_tuning_2.png"),)),
    Artifact("sweep-tuning-5", "the fifth tuning sweep, gamma of theta_3, theta_5 with the "
             "least-squares composite gain on the four paper runs "
             "(docs/sweep_compensator_tuning_5.png)",
             (_run("sweep", "drake_mm/scenarios/sweeps/compensator_tuning_5.yaml", "--out", OUT,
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
             (_run("sweep", "drake_mm/scenarios/sweeps/obstacle_layouts.yaml", "--out", OUT,
                   "--no-progress-bar", DURATION),
              (PYTHON, "-m", "drake_mm.studies.avoidance_study", OUT)), 3600.0,
             copies=_figures("", ["avoidance_clearance", "avoidance_failures"]),
             numbers=layout_numbers,
             tables=(Table("docs/obstacles.md", "layout-study", layout_table),)),
)

#: The artifacts by name.
BY_NAME = {a.name: a for a in ARTIFACTS}


def select(only: str | None) -> list[Artifact]:
    """The artifacts named in ``only`` (comma-separated, registry order), or all."""
    if not only:
        return list(ARTIFACTS)
    names = [n.strip() for n in only.split(",") if n.strip()]
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        raise ValueError(f"unknown artifact(s) {unknown}; known: {', '.join(BY_NAME)}")
    return [a for a in ARTIFACTS if a.name in names]


def listing(artifacts) -> str:
    """``--list``: one line per artifact, its estimated time and what it is."""
    lines = [f"{a.name:<20} {minutes(a.estimate_s):>7}  {a.what}" for a in artifacts]
    total = sum(a.estimate_s for a in artifacts)
    lines.append(f"{'total':<20} {minutes(total):>7}  (idle 2-core machine)")
    return "\n".join(lines)
