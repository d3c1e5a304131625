"""Build once, read the model once, check once: counted on a real run's set-up
(load -> resolve -> build)."""

import drake_mm.pipeline.validation as validation
import drake_mm.robot.kinematics as kinematics_module
import drake_mm.robot.subsystem as subsystem
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.resolve import resolve
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import prepare_run

EXPERIMENTS = SCENARIOS_DIR  # the packaged scenario files


def _count(monkeypatch, module, name):
    calls = []
    original = getattr(module, name)

    def counted(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return calls


def test_a_run_parses_the_model_once_and_checks_the_scenario_once(monkeypatch):
    sc = load_scenario(EXPERIMENTS / "obstacle_avoidance.yaml")
    sc.name = "counted"   # a scenario this process has not checked yet
    kinematics_module.KINEMATICS_BY_URL.pop(sc.robot.model_url, None)
    parses_kin = _count(monkeypatch, kinematics_module, "add_mobile_manipulator")
    parses_plant = _count(monkeypatch, subsystem, "add_mobile_manipulator")
    checks = _count(monkeypatch, validation, "_check_reach")
    validates = _count(monkeypatch, type(sc), "validate")
    resolved = resolve(sc)                 # what the CLI does before a run ...
    run = prepare_run(resolved)            # ... and the run's own build checks nothing
    assert len(parses_kin) == 1            # the kinematics: once per model URL
    assert len(parses_plant) == 1          # the simulated plant: once per run
    assert len(checks) == 1 and len(validates) == 1
    assert run.station.kinematics is validation.kinematics_for(sc.robot.model_url)
    assert run.scenario is resolved.scenario and run.scenario is not sc
    # A second run of the same model in this process parses only its plant.
    sc.name = "counted_again"
    prepare_run(sc)                        # a Scenario: resolved (checked) here
    assert len(parses_kin) == 1 and len(parses_plant) == 2 and len(checks) == 2


def test_the_station_takes_only_a_resolved_scenario():
    import pytest

    from drake_mm.pipeline.station import build_station

    with pytest.raises(TypeError, match="ResolvedScenario"):
        build_station(load_scenario(EXPERIMENTS / "point_stabilization.yaml"))


def test_resolving_leaves_the_given_scenario_as_it_was():
    from drake_mm.pipeline.scenario import dump_scenario

    from drake_mm.schema import KinematicControllerParams

    sc = load_scenario(EXPERIMENTS / "cyton7" / "point_stabilization.yaml")
    sc.controller.W = list(KinematicControllerParams().W)   # 5 entries: the 3-DOF arm's
    before = dump_scenario(sc)
    resolved = resolve(sc)
    assert dump_scenario(sc) == before
    assert resolve(resolved) is resolved
    assert resolved.scenario.controller.W == [1.0] * (2 + 7)  # the model's 7 joints


import math

import pytest


@pytest.mark.parametrize("file, section, field, value", [
    ("trajectory_tracking", "controller", "K", [1.0, 1.0]),          # 3 values needed
    ("trajectory_tracking", "controller", "W", [1.0] * 4),           # 2 + na = 5 needed
    ("trajectory_tracking", "controller", "period", 0.0),
    ("trajectory_tracking", "compensator", "H", [33.4]),
    ("trajectory_tracking", "compensator", "mode", "bogus"),
    ("obstacle_avoidance", "obstacle_avoidance", "B", 0.0),
    ("obstacle_avoidance", "obstacle_avoidance", "K", math.nan),
    ("obstacle_avoidance", "sensor", "max_range", 0.0),
    ("obstacle_avoidance", "sensor", "model", "sonar"),
    ("path_following", "reference", "v_P", 0.0),
    ("path_following", "reference", "k1", -1.0),
])
def test_resolve_names_the_controller_field(file, section, field, value):
    # The blocks check none of these values: resolving the scenario is where each is
    # refused, once, with the field named.
    sc = load_scenario(EXPERIMENTS / f"{file}.yaml")
    setattr(getattr(sc, section), field, value)
    with pytest.raises(ValueError, match=rf"\b{section}\.{field}\b"):
        resolve(sc)
