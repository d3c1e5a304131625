"""Counting and timing the Python LeafSystems' callbacks inside a simulation.

``with SystemProfiler() as prof: ...build and simulate...`` wraps the calc, update,
check (periodic publish) and derivative methods of drake_mm's LeafSystem classes
(:data:`CLASSES`; the run's monitors, which live above this layer, can be passed in
as ``SystemProfiler(CLASSES + (...))``) (the wrapping must be in
place when the systems are built: ports keep the bound methods they were declared
with), then ``prof.table()`` gives, per system, the number of calls and the wall
time spent inside them.  Hand-written LeafSystems are labelled by their class; the
Python implementation of a law block (``PythonLawSystem``, one class for all blocks)
by its block's name, e.g. ``low_level_velocity_loops``.  C++ blocks (the "symbolic"
implementation) are not seen here.
"""

import collections
import functools
import time

from drake_mm.common.law_blocks import PythonLawSystem
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.range_sensor import RangeSensor
from drake_mm.control.systems.references import PathReference, TrajectoryReference
from drake_mm.control.systems.safety_layer import SafetyFilter

#: The hand-written LeafSystems, and the one class of every law block's Python
#: implementation (the dynamic compensator, the impedance filter, the robot's
#: low-level loops and odometry/encoders when built with implementation="python").
CLASSES = (KinematicController, RangeSensor, TrajectoryReference,
           PathReference, SafetyFilter, PythonLawSystem)

#: Methods that return a calc callback at construction (the callback is what is timed).
FACTORIES = ("_make_calc",)


def _callbacks(cls):
    """(name, method, is_factory) of the callbacks of ``cls`` to time."""
    for name, fn in vars(cls).items():
        if not callable(fn):
            continue
        if name.startswith(("_Calc", "_Update", "_Check", "_Reset")) \
                or name == "DoCalcTimeDerivatives":
            yield name, fn, False
        elif name in FACTORIES:
            yield name, fn, True


def _label(system) -> str:
    if isinstance(system, PythonLawSystem):
        return system.block.name
    return type(system).__name__


class SystemProfiler:
    """Context manager: counts and times the Python callbacks of drake_mm's systems."""

    def __init__(self, classes=CLASSES):
        self._classes = classes
        self._saved = []
        self.calls = collections.Counter()
        self.seconds = collections.Counter()
        self.callback_calls = collections.Counter()   # (label, callback name) -> calls

    def __enter__(self):
        for cls in self._classes:
            for name, fn, factory in list(_callbacks(cls)):
                self._saved.append((cls, name, fn))
                wrapped = self._wrap_factory(fn) if factory else self._wrap_method(fn)
                setattr(cls, name, wrapped)
        return self

    def __exit__(self, *exc):
        for cls, name, fn in self._saved:
            setattr(cls, name, fn)
        self._saved.clear()
        return False

    def _timed(self, label, fn):
        """``fn`` counted and timed under ``label`` (or the label of its first argument)."""
        calls, seconds, by_callback = self.calls, self.seconds, self.callback_calls
        clock = time.perf_counter
        name = getattr(fn, "__name__", "calc")

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                key = label if label is not None else _label(args[0])
                seconds[key] += clock() - start
                calls[key] += 1
                by_callback[key, name] += 1
        return wrapper

    def _wrap_method(self, fn):
        """A callback method ``fn(system, ...)``, timed under the system's label."""
        return self._timed(None, fn)

    def _wrap_factory(self, fn):
        """A method returning a callback: the callback it returns is timed."""
        @functools.wraps(fn)
        def factory(system, *args, **kwargs):
            return self._timed(_label(system), fn(system, *args, **kwargs))
        return factory

    def table(self) -> dict:
        """{label: {"calls": n, "seconds": s, "us_per_call": ..., "callbacks": {name: n}}}
        (label: see the module; ``callbacks``: the calls of each callback, e.g. the
        periodic update ``_Update`` and the output ports' ``calc``).  A callback's time
        includes what it evaluates upstream (input ports of other Python systems)."""
        return {k: {"calls": self.calls[k], "seconds": round(self.seconds[k], 4),
                    "us_per_call": round(1e6 * self.seconds[k] / self.calls[k], 1),
                    "callbacks": {name: n for (label, name), n in
                                  sorted(self.callback_calls.items()) if label == k}}
                for k in sorted(self.calls, key=lambda k: -self.seconds[k])}
