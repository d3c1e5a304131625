"""Stop signals of runs and batches: SIGINT, SIGTERM and SIGHUP as a controlled stop.

The one signal module of the project.  A batch of runs on worker processes (a sweep,
``drake-mm run --jobs``) uses :func:`signals_interrupt` (SIGTERM and SIGHUP raise
:class:`SweepInterrupted`; its records are staged, so there is nothing to hold) and
:func:`interrupt_reason`; a run in this process uses the rest.

For a run, this module holds :func:`stop_signals` (the context manager that installs the handler,
:func:`on_stop_signal`), :class:`StopSignal` (what a first signal raises),
:class:`FinalWrite` (the state of a run's transaction that the handler reads),
:func:`exit_if_deferred`, :func:`received_signal` and :func:`consume_stop_signal`.

Inside :func:`stop_signals` (the command line's main thread) SIGINT, SIGTERM and SIGHUP
stop a run the way Ctrl-C does: the simulation stops at once (the handler raises
:class:`StopSignal`, a KeyboardInterrupt, in the next Python callback of the loop), the
log up to that moment and a summary with ``"complete": false`` and ``"stopped_because"``
naming the signal are written, and the summary's ``"signal"`` tells the caller not to
start further runs.  A signal during the build (before the simulation) writes a summary
saying what was being built; one while the run takes its folder (from the command line's
``[i/n] NAME`` line: the lock, the stale staging folders, the new staging folder) is
noted and stops the run the same way as soon as it can write its summary.  From the end
of the simulation until the run's folder is in place (the final write) a first signal is
held until the log and the summary are written (during the figures it stops the
figures); a second one is deferred until the final write ends, at most
:data:`DEFER_LIMIT_S`, then exits the process (status 128 + the signal's number) with
the run in place; a third signal, or the limit passed, exits at once with the old run
left as it was.  Outside it (a library call, e.g. from a worker thread) nothing is
installed and Ctrl-C in the main thread stops a simulation as before.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

from drake_mm.common import atomic

#: The signals :func:`stop_signals` turns into a controlled stop.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))


class StopSignal(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM, SIGHUP) received inside :func:`stop_signals`.

    Attributes
    ----------
    signum : the signal's number.
    name : its name ("SIGTERM").
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
        self.name = signal_name(signum)


def signal_name(signum: int) -> str:
    """'SIGTERM' for 15; SIGINT is 'SIGINT (Ctrl-C)'."""
    try:
        name = signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"
    return "SIGINT (Ctrl-C)" if name == "SIGINT" else name


#: Seconds a second stop signal during a run's final write waits for the write to end.
DEFER_LIMIT_S = 30.0


class _StopState:
    """What the handler of :func:`stop_signals` knows: the first signal received,
    whether a final write is under way (``hold``) and whether a first signal stops
    what is being written (``interruptible``: the figures), whether a run is taking
    its folder (``starting``: a first signal is noted, and stops the run once it can
    write a summary), the deferred second signal and the timer that bounds its
    wait."""

    def __init__(self):
        self.installed = False
        self.received: int | None = None
        self.hold = 0
        self.interruptible = False
        self.starting = False
        self.deferred: int | None = None
        self.timer = None

    def reset(self, installed: bool) -> None:
        if self.timer is not None:
            self.timer.cancel()
        self.installed, self.received, self.hold = installed, None, 0
        self.interruptible, self.starting = False, False
        self.deferred, self.timer = None, None


_STOP = _StopState()


def _exit_now(signum: int, why: str) -> None:
    """Leave the process at once (status 128 + signum), removing the temporary files
    being written; a staging folder not yet in place is left for the next run."""
    for tmp in list(atomic.WRITING):
        try:
            os.unlink(tmp)
        except OSError:
            pass
    try:
        os.write(2, f"drake-mm: {why}\n".encode())
    finally:
        os._exit(128 + signum)


def _deferred_too_long(signum: int) -> None:
    """The bound of a deferred signal (run by a timer thread)."""
    if _STOP.hold:
        _exit_now(signum, f"{signal_name(signum)}: the run's files were still being "
                          f"written after {DEFER_LIMIT_S:.0f} s: exiting (the run's folder "
                          "is left as it was before this run)")


def on_stop_signal(signum, frame):
    """The handler :func:`stop_signals` installs for :data:`STOP_SIGNALS`.

    A first signal raises :class:`StopSignal` (or, during a final write, is held or
    noted: see :class:`FinalWrite`); a second one during a final write is deferred until
    it ends (at most :data:`DEFER_LIMIT_S`); any other exits the process at once.

    Parameters
    ----------
    signum : the signal's number.
    frame : the interrupted frame (unused).
    """
    state = _STOP
    if state.received is None:
        state.received = signum
        if state.hold and state.starting:  # raised once the run can write its summary
            return
        if state.hold and not state.interruptible:  # once the log and summary are written
            os.write(2, f"drake-mm: {signal_name(signum)}: writing the log and the "
                        "summary first (a second signal exits once they are)\n".encode())
            return
        raise StopSignal(signum)
    if state.hold and state.deferred is None:  # the final write: finish it, then exit
        state.deferred = signum
        state.timer = threading.Timer(DEFER_LIMIT_S, _deferred_too_long, (signum,))
        state.timer.daemon = True
        state.timer.start()
        os.write(2, f"drake-mm: {signal_name(signum)} again: exiting once the run's files "
                    f"are written (at most {DEFER_LIMIT_S:.0f} s; a third signal exits at "
                    "once)\n".encode())
        return
    _exit_now(signum, f"{signal_name(signum)} again: exiting at once (the files already "
                      "in place are whole; a run not yet in place is left as it was "
                      "before it)")


@contextlib.contextmanager
def stop_signals():
    """Handle SIGINT, SIGTERM and SIGHUP as a controlled stop of the runs inside.

    Installed only in the main thread (signal handlers cannot be set elsewhere; a
    call from another thread leaves everything as it is).  A signal whose handling is
    ignored when this starts (``nohup``; SIGINT of a background job) stays ignored.
    """
    if threading.current_thread() is not threading.main_thread() or _STOP.installed:
        yield
        return
    previous = {}
    for signum in STOP_SIGNALS:
        handler = signal.getsignal(signum)
        if handler is signal.SIG_IGN:
            continue
        previous[signum] = handler
        signal.signal(signum, on_stop_signal)
    _STOP.reset(True)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        _STOP.reset(False)


class FinalWrite:
    """A run inside its transaction, from the build to the end of the ``with`` block
    (the run's folder in place).  Until :meth:`begin` (the build and the simulation) a
    first stop signal stops the run; from :meth:`begin` (the simulation has ended) it
    is held until the log and the summary are written.  A second signal, from the
    build on, is deferred until the run is in place (see :func:`stop_signals`): a
    first signal always ends in a written run, however soon the second follows it, and
    no moment between the simulation's end and the final write lets a signal through
    unhandled."""

    def __init__(self):
        self._held = False
        self._before = False

    def begin(self) -> None:
        """The simulation has ended: a first stop signal from here is held."""
        _STOP.interruptible = False

    def starting(self) -> None:
        """The run is taking its folder (lock, stale staging, the new staging folder): a
        first stop signal from here is noted and stops the run at :meth:`started`."""
        _STOP.starting = True

    def started(self) -> None:
        """The run can write its summary: a first stop signal noted since
        :meth:`starting` stops it now (raises :class:`StopSignal`), as one during the
        build does."""
        _STOP.starting = False
        if self._held and _STOP.received is not None:
            raise StopSignal(_STOP.received)

    @contextlib.contextmanager
    def interruptible(self):
        """A first stop signal inside stops it (the figures: they can be dropped)."""
        before = _STOP.interruptible
        _STOP.interruptible = True
        try:
            yield
        finally:
            _STOP.interruptible = before

    def __enter__(self):
        self._held, self._before = True, _STOP.interruptible
        _STOP.hold += 1
        _STOP.interruptible = True
        return self

    def __exit__(self, *exc):
        if self._held:
            self._held = False
            _STOP.hold -= 1
            _STOP.interruptible = self._before
            _STOP.starting = False
        return False


def exit_if_deferred() -> None:
    """A second signal deferred until the run's folder was in place: exit now."""
    signum = _STOP.deferred
    if signum is None or _STOP.hold:
        return
    if _STOP.timer is not None:
        _STOP.timer.cancel()
    sys.stdout.flush()
    print(f"drake-mm: {signal_name(signum)} again: the run's files are written; exiting",
          file=sys.stderr, flush=True)
    raise SystemExit(128 + signum)


def received_signal() -> int | None:
    """The stop signal received inside :func:`stop_signals`, or None."""
    return _STOP.received


def consume_stop_signal() -> None:
    """Take the stop signal received as the normal end of a run (a live run's Ctrl-C):
    its files, the figures too, are then written as at the end of its duration, and a
    next signal is a first one again."""
    _STOP.received = None


# ----------------------------------------------------------------------------
# a batch of runs on worker processes (sweeps, drake-mm run --jobs)
# ----------------------------------------------------------------------------
class SweepInterrupted(BaseException):
    """SIGTERM / SIGHUP while a batch runs (Ctrl-C is KeyboardInterrupt)."""


def interrupt_reason(err) -> str:
    """What interrupted a batch: "Ctrl-C" for a KeyboardInterrupt, else the signal's
    name carried by :class:`SweepInterrupted`."""
    return "Ctrl-C" if isinstance(err, KeyboardInterrupt) else (str(err) or "signal")


@contextlib.contextmanager
def signals_interrupt():
    """SIGTERM and SIGHUP raise :class:`SweepInterrupted` in the main thread while
    inside (Ctrl-C raises KeyboardInterrupt as usual); nothing off the main thread.  A
    signal whose handling is ignored when this starts (``nohup``) stays ignored, as in
    :func:`stop_signals`."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise SweepInterrupted(signal.Signals(signum).name)

    old = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
            old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h if h is not None else signal.SIG_DFL)
