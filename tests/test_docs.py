"""The documentation: the Sphinx build with warnings as errors, and the README's shape.

The build reads a copy of ``docs/`` and ``README.md`` (the index page includes the
README), so the pages generated for the API reference (``docs/_api/``) are written
into the test's temporary folder, not into the source tree.  Nothing is fetched from
the network (``docs/conf.py`` sets no intersphinx inventory).
"""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")


def _build(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(README, src / "README.md")
    shutil.copytree(ROOT / "docs", src / "docs",
                    ignore=shutil.ignore_patterns("_build", "_api", "__pycache__"))
    out = tmp_path / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         str(src / "docs"), str(out)],
        capture_output=True, text=True, timeout=600, check=False, cwd=src)
    assert proc.returncode == 0, f"sphinx -W failed:\n{proc.stdout}\n{proc.stderr}"
    return out


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    """One build (about 40 s), then its index page and its API reference."""
    html = _build(tmp_path)
    index = (html / "index.html").read_text()
    # The front page is the README, with the table of contents over the pages.
    assert "Set-up: two commands" in index
    for page in ("usage", "scenarios", "experiments", "safety", "sweeps", "reliability",
                 "performance", "design", "tests", "live", "api"):
        assert (html / f"{page}.html").is_file(), page
        assert f'href="{page}.html' in index, page
    # The README's image resolves from the index page.
    assert (html / "_images" / "trajectory_tracking_stroboscopic.png").is_file()

    # The API reference, generated from the docstrings: one page per module.
    page = (html / "_api" / "drake_mm.control.laws.compensation.html").read_text()
    assert "PlatformCompensationLaw" in page
    assert "Eqs. (26)-(30) for the platform" in page   # the class's docstring
    schema = (html / "_api" / "drake_mm.schema.scenario.html").read_text()
    assert 'id="drake_mm.schema.scenario.Scenario"' in schema


def test_readme_is_short():
    lines = README.read_text().splitlines()
    assert len(lines) <= 320, f"README.md has {len(lines)} lines (at most 320)"


def test_readme_links_resolve():
    """Every relative link and image of the README names a file of the tree."""
    text = README.read_text()
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    assert targets
    for target in targets:
        if re.match(r"[a-z]+://", target):
            continue
        path = target.split("#")[0]
        assert (ROOT / path).exists(), f"README links to {target}: no such file"


def test_ci_runs_the_readme_test_command():
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines()
          if "pytest" in line and not line.startswith("#")]
    assert ci and ci[0].strip() in README.read_text()
