"""Diagrams as pictures: Graphviz DOT text and, where Graphviz's ``dot`` exists, SVG."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from drake_mm.common.atomic import atomic_write, shown_path, write_text

DOT_HINT = (
    "Graphviz 'dot' not found: wrote {dot} only. Install Graphviz (Debian: "
    "apt-get install graphviz) and run: dot -Tsvg {dot} -o {svg}"
)


def without_exported_ports(dot: str) -> str:
    """The DOT text of a Diagram without its own input/output port clusters and their
    edges (the blocks and the connections between them stay)."""
    top = re.match(r"digraph _(\d+) \{", dot)
    if top is None:
        return dot
    sid = top.group(1)
    lines, out, skip = dot.splitlines(), [], 0
    for line in lines:
        if skip:
            skip += line.count("{") - line.count("}")
            continue
        if re.match(rf"subgraph clusters{sid}(in|out) \{{", line):
            skip = 1
            continue
        if re.search(rf"(-> s{sid}out:|^s{sid}in:)", line):
            continue
        out.append(line)
    return "\n".join(out) + "\n"


def write_diagram(system, path, *, max_depth: int = 1, quiet: bool = False,
                  exported_ports: bool = True) -> dict:
    """Write ``system``'s Graphviz picture.

    Parameters
    ----------
    system : a pydrake System (usually a Diagram).
    path : output path without or with suffix; ``<path>.dot`` is always written and
        ``<path>.svg`` too when Graphviz's ``dot`` program is on PATH.
    max_depth : how many levels of nested diagrams to expand (1 shows the blocks of
        the top-level diagram with the robot subsystem as one box).
    quiet : do not print the hint when ``dot`` is missing.
    exported_ports : draw the diagram's own exported ports (False: only the blocks and
        their connections, e.g. the Fig. 4 picture of a station, whose many outputs
        only feed the logger).

    Returns
    -------
    dict with keys ``"dot"`` and ``"svg"`` (``None`` when no SVG was made).
    """
    path = Path(path)
    if path.suffix in (".dot", ".svg"):
        path = path.with_suffix("")
    path.parent.mkdir(parents=True, exist_ok=True)
    dot_path = path.with_suffix(".dot")
    svg_path = path.with_suffix(".svg")
    text = system.GetGraphvizString(max_depth=max_depth)
    if not exported_ports:
        text = without_exported_ports(text)
    write_text(dot_path, text)
    exe = shutil.which("dot")
    if exe is None:
        if not quiet:
            # A run writes in its staging folder: name the files where they will be.
            print(DOT_HINT.format(dot=shown_path(dot_path), svg=shown_path(svg_path)),
                  file=sys.stderr)
        return {"dot": dot_path, "svg": None}
    atomic_write(svg_path, lambda tmp: subprocess.run(
        [exe, "-Tsvg", str(dot_path), "-o", str(tmp)], check=True, capture_output=True))
    return {"dot": dot_path, "svg": svg_path}
