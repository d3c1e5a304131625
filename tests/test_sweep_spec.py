"""Sweep files: fields by dotted path, expansion into runs, seeded draws, bad input.

The expected run lists and draws are worked out here from the rules the sweep
module documents (grid product with the last axis fastest, samples innermost; sample
k draws from ``numpy.random.SeedSequence([seed, k]).spawn(2)[0]``), not read back
from the module.
"""

import itertools
from pathlib import Path
import textwrap

import numpy as np
import pytest

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.schema import Obstacle
from drake_mm.studies.sweep_spec import (
    Assignment,
    Case,
    GridAxis,
    RandomDraw,
    SweepError,
    SweepSpec,
    expand_sweep,
    get_field,
    load_sweep,
    resolve_base,
    set_field,
)


@pytest.fixture
def scenario():
    return load_scenario(experiment_path("obstacle_avoidance"))


# ----------------------------------------------------------------------------
# fields by dotted path
# ----------------------------------------------------------------------------
def test_set_field_walks_dataclasses_lists_and_pydrake_structs(scenario):
    set_field(scenario, "compensator.initial_error", 0.45)
    set_field(scenario, "controller.K", [0.2, 0.3, 0.4])
    set_field(scenario, "initial_q[2]", 0.25)
    set_field(scenario, "obstacles[0].position", [2.0, -1.0])
    set_field(scenario, "simulator.max_step_size", 0.002)
    set_field(scenario, "faults.noise.seed", 7)
    assert scenario.compensator.initial_error == 0.45
    assert scenario.controller.K == [0.2, 0.3, 0.4]
    assert scenario.initial_q == [-0.5, -0.1, 0.25, 0.0, 0.6065, -1.2346]
    assert scenario.obstacles[0].position == [2.0, -1.0]
    assert scenario.simulator.max_step_size == 0.002
    assert scenario.faults.noise.seed == 7
    assert get_field(scenario, "obstacles[0].radius") == 0.15


def test_values_are_converted_to_the_field_type(scenario):
    set_field(scenario, "compensator.initial_error", 1)       # an int for a float field
    assert isinstance(scenario.compensator.initial_error, float)
    set_field(scenario, "controller.period", "2e-2")         # YAML 1.1 reads 2e-2 as text
    assert scenario.controller.period == 0.02


@pytest.mark.parametrize("path, value, words", [
    ("compensator.intial_error", 0.1, ["compensator", "'intial_error'", "initial_error"]),
    ("initial_q[9]", 0.1, ["initial_q", "6 entries", "[9]"]),
    ("controller.K[0].x", 0.1, ["controller.K[0]"]),
    ("compensator.initial_error", "lots", ["compensator.initial_error", "'lots'"]),
    ("controller.K", 0.5, ["controller.K", "0.5"]),
    ("obstacles[0]..radius", 0.1, ["obstacles[0]..radius"]),
])
def test_bad_field_or_value_is_an_error_naming_it(scenario, path, value, words):
    with pytest.raises(SweepError) as err:
        set_field(scenario, path, value)
    for w in words:
        assert w in str(err.value)


# ----------------------------------------------------------------------------
# expansion
# ----------------------------------------------------------------------------
def _spec(**kw):
    base = {"base": "trajectory_tracking", "set": [Assignment("duration", 3.0)]}
    base.update(kw)
    return SweepSpec(**base)


def test_grid_times_cases_times_samples_in_documented_order():
    spec = _spec(
        cases=[Case(name="a"), Case(name="b", set=[Assignment("robot.lateral_grip", 0.5)])],
        grid=[GridAxis("compensator.mode", ["adaptive", "fixed", "none"]),
              GridAxis("compensator.initial_error", [0.1, 0.6])],
        samples=2, random=[RandomDraw("initial_q[0]", "uniform", low=-0.6, high=-0.4)])
    runs = expand_sweep(spec, check=False)
    expected = [(c, m, e, k) for c in "ab" for m in ("adaptive", "fixed", "none")
                for e in (0.1, 0.6) for k in range(2)]
    assert len(runs) == 2 * 3 * 2 * 2 == 24
    got = [(r.values["case"], r.values["compensator.mode"],
            r.values["compensator.initial_error"], r.values["sample"]) for r in runs]
    assert got == expected
    assert [r.run_id for r in runs] == [f"run{i:04d}" for i in range(24)]
    for r in runs:
        sc = r.scenario
        assert sc.name == r.run_id and sc.duration == 3.0
        assert sc.compensator.mode == r.values["compensator.mode"]
        assert sc.robot.lateral_grip == (0.5 if r.values["case"] == "b" else 0.9)
        assert load_scenario_text(r.scenario_yaml).compensator.initial_error == \
            r.values["compensator.initial_error"]
    assert len({r.key for r in runs}) == 24


