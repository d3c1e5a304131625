"""The numbers the docs quote are those of the stamped JSON (``docs/numbers/*.json``).

``python -m drake_mm.docs`` (:mod:`drake_mm.docs`) reruns what each table comes from,
stamps the result (commit, date, command) into ``docs/numbers/NAME.json`` and writes
the tables between markers from that JSON.  Here: the README's table of the paper's
experiments, the fault table (its first row worked out from the JSON by hand), χ and
the exit statuses agree with the JSON, so a number edited by hand or a JSON regenerated
without its pages fails; every stamp has its keys; the rewrite between markers, the
paper's table and a whole artifact (a fake command, no simulation) on small inputs
worked out by hand; ``--help`` and the docs agree with the one exit-status table.
"""

import datetime
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from drake_mm import cli
from drake_mm import docs as D
from drake_mm.common import exit_status

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _record(name):
    return json.loads((ROOT / "docs" / "numbers" / f"{name}.json").read_text())


def _block(page, marker):
    """A block of a page without its first line (the comment naming its source)."""
    text = D.read_block((ROOT / page).read_text(), marker)
    first, _, rest = text.partition("\n")
    assert first.startswith(f"<!-- generated from docs/numbers/") and first.endswith("-->")
    return rest


# --- the pages against the stamped JSON ------------------------------------------


def test_readme_paper_table_is_the_stamped_json():
    record = _record("paper")
    block = _block("README.md", "paper-metrics")
    assert block == D.paper_table(record["data"])
    # Cell by cell for one column, from the JSON's numbers in metres.
    rows = [line for line in block.splitlines() if line.startswith("| ")][1:]
    assert [r.split(" | ")[0][2:] for r in rows] == list(D.PAPER_RUNS)
    for line, run in zip(rows, record["data"]):
        final = 1e3 * run["metrics"]["final_error_m"]
        cell = line.split(" | ")[1]
        assert cell.endswith(" mm") and float(cell[:-3]) == pytest.approx(final, rel=5e-3)


def test_fault_table_first_row_is_the_stamped_json():
    from drake_mm.schema import MODES
    from drake_mm.studies.fault_table import COLUMNS

    data = _record("fault-table")["data"]
    block = _block("docs/reliability.md", "fault-table")
    assert block == D.fault_table(data)
    first_case = data["cases"][0]
    by_mode = {r["compensator.mode"]: r for r in data["rows"] if r["case"] == first_case}
    cells = [" / ".join(fmt.format(by_mode[m][key] * scale) for m in MODES)
             for key, _, scale, fmt in COLUMNS]
    first_row = [line for line in block.splitlines() if line.startswith("| ")][1]
    assert first_row == f"| {first_case} | " + " | ".join(cells) + " |"


def test_identified_chi_is_the_stamped_json():
    data = _record("identify")["data"]
    block = _block("docs/robot.md", "identify")
    assert block == D.identify_text(data)
    quoted = re.search(r"= \[([^\]]*)\],", block).group(1)
    assert [float(x) for x in quoted.split(",")] == pytest.approx(data["chi"], abs=5e-6)


def test_exit_statuses_in_docs_and_help_are_the_table():
    """The docs' table and the README's sentence from the stamped copy of the table,
    which is the table of the code; --help from the same table."""
    from dataclasses import asdict

    data = _record("exit-status")["data"]
    assert data == [asdict(s) for s in exit_status.EXIT_STATUSES], \
        "drake_mm/common/exit_status.py changed: run python -m drake_mm.docs --only exit-status"
    assert _block("docs/reliability.md", "exit-status") == exit_status.markdown_table()
    assert _block("README.md", "exit-status") == exit_status.short_line()
    codes = [s.code for s in exit_status.EXIT_STATUSES]
    assert codes == ["0", "1", "2", "4", "5", "128+N", "130"]
    assert cli.EXIT_STATUS_HELP == exit_status.help_text()
    proc = subprocess.run([sys.executable, "-m", "drake_mm", "--help"], capture_output=True,
                          text=True, timeout=120, check=True)
    assert exit_status.help_text() in proc.stdout
    for code in codes:
        assert re.search(rf"^  {re.escape(code)} +\S", proc.stdout, re.M), code


