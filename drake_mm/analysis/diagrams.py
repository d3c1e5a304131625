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


def _block_names(dot: str) -> dict[str, str]:
    """Node or cluster id (``"157"``) -> the system's name, from Drake's DOT labels."""
    names = dict(re.findall(r"^s(\d+) \[shape=none, border=0, label=<.*?name=([^<\s]+)",
                            dot, re.M | re.S))
    names.update(re.findall(r"^subgraph cluster(\d+)diagram \{.*?name=([^<\s]+)",
                            dot, re.M | re.S))
    return names


def _endpoint_name(node: str, names: dict[str, str]) -> str:
    """The block an edge end (``s157:y0:e``, ``s192out:3:e``) belongs to."""
    m = re.match(r"s(\d+)(in|out)?:", node)
    if m is None:
        return node
    return names.get(m.group(1), node.split(":")[0])


def readable(dot: str) -> str:
    """Drake's DOT text of a Diagram, made easier to read where diagrams are nested.

    - Class names in the block headers lose their module path
      (``drake_mm.control.systems.kinematic_controller.KinematicController`` ->
      ``KinematicController``).
    - A nested diagram's exported ports (its grey "output ports" and "input ports"
      boxes) become a labelled bus: each port names the block that feeds it (``q ←
      mobile_manipulator``) or the blocks it feeds (``v_ref → compensator``), and the
      edges from those blocks to the bus are kept for the layout but not drawn.  Of
      the edges of the diagram as run, these are the ones that crossed everything
      else (one per logged signal, from every block of the station).

    The top-level diagram's own ports and every other edge are left as they are.
    """
    top = re.match(r"digraph _(\d+) \{", dot)
    top_id = top.group(1) if top else None
    names = _block_names(dot)
    fed_by: dict[tuple[str, str, str], list[str]] = {}
    lines = []
    for line in dot.splitlines():
        into = re.match(r"^(\S+) -> s(\d+)out:(\d+):w\b", line)
        out_of = re.match(r"^s(\d+)in:(\d+):e -> (\S+)", line)
        if into and into.group(2) != top_id:
            fed_by.setdefault((into.group(2), "out", into.group(3)), []).append(
                _endpoint_name(into.group(1), names))
            line = line.split(" [")[0].rstrip(";") + " [style=invis];"
        elif out_of and out_of.group(1) != top_id:
            fed_by.setdefault((out_of.group(1), "in", out_of.group(2)), []).append(
                _endpoint_name(out_of.group(3), names))
            line = line.split(" [")[0].rstrip(";") + " [style=invis];"
        lines.append(line)
    text = "\n".join(lines) + "\n"

    def bus(m: re.Match) -> str:
        sid, kind = m.group(1), m.group(2)
        arrow = "&#8592;" if kind == "out" else "&#8594;"

        def cell(c: re.Match) -> str:
            blocks = fed_by.get((sid, kind, c.group(1)))
            if not blocks:
                return c.group(0)
            shown = ", ".join(dict.fromkeys(blocks))
            return (f'<TD BORDER="1" PORT="{c.group(1)}">{c.group(2)} '
                    f'<FONT COLOR="grey35">{arrow} {shown}</FONT></TD>')

        return re.sub(r'<TD BORDER="1" PORT="(\d+)">([^<]*)</TD>', cell, m.group(0))

    text = re.sub(r"^s(\d+)(in|out) \[shape=none, label=<.*?>\];", bus, text,
                  flags=re.M | re.S)
    return re.sub(r"<B>(?:[A-Za-z_][A-Za-z0-9_]*\.)+([A-Za-z_][A-Za-z0-9_]*)</B>", r"<B>\1</B>",
                  text)


def write_diagram(system, path, *, max_depth: int = 1, quiet: bool = False,
                  exported_ports: bool = True) -> dict:
    """Write ``system``'s Graphviz picture.

    Parameters
    ----------
    system : a pydrake System (usually a Diagram).
    path : output path without or with suffix; ``<path>.dot`` is always written and
        ``<path>.svg`` too when Graphviz's ``dot`` program is on PATH.
    max_depth : how many levels of nested diagrams to expand (1 shows the blocks of
        the top-level diagram with the robot subsystem as one box); the nested ones
        are drawn as :func:`readable` says.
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
    text = readable(text)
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
