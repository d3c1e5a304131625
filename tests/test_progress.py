"""The one progress display of runs and sweeps: a bar on a terminal, lines otherwise."""

import io
import math
import sys

from drake_mm.common.progress import ProgressDisplay, format_duration
from drake_mm.pipeline.simulation import RunProgress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_format_duration_by_hand():
    assert format_duration(42.4) == "42s"
    assert format_duration(65) == "1m05s"
    assert format_duration(3600) == "60m00s"
    assert format_duration(None) == "?" and format_duration(math.inf) == "?"


def test_a_display_off_a_terminal_draws_no_bar_and_writes_lines():
    stream = io.StringIO()
    d = ProgressDisplay(10, stream=stream)
    assert not d.has_bar
    d.advance_to(5)                      # nothing without a bar
    d.write("a line")
    d.close()
    assert stream.getvalue() == "a line\n"


def test_a_display_on_a_terminal_draws_a_bar_and_writes_above_it():
    stream = Terminal()
    d = ProgressDisplay(4, stream=stream, unit="run")
    assert d.has_bar
    d.advance_to(3, postfix="failed 1")
    d.write("a message")
    d.close()
    text = stream.getvalue()
    assert "3/4" in text and "failed 1" in text and "a message\n" in text


def test_a_run_shows_lines_off_a_terminal_and_a_bar_on_one(monkeypatch):
    plain = io.StringIO()
    monkeypatch.setattr(sys, "stderr", plain)
    shown = RunProgress("demo", 20.0, True)
    shown.update(5.0)
    shown.note(6.0, "an obstacle appears")
    shown.close()
    lines = plain.getvalue().splitlines()
    assert lines[0].startswith("  [demo] t =    5.0 / 20.0 s   wall ")
    assert lines[1] == "  [demo] t =    6.0 s: an obstacle appears"

    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    shown = RunProgress("demo", 20.0, True)
    shown.update(10.0)
    shown.close()
    assert "50%" in term.getvalue() and "10.0/20.0 s simulated" in term.getvalue()

    quiet = Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    shown = RunProgress("demo", 20.0, False)
    shown.update(10.0)
    shown.note(10.0, "nothing shown")
    shown.close()
    assert quiet.getvalue() == ""