def test_every_stamp_has_its_keys():
    records = sorted((ROOT / "docs" / "numbers").glob("*.json"))
    assert {p.stem for p in records} >= {a.name for a in D.ARTIFACTS if a.tables}
    for path in records:
        record = json.loads(path.read_text())
        assert record["artifact"] == path.stem and path.stem in D.BY_NAME
        stamp = record["stamp"]
        assert set(D.STAMP_KEYS) <= set(stamp), path
        assert stamp["commit"] is None or re.fullmatch(r"[0-9a-f]{40}", stamp["commit"])
        assert datetime.datetime.fromisoformat(stamp["date"]).tzinfo is not None
        assert isinstance(stamp["command"], str) and stamp["command"]
        assert all(isinstance(c, str) for c in stamp["commands"])
        for name in record["files"]:
            assert (ROOT / name).is_file(), f"{path.name} names {name}: no such file"


def test_every_block_of_the_pages_belongs_to_an_artifact():
    tables = {(t.page, t.marker) for a in D.ARTIFACTS for t in a.tables}
    found = set()
    for page in PAGES:
        for marker in re.findall(r"^<!-- ([a-z0-9-]+):begin -->$", page.read_text(), re.M):
            found.add((page.relative_to(ROOT).as_posix(), marker))
    assert found == tables


def test_every_figure_the_pages_show_has_an_artifact():
    made = {dst for a in D.ARTIFACTS for _, dst in a.copies}
    for dst in made:
        assert (ROOT / dst).is_file(), dst
    for page in PAGES:
        for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+\.(?:png|svg))\)", page.read_text()):
            path = (page.parent / target).resolve().relative_to(ROOT).as_posix()
            assert path in made, f"{page.name} shows {target}: no artifact makes it"


# --- the machinery on small inputs -----------------------------------------------


def test_replace_block_is_exact():
    text = "# Page\n\nbefore\n<!-- t:begin -->\nold 1\nold 2\n<!-- t:end -->\nafter\n"
    assert D.replace_block(text, "t", "| a |\n|---|\n| 1 |") == (
        "# Page\n\nbefore\n<!-- t:begin -->\n| a |\n|---|\n| 1 |\n<!-- t:end -->\nafter\n")
    assert D.replace_block(text, "t", "") == (
        "# Page\n\nbefore\n<!-- t:begin -->\n<!-- t:end -->\nafter\n")
    assert D.read_block(D.replace_block(text, "t", "x\n"), "t") == "x\n"
    for bad in ("no markers\n", text + "<!-- t:begin -->\n",
                "<!-- t:end -->\n<!-- t:begin -->\n"):
        with pytest.raises(ValueError):
            D.replace_block(bad, "t", "x\n")


def test_paper_table_of_a_small_json_by_hand():
    rows = [
        {"name": "point_stabilization", "complete": True, "collisions": 0,
         "safety_corrected_samples": None,
         "metrics": {"final_error_m": 9.1e-5, "rms_error_second_half_m": 0.00683,
                     "command_peak_ratio": 0.184, "scaling_count": 0,
                     "chi_hat_range_last_10pct": [0.0001, 0.0078, 0.0, 0.0, 0.002, 0.0],
                     "chi_hat_sign_changes": 0, "slip_max_m_s": 4.2e-5,
                     "theta_final": [1.8149, 0.6], "theta_d": [3.141592653589793, 0.6],
                     "theta1_fraction_of_way": 0.5771}},
        {"name": "obstacle_avoidance", "complete": False, "collisions": 1,
         "safety_corrected_samples": 3,
         "metrics": {"final_error_m": 0.0016, "rms_error_second_half_m": 0.01,
                     "rms_rho_second_half_m": 0.000719, "command_peak_ratio": 0.355,
                     "scaling_count": 2, "chi_hat_sign_changes": 2,
                     "chi_hat_range_last_10pct": [0.001, 0.0, 0.0209, 0.0, 0.0, 0.0],
                     "slip_max_m_s": 0.000136, "min_clearance_m": 0.1544}},
    ]
    assert D.paper_table(rows) == (
        "| run | final ‖h̃‖ | RMS ‖h̃‖ 2nd half | RMS ρ 2nd half | peak \\|v_c\\|/limit "
        "| scaled | largest θ̂ range last 10 % | max slip | other |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
        "| point_stabilization | 0.0910 mm | 6.83 mm | – | 0.18 | 0 | 0.78 % (θ̂2) | 0.04 mm/s "
        "| θ1 = 1.81 rad (58 % of the way to π) |\n"
        "| obstacle_avoidance | 1.60 mm | 10.0 mm | 0.719 mm | 0.35 | 2 | 2.09 % (θ̂3) "
        "| 0.14 mm/s | clearance 154 mm; the safety layer corrects 3 samples; "
        "2 sign change(s) of θ̂; 1 contact(s); INCOMPLETE |\n")


