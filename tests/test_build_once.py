"""Build once, read the model once, check once: counted on a real run's set-up."""

import drake_mm.pipeline.validation as validation
import drake_mm.robot.kinematics as kinematics_module
import drake_mm.robot.subsystem as subsystem
from drake_mm.experiments import EXPERIMENTS_DIR
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import prepare_run

EXPERIMENTS = EXPERIMENTS_DIR  # the packaged scenario files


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
    validation.check_scenario(sc)          # what the CLI does before a run ...
    run = prepare_run(sc)                  # ... and the run's own build
    assert len(parses_kin) == 1            # the kinematics: once per model URL
    assert len(parses_plant) == 1          # the simulated plant: once per run
    assert len(checks) == 1 and len(validates) == 1
    assert run.station.kinematics is validation.kinematics_for(sc.robot.model_url)
    # A second run of the same model in this process parses only its plant.
    sc.name = "counted_again"
    prepare_run(sc)
    assert len(parses_kin) == 1 and len(parses_plant) == 2 and len(checks) == 2
