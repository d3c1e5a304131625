"""The controls of a live run and the scripts that replay them.

Sliders (values in m)
---------------------
``target_x``, ``target_y``, ``target_z``
    The point of point stabilisation (section 3.1).
``offset_x``, ``offset_y``, ``offset_z``
    A shift of the scenario's trajectory or path (sections 3.2, 3.3).

Buttons
-------
``point``, ``trajectory``, ``path``
    The motion problem; a trajectory starts again from its beginning when chosen.
``pause``, ``resume``
    Hold the simulation (the page stays live) and go on.
``reset``
    The robot and the loop's blocks back to their state at t = 0 (the simulated time
    goes on; the dropped obstacles stay).
``drop_obstacle``, ``clear_obstacles``
    An obstacle placed ahead of the platform; every dropped obstacle removed.
``stop``
    End the run (its files are written as on Ctrl-C).

A script is a YAML file of timed interactions (:class:`Script`)::

    events:
      - {t: 2.0, set: target_x, value: 1.5}
      - {t: 3.0, press: drop_obstacle}

A live run writes the interactions it received as such a script
(``interactions.yaml`` in its folder): ``--script`` on that file replays the run.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import yaml

#: slider name -> (label in the page, minimum, maximum, step); values in m.
SLIDERS = {
    "target_x": ("target x (m)", -10.0, 10.0, 0.01),
    "target_y": ("target y (m)", -10.0, 10.0, 0.01),
    "target_z": ("target z (m)", 0.0, 1.2, 0.01),
    "offset_x": ("offset x (m)", -3.0, 3.0, 0.01),
    "offset_y": ("offset y (m)", -3.0, 3.0, 0.01),
    "offset_z": ("offset z (m)", -0.5, 0.5, 0.01),
}

#: The problem buttons, by the problem they choose (schema.PROBLEMS).
PROBLEM_BUTTONS = {"point": "point_stabilization", "trajectory": "trajectory_tracking",
                   "path": "path_following"}

#: button name -> label in the page.
BUTTONS = {
    "point": "problem: point stabilisation",
    "trajectory": "problem: the scenario's trajectory",
    "path": "problem: the scenario's path",
    "pause": "pause",
    "resume": "resume",
    "reset": "reset the robot",
    "drop_obstacle": "drop an obstacle ahead",
    "clear_obstacles": "clear the dropped obstacles",
    "stop": "stop and write the run",
}

#: The buttons the run's loop acts on (the problem buttons are read by the reference).
LOOP_BUTTONS = ("pause", "resume", "reset", "drop_obstacle", "clear_obstacles", "stop")


class ScriptError(ValueError):
    """A script that cannot be replayed; the message names the file and the field."""


@dataclasses.dataclass
class ScriptEvent:
    """One timed interaction: at ``t`` (s, simulated) set slider ``set`` to ``value``,
    or press button ``press``."""

    t: float
    set: str = ""
    value: float = math.nan
    press: str = ""

    def as_dict(self) -> dict:
        """The event as it is written in a script (only the fields it uses)."""
        if self.press:
            return {"t": self.t, "press": self.press}
        return {"t": self.t, "set": self.set, "value": self.value}


@dataclasses.dataclass
class Script:
    """A script: its events in time order (:func:`load_script`)."""

    events: list[ScriptEvent] = dataclasses.field(default_factory=list)


def _event(raw, where: str) -> ScriptEvent:
    if not isinstance(raw, dict):
        raise ScriptError(f"{where}: a mapping {{t: ..., set: ..., value: ...}} or "
                          f"{{t: ..., press: ...}}, got {raw!r}")
    unknown = sorted(set(raw) - {"t", "set", "value", "press"})
    if unknown:
        raise ScriptError(f"{where}.{unknown[0]}: unknown key; allowed t, set, value, press")
    t = raw.get("t")
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) \
            or t < 0:
        raise ScriptError(f"{where}.t = {t!r}: must be a time >= 0 (s)")
    if ("set" in raw) == ("press" in raw):
        raise ScriptError(f"{where}: give either set (a slider) or press (a button)")
    if "press" in raw:
        if "value" in raw:
            raise ScriptError(f"{where}.value: a button press takes no value")
        name = raw["press"]
        if name not in BUTTONS:
            raise ScriptError(f"{where}.press = {name!r}: allowed {', '.join(BUTTONS)}")
        return ScriptEvent(t=float(t), press=name)
    name, value = raw["set"], raw.get("value")
    if name not in SLIDERS:
        raise ScriptError(f"{where}.set = {name!r}: allowed {', '.join(SLIDERS)}")
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ScriptError(f"{where}.value = {value!r}: {name} needs a finite number (m)")
    _, low, high, _ = SLIDERS[name]
    if not low <= value <= high:
        raise ScriptError(f"{where}.value = {value!r}: {name} allowed in [{low:g}, {high:g}]")
    return ScriptEvent(t=float(t), set=name, value=float(value))


def script_from_yaml(text: str, source="<text>") -> Script:
    """A :class:`Script` from YAML text; :class:`ScriptError` naming ``source`` and the
    field for anything that is not a script."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ScriptError(f"{source}: not YAML: {' '.join(str(err).split())}") from err
    if not isinstance(doc, dict) or set(doc) != {"events"} \
            or not isinstance(doc["events"], list):
        raise ScriptError(f"{source}: a script is a mapping with one key, events: a list "
                          "of {t, set, value} or {t, press}")
    try:
        events = [_event(raw, f"events[{i}]") for i, raw in enumerate(doc["events"])]
    except ScriptError as err:
        raise ScriptError(f"{source}: {err}") from None
    # Events at one time keep the file's order.
    return Script(sorted(events, key=lambda e: e.t))


def load_script(path) -> Script:
    """Read a script file (:func:`script_from_yaml`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise ScriptError(f"{path}: cannot read the script: {reason}") from err
    return script_from_yaml(text, source=path)


def script_text(events) -> str:
    """The YAML text of a script of ``events`` (:class:`ScriptEvent`), one per line;
    times and values written so that they read back exactly."""
    lines = ["# drake-mm live --script FILE replays these interactions", "events:"]
    for e in events:
        if e.press:
            lines.append(f"  - {{t: {e.t!r}, press: {e.press}}}")
        else:
            lines.append(f"  - {{t: {e.t!r}, set: {e.set}, value: {e.value!r}}}")
    if not events:
        lines[-1] = "events: []"
    return "\n".join(lines) + "\n"
