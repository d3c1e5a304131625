"""A ``--html`` run names the page it writes, not a Meshcat server that ends with it.

Drake logs ``Meshcat listening for connections at http://localhost:7000`` when a
Meshcat starts; a recorded run's server is gone when the command ends, so the run
prints where ``meshcat.html`` goes instead (:mod:`drake_mm.analysis.viewer`).
"""

import logging
import subprocess
import sys

from drake_mm.analysis.viewer import SERVER_LINE, without_server_line


def test_a_html_run_prints_the_page_not_the_server(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "drake_mm", "run", "trajectory_tracking", "--duration",
         "0.2", "--html", "--no-figures", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    page = tmp_path / "trajectory_tracking" / "meshcat.html"
    assert page.is_file()
    assert "listening" not in out and "localhost:7" not in out, out
    lines = [line for line in proc.stdout.splitlines() if "meshcat.html" in line]
    assert lines == [f"recording the animation into {page} (written at the end of the "
                     "run; open the file, no server needed)"], out


def test_only_the_server_line_is_dropped(caplog):
    logger = logging.getLogger("drake")
    with caplog.at_level(logging.INFO, logger="drake"):
        with without_server_line():
            logger.info(f"{SERVER_LINE} at http://localhost:7000")
            logger.warning("another message")
        logger.info(f"{SERVER_LINE} at http://localhost:7001")   # outside: kept
    assert [r.getMessage() for r in caplog.records] == [
        "another message", f"{SERVER_LINE} at http://localhost:7001"]