def load_scenario_text(text):
    from pydrake.common.yaml import yaml_load_typed

    from drake_mm.schema import Scenario

    return yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())


def test_random_draws_follow_the_seed_rule_and_are_shared_across_the_grid():
    seed, std, low, high = 11, 0.05, -0.3, 0.3
    spec = _spec(grid=[GridAxis("compensator.mode", ["adaptive", "none"])], samples=3,
                 seed=seed, random=[
                     RandomDraw("initial_q[0]", "normal", mean=0.0, std=std,
                                add_to_base=True),
                     RandomDraw("initial_q[2]", "uniform", low=low, high=high),
                     RandomDraw("faults.noise.seed", "choice", choices=[4, 5, 6])])
    runs = expand_sweep(spec, check=False)
    base_x = -0.5   # trajectory_tracking.yaml: initial_q[0]
    for k in range(3):
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]).spawn(2)[0])
        dx = rng.normal(0.0, std)
        psi = rng.uniform(low, high)
        choice = [4, 5, 6][int(rng.integers(3))]
        for mode_index in range(2):
            r = runs[mode_index * 3 + k]
            assert r.values["sample"] == k
            assert r.scenario.initial_q[0] == pytest.approx(base_x + dx, abs=1e-15)
            assert r.scenario.initial_q[2] == pytest.approx(psi, abs=1e-15)
            assert r.scenario.faults.noise.seed == choice
            assert r.values["initial_q[0]"] == r.scenario.initial_q[0]
    other = expand_sweep(_spec(samples=3, seed=seed + 1, random=spec.random), check=False)
    assert other[0].scenario.initial_q[0] != runs[0].scenario.initial_q[0]


def test_invalid_combination_is_a_recorded_run_not_an_error():
    spec = _spec(grid=[GridAxis("reference.paper.z", [0.47, 2.0])])
    ok, bad = expand_sweep(spec)
    assert ok.invalid is None
    assert bad.invalid is not None
    assert "reference.paper.z" in bad.invalid and "reach" in bad.invalid


def test_the_expansion_reports_each_run_done_of_the_total():
    spec = _spec(grid=[GridAxis("compensator.mode", ["adaptive", "fixed", "none"])],
                 cases=[Case("a"), Case("b", set=[Assignment("compensator.initial_error", 0.5)])])
    calls = []
    expand_sweep(spec, check=False, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(k, 6) for k in range(1, 7)]   # 2 cases x 3 modes


def test_a_long_expansion_is_shown_after_five_seconds_then_every_ten():
    """A fake clock: 1 run a second over 30 runs.  Nothing before 5 s; lines at
    5 s, 15 s, 25 s with the rate measured so far, then the end."""
    import io

    from drake_mm.studies.sweep.progress import ExpansionProgress

    now = [100.0]
    text = io.StringIO()
    shown = ExpansionProgress("drake-mm sweep", stream=text, clock=lambda: now[0])
    for done in range(1, 31):
        now[0] = 100.0 + done
        shown(done, 30)
    lines = text.getvalue().splitlines()
    assert lines == [
        "drake-mm sweep: expanding and checking the runs: 5 of 30, 5s, about 25s left",
        "drake-mm sweep: expanding and checking the runs: 15 of 30, 15s, about 15s left",
        "drake-mm sweep: expanding and checking the runs: 25 of 30, 25s, about 5s left",
        "drake-mm sweep: expanding and checking the runs: 30 of 30, 30s, done"]
    quick = io.StringIO()
    fast = ExpansionProgress(stream=quick, clock=lambda: now[0])
    for done in range(1, 31):   # all within the quiet time: not a line
        fast(done, 30)
    assert quick.getvalue() == ""


def test_the_same_run_twice_is_refused():
    with pytest.raises(SweepError, match="same scenario"):
        expand_sweep(_spec(samples=2), check=False)
    with pytest.raises(SweepError, match="same scenario"):
        expand_sweep(_spec(grid=[GridAxis("compensator.K_v", [[10.0, 10.0], [10, 10]])]),
                     check=False)