def test_an_artifact_is_run_stamped_and_written(tmp_path):
    """A fake artifact whose command writes a figure and numbers: the figure copied
    with the stamp in its text chunks, the JSON stamped, the table written from it."""
    from PIL import Image

    docs_root = tmp_path / "tree"
    (docs_root / "docs").mkdir(parents=True)
    (docs_root / "README.md").write_text("# x\n<!-- fake:begin -->\nold\n<!-- fake:end -->\n")
    script = ("import json, sys; from pathlib import Path; from PIL import Image; "
              "out = Path(sys.argv[1]); Image.new('RGB', (4, 3)).save(out / 'f.png'); "
              "(out / 'n.json').write_text(json.dumps({'a': 1.25}))")
    fake = D.Artifact(
        "fake", "a test", ((D.PYTHON, "-c", script, D.OUT),), 0.0,
        copies=(("f.png", "docs/fake.png"),),
        numbers=lambda out: json.loads((out / "n.json").read_text()),
        tables=(D.Table("README.md", "fake", lambda data: f"| a |\n|---|\n| {data['a']} |\n"),))
    lines = []
    record = D.make_artifact(fake, tmp_path / "out", docs_root, log=lines.append)
    assert record["data"] == {"a": 1.25} and record["files"] == ["docs/fake.png", "README.md"]
    stamp = json.loads((docs_root / "docs" / "numbers" / "fake.json").read_text())["stamp"]
    assert set(D.STAMP_KEYS) <= set(stamp) and stamp["reused"] is False
    assert stamp["commands"] == [f"python -c {shlex.quote(script)} {tmp_path / 'out' / 'fake'}"]
    readme = (docs_root / "README.md").read_text()
    assert readme == ("# x\n<!-- fake:begin -->\n<!-- generated from docs/numbers/fake.json ("
                      f"{D.stamp_text(stamp)}): edit the source, not this block -->\n"
                      "| a |\n|---|\n| 1.25 |\n<!-- fake:end -->\n")
    with Image.open(docs_root / "docs" / "fake.png") as im:
        assert im.size == (4, 3)
        assert im.info["Creation Time"] == stamp["date"]
        assert im.info["Source"].startswith(f"drake_mm commit {stamp['commit']}")
    # A failing command: nothing of the artifact rewritten, the scratch folder emptied.
    broken = D.Artifact("fake", "a test", ((D.PYTHON, "-c", "raise SystemExit(3)"),), 0.0,
                        tables=fake.tables, numbers=fake.numbers)
    with pytest.raises(D.DocsError, match="exited with status 3"):
        D.make_artifact(broken, tmp_path / "out", docs_root, log=lines.append)
    assert (docs_root / "README.md").read_text() == readme
    assert not (tmp_path / "out" / "fake" / "f.png").exists()


