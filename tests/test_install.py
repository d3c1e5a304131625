"""A regular install: the wheel carries the model package and the paper's scenarios.

The test builds the wheel (``pip wheel . --no-deps``) from a copy of the sources (so
that the build leaves no ``build/`` folder in the working tree), installs it with
``--no-deps`` into a fresh venv and runs the packaged ``trajectory_tracking`` for 2 s
from a temporary directory, where no source tree is in sight.

The fresh venv gets the dependencies (drake and the rest, ~1 GB) from this test's own
environment: a ``.pth`` file in its site-packages lists this interpreter's
site-packages folders, which Python appends to ``sys.path`` after the fresh venv's
own.  The wheel's ``drake_mm`` is therefore found first; the ``.pth`` files of the
appended folders are not run, so this environment's editable ``drake_mm`` stays out
(the test checks which ``drake_mm`` the fresh venv imports).
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DATA = {"drake_mm/models/package.xml", "drake_mm/models/urdf/mobile_manipulator.urdf",
                "drake_mm/scenarios/point_stabilization.yaml",
                "drake_mm/scenarios/trajectory_tracking.yaml",
                "drake_mm/scenarios/path_following.yaml",
                "drake_mm/scenarios/obstacle_avoidance.yaml",
                "drake_mm/scenarios/sweeps/fault_table.yaml"}


def _run(cmd, **kwargs):
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False,
                          **kwargs)
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "drake_mm", src / "drake_mm",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    wheels = tmp_path_factory.mktemp("wheels")
    _run([sys.executable, "-m", "pip", "wheel", str(src), "-w", str(wheels), "--no-deps",
          "-q"])
    (path,) = wheels.glob("drake_mm-*.whl")
    return path


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory, wheel):
    venv = tmp_path_factory.mktemp("venv")
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    purelib = Path(_run([str(python), "-c",
                         "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
                        ).stdout.strip())
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (purelib / "_dependencies_from_the_test_environment.pth").write_text(
        "\n".join(sorted(ours)) + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
          str(wheel)])
    return venv


def test_the_wheel_holds_the_model_package_and_the_scenarios(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert PACKAGE_DATA <= names
    # Nothing outside the package (no top-level models/ or experiments/).
    tops = {n.split("/")[0] for n in names}
    assert tops == {"drake_mm", wheel.name.split("-")[0] + "-" + wheel.name.split("-")[1]
                    + ".dist-info"}


def test_the_installed_package_runs_a_packaged_scenario_from_anywhere(fresh_venv, tmp_path):
    python = fresh_venv / "bin" / "python"
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    script = ("import drake_mm, drake_mm.robot.model as m, drake_mm.scenarios as e; "
              "print(drake_mm.__file__); print(m.models_dir()); print(e.SCENARIOS_DIR); "
              "from drake_mm.robot.kinematics import MobileManipulatorKinematics; "
              "print(MobileManipulatorKinematics().platform_box())")
    where = _run([str(python), "-c", script], cwd=work, env=env).stdout.split("\n")
    # The wheel's copy, its package data, the package:// model resolved from it.
    for line in where[:3]:
        assert Path(line).resolve().is_relative_to(fresh_venv.resolve()), where
    assert where[3] == "(0.508, 0.497, 0.274, 0.0)"   # the URDF's collision box
    out = tmp_path / "out"
    proc = _run([str(fresh_venv / "bin" / "drake-mm"), "run", "trajectory_tracking",
                 "--duration", "2", "--no-figures", "--out", str(out)], cwd=work, env=env)
    summary = json.loads((out / "trajectory_tracking" / "summary.json").read_text())
    assert summary["complete"], proc.stdout + proc.stderr
    assert summary["simulated_s"] == pytest.approx(2.0)
    assert (out / "trajectory_tracking" / "log.npz").is_file()
    assert list(work.iterdir()) == []   # nothing written where it was started
    # run-paper finds the four packaged scenarios too.
    _run([str(fresh_venv / "bin" / "drake-mm"), "run-paper", "--duration", "0.5",
          "--no-figures", "--out", str(tmp_path / "paper")], cwd=work, env=env)
    for name in ("point_stabilization", "trajectory_tracking", "path_following",
                 "obstacle_avoidance"):
        s = json.loads((tmp_path / "paper" / name / "summary.json").read_text())
        assert s["complete"] and s["simulated_s"] == pytest.approx(0.5), name
    # An unknown name is bad input (status 2) naming the packaged experiments.
    bad = subprocess.run([str(fresh_venv / "bin" / "drake-mm"), "run", "trajectory_trackin",
                          "--out", str(out)], capture_output=True, text=True, cwd=work,
                         env=env, timeout=300, check=False)
    assert bad.returncode == 2
    assert "trajectory_trackin" in bad.stderr and "trajectory_tracking" in bad.stderr
