"""The exit statuses of ``drake-mm``: one table, from which ``--help`` and the docs are made.

:data:`EXIT_STATUSES` is the table as data.  :func:`help_text` is the epilog of
``drake-mm --help`` and of each command's help, :func:`markdown_table` the table of
``docs/reliability.md`` and :func:`short_line` the sentence of the README (both written
between markers by ``python -m drake_mm.docs --only exit-status``), so that the three
cannot disagree.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass


@dataclass(frozen=True)
class ExitStatus:
    """One exit status.

    Attributes
    ----------
    code : str
        The status as printed: ``"0"``, ``"128+N"``.
    name : str
        A one-word name (``collision``), the first word of its ``--help`` line.
    meaning : str
        What it means, one paragraph (``--help`` and the docs' table).
    short : str
        A few words for the README's one sentence.
    """

    code: str
    name: str
    meaning: str
    short: str


#: Every status ``drake-mm`` exits with, in increasing order.
EXIT_STATUSES = (
    ExitStatus("0", "done", "every run complete", "done"),
    ExitStatus(
        "1", "stopped",
        "a run stopped early (a guard, a divergence) or failed, could not write its "
        "outputs, or the command was stopped by a signal (SIGINT / Ctrl-C, SIGTERM, "
        "SIGHUP); what finished is written (its log and summary; the remaining runs are "
        "not started; a sweep resumes from there when run again)",
        "a run stopped early or was interrupted"),
    ExitStatus(
        "2", "bad input",
        "the input is refused (one line on stderr naming the file and the field), or an "
        "output folder is in use by another drake-mm process (its PID named; --wait "
        "waits for it instead): nothing was run",
        "bad input (one line naming the file and the field; nothing is run)"),
    ExitStatus(
        "4", "collision",
        "in a run the robot touched an obstacle (summary.json's collisions; stopped "
        "there with guards.on_collision: stop, the default)",
        "the robot touched an obstacle"),
    ExitStatus(
        "5", "blocked",
        "in a run the safety layer found no safe command (or the robot was held at "
        "rest before a gap it cannot pass) and stopped the robot (summary.json's "
        "blocked: time, obstacle point, distance)",
        "the safety layer stopped the robot"),
    ExitStatus(
        "128+N", "deferred signal",
        "a second stop signal N during a run's final write: the process exits once the "
        "run's files are in place (at most 30 s later; past that, or at a third signal, "
        "at once, the run's folder left as it was before the run)",
        "a second signal N during a run's final write"),
    ExitStatus(
        "130", "interrupted",
        "Ctrl-C outside a run (while the command starts or checks its input)",
        "interrupted outside a run"),
)

#: Width of the ``--help`` lines and the indent of their continuation lines.
HELP_WIDTH = 79
HELP_INDENT = 7


def help_text(statuses=EXIT_STATUSES) -> str:
    """The ``exit status:`` block of ``--help``: one entry per status, wrapped.

    Parameters
    ----------
    statuses : sequence of ExitStatus
        The table (default: :data:`EXIT_STATUSES`).

    Returns
    -------
    str
        ``"exit status:\\n  0    done: every run complete\\n..."``; no final newline.
    """
    lines = ["exit status:"]
    pad = " " * HELP_INDENT
    for s in statuses:
        head = f"  {s.code:<{HELP_INDENT - 3}} " if len(s.code) < HELP_INDENT - 2 \
            else f"  {s.code}  "
        lines.extend(textwrap.wrap(f"{s.name}: {s.meaning}", width=HELP_WIDTH,
                                   initial_indent=head, subsequent_indent=pad,
                                   break_on_hyphens=False))
    return "\n".join(lines)


def _code_md(code: str) -> str:
    return code.replace("+", " + ")


def markdown_table(statuses=EXIT_STATUSES) -> str:
    """The docs' table of the statuses (Markdown, one row per status, final newline).

    Parameters
    ----------
    statuses : sequence of ExitStatus
        The table (default: :data:`EXIT_STATUSES`).

    Returns
    -------
    str
        ``| status | name | meaning |`` and one row per status.
    """
    rows = ["| status | name | meaning |", "|---|---|---|"]
    rows += [f"| {_code_md(s.code)} | {s.name} | {s.meaning} |" for s in statuses]
    return "\n".join(rows) + "\n"


def short_line(statuses=EXIT_STATUSES) -> str:
    """The README's sentence: ``Exit status 0: done; 1: ...; 130: ...`` (final newline).

    Parameters
    ----------
    statuses : sequence of ExitStatus
        The table (default: :data:`EXIT_STATUSES`).

    Returns
    -------
    str
        One sentence listing every status with its short meaning.
    """
    parts = [f"{_code_md(s.code)} {s.short}" for s in statuses]
    return "Exit status " + "; ".join(parts) + ".\n"
