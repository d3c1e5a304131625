"""Counting and timing the Python LeafSystems' callbacks inside a simulation.

``with SystemProfiler() as prof: ...build and simulate...`` wraps the calc, update
and derivative methods of drake_mm's LeafSystem classes (the wrapping must be in
place when the systems are built: ports keep the bound methods they were declared
with), then ``prof.table()`` gives, per system class, the number of calls and the
wall time spent inside them.  C++ blocks are not seen here.
"""

import collections
import functools
import time

from drake_mm.control.systems.dynamic_compensator import AdaptiveDynamicCompensator
from drake_mm.control.systems.impedance_filter import ImpedanceFilter, ObstacleRepulsion
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.range_sensor import RangeSensor
from drake_mm.control.systems.references import PathReference, TrajectoryReference
from drake_mm.robot.low_level_loops import LowLevelVelocityLoops
from drake_mm.robot.sensors import OdometryAndEncoders

CLASSES = (KinematicController, AdaptiveDynamicCompensator, ImpedanceFilter, ObstacleRepulsion,
           RangeSensor, TrajectoryReference, PathReference, LowLevelVelocityLoops,
           OdometryAndEncoders)


def _callbacks(cls):
    for name, fn in vars(cls).items():
        if callable(fn) and (name.startswith("_Calc") or name.startswith("_Update")
                             or name == "DoCalcTimeDerivatives"):
            yield name, fn


class SystemProfiler:
    """Context manager: counts and times the Python callbacks of drake_mm's systems."""

    def __init__(self, classes=CLASSES):
        self._classes = classes
        self._saved = []
        self.calls = collections.Counter()
        self.seconds = collections.Counter()

    def __enter__(self):
        for cls in self._classes:
            for name, fn in list(_callbacks(cls)):
                self._saved.append((cls, name, fn))
                setattr(cls, name, self._wrap(cls.__name__, fn))
        return self

    def __exit__(self, *exc):
        for cls, name, fn in self._saved:
            setattr(cls, name, fn)
        self._saved.clear()
        return False

    def _wrap(self, label, fn):
        calls, seconds = self.calls, self.seconds
        clock = time.perf_counter

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds[label] += clock() - start
                calls[label] += 1
        return wrapper

    def table(self) -> dict:
        """{class name: {"calls": n, "seconds": s, "us_per_call": ...}}."""
        return {k: {"calls": self.calls[k], "seconds": round(self.seconds[k], 4),
                    "us_per_call": round(1e6 * self.seconds[k] / self.calls[k], 1)}
                for k in sorted(self.calls, key=lambda k: -self.seconds[k])}
