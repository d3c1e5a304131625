"""Regenerating the numbers and figures the documentation quotes.

``python -m drake_mm.docs`` reruns what each table and figure of ``README.md`` and
``docs/*.md`` comes from and rewrites them.  Each
:class:`~drake_mm.docs.registry.Artifact` of :data:`~drake_mm.docs.registry.ARTIFACTS`
names the commands that make it, the files it copies into ``docs/`` and the tables it
writes between markers (``<!-- NAME:begin -->`` … ``<!-- NAME:end -->``) of a page.
Every artifact leaves ``docs/numbers/NAME.json``: its stamp (the git commit, the date
and the commands), the files it wrote and the numbers of its tables; the tables are
written from that JSON only, so no number in the pages is typed by hand, and
``tests/test_docs_numbers.py`` checks that the pages agree with it.  The PNG figures
carry the stamp as text chunks (``Source``, ``Creation Time``, ``Comment``), the SVG
figures as a comment.

Usage::

    python -m drake_mm.docs --list                       # the artifacts, their times
    python -m drake_mm.docs                              # every artifact (long)
    python -m drake_mm.docs --only paper,fault-table     # some of them
    python -m drake_mm.docs --tables                     # the tables from docs/numbers/
    python -m drake_mm.docs --only diagram --docs-root /tmp/copy --duration 1  # a trial

Exit status: 0 done; 1 a command failed (that artifact's files and tables are left as
they were; the others are written); 2 bad arguments.

Every name is imported from here (``from drake_mm import docs``); the modules:

- :mod:`~drake_mm.docs.registry`: the artifacts, their commands and the registry's own
  table;
- :mod:`~drake_mm.docs.tables`: the numbers of each table and its Markdown;
- :mod:`~drake_mm.docs.blocks`: the blocks between marker lines;
- :mod:`~drake_mm.docs.stamps`: the checkout, the stamp and its marks on the figures;
- :mod:`~drake_mm.docs.making`: making one artifact (commands, copies, JSON, tables);
- :mod:`~drake_mm.docs.cli`: the command line.
"""

from drake_mm.docs.blocks import block_body, markers, read_block, replace_block
from drake_mm.docs.cli import main
from drake_mm.docs.making import (SCRATCH_MARK, expand, make_artifact, numbers_path,
                                  write_tables)
from drake_mm.docs.registry import (ARTIFACTS, BY_NAME, DURATION, OUT, PYTHON, Artifact,
                                    Table, listing, minutes, registry_numbers,
                                    registry_table, select)
from drake_mm.docs.stamps import (CHECKOUT, NUMBERS_DIR, STAMP_KEYS, DocsError, make_stamp,
                                  stamp_png, stamp_svg, stamp_text)
from drake_mm.docs.tables import (BUDGET_ROWS, PAPER_FIGURES, PAPER_METRICS, PAPER_RUNS,
                                  budget_numbers, budget_table, closed_loop_numbers,
                                  closed_loop_table, exit_status_line, exit_status_numbers,
                                  exit_status_table, fault_numbers, fault_table,
                                  identify_numbers, identify_text, paper_numbers,
                                  paper_table, settling_table, sig)

__all__ = [
    "ARTIFACTS", "BUDGET_ROWS", "BY_NAME", "CHECKOUT", "DURATION", "NUMBERS_DIR", "OUT",
    "PAPER_FIGURES", "PAPER_METRICS", "PAPER_RUNS", "PYTHON", "SCRATCH_MARK",
    "STAMP_KEYS", "Artifact", "DocsError", "Table", "block_body", "budget_numbers",
    "budget_table", "closed_loop_numbers", "closed_loop_table", "exit_status_line",
    "exit_status_numbers", "exit_status_table", "expand", "fault_numbers", "fault_table",
    "identify_numbers", "identify_text", "listing", "main", "make_artifact", "make_stamp",
    "markers", "minutes", "numbers_path", "paper_numbers", "paper_table", "read_block",
    "registry_numbers", "registry_table", "replace_block", "select", "settling_table",
    "sig", "stamp_png", "stamp_svg", "stamp_text", "write_tables",
]
