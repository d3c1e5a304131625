"""Physics sanity of a scenario, refused by --check and run alike with the field named:
waypoint times closer than the controller's period, a reference or an arm pose below
the floor, a model with a negative mass or an impossible inertia."""

import copy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.scenario import ScenarioError, load_scenario
from drake_mm.pipeline.validation import check_physics, check_scenario


def _waypoint_tracking(times):
    sc = load_scenario(experiment_path("trajectory_tracking"))
    sc.reference.curve = "waypoints"
    sc.reference.waypoints = [[0.5, 0.0, 0.47], [0.8, 0.1, 0.47], [1.1, 0.0, 0.47]]
    sc.reference.waypoint_times = times
    sc.initial_q = [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]
    return sc


def test_waypoint_times_closer_than_the_controller_period_are_refused():
    sc = _waypoint_tracking([0.0, 5.0, 5.0 + 1e-9])
    with pytest.raises(ScenarioError, match=r"waypoint_times\[2\] - waypoint_times\[1\] "
                                            r"= 1e-09 s is shorter than the controller's "
                                            r"period 0\.005 s"):
        check_scenario(sc)
    check_scenario(_waypoint_tracking([0.0, 5.0, 10.0]))          # a sound one passes


@pytest.mark.parametrize("z", [-0.05, -1e-3])
def test_a_target_below_the_floor_is_refused(z):
    sc = load_scenario(experiment_path("point_stabilization"))
    sc.reference.target = [1.0, 0.5, z]
    with pytest.raises(ScenarioError, match=r"reference.target = .*below the floor"):
        check_scenario(sc)


def test_an_end_effector_starting_below_the_floor_is_refused():
    # (the shipped arm cannot reach below the floor: a kinematics whose h says so)
    sc = load_scenario(experiment_path("point_stabilization"))
    kin = SimpleNamespace(h_and_J=lambda q: (np.array([0.5, 0.0, -0.02]), None),
                          plant=SimpleNamespace(num_bodies=lambda: 1))
    with pytest.raises(ScenarioError, match=r"initial_q = .*starts at z = -0\.02 m, "
                                            r"below the floor"):
        check_physics(sc, kin)


def _model_with(tmp_path, old, new):
    src = Path(load_scenario(experiment_path("point_stabilization")).robot.model_url
               .replace("package://drake_mm/", str(Path(__file__).parents[1] / "drake_mm"
                                                   / "models") + "/"))
    text = src.read_text()
    assert old in text
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(text.replace(old, new, 1))
    sc = load_scenario(experiment_path("point_stabilization"))
    sc.robot.model_url = str(urdf)
    return sc


def test_a_negative_link_mass_is_refused(tmp_path):
    sc = _model_with(tmp_path, '<mass value="1.2"', '<mass value="-1.2"')
    with pytest.raises(ScenarioError, match=r"robot.model_url = .*robot.urdf: link '.*' "
                                            r"has mass -1\.2 kg"):
        check_scenario(copy.deepcopy(sc))


def test_an_impossible_inertia_is_refused(tmp_path):
    # principal moments 0.001, 0.001, 0.01: the two smaller sum to less than the largest
    import re

    text = Path(__file__).parents[1].joinpath(
        "drake_mm/models/urdf/mobile_manipulator.urdf").read_text()
    first = re.search(r'<inertia [^>]*/>', text.split("<mass value=\"1.2\"", 1)[1]).group(0)
    sc = _model_with(tmp_path, first, '<inertia ixx="0.001" iyy="0.001" izz="0.01" '
                                      'ixy="0" ixz="0" iyz="0"/>')
    with pytest.raises(ScenarioError, match=r"its inertia \(principal moments .*\) is not "
                                            r"one a rigid body can have"):
        check_scenario(copy.deepcopy(sc))


def test_the_shipped_models_pass():
    for name in ("point_stabilization", "cyton7/trajectory_tracking"):
        check_scenario(load_scenario(experiment_path(name)))


def test_a_joint_limit_above_its_upper_one_is_refused_by_name(tmp_path):
    # (Drake's parser stops on it with a bare assertion from joint.h)
    sc = _model_with(tmp_path, '<limit lower="-3.5" upper="3.5"',
                     '<limit lower="3.5" upper="-3.5"')
    with pytest.raises(ScenarioError, match=r"robot.model_url = .*robot.urdf: joint "
                                            r"'theta1': lower limit 3.5 is above its upper "
                                            r"limit -3.5"):
        check_scenario(copy.deepcopy(sc))


def test_a_bad_model_is_refused_alike_by_check_and_run(tmp_path, capsys):
    import yaml

    from drake_mm.cli import main

    sc = _model_with(tmp_path, '<limit lower="-3.5" upper="3.5"',
                     '<limit lower="3.5" upper="-3.5"')
    text = yaml.safe_load(Path(experiment_path("point_stabilization")).read_text())
    text["robot"] = {**(text.get("robot") or {}), "model_url": sc.robot.model_url}
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(text))
    lines = []
    for extra in (["--check"], []):
        assert main(["run", str(f), "--out", str(tmp_path / "out")] + extra) == 2
        lines.append(capsys.readouterr().err.strip())
    assert lines[0] == lines[1] and "lower limit 3.5 is above" in lines[0]
    assert not (tmp_path / "out").exists()
