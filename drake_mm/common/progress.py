"""Progress on a stream, shared by a run and a sweep: a tqdm bar or plain lines.

:class:`ProgressDisplay` draws a tqdm bar when its stream is a terminal (or when asked)
and otherwise leaves its owner to print plain lines; a message written while a bar is
drawn goes above the bar, not through it.  What is counted is the owner's: a run counts
simulated seconds (:class:`drake_mm.pipeline.simulation.RunProgress`), a sweep its runs
(:class:`drake_mm.studies.sweep.progress.Progress`).  :func:`format_duration` is the
``1m05s`` text of both.
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["ProgressDisplay", "format_duration"]


def format_duration(seconds) -> str:
    """``42s``, ``1m05s``; ``?`` for None or a non-finite number."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    seconds = round(seconds)
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


class ProgressDisplay:
    """A tqdm bar of ``total`` on ``stream``, or no bar (the owner prints lines).

    Parameters
    ----------
    total : what the bar counts to (a bar of 0 is never drawn).
    bar : True (a bar), False (no bar), None (a bar when ``stream`` is a terminal).
    stream : where to write (default: ``sys.stderr`` at construction).
    **tqdm_args : passed to ``tqdm`` (``desc``, ``unit``, ``bar_format``).

    Attributes
    ----------
    stream : the stream written to.
    start : ``time.perf_counter()`` at construction (:meth:`elapsed`).
    """

    def __init__(self, total, *, bar=None, stream=None, **tqdm_args):
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        if bar is None:
            bar = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = None
        if bar and total:
            from tqdm import tqdm

            self._bar = tqdm(total=total, file=self.stream, dynamic_ncols=True, **tqdm_args)

    @property
    def has_bar(self) -> bool:
        """Whether a bar is drawn (else the owner prints its own lines)."""
        return self._bar is not None

    def elapsed(self) -> float:
        """Wall seconds since construction."""
        return time.perf_counter() - self.start

    def advance_to(self, n: float, postfix: str | None = None) -> None:
        """Move the bar to ``n`` (with ``postfix`` after it); nothing without a bar."""
        if self._bar is None:
            return
        if postfix is not None:
            self._bar.set_postfix_str(postfix, refresh=False)
        self._bar.update(n - self._bar.n)

    def write(self, text: str) -> None:
        """``text`` as a line of its own (above the bar when there is one)."""
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar (nothing without one)."""
        if self._bar is not None:
            self._bar.close()
