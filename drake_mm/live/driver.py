"""The loop of a live run: real time, the page's buttons, and what the run writes.

:class:`LiveRun` is handed to :func:`drake_mm.pipeline.run.run_scenario` (``live=``):
the run is then a normal run (its folder's lock, the staging folder, the log, the
summary and the figures), whose diagram has the live ``reference`` block and the
obstacle pool, and whose simulation is :meth:`LiveRun.advance`:

- the simulator is paced at ``rate`` times real time (``Simulator.
  set_target_realtime_rate``; 0: as fast as it goes), advanced in steps of
  :data:`STEP` simulated seconds; after each step the loop's buttons are read
  (:meth:`~drake_mm.live.interactions.Interactions.presses`) and acted on at that
  step's time (recorded with it, so a replay acts at the same instant);
- ``pause`` holds the simulation until ``resume`` (the page stays live; a script's
  pause takes no simulated time and is only recorded); ``reset`` puts every block's
  state back as it was at t = 0 but the reference's (whose problem restarts) and the
  scene's (the dropped obstacles stay), the simulated time going on; ``drop_obstacle``
  and ``clear_obstacles`` move obstacles of the pool (:mod:`drake_mm.live.obstacles`);
- the run ends at its duration, at ``stop``, or at a first stop signal (Ctrl-C,
  SIGTERM, SIGHUP), which a live run takes as its normal end: the log, the summary and
  the figures are written as at the end of its duration.  A contact (with
  ``guards.on_collision: stop``), a blocked safety layer or a guard ends it as any run.

The summary has ``live: true``, ``live_run`` (how it ended, the pacing, the time
paused), ``interactions`` (every slider change and button press, with its time) and
``dropped_obstacles``; ``interactions.yaml`` in the run's folder is the same record as a
script (``--script`` replays it).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from drake_mm.common import atomic
from drake_mm.live.controls import ScriptEvent, script_text
from drake_mm.live.obstacles import ObstaclePool, forget_scans, with_obstacle_pool
from drake_mm.live.scene import LiveScene
from drake_mm.pipeline.simulation import prepare_run
from drake_mm.pipeline.stop_signals import StopSignal, consume_stop_signal

#: Simulated seconds between two readings of the loop's buttons.
STEP = 0.02
#: Wall seconds between two readings of the buttons while paused.
PAUSED_POLL = 0.05
#: Simulated seconds between two drains of the command-limit loggers.
DRAIN_EVERY = 1.0


class LiveRun:
    """A live run of ``scenario`` (see the module docstring).

    Parameters
    ----------
    scenario : the checked :class:`~drake_mm.schema.Scenario` (its ``duration`` ends
        the run); the obstacle pool is added to a copy of it.
    interactions : an :class:`~drake_mm.live.interactions.Interactions` source.
    reference : the :class:`~drake_mm.live.reference.LiveReference` reading it.
    meshcat : the page's Meshcat, or None (headless).
    rate : target real-time rate (1.0: real time; 0: as fast as possible).
    wait_for_page : with a page, hold the start until a browser has connected.
    log : called with each line to tell the user (default: stderr).
    """

    def __init__(self, scenario, interactions, reference, *, meshcat=None,
                 rate: float = 1.0, wait_for_page: bool = False, log=None):
        if not (math.isfinite(rate) and rate >= 0):
            raise ValueError(f"rate = {rate!r}: must be >= 0 (0: as fast as possible)")
        self.scenario = scenario
        self.interactions = interactions
        self.reference = reference
        self.meshcat = meshcat
        self.rate = float(rate)
        self.wait_for_page = wait_for_page
        self._log = log or (lambda text: print(f"drake-mm: {text}", file=sys.stderr,
                                               flush=True))
        self.run = self.pool = self.scene = None
        self.ended_by = None
        self.paused_s = self.waited_s = 0.0
        self.blocked_before_reset = []
        self.rtf_running = None

    # -- the run's diagram ------------------------------------------------------------
    def prepare(self):
        """The run's diagram: the scenario with the obstacle pool, the live reference,
        Meshcat (with a page); returns the
        :class:`~drake_mm.pipeline.simulation.RunDiagram`."""
        # The page moves obstacles and resets the state: the collision checks run at
        # every sample on the run's own scene graph (pipeline.collisions, per step).
        self.run = prepare_run(with_obstacle_pool(self.scenario), meshcat=self.meshcat,
                               reference=self.reference, collision_checks="per_step")
        self.pool = ObstaclePool(self.run.station, len(self.scenario.obstacles))
        if self.meshcat is not None:
            self.scene = LiveScene(self.meshcat, self.run, self.reference)
        return self.run

    # -- the simulation ---------------------------------------------------------------
    def advance(self, simulator, events, shown, drain) -> None:
        """Run the simulation to the end of the live run (``simulate``'s ``advance``)."""
        context = simulator.get_mutable_context()
        start_state = context.Clone()
        duration = self.scenario.duration
        events = list(events)
        paused = False
        k = 0
        next_drain = next_note = 0.0
        loop_start = t_start = None
        try:
            if self.wait_for_page and self.meshcat is not None:
                self._wait_for_page()
            simulator.set_target_realtime_rate(self.rate)
            simulator.ResetStatistics()
            loop_start, t_start = time.perf_counter(), context.get_time()
            while True:
                t = context.get_time()
                if t >= duration - 1e-12:
                    self.ended_by = f"its duration ({duration:g} s)"
                    break
                k += 1
                t_next = min(k * STEP, duration)
                while events and events[0][0] <= t_next:
                    t_event, apply, what = events.pop(0)
                    simulator.AdvanceTo(t_event)
                    apply(context)
                    shown.note(t_event, what)
                simulator.AdvanceTo(t_next)
                t = context.get_time()
                if t >= next_drain:
                    drain()
                    next_drain = t + DRAIN_EVERY
                if t >= next_note:
                    shown.update(t)
                    next_note = t + 5.0
                for press in self.interactions.presses(t):
                    self.interactions.record(ScriptEvent(t=t, press=press))
                    if press == "stop":
                        self.ended_by = f"the page's stop button at t = {t:.3f} s"
                        break
                    if press == "pause" and self.interactions.interactive:
                        paused = True
                    elif press == "resume":
                        paused = False
                    else:
                        self._act(press, context, start_state)
                if self.ended_by is not None:
                    break
                if paused:
                    paused = self._hold(context, start_state)
                    if self.ended_by is not None:
                        break
                    simulator.ResetStatistics()     # pace real time from here on
                if self.scene is not None:
                    self.scene.update(context, rtf=self._rtf(simulator), paused=False,
                                      standing=len(self.pool.standing()))
        except KeyboardInterrupt as err:  # a first stop signal: the live run's end
            name = err.name if isinstance(err, StopSignal) else "SIGINT (Ctrl-C)"
            self.ended_by = f"{name} at t = {context.get_time():.3f} s"
            consume_stop_signal()
        finally:
            if loop_start is not None:
                running = time.perf_counter() - loop_start - self.paused_s
                self.rtf_running = ((context.get_time() - t_start) / running
                                    if running > 0 else None)
            drain()
            if self.meshcat is not None:
                self.interactions_off()

    def interactions_off(self) -> None:
        """Take the controls off the page once the run ends (the scene stays)."""
        remove = getattr(self.interactions, "remove", None)
        if remove is not None:
            remove()

    @staticmethod
    def _rtf(simulator):
        rate = simulator.get_actual_realtime_rate()
        return rate if math.isfinite(rate) and rate > 0 else None

    def _wait_for_page(self) -> None:
        self._log(f"waiting for a browser at {self.meshcat.web_url()} (Ctrl-C ends the "
                  "run)")
        start = time.perf_counter()
        while self.meshcat.GetNumActiveConnections() == 0:
            time.sleep(PAUSED_POLL)
        self.waited_s += time.perf_counter() - start

    def _hold(self, context, start_state) -> bool:
        """Paused: serve the buttons until resume (False) or stop."""
        start = time.perf_counter()
        t = context.get_time()
        self._log(f"paused at t = {t:.2f} s")
        try:
            while True:
                if self.scene is not None:
                    self.scene.update(context, rtf=None, paused=True,
                                      standing=len(self.pool.standing()), force=True)
                for press in self.interactions.presses(t):
                    self.interactions.record(ScriptEvent(t=t, press=press))
                    if press == "resume":
                        self._log(f"resumed at t = {t:.2f} s")
                        return False
                    if press == "stop":
                        self.ended_by = f"the page's stop button at t = {t:.3f} s"
                        return False
                    if press != "pause":
                        self._act(press, context, start_state)
                time.sleep(PAUSED_POLL)
        finally:
            self.paused_s += time.perf_counter() - start

    def _act(self, press: str, context, start_state) -> None:
        """A button that changes the run: reset, drop, clear."""
        t = context.get_time()
        station = self.run.station
        if press == "reset":
            self._reset(context, start_state)
            self._log(f"t = {t:.2f} s: reset (the robot back at its start)")
        elif press == "drop_obstacle":
            q = station.diagram.GetOutputPort("q").Eval(
                station.diagram.GetMyContextFromRoot(context))
            placed = self.pool.drop_ahead(context, np.asarray(q))
            if placed is None:
                self._log(f"t = {t:.2f} s: not dropped: all {len(self.pool.placements)} "
                          "obstacles of the pool stand (clear them first)")
            else:
                x, y = placed.obstacle.position
                self._log(f"t = {t:.2f} s: obstacle_{placed.index} dropped at "
                          f"({x:.2f}, {y:.2f}) m")
        elif press == "clear_obstacles":
            n = self.pool.clear(context)
            forget_scans(station.safety_filter)
            self._log(f"t = {t:.2f} s: {n} obstacle(s) cleared")

    def _reset(self, context, start_state) -> None:
        """Every state as at t = 0, but the reference's (restarted) and the time."""
        ref_context = self.reference.GetMyMutableContextFromRoot(context)
        kept = ref_context.get_discrete_state_vector().CopyToVector()
        if context.num_continuous_states():
            context.SetContinuousState(start_state.get_continuous_state_vector().CopyToVector())
        context.SetDiscreteState(start_state.get_discrete_state())
        for i in range(context.num_abstract_states()):
            context.get_mutable_abstract_state(i).SetFrom(start_state.get_abstract_state(i))
        ref_context.get_mutable_discrete_state_vector().SetFromVector(kept)
        self.reference.restart(ref_context, context.get_time())
        safety = self.run.station.safety_filter
        forget_scans(safety)
        if safety is not None and safety.blocked is not None:
            # Blocked, then reset before the run's end: the layer acts again from t = 0's
            # state; the block is kept in the summary (live_run's blocked_before_reset).
            self.blocked_before_reset.append(safety.blocked)
            safety.blocked = None

    # -- what the run writes ----------------------------------------------------------
    def events(self) -> list:
        """The interactions of the run: its state at t = 0, then each change, in time
        order."""
        recorded = sorted(self.interactions.events, key=lambda e: e.t)
        return self.interactions.initial_events() + recorded

    def summary(self) -> dict:
        """The live run's entries of summary.json."""
        return {
            "live": True,
            "live_run": {
                "ended_by": self.ended_by or "the simulation stopped (see stopped_because)",
                "interactive": bool(self.interactions.interactive),
                "target_real_time_rate": self.rate if self.rate > 0 else None,
                "real_time_factor_running": (None if self.rtf_running is None
                                             else round(self.rtf_running, 3)),
                "paused_s": round(self.paused_s, 3),
                "waited_for_page_s": round(self.waited_s, 3),
                "url": None if self.meshcat is None else self.meshcat.web_url(),
                "blocked_before_reset": self.blocked_before_reset,
            },
            "interactions": [e.as_dict() for e in self.events()],
            "dropped_obstacles": [p.as_dict() for p in self.pool.placements],
        }

    def write_files(self, folder) -> None:
        """``interactions.yaml``: the run's interactions as a script (atomic write)."""
        atomic.write_text(folder / "interactions.yaml", script_text(self.events()))

    def clearance(self, log, platform_shapes) -> np.ndarray:
        """The clearance to the obstacles dropped, at each logged sample."""
        return self.pool.clearance(log, platform_shapes)

    def obstacles(self) -> list:
        """The obstacles dropped during the run (for the figures)."""
        return self.pool.obstacles()


__all__ = ["LiveRun", "STEP"]