def test_the_command_line(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "drake_mm.docs", *args],
                              capture_output=True, text=True, timeout=120, check=False)

    listed = run("--list")
    assert listed.returncode == 0
    assert [line.split()[0] for line in listed.stdout.splitlines()] == \
        [a.name for a in D.ARTIFACTS] + ["total"]
    assert run("--only", "nothing").returncode == 2
    assert run("--only", "paper", "--duration", "5").returncode == 2   # needs --docs-root
    # The exit-status artifact on a copy of the pages: the same blocks as the tree's,
    # but for the stamp's line.
    tree = tmp_path / "tree"
    (tree / "docs").mkdir(parents=True)
    for name in ("README.md", "docs/reliability.md"):
        (tree / name).write_text((ROOT / name).read_text())
    done = run("--only", "exit-status", "--docs-root", str(tree), "--out", str(tmp_path / "o"))
    assert done.returncode == 0, done.stderr
    for name in ("README.md", "docs/reliability.md"):
        new = D.read_block((tree / name).read_text(), "exit-status").partition("\n")[2]
        assert new == _block(name, "exit-status")


def test_the_artifact_table_is_the_registry():
    record = _record("artifact-list")
    assert record["data"] == D.registry_numbers(None), \
        "drake_mm/docs/registry.py's ARTIFACTS changed: run python -m drake_mm.docs --only artifact-list"
    assert _block("docs/regenerating.md", "artifact-list") == D.registry_table(record["data"])


def test_settling_table_of_a_small_json_by_hand():
    """chi_hat(T) / chi: 0.3 / 0.25 = 1.200, 0.2 / 0.2 = 1.000, 0.0022 / 0.0011 = 2.000,
    0.99 / 1.0 = 0.990, 0.013 / 0.013 = 1.000, 1.01 / 1.0 = 1.010; the largest range
    0.0125 of theta_5."""
    rows = [{"name": "trajectory_tracking", "complete": True, "collisions": 0,
             "chi_true": [0.25, 0.2, 0.0011, 1.0, 0.013, 1.0],
             "metrics": {"chi_hat_final": [0.3, 0.2, 0.0022, 0.99, 0.013, 1.01],
                         "chi_hat_range_last_10pct": [0.001, 0.0, 0.004, 0.0, 0.0125, 0.0],
                         "chi_hat_sign_changes": 0, "rms_error_second_half_m": 0.00135,
                         "final_error_m": 0.000182}}]
    assert D.settling_table(rows) == (
        "| run | θ̂1/θ1 | θ̂2/θ2 | θ̂3/θ3 | θ̂4/θ4 | θ̂5/θ5 | θ̂6/θ6 "
        "| largest range last 10 % | sign changes | RMS ‖h̃‖ 2nd half | final ‖h̃‖ |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
        "| trajectory_tracking | 1.200 | 1.000 | 2.000 | 0.990 | 1.000 | 1.010 "
        "| 1.25 % (θ̂5) | 0 | 1.35 mm | 0.182 mm |\n")


def test_an_artifact_accepts_only_its_stated_exit_statuses(tmp_path):
    """A command that exits 5 (a run blocked by the safety layer, as the narrow gap's):
    refused by default, accepted by an artifact that states it; the narrow gap's
    artifact states it."""
    docs_root = tmp_path / "tree"
    (docs_root / "docs").mkdir(parents=True)
    script = ("import sys; from pathlib import Path; from PIL import Image; "
              "Image.new('RGB', (4, 3)).save(Path(sys.argv[1]) / 'f.png'); sys.exit(5)")
    argv = ((D.PYTHON, "-c", script, D.OUT),)
    copies = (("f.png", "docs/fake.png"),)
    with pytest.raises(D.DocsError, match="exited with status 5"):
        D.make_artifact(D.Artifact("fake", "a test", argv, 0.0, copies=copies),
                        tmp_path / "out", docs_root, log=lambda _: None)
    assert not (docs_root / "docs" / "fake.png").exists()
    record = D.make_artifact(D.Artifact("fake", "a test", argv, 0.0, copies=copies,
                                        exit_statuses=(0, 5)),
                             tmp_path / "out", docs_root, log=lambda _: None)
    assert record["files"] == ["docs/fake.png"]
    assert {a.name: a.exit_statuses for a in D.ARTIFACTS}["obstacle-runs"] == (0, 5)
