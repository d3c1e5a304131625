"""Where a live run's interactions come from: the page (Meshcat) or a script.

Both sources answer the same three questions at a simulated time t, so the
``reference`` block and the run's loop read a script exactly as they read the page:

- :meth:`Interactions.sliders`: the sliders' values;
- :meth:`Interactions.problem`: the motion problem chosen and how many times a problem
  button was pressed (a trajectory restarts when chosen again);
- :meth:`Interactions.presses`: the loop's buttons pressed since the last question.

Each source also keeps the interactions as they took effect (:attr:`Interactions.events`,
:class:`~drake_mm.live.controls.ScriptEvent`, in the order they were recorded): written
as a script, they replay the run.
"""

from __future__ import annotations

import bisect

from drake_mm.common.checks import require
from drake_mm.live.controls import (
    BUTTONS,
    LOOP_BUTTONS,
    PROBLEM_BUTTONS,
    SLIDERS,
    Script,
    ScriptEvent,
)

#: problem (schema.PROBLEMS) -> its button.
BUTTON_OF_PROBLEM = {problem: button for button, problem in PROBLEM_BUTTONS.items()}


class Interactions:
    """The interface of both sources (see the module docstring).

    Parameters
    ----------
    initial : slider name -> value at t = 0.
    problem : the problem at t = 0 (a key of :data:`~drake_mm.live.controls.PROBLEM_BUTTONS`).
    """

    #: Whether the source is a person at a page (the run then paces real time).
    interactive = False

    def __init__(self, initial: dict, problem: str):
        require(set(initial) == set(SLIDERS), sorted(initial))
        require(problem in PROBLEM_BUTTONS, problem)
        self.initial = {name: float(initial[name]) for name in SLIDERS}
        self.initial_problem = problem
        self.events: list[ScriptEvent] = []

    def sliders(self, t: float) -> dict:
        """slider name -> value (m) at simulated time ``t``."""
        raise NotImplementedError

    def problem(self, t: float) -> tuple[str, int]:
        """(button of the problem chosen, problem presses so far) at time ``t``."""
        raise NotImplementedError

    def presses(self, t: float) -> list:
        """The loop's buttons (:data:`~drake_mm.live.controls.LOOP_BUTTONS`) pressed up
        to time ``t`` since the last call, in order."""
        raise NotImplementedError

    def record(self, event: ScriptEvent) -> None:
        """Keep an interaction that took effect (the run's summary and its script)."""
        self.events.append(event)

    def initial_events(self) -> list:
        """The state at t = 0 as events (a replay starts from it)."""
        return [ScriptEvent(t=0.0, set=name, value=value)
                for name, value in self.initial.items()] + [
            ScriptEvent(t=0.0, press=self.initial_problem)]


class ScriptedInteractions(Interactions):
    """The interactions of a :class:`~drake_mm.live.controls.Script`, at their times.

    A slider holds the value of its last ``set`` at or before t (``initial`` before
    the first); a button is pressed at its event's time.
    """

    def __init__(self, script: Script, initial: dict, problem: str):
        events = sorted(script.events, key=lambda e: e.t)
        # The script's own events at t = 0 set the state at t = 0.
        start = dict(initial)
        first_problem = problem
        for e in events:
            if e.t > 0:
                break
            if e.set:
                start[e.set] = e.value
            elif e.press in PROBLEM_BUTTONS:
                first_problem = e.press
        super().__init__(start, first_problem)
        self._sets = {name: ([], []) for name in SLIDERS}
        self._problems = ([], [])
        self._loop = []
        for e in events:
            if e.set:
                times, values = self._sets[e.set]
                times.append(e.t)
                values.append(e.value)
            elif e.press in PROBLEM_BUTTONS:
                if e.t > 0:
                    self._problems[0].append(e.t)
                    self._problems[1].append(e.press)
            else:
                self._loop.append(e)
        self._next_loop = 0

    def sliders(self, t: float) -> dict:
        out = {}
        for name, (times, values) in self._sets.items():
            k = bisect.bisect_right(times, t)
            out[name] = values[k - 1] if k else self.initial[name]
        return out

    def problem(self, t: float) -> tuple[str, int]:
        k = bisect.bisect_right(self._problems[0], t)
        return (self._problems[1][k - 1] if k else self.initial_problem), k

    def presses(self, t: float) -> list:
        out = []
        while self._next_loop < len(self._loop) and self._loop[self._next_loop].t <= t:
            out.append(self._loop[self._next_loop].press)
            self._next_loop += 1
        return out

    def last_time(self) -> float:
        """The time of the script's last event (s; 0 for an empty script)."""
        times = [e.t for e in self._loop] + self._problems[0] + [
            t for times, _ in self._sets.values() for t in times]
        return max(times, default=0.0)


class MeshcatInteractions(Interactions):
    """The sliders and buttons of the page, added to ``meshcat`` (its controls panel).

    The sliders start at ``initial`` (rounded by Meshcat to their step; the values it
    keeps are the initial state).
    """

    interactive = True

    def __init__(self, meshcat, initial: dict, problem: str):
        self._meshcat = meshcat
        start = {}
        for name, (label, low, high, step) in SLIDERS.items():
            value = min(max(float(initial[name]), low), high)
            start[name] = float(meshcat.AddSlider(label, low, high, step, value))
        for label in BUTTONS.values():
            meshcat.AddButton(label)
        super().__init__(start, problem)
        self._seen = {name: 0 for name in BUTTONS}
        self._problem, self._problem_presses = problem, 0

    def _new_clicks(self, name: str) -> int:
        clicks = self._meshcat.GetButtonClicks(BUTTONS[name])
        new, self._seen[name] = clicks - self._seen[name], clicks
        return max(new, 0)

    def sliders(self, t: float) -> dict:
        return {name: float(self._meshcat.GetSliderValue(label))
                for name, (label, *_) in SLIDERS.items()}

    def problem(self, t: float) -> tuple[str, int]:
        for name in PROBLEM_BUTTONS:
            new = self._new_clicks(name)
            if new:
                self._problem, self._problem_presses = name, self._problem_presses + new
        return self._problem, self._problem_presses

    def presses(self, t: float) -> list:
        out = []
        for name in LOOP_BUTTONS:
            out += [name] * self._new_clicks(name)
        return out

    def remove(self) -> None:
        """Take the controls off the page (the run has ended)."""
        self._meshcat.DeleteAddedControls()