@pytest.mark.parametrize("spec, words", [
    (_spec(samples=0), ["samples = 0"]),
    (_spec(grid=[GridAxis("duration", [])]), ["grid[0]", "duration", "values = []"]),
    (_spec(random=[RandomDraw("duration", "gauss")]), ["random[0]", "'gauss'"]),
    (_spec(random=[RandomDraw("duration", "uniform", low=2.0, high=1.0)]), ["low = 2.0"]),
    (_spec(random=[RandomDraw("compensator.mode", "normal", add_to_base=True)]),
     ["add_to_base", "compensator.mode"]),
    (_spec(grid=[GridAxis("duration", [1.0])], random=[RandomDraw("duration")]),
     ["varied twice"]),
    (_spec(cases=[Case(name="x"), Case(name="x")]), ["cases", "name"]),
    (_spec(base="no_such_experiment"), ["no_such_experiment"]),
    (_spec(group_by="controller.K"), ["group_by", "controller.K"]),
    (_spec(set=[Assignment("controler.K", [1, 1, 1])]), ["set[0]", "'controler'"]),
])
def test_bad_sweep_is_an_error_naming_the_entry(spec, words):
    with pytest.raises(SweepError) as err:
        expand_sweep(spec, check=False)
    for w in words:
        assert w in str(err.value)


def test_load_sweep_file_and_relative_base(tmp_path):
    (tmp_path / "sc").mkdir()
    src = load_scenario(experiment_path("point_stabilization"))
    from drake_mm.pipeline.scenario import dump_scenario

    (tmp_path / "sc" / "mine.yaml").write_text(dump_scenario(src))
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent("""\
        base: sc/mine.yaml
        grid:
          - {field: "reference.target", values: [[3.0, -2.0, 0.55], [2.0, 1.0, 0.5]]}
        """))
    spec = load_sweep(path)
    assert resolve_base(spec.base, tmp_path) == tmp_path / "sc" / "mine.yaml"
    runs = expand_sweep(spec, tmp_path, duration=2.0, check=False)
    assert [r.scenario.reference.target for r in runs] == [[3.0, -2.0, 0.55],
                                                          [2.0, 1.0, 0.5]]
    assert all(r.scenario.duration == 2.0 for r in runs)
    path.write_text("base: trajectory_tracking\ngird: []\n")
    with pytest.raises(SweepError, match="gird"):
        load_sweep(path)
    with pytest.raises(FileNotFoundError):
        load_sweep(tmp_path / "missing.yaml")


def test_obstacle_layout_per_sample_is_seeded():
    from drake_mm.studies.layouts import ObstacleLayout

    spec = _spec(samples=2, seed=5, obstacle_layout=ObstacleLayout(count=[2, 2]),
                 grid=[GridAxis("compensator.mode", ["adaptive", "none"])])
    runs = expand_sweep(spec)
    assert all(r.invalid is None for r in runs), [r.invalid for r in runs]
    assert all(len(r.scenario.obstacles) == 2 for r in runs)
    assert all(isinstance(o, Obstacle) for r in runs for o in r.scenario.obstacles)
    # Sample k's layout is the same at every grid point, and differs between samples.
    for k in range(2):
        assert runs[k].scenario.obstacles == runs[2 + k].scenario.obstacles
    assert runs[0].scenario.obstacles != runs[1].scenario.obstacles
    assert [r.values["obstacles"] for r in runs] == [2, 2, 2, 2]


def test_the_repository_sweep_files_expand():
    from drake_mm.studies.fault_table import SWEEP_FILE

    spec = load_sweep(SWEEP_FILE)
    runs = expand_sweep(spec, SWEEP_FILE.parent, check=False)
    assert len(runs) == 10 * 3
    names = list(dict.fromkeys(r.values["case"] for r in runs))
    assert names[:4] == ["point_stabilization", "trajectory_tracking", "path_following",
                         "obstacle_avoidance"]
    late = [r for r in runs if r.values["case"] == "obstacle appears late"]
    assert all(r.scenario.obstacles[0].appear_time == 4.0 for r in late)
    ie = Path(__file__).resolve().parents[1] / "drake_mm" / "scenarios" / "sweeps" / "initial_error.yaml"
    spec = load_sweep(ie)
    runs = expand_sweep(spec, ie.parent, check=False)
    errors = sorted({r.values["compensator.initial_error"] for r in runs})
    assert errors[0] == 0.0 and errors[-1] == pytest.approx(0.9)
    assert len(runs) == len(errors) * 3 * 5
    assert {r.values["compensator.mode"] for r in runs} == {"adaptive", "fixed", "none"}
    assert list(itertools.islice((r.values["sample"] for r in runs), 5)) == [0, 1, 2, 3, 4]


def test_a_shipped_robots_experiment_is_a_base_by_name(tmp_path):
    from drake_mm.scenarios import SCENARIOS_DIR
    from drake_mm.studies.sweep_spec import resolve_base

    assert resolve_base("cyton7/trajectory_tracking", tmp_path) == \
        SCENARIOS_DIR / "cyton7" / "trajectory_tracking.yaml"
    assert resolve_base("mine/trajectory_tracking.yaml", tmp_path) == \
        tmp_path / "mine" / "trajectory_tracking.yaml"
