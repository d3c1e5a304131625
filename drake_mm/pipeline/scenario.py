"""Scenarios: typed dataclasses loaded from YAML (a misspelt key is an error).

A scenario is everything one run needs: the robot, its initial state, the motion
problem and its reference, the controller's gains and limits, the compensator,
the obstacles, the simulator settings, the duration and the logging period.
"""


from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_mm.schema import (
    Scenario,
)


def load_scenario(path) -> Scenario:
    """Load a scenario YAML file (unknown keys and wrong types are errors)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"scenario file not found: {path}")
    scenario = yaml_load_typed(schema=Scenario, filename=str(path), defaults=Scenario())
    if scenario.name == "run":
        scenario.name = path.stem
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text, every default filled in."""
    return yaml_dump_typed(scenario)
