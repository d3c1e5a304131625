"""Runs with and without contacts for the collision monitor's reference
(tests/data/make_collision_reference.py writes what the monitor reported in them;
tests/test_collision_reference.py checks the monitor still reports exactly that).

* ``line_*``: the platform tracks a straight line at 0.2 m/s into (``into``) or past
  (``beside``, 0.050 m clear) a cylinder the range sensor does not see, with two far
  obstacles (several pairs: the scene graph's pairwise query), stopping at the contact
  or going on.
* ``slalom_*``: the slalom, its obstacles 0.28-0.31 m beside the line, with the safety
  layer off and W = I (the null-space avoidance alone), going on through every contact or stopping at the first.
* ``obstacle_run``, ``slalom_safe``: the paper's obstacle run and the slalom as shipped
  but for the look-ahead's reference score and the arm's take-up, which came after the
  reference (no contact: the smallest distance is what is compared).
"""

import json
import tempfile
from pathlib import Path

from drake_mm.pipeline.scenario import load_scenario

PACKAGED = Path(__file__).resolve().parents[1] / "drake_mm" / "scenarios"
H0 = [0.43026693, 0.0, 0.48932733]      # h(q0) at the line's start pose


#: Two more obstacles far from the line (the monitor's pairs of several obstacles)
FAR = """
  - {shape: box, position: [3.0, 3.0], size: [0.3, 0.3], height: 0.25, appear_time: 1000.0}
  - {shape: cylinder, position: [-2.0, 2.5], radius: 0.2, height: 0.25, appear_time: 1000.0}
"""


def line_text(name: str, y_obstacle: float, on_collision: str, far: bool = False) -> str:
    """The scenario file of a 5 s straight line at 0.2 m/s from x = 0 past a cylinder
    of radius 0.1 m at (1.0, ``y_obstacle``) that the range sensor does not see
    (``appear_time`` after the run); with ``far``, the two :data:`FAR` obstacles too."""
    line = [[H0[0] + 0.5 * k, 0.0, H0[2]] for k in range(3)]
    return f"""
name: {name}
duration: 5.0
initial_q: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]
reference:
  problem: trajectory_tracking
  curve: waypoints
  waypoints: {json.dumps(line)}
  waypoint_times: [0.0, 2.5, 5.0]
obstacles:
  - {{shape: cylinder, position: [1.0, {y_obstacle}], radius: 0.1, height: 0.25,
      appear_time: 1000.0}}{FAR.rstrip() if far else ""}
guards: {{on_collision: {on_collision}}}
"""


def _from_text(text: str):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scenario.yaml"
        path.write_text(text)
        return load_scenario(path)


def _slalom(on_collision: str, duration: float):
    sc = load_scenario(PACKAGED / "obstacle_slalom.yaml")
    sc.duration = duration
    sc.safety.enabled = False
    sc.controller.W = [1.0] * 5
    sc.guards.on_collision = on_collision
    for obstacle in sc.obstacles:     # closer to the line: the platform grazes them
        obstacle.position = [obstacle.position[0], 0.62 * obstacle.position[1]]
    return sc


def _packaged(name: str, duration: float):
    sc = load_scenario(PACKAGED / f"{name}.yaml")
    sc.duration = duration
    # the safety layer's look-ahead as when the reference was made (both came later and
    # change the slalom's path; the reference compares the monitor, not the layer)
    sc.safety.lookahead_reference = False
    sc.safety.arm_takes_up = False
    return sc


CASES = {
    "line_into_stop": lambda: _from_text(line_text("line", 0.0, "stop", far=True)),
    "line_into_continue": lambda: _from_text(line_text("line", 0.0, "continue", far=True)),
    "line_beside": lambda: _from_text(line_text("line", 0.3985, "continue", far=True)),
    "slalom_continue": lambda: _slalom("continue", 35.0),
    "slalom_stop": lambda: _slalom("stop", 15.0),
    "obstacle_run": lambda: _packaged("obstacle_avoidance", 20.0),
    "slalom_safe": lambda: _packaged("obstacle_slalom", 20.0),
}


def scenario(name: str):
    """The scenario of case ``name`` (a new object each call)."""
    return CASES[name]()
