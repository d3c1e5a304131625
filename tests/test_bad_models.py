"""Generated bad models through ``drake-mm run --check``: the default robot's URDF
with one defect each (a joint's lower limit above its upper one, a velocity limit
<= 0 or not finite, a mass <= 0 or not finite, an inertia that is not positive
definite or breaks the triangle inequality, a link placed below the floor).  Each is
refused with exit status 2 and one line naming the joint or link and the defect, no
traceback: in-process through the command line's own entry point (one check per
example), and twice as a child process for the exit status.
"""

import contextlib
import io
import itertools
import math
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_mm.cli import main
from drake_mm.scenarios import experiment_path

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "drake_mm" / "models" / "urdf" / "mobile_manipulator.urdf"
ET.register_namespace("drake", "http://drake.mit.edu")

ARM_JOINTS = ("theta1", "theta2", "theta3")
LINKS = ("platform", "wheel_front_left", "arm_base", "turret", "upper_arm", "forearm",
         "end_effector")
#: fixed joints whose <origin> places a link: (joint, the link it places)
MOUNTS = (("wheel_front_left_mount", "wheel_front_left"),
          ("wheel_rear_right_mount", "wheel_rear_right"), ("arm_mount", "arm_base"))

_COUNTER = itertools.count()


def _joint(root, name):
    return next(j for j in root.iter("joint") if j.get("name") == name)


def _link(root, name):
    return next(k for k in root.iter("link") if k.get("name") == name)


def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ("nan" if math.isnan(x) else
                                                     ("inf" if x > 0 else "-inf"))


@st.composite
def defects(draw):
    """(edit of the XML root, the name the refusal must hold, a word of the reason)."""
    kind = draw(st.sampled_from(["limits", "velocity", "mass", "inertia", "below"]))
    if kind == "limits":
        joint = draw(st.sampled_from(ARM_JOINTS))
        upper = draw(st.floats(-3.0, 3.0))
        lower = upper + draw(st.floats(1e-3, 3.0))

        def edit(root):
            limit = _joint(root, joint).find("limit")
            limit.set("lower", _num(lower))
            limit.set("upper", _num(upper))
        return edit, f"joint '{joint}'", "lower limit"
    if kind == "velocity":
        joint = draw(st.sampled_from(ARM_JOINTS))
        value = draw(st.one_of(st.floats(max_value=0.0, allow_nan=False),
                               st.sampled_from([math.inf, -math.inf, math.nan])))
        return (lambda root: _joint(root, joint).find("limit").set("velocity", _num(value)),
                f"joint '{joint}'", "velocity limit")
    if kind == "mass":
        link = draw(st.sampled_from(LINKS))
        value = draw(st.one_of(st.floats(max_value=0.0, allow_nan=False),
                               st.sampled_from([math.inf, math.nan])))
        return (lambda root: _link(root, link).find("inertial/mass").set("value",
                                                                         _num(value)),
                f"link '{link}'", "mass")
    if kind == "inertia":
        link = draw(st.sampled_from(LINKS))
        a = draw(st.floats(1e-5, 1.0))
        b = draw(st.floats(1e-5, 1.0))
        if draw(st.booleans()):  # the triangle inequality broken
            moments = (a, b, (a + b) * draw(st.floats(1.01, 100.0)))
        else:                    # a moment <= 0: not positive definite
            moments = (a, b, -a * draw(st.floats(0.0, 1.0)))

        def edit(root):
            inertia = _link(root, link).find("inertial/inertia")
            for k, v in zip(("ixx", "iyy", "izz"), moments):
                inertia.set(k, _num(v))
            for k in ("ixy", "ixz", "iyz"):
                inertia.set(k, "0")
        return edit, f"link '{link}'", "inertia"
    joint, link = draw(st.sampled_from(MOUNTS))
    z = -draw(st.floats(0.01, 2.0))

    def edit(root):
        origin = _joint(root, joint).find("origin")
        x, y, _ = origin.get("xyz").split()
        origin.set("xyz", f"{x} {y} {_num(z)}")
    return edit, f"link '{link}'", "below the floor"


def _bad_scenario(folder: Path, edit) -> Path:
    """A copy of the default robot's URDF with ``edit`` applied and a scenario using it
    (a file name of its own: models are cached by URL)."""
    n = next(_COUNTER)
    root = ET.parse(URDF).getroot()
    edit(root)
    urdf = folder / f"robot{n}.urdf"
    ET.ElementTree(root).write(urdf, encoding="unicode", xml_declaration=True)
    text = yaml.safe_load(Path(experiment_path("point_stabilization")).read_text())
    text["name"] = f"bad_model_{n}"
    text["robot"] = {**(text.get("robot") or {}), "model_url": str(urdf)}
    scenario = folder / f"bad{n}.yaml"
    scenario.write_text(yaml.safe_dump(text))
    return scenario


def _assert_refused(lines, name, word):
    assert "Traceback" not in "\n".join(lines), lines
    refusal = [line for line in lines if line.startswith("drake-mm: error in ")]
    assert len(refusal) == 1, lines
    assert "robot.model_url = " in refusal[0], refusal[0]
    assert name in refusal[0] and word in refusal[0], refusal[0]


def test_the_unedited_copy_passes(tmp_path):
    scenario = _bad_scenario(tmp_path, lambda root: None)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(scenario), "--check"]) == 0, err.getvalue()


@settings(max_examples=15, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(defects())
def test_a_generated_bad_model_is_refused_by_check(defect):
    edit, name, word = defect
    with tempfile.TemporaryDirectory(prefix="drake_mm_bad_model_") as tmp:
        scenario = _bad_scenario(Path(tmp), edit)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(["run", str(scenario), "--check"])
        lines = err.getvalue().splitlines()
        assert status == 2, lines
        assert len(lines) == 1, lines
        _assert_refused(lines, name, word)


def test_bad_models_exit_2_from_the_command_line(tmp_path):
    cases = [(lambda root: _joint(root, "theta2").find("limit").set("velocity", "0"),
              "joint 'theta2'", "velocity limit"),
             (lambda root: _joint(root, "arm_mount").find("origin").set("xyz", "0.1 0 -0.3"),
              "link 'arm_base'", "below the floor")]
    for edit, name, word in cases:
        scenario = _bad_scenario(tmp_path, edit)
        proc = subprocess.run([sys.executable, "-m", "drake_mm", "run", str(scenario),
                               "--check"], capture_output=True, text=True, timeout=300,
                              check=False)
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert proc.stdout == ""
        _assert_refused(proc.stderr.splitlines(), name, word)
