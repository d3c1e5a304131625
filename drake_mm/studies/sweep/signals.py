"""Stop signals of a sweep's own process.

This module holds :class:`SweepInterrupted` (what SIGTERM and SIGHUP raise while a
sweep or a ``drake-mm run --jobs`` batch runs), the context manager
:func:`signals_interrupt` that installs that handler in the main thread, and
:func:`interrupt_reason`, the short text ("Ctrl-C", "SIGTERM") a batch reports for
either kind of interruption.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["SweepInterrupted", "interrupt_reason", "signals_interrupt"]


class SweepInterrupted(BaseException):
    """SIGTERM / SIGHUP while a sweep runs (Ctrl-C is KeyboardInterrupt)."""


def interrupt_reason(err) -> str:
    """What interrupted a batch: "Ctrl-C" for a KeyboardInterrupt, else the signal's
    name carried by :class:`SweepInterrupted`."""
    return "Ctrl-C" if isinstance(err, KeyboardInterrupt) else (str(err) or "signal")


# Apart from pipeline.stop_signals (holds signals over a run's write): sweep stores are
# staged.
@contextlib.contextmanager
def signals_interrupt():
    """SIGTERM and SIGHUP raise :class:`SweepInterrupted` in the main thread while
    inside (Ctrl-C raises KeyboardInterrupt as usual); nothing off the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise SweepInterrupted(signal.Signals(signum).name)

    old = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
