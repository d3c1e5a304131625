"""Commands beyond the limits a robot accepts: counted, not clamped (summary.json).

Two commands of a run are checked against limits, sample by sample:

- ``v_ref`` (the compensator's output) against the robot's firmware limits
  (``robot.firmware_limits`` for u, omega and the joints' URDF velocity limits: what
  the firmware clamps it to), sampled at every plant step (``robot.time_step``).  What
  is counted is the compensator's demand ``v_ref_demand``: with
  ``compensator.anti_windup`` (the default) the v_ref it sends saturates at these same
  limits, so a sample counted here is one the compensator saturated;
- ``v_c`` (the kinematic controller's output) against ``controller.limits``, at the
  controller's period (it is held between its samples).

Each is logged by a C++ ``VectorLogSink`` at that period
(:func:`drake_mm.pipeline.simulation.add_run_systems`);
:func:`drake_mm.pipeline.simulation.simulate` hands the samples to a :class:`LimitEvents`
after every stretch of simulated time and clears the sink, so the memory does not grow
with the run's length.  Nothing is clamped by this: it only reports what the robot
would have been asked (or, for v_ref, what the compensator asked before its
saturation).
"""

from __future__ import annotations

import numpy as np
from drake_mm.common.checks import require


def channel_names(na: int) -> list[str]:
    """['u', 'omega', 'theta1_dot', ...] for a robot with ``na`` arm joints."""
    return ["u", "omega"] + [f"theta{i + 1}_dot" for i in range(na)]


class LimitEvents:
    """Samples of a command beyond its limits: count, first time, peak ratio, channel.

    Parameters
    ----------
    limits : (n,) positive limits of the n channels.
    channels : (n,) their names.
    period : s, the sampling period (reported).
    """

    def __init__(self, limits, channels, period: float):
        self.limits = np.asarray(limits, dtype=float)
        require(self.limits.ndim == 1 and np.all(self.limits > 0), limits)
        require(len(channels) == self.limits.size, (channels, limits))
        self.channels = list(channels)
        self.period = float(period)
        self.samples = 0
        self.count = 0
        self.first_time = None
        self.peak_ratio = 0.0
        self.peak_time = None
        self.peak_channel = None
        self._last_t = -np.inf

    def add(self, t, values) -> None:
        """Account for samples ``values`` (N, n) taken at times ``t`` (N,) (increasing;
        a sample at a time already seen, e.g. the forced publish at t = 0, is skipped)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        values = np.asarray(values, dtype=float).reshape(len(t), -1)
        keep = t > self._last_t
        keep[1:] &= t[1:] > t[:-1]
        t, values = t[keep], values[keep]
        if not len(t):
            return
        self._last_t = float(t[-1])
        ratio = np.abs(values) / self.limits                   # |command| / limit
        worst = np.max(ratio, axis=1)
        over = worst > 1.0
        self.samples += len(t)
        self.count += int(np.count_nonzero(over))
        if self.first_time is None and over.any():
            self.first_time = float(t[np.argmax(over)])
        k = int(np.argmax(worst))
        if worst[k] > self.peak_ratio:  # NaN never compares greater
            self.peak_ratio = float(worst[k])
            self.peak_time = float(t[k])
            self.peak_channel = self.channels[int(np.argmax(ratio[k]))]

    def summary(self) -> dict:
        """``{count, samples, sample_period_s, first_time, peak_ratio, peak_time,
        channel}``; ``first_time`` None when no sample was beyond the limits."""
        return {"count": self.count, "samples": self.samples,
                "sample_period_s": self.period, "first_time": self.first_time,
                "peak_ratio": self.peak_ratio, "peak_time": self.peak_time,
                "channel": self.peak_channel,
                "limits": [float(x) for x in self.limits]}


def describe_events(name: str, events: dict) -> str:
    """'v_ref beyond the firmware limits in 598 samples from t = 16.02 s, peak 32.0 x
    (omega)'; '' when there were none."""
    if not events or not events.get("count"):
        return ""
    return (f"{name} beyond the limits in {events['count']} of {events['samples']} "
            f"samples from t = {events['first_time']:.2f} s, peak "
            f"{events['peak_ratio']:.2f} x ({events['channel']})")
