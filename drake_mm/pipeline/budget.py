"""What a run costs the machine, estimated from its scenario before it runs.

:func:`estimate_run` works out a run's :class:`RunEstimate` by arithmetic alone (no model
is built): the logged samples and the size of ``log.npz`` (every array of
:mod:`drake_mm.analysis.log_schema`), the peak memory (:data:`BASE_RUN_BYTES` +
:data:`LOG_MEMORY_FACTOR` x the log) and the wall time at a stated real-time factor
(:data:`ASSUMED_RTF`, scaled by the step and the integration scheme).  On it:

- :func:`check_run_time`: a warning past :data:`WARN_WALL_S`, refused past
  :data:`MAX_WALL_S` unless forced;
- ``_check_memory``: the run's memory within what the machine has available
  (:func:`available_memory_bytes`);
- ``_check_event_periods``: every periodic event (``log_period``, ``controller.period``,
  ``sensor.period``, ``guards.check_period``, ``faults.noise.period``) no shorter than the
  plant step.

The last two are part of :func:`drake_mm.pipeline.validation.check_scenario`.  Every
refusal is a :class:`~drake_mm.pipeline.scenario.ScenarioError` naming the field.  The
module also holds the messages' number formatting (``_fmt``, ``_bytes``, ``_duration``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np

from drake_mm.analysis.log_schema import SIGNALS
from drake_mm.common.checks import value_text as _fmt
from drake_mm.pipeline.scenario import ScenarioError

__all__ = [
    "RunEstimate",
    "estimate_run",
    "available_memory_bytes",
    "check_run_time",
    "ASSUMED_RTF",
    "SINGLE_STAGE_SCHEMES",
    "MULTI_STAGE_COST",
    "WARN_WALL_S",
    "MAX_WALL_S",
    "BASE_RUN_BYTES",
    "LOG_MEMORY_FACTOR",
]

#: Conservative real-time factors (simulated s per wall s) of a run at the paper's
#: 1 ms plant step, by ``implementation`` (ours: about half of what
#: benchmarks/closed_loop.py prints on a 2-core x86_64 machine, so that estimates err long).
ASSUMED_RTF = {"symbolic": 4.0, "python": 1.5}
#: Integration schemes that cost about one plant-rate evaluation per step; the others
#: are counted :data:`MULTI_STAGE_COST` times as expensive (ours).
SINGLE_STAGE_SCHEMES = ("explicit_euler", "semi_explicit_euler")
MULTI_STAGE_COST = 3.0
#: Estimated wall time (s) past which a run is announced with a warning (ours: 1 h) ...
WARN_WALL_S = 3600.0
#: ... and past which it is refused unless forced (ours: 24 h).
MAX_WALL_S = 86400.0
#: Memory of a run apart from its log (bytes; ours: above the peak resident size of a
#: paper run with figures).
BASE_RUN_BYTES = 300e6
#: Peak memory of a run per byte of its log (ours: the logger's storage grows by
#: doubling, and the log is copied when it is collected and drawn).
LOG_MEMORY_FACTOR = 3.0


# ----------------------------------------------------------------------------
# formatting
# ----------------------------------------------------------------------------
def _bytes(n: float) -> str:
    if not math.isfinite(n):
        return "unbounded"
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "forever"
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.3g} s"


def _event_periods(sc):
    """(field, period) of every periodic event of a run."""
    periods = [("log_period", sc.log_period), ("controller.period", sc.controller.period),
               ("sensor.period", sc.sensor.period),
               ("guards.check_period", sc.guards.check_period)]
    noise = sc.faults.noise
    if len(noise.q_sigma) or len(noise.v_sigma):
        periods.append(("faults.noise.period", noise.period))
    return periods


def _check_event_periods(sc, est) -> None:
    step = sc.robot.time_step
    for where, period in _event_periods(sc):
        if period < step * (1 - 1e-9):
            cost = ""
            if where == "log_period":
                cost = (f"; the log would hold {est.samples:.3g} samples, "
                        f"{_bytes(est.log_bytes)}")
            raise ScenarioError(
                f"{where} = {_fmt(period)} s: shorter than the plant step robot.time_step "
                f"= {_fmt(step)} s (the state changes once per step, and each event "
                f"forces the simulator to stop{cost}); allowed: >= robot.time_step")


# ----------------------------------------------------------------------------
# what a run costs the machine
# ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class RunEstimate:
    """What a run will take, estimated from the scenario before it runs.

    Attributes
    ----------
    samples : logged samples (duration / log_period + 1).
    values_per_sample : numbers per sample in ``log.npz`` (every array of
        :mod:`drake_mm.analysis.log_schema`, arm_points and t included).
    log_bytes : size of ``log.npz`` (8 bytes per number).
    memory_bytes : peak memory of the run: :data:`BASE_RUN_BYTES` +
        :data:`LOG_MEMORY_FACTOR` x ``log_bytes``.
    steps : simulator steps (duration / the shorter of the plant step and the
        integrator's largest step).
    wall_s : wall time at :data:`ASSUMED_RTF` (scaled by the step and the integration
        scheme; at least duration / target_realtime_rate when that is set).
    """

    samples: float
    values_per_sample: int
    log_bytes: float
    memory_bytes: float
    steps: float
    wall_s: float

    def describe(self) -> str:
        """One line: samples, log size, memory, wall time."""
        return (f"{self.samples:.3g} samples of {self.values_per_sample} values "
                f"(log.npz {_bytes(self.log_bytes)}), peak memory about "
                f"{_bytes(self.memory_bytes)}, about {_duration(self.wall_s)} wall")


def _shape_size(shape: str, na: int) -> tuple[bool, int]:
    """(per sample?, numbers) of a log_schema shape text like '(N, 3+na)', '(2+na,)'."""
    dims = [d.strip() for d in shape.strip("()").split(",") if d.strip()]
    per_sample = bool(dims) and dims[0] == "N"
    size = 1
    for d in dims[1:] if per_sample else dims:
        size *= sum(na if term.strip() == "na" else int(term) for term in d.split("+"))
    return per_sample, size


def estimate_run(scenario, na: int | None = None) -> RunEstimate:
    """The :class:`RunEstimate` of ``scenario`` (``na``: arm joints; default from
    ``initial_q``).  Only arithmetic: no model is built."""
    sc = scenario
    na = len(sc.initial_q) - 3 if na is None else na
    problem = sc.reference.problem
    values = 0
    for sig in SIGNALS:
        if sig.source is not None and not sig.logged_in(problem):
            continue
        per_sample, size = _shape_size(sig.shape, na)
        values += size if per_sample else 0
    samples = math.floor(sc.duration / sc.log_period) + 1 if sc.log_period > 0 else math.inf
    log_bytes = 8.0 * values * samples
    step = min(sc.robot.time_step, sc.simulator.max_step_size)
    steps = sc.duration / step
    rtf = ASSUMED_RTF.get(sc.implementation, min(ASSUMED_RTF.values()))
    scheme = 1.0 if sc.simulator.integration_scheme in SINGLE_STAGE_SCHEMES         else MULTI_STAGE_COST
    wall = sc.duration / rtf * max(1.0, 1e-3 / step) * scheme
    if sc.simulator.target_realtime_rate > 0:
        wall = max(wall, sc.duration / sc.simulator.target_realtime_rate)
    return RunEstimate(samples=float(samples), values_per_sample=values, log_bytes=log_bytes,
                       memory_bytes=BASE_RUN_BYTES + LOG_MEMORY_FACTOR * log_bytes,
                       steps=steps, wall_s=wall)


def available_memory_bytes() -> float | None:
    """Memory this process can still use (bytes), or None if the machine does not say.

    The smallest of the kernel's MemAvailable (``/proc/meminfo``) and the room left
    under a cgroup (container) memory limit; ``os.sysconf`` where there is no /proc.
    """
    candidates = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    candidates.append(float(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max",
                                    "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            limit = Path(limit_file).read_text().strip()
            usage = float(Path(usage_file).read_text().strip())
        except (OSError, ValueError):
            continue
        if limit != "max" and float(limit) < 2 ** 60:
            candidates.append(max(0.0, float(limit) - usage))
    if not candidates:
        try:
            candidates.append(float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")))
        except (ValueError, OSError, AttributeError):
            return None
    return min(candidates)


def _check_memory(sc, est) -> None:
    available = available_memory_bytes()
    if available is None or est.memory_bytes <= available:
        return
    raise ScenarioError(
        f"log_period = {_fmt(sc.log_period)} s, duration = {_fmt(sc.duration)} s: the run "
        f"would need about {_bytes(est.memory_bytes)} of memory ({est.samples:.3g} logged "
        f"samples of {est.values_per_sample} values, log.npz {_bytes(est.log_bytes)}), "
        f"more than the {_bytes(available)} this machine has available; use a longer "
        "log_period or a shorter duration", field="log_period")


def check_run_time(scenario, estimate: RunEstimate | None = None, *,
                   force: bool = False) -> str | None:
    """Refuse a run that would take longer than :data:`MAX_WALL_S` at the assumed
    speed, unless ``force``; return a warning for one longer than :data:`WARN_WALL_S`.

    Returns
    -------
    The warning text, or None.

    Raises
    ------
    ScenarioError
        Naming ``duration`` (or the step that makes the run slow) and the estimate.
    """
    est = estimate if estimate is not None else estimate_run(scenario)
    if est.wall_s <= WARN_WALL_S:
        return None
    sc = scenario
    what = (f"duration = {_fmt(sc.duration)} s: the run would take about "
            f"{_duration(est.wall_s)} of wall time ({est.steps:.3g} simulator steps of "
            f"{_fmt(min(sc.robot.time_step, sc.simulator.max_step_size))} s at an assumed "
            f"real-time factor of {_fmt(ASSUMED_RTF.get(sc.implementation, 1.5))} for "
            f"implementation {sc.implementation!r} at a 1 ms step")
    if sc.simulator.target_realtime_rate > 0:
        what += f", simulator.target_realtime_rate = {_fmt(sc.simulator.target_realtime_rate)}"
    what += ")"
    if est.wall_s > MAX_WALL_S and not force:
        raise ScenarioError(f"{what}; refused past {_duration(MAX_WALL_S)} (--force runs it "
                            "anyway)", field="duration")
    return what
