"""The log schema is the one description of log.npz: station, logger, docs/usage.md."""

from pathlib import Path

from drake_mm.analysis.log_schema import SIGNALS, logged_signals, markdown_table

USAGE = Path(__file__).resolve().parents[1] / "docs" / "usage.md"


def test_docs_table_is_the_schema():
    assert markdown_table() in USAGE.read_text(), \
        "docs/usage.md's log.npz table differs from python -m drake_mm.analysis.log_schema"


def test_path_signals_only_for_path_following():
    names = {s.name for s in logged_signals("trajectory_tracking")}
    assert {"rho", "s"} & names == set()
    assert {"rho", "s"} <= {s.name for s in logged_signals("path_following")}
    # Arrays the run adds are not logged signals.
    assert {"t", "arm_points", "firmware_limits"} & names == set()
    assert len({s.name for s in SIGNALS}) == len(SIGNALS)
