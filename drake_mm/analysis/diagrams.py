"""Diagrams as pictures: Graphviz DOT text and, where Graphviz's ``dot`` exists, SVG."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

DOT_HINT = (
    "Graphviz 'dot' not found: wrote {dot} only. Install Graphviz (Debian: "
    "apt-get install graphviz) and run: dot -Tsvg {dot} -o {svg}"
)


def write_diagram(system, path, *, max_depth: int = 1, quiet: bool = False) -> dict:
    """Write ``system``'s Graphviz picture.

    Parameters
    ----------
    system : a pydrake System (usually a Diagram).
    path : output path without or with suffix; ``<path>.dot`` is always written and
        ``<path>.svg`` too when Graphviz's ``dot`` program is on PATH.
    max_depth : how many levels of nested diagrams to expand (1 shows the blocks of
        the top-level diagram with the robot subsystem as one box).
    quiet : do not print the hint when ``dot`` is missing.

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
    tmp = dot_path.with_suffix(".dot.tmp")
    tmp.write_text(text)
    tmp.replace(dot_path)
    exe = shutil.which("dot")
    if exe is None:
        if not quiet:
            print(DOT_HINT.format(dot=dot_path, svg=svg_path), file=sys.stderr)
        return {"dot": dot_path, "svg": None}
    svg_tmp = svg_path.with_suffix(".svg.tmp")
    subprocess.run([exe, "-Tsvg", str(dot_path), "-o", str(svg_tmp)], check=True,
                   capture_output=True)
    svg_tmp.replace(svg_path)
    return {"dot": dot_path, "svg": svg_path}
