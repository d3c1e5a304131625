"""What a sweep shows while it runs, on stderr.

This module holds :class:`ExpansionProgress` (the expansion and checking of a large
sweep's runs, a line every few seconds once it takes long) and :class:`Progress` (the
runs of a batch: done, failed and the ETA, as a tqdm bar on a terminal or one plain
line per run, drawn by :class:`drake_mm.common.progress.ProgressDisplay`, the display
a single run's progress uses too).
"""

from __future__ import annotations

import math
import sys
import time

from drake_mm.common.progress import ProgressDisplay, format_duration
from drake_mm.studies.sweep.results import FAILED

__all__ = ["EXPANSION_EVERY_S", "EXPANSION_QUIET_S", "ExpansionProgress", "Progress"]

#: Seconds of a sweep's expansion before its progress is shown, and between lines.
EXPANSION_QUIET_S, EXPANSION_EVERY_S = 5.0, 10.0


class ExpansionProgress:
    """The expansion of a large sweep on stderr: nothing for the first
    :data:`EXPANSION_QUIET_S` seconds, then a line every :data:`EXPANSION_EVERY_S`
    (``PROG: expanding and checking the runs: K of N, T s, about R left``) and one
    when it is done, so that a sweep of many runs is never silent for minutes.

    Parameters
    ----------
    prog : the command's name at the start of each line.
    stream : where the lines go (default stderr).
    clock : the time source (seconds).
    """

    def __init__(self, prog: str = "drake-mm sweep", stream=None, clock=time.monotonic):
        self._prog, self._stream, self._clock = prog, stream, clock
        self._start = clock()
        self._next = self._start + EXPANSION_QUIET_S
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        now = self._clock()
        if done < total and now < self._next:
            return
        if done >= total and not self.shown:
            return
        self._next = now + EXPANSION_EVERY_S
        self.shown = True
        elapsed = now - self._start
        left = elapsed / done * (total - done) if done else math.inf
        tail = "done" if done >= total else f"about {format_duration(left)} left"
        print(f"{self._prog}: expanding and checking the runs: {done} of {total}, "
              f"{format_duration(elapsed)}, {tail}",
              file=self._stream if self._stream is not None else sys.stderr, flush=True)


class Progress:
    """Runs done / failed / ETA: a tqdm bar on a terminal, else one plain line per run.

    Parameters
    ----------
    total : runs to run in this call.
    bar : True (a bar), False (plain lines), None (a bar when ``stream`` is a
        terminal) or "off" (nothing per run; messages still written).
    stream : where to write (default stderr).
    """

    def __init__(self, total: int, *, bar=None, stream=None, label="runs"):
        self.total, self.done, self.failed = total, 0, 0
        self.quiet = bar == "off"
        self._display = ProgressDisplay(total, bar=False if self.quiet else bar,
                                        stream=stream, unit="run", desc=label)
        self.stream = self._display.stream

    def eta(self):
        """Wall seconds left at the mean pace so far (None before the first run)."""
        if not self.done:
            return None
        return self._display.elapsed() / self.done * (self.total - self.done)

    def update(self, row: dict) -> None:
        """One more run ended, as ``row`` (its results row)."""
        self.done += 1
        self.failed += row["status"] in FAILED
        if self._display.has_bar:
            self._display.advance_to(self.done, postfix=f"failed {self.failed}")
            return
        if self.quiet:
            return
        status = row["status"]
        if status != "complete":
            status += f": {row.get('stopped_because', '')}"
        wall = f", {row['wall_s']:.1f} s" if row.get("wall_s") is not None else ""
        retry = "".join(f", {label} {row[k]}x" for k, label in
                        (("attempts", "on workers"), ("tries", "tried"))
                        if (row.get(k) or 1) > 1)
        print(f"[{self.done}/{self.total}] {row['run_id']} {status}{wall}{retry} | done "
              f"{self.done}, failed {self.failed}, ETA {format_duration(self.eta())}",
              file=self.stream, flush=True)

    def write(self, text: str) -> None:
        """A message of its own line (above the bar when there is one)."""
        self._display.write(text)

    def close(self) -> None:
        """End the bar (nothing without one)."""
        self._display.close()
