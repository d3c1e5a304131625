"""The pictures of the diagram as run (``diagram_full``): the station's exported ports
as a labelled bus, the edges that crossed everything else not drawn, every connection
still there.  Readability is measured on the SVG Graphviz lays out: its width and the
number of places where two drawn edges cross."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from drake_mm.analysis.diagrams import readable, write_diagram
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import prepare_run

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot not found")


@pytest.fixture(scope="module")
def run_diagram():
    return prepare_run(load_scenario(experiment_path("obstacle_avoidance"))).diagram


def _edge_polylines(svg: str) -> list[np.ndarray]:
    """Each drawn edge of a Graphviz SVG as a polyline (its cubic Béziers sampled)."""
    out = []
    for group in re.findall(r'<g id="edge\d+" class="edge">(.*?)</g>', svg, re.S):
        d = re.search(r'<path[^>]* d="([^"]+)"', group)
        if d is None:
            continue
        xy = [np.array(p, float) for p in re.findall(r"(-?[\d.]+),(-?[\d.]+)", d.group(1))]
        pts = [xy[0]]
        for i in range(1, len(xy) - 2, 3):
            p0, p1, p2, p3 = pts[-1], xy[i], xy[i + 1], xy[i + 2]
            for t in np.linspace(0.0, 1.0, 9)[1:]:
                pts.append((1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1
                           + 3 * (1 - t) * t ** 2 * p2 + t ** 3 * p3)
        out.append(np.array(pts))
    return out


def _crossings(a: np.ndarray, b: np.ndarray) -> int:
    """Proper crossings of two polylines (shared end points are not crossings)."""
    n = 0
    q, s = b[:-1], b[1:] - b[:-1]
    for p, r in zip(a[:-1], a[1:] - a[:-1]):
        den = r[0] * s[:, 1] - r[1] * s[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((q[:, 0] - p[0]) * s[:, 1] - (q[:, 1] - p[1]) * s[:, 0]) / den
            u = ((q[:, 0] - p[0]) * r[1] - (q[:, 1] - p[1]) * r[0]) / den
        eps = 1e-6
        n += int(np.sum((den != 0) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)))
    return n


def _layout(dot_text: str, tmp_path, name: str):
    """(width in pt, number of edge crossings) of ``dot_text`` laid out by Graphviz."""
    src, svg = tmp_path / f"{name}.dot", tmp_path / f"{name}.svg"
    src.write_text(dot_text)
    subprocess.run(["dot", "-Tsvg", str(src), "-o", str(svg)], check=True)
    text = svg.read_text()
    width = float(re.search(r'<svg width="([\d.]+)pt"', text).group(1))
    edges = _edge_polylines(text)
    return width, sum(_crossings(edges[i], edges[j]) for i in range(len(edges))
                      for j in range(i + 1, len(edges)))


@needs_dot
def test_the_full_diagram_is_narrower_and_its_edges_cross_far_less(run_diagram, tmp_path):
    raw = run_diagram.GetGraphvizString(max_depth=2)
    files = write_diagram(run_diagram, tmp_path / "diagram_full", max_depth=2, quiet=True)
    width, crossings = _layout(files["dot"].read_text(), tmp_path, "made")
    raw_width, raw_crossings = _layout(raw, tmp_path, "raw")
    # Measured: Drake's picture 3 141 pt wide with 284 crossings; this one 2 421 pt, 62.
    # (The collision monitor's sample buffer, a diagram of three blocks fed by the
    # station's plant_state, doubled the crossings: 2 197 pt and 31 before it.)
    assert width < 0.85 * raw_width and width < 2500
    assert crossings < 0.25 * raw_crossings and crossings <= 70


def test_the_bus_names_the_block_behind_each_port_and_keeps_every_connection(run_diagram):
    raw = run_diagram.GetGraphvizString(max_depth=2)
    made = readable(raw)
    # Every edge of Drake's picture is still in it (drawn, or hidden under the bus).
    edge = re.compile(r"^(\S+ -> \S+?)(?: \[.*)?;?$")
    raw_edges = {edge.match(x).group(1) for x in raw.splitlines() if " -> " in x}
    made_edges = {edge.match(x).group(1) for x in made.splitlines() if " -> " in x}
    assert raw_edges == made_edges
    hidden = [x for x in made.splitlines() if "style=invis" in x]
    # (an output bus's feeding edges, or an input bus's fed ones: the collision
    # monitor's sample buffer is a diagram with an input)
    assert hidden and all(re.search(r"-> s\d+out:\d+:w|^s\d+in:\d+:e ->", x) for x in hidden)
    # The station's output bus: each port names its source block.
    for port, block in [("q", "mobile_manipulator"), ("v_c", "kinematic_controller"),
                        ("v_ref", "dynamic_compensator"), ("v_obs", "impedance_filter"),
                        ("d", "range_sensor"), ("v_s", "safety_layer")]:
        assert re.search(rf">{port} <FONT[^>]*>&#8592; {block}</FONT>", made), port
    # Class names without their module path; names of the blocks kept.
    assert "<B>KinematicController</B>" in made and "drake_mm.control." not in made
    assert made.count("name=") == raw.count("name=")


def test_a_picture_without_nesting_only_loses_the_module_paths():
    dot = ('digraph _1 {\nrankdir=LR\ns2 [shape=none, border=0, label=<<B>pkg.mod.Block</B>'
           '<BR/>name=b>];\ns2:y0:e -> s3:u0:w\n}\n')
    assert readable(dot) == dot.replace("pkg.mod.Block", "Block")
