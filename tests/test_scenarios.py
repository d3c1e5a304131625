"""Scenario files, the Fig. 4 diagram and the CLI's handling of bad input."""

import subprocess
import sys

import numpy as np
import pytest

from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.scenario import ScenarioError, dump_scenario, load_scenario
from drake_mm.pipeline.resolve import resolve
from drake_mm.pipeline.station import BLOCKS, SAFETY_BLOCK, build_station
from drake_mm.schema import Scenario

EXPERIMENTS = SCENARIOS_DIR  # the packaged scenario files
PAPER = ["point_stabilization", "trajectory_tracking", "path_following", "obstacle_avoidance"]


@pytest.mark.parametrize("path", sorted(EXPERIMENTS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_scenario_file_loads_and_validates(path):
    sc = load_scenario(path)
    sc.validate()
    assert sc.name == path.stem
    # Section 5: the same controller parameters in all four, 30 % initial error.
    assert sc.controller.K == [0.12, 0.12, 0.12]
    assert sc.controller.L_K == [0.15, 0.15, 0.15]
    assert sc.controller.D == [0.14, 0.2, 0.02, 0.02, 0.02]
    # (the joint-limits run lets the arm's null-space rates up to 1 rad/s: its file says so)
    assert sc.controller.L_D == ([0.7, 1.0, 1.0, 1.0, 1.0] if path.stem == "joint_limits"
                                 else [0.7, 1.0, 0.1, 0.1, 0.1])
    assert sc.compensator.H == [33.4, 16.7]
    assert sc.compensator.initial_error == pytest.approx(0.3)
    assert sc.obstacle_avoidance.k_uobs == 0.5 and sc.obstacle_avoidance.k_wobs == 0.9


def test_all_four_paper_experiments_exist():
    assert set(PAPER) <= {p.stem for p in EXPERIMENTS.glob("*.yaml")}
    assert len(PAPER) == 4


def test_scenario_round_trips_through_yaml(tmp_path):
    sc = load_scenario(EXPERIMENTS / "obstacle_avoidance.yaml")
    f = tmp_path / "again.yaml"
    f.write_text(dump_scenario(sc))
    again = load_scenario(f)
    assert again.obstacles[0].position == sc.obstacles[0].position
    assert again.controller == sc.controller


def test_misspelt_key_is_an_error(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("duration: 10\ncontroler:\n  K: [1, 1, 1]\n")
    with pytest.raises(ScenarioError, match="controler") as info:
        load_scenario(f)
    assert info.value.field == "controler" and info.value.line == 2


def test_diagram_names_every_block_and_the_connections_of_fig4():
    station = build_station(resolve(load_scenario(EXPERIMENTS / "obstacle_avoidance.yaml")))
    dot = station.diagram.GetGraphvizString(max_depth=1)
    for name in ("mobile_manipulator", "reference", "kinematic_controller", "range_sensor",
                 "impedance_filter", "dynamic_compensator"):
        assert f"name={name}" in dot
    d = station.diagram
    # Fig. 4: reference -> controller -> compensator -> robot -> (q, v) back.
    sys_of = {name: station.system(name) for name in BLOCKS + (SAFETY_BLOCK,)}
    connections = d.connection_map()
    found = {(src[0].get_name(), int(src[1]), dst[0].get_name(), int(dst[1]))
             for dst, src in connections.items()}

    def port(sysname, kind, name):
        s = sys_of[sysname]
        p = s.GetOutputPort(name) if kind == "out" else s.GetInputPort(name)
        return s.get_name(), int(p.get_index())

    expected = [
        (("reference", "h_d"), ("kinematic_controller", "h_d")),
        (("reference", "v_hd"), ("kinematic_controller", "v_hd")),
        (("mobile_manipulator", "q"), ("kinematic_controller", "q")),
        (("impedance_filter", "v_obs"), ("kinematic_controller", "v_obs")),
        (("range_sensor", "d"), ("impedance_filter", "d")),
        (("range_sensor", "alpha"), ("impedance_filter", "alpha")),
        (("mobile_manipulator", "query"), ("range_sensor", "query")),
        # ... through the safety layer (ours, on by default), then on as in Fig. 4.
        (("kinematic_controller", "v_c"), ("safety_layer", "v_c")),
        (("kinematic_controller", "v_c_dot"), ("safety_layer", "v_c_dot")),
        (("safety_layer", "v_s"), ("dynamic_compensator", "v_c")),
        (("safety_layer", "v_s_dot"), ("dynamic_compensator", "v_c_dot")),
        (("range_sensor", "scan"), ("safety_layer", "scan")),
        (("mobile_manipulator", "v"), ("dynamic_compensator", "v")),
        (("dynamic_compensator", "v_ref"), ("mobile_manipulator", "v_ref")),
    ]
    for (s_sys, s_port), (d_sys, d_port) in expected:
        assert (*port(s_sys, "out", s_port), *port(d_sys, "in", d_port)) in found, \
            f"{s_sys}.{s_port} -> {d_sys}.{d_port} missing"


@pytest.mark.parametrize("yaml_text,needle", [
    ("controller:\n  K: [0.12, -0.1, 0.12]\n", "controller.K"),
    ("controller:\n  period: 0\n", "controller.period"),
    ("duration: -1\n", "duration"),
    ("compensator:\n  mode: magic\n", "compensator.mode"),
    ("controller:\n  limits: [1, 2, 1.5, 1.5]\n", "controller.limits"),
])
def test_cli_rejects_bad_values_with_status_2(tmp_path, yaml_text, needle):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml_text)
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run", str(f), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True)
    assert res.returncode == 2, res.stderr
    assert needle in res.stderr
    assert "Traceback" not in res.stderr


def test_scenario_defaults_are_valid():
    Scenario().validate()


def test_with_the_safety_layer_off_the_controller_feeds_the_compensator():
    sc = load_scenario(EXPERIMENTS / "obstacle_avoidance.yaml")
    sc.safety.enabled = False
    station = build_station(resolve(sc))
    d = station.diagram
    names = {s.get_name() for s in d.GetSystems()}
    assert SAFETY_BLOCK not in names and names == set(BLOCKS)
    found = {(src[0].get_name(), src[0].get_output_port(int(src[1])).get_name(),
              dst[0].get_name(), dst[0].get_input_port(int(dst[1])).get_name())
             for dst, src in d.connection_map().items()}
    for port in ("v_c", "v_c_dot"):
        assert ("kinematic_controller", port, "dynamic_compensator", port) in found


def test_the_fig4_picture_drops_only_the_station_ports():
    from drake_mm.analysis.diagrams import without_exported_ports

    station = build_station(resolve(load_scenario(EXPERIMENTS / "trajectory_tracking.yaml")))
    dot = station.diagram.GetGraphvizString(max_depth=1)
    pic = without_exported_ports(dot)
    assert "output ports" in dot and "output ports" not in pic
    assert "color=green" in dot and "color=green" not in pic
    for name in BLOCKS:
        assert f"name={name}" in pic
    edges = [line for line in dot.splitlines() if "->" in line and "green" not in line]
    assert edges and all(edge in pic.splitlines() for edge in edges)


# ----------------------------------------------------------------------------
# the command line: --version, -q, --check; what a summary records of its making
# ----------------------------------------------------------------------------
REPO = EXPERIMENTS.parents[1]


def _pinned_drake() -> str:
    """The drake version pinned in pyproject.toml ("drake==X")."""
    import re

    return re.search(r'"drake==([^"]+)"', (REPO / "pyproject.toml").read_text()).group(1)


def _cli(*args):
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from drake_mm import cli

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = cli.main([str(a) for a in args])
    return status, out.getvalue(), err.getvalue()


def test_version_names_drake_mm_drake_and_python():
    import platform

    res = subprocess.run([sys.executable, "-m", "drake_mm", "--version"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == (f"drake-mm 0.1.0 (drake {_pinned_drake()}, Python "
                                  f"{platform.python_version()})")


def test_quiet_drops_the_progress_lines_only(tmp_path):
    base = ("run", EXPERIMENTS / "trajectory_tracking.yaml", "--duration", "0.5",
            "--no-figures", "--out", tmp_path)
    status, out, err = _cli(*base)
    assert status == 0 and "t =    0.5 / 0.5 s" in err and "[1/1] trajectory_tracking" in out
    status, out, err = _cli(*base, "-q")
    assert status == 0 and err == ""
    assert "[1/1]" not in out and "trajectory_tracking: |h~| final" in out
    status, out, err = _cli("run", tmp_path / "missing.yaml", "--quiet")
    assert status == 2 and "no such file" in err  # errors are still printed


def test_check_runs_nothing_and_prints_the_estimate(tmp_path):
    out = tmp_path / "out"
    status, stdout, err = _cli("run", EXPERIMENTS / "trajectory_tracking.yaml", "--check",
                               "--out", out)
    # 60 s / 0.05 s + 1 = 1201 samples of 76 numbers (tests/test_bad_input.py): 730208
    # bytes; 60 s at RTF 4: 15 s.
    assert status == 0 and err == ""
    assert "trajectory_tracking: ok; 1.2e+03 samples of 76 values (log.npz 730 kB)" in stdout
    assert "about 15 s wall" in stdout
    assert not out.exists()


def test_summary_records_versions_time_command_and_commit(tmp_path):
    import datetime
    import importlib.metadata as md
    import json

    import matplotlib
    import numpy as np
    import scipy

    from drake_mm.pipeline.run import run_scenario

    sc = load_scenario(EXPERIMENTS / "trajectory_tracking.yaml")
    sc.duration = 0.2
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    run_scenario(sc, tmp_path, figures=False, progress=False)
    after = datetime.datetime.now(datetime.timezone.utc)
    v = json.loads((tmp_path / "trajectory_tracking" / "summary.json").read_text())["versions"]
    assert v["drake"] == _pinned_drake() == md.version("drake")
    assert (v["numpy"], v["scipy"], v["matplotlib"]) == (
        np.__version__, scipy.__version__, matplotlib.__version__)
    assert v["drake_mm"] == "0.1.0"
    stamp = datetime.datetime.fromisoformat(v["timestamp"])
    assert stamp.tzinfo is not None and before <= stamp <= after
    assert v["command"] == sys.argv
    git = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True)
    expected = git.stdout.strip() if (REPO / ".git").exists() and git.returncode == 0 else None
    assert v["git_commit"] == expected


def test_no_git_is_no_commit_and_no_failure(monkeypatch, tmp_path):
    from drake_mm.pipeline import run

    monkeypatch.setenv("PATH", str(tmp_path))  # no git on the PATH
    assert run.git_commit() is None
    assert run.versions()["git_commit"] is None
    assert run.git_commit(tmp_path) is None  # and a folder that is not a checkout


def test_run_variants_runs_each_changed_copy_and_loads_its_log(tmp_path):
    from drake_mm.pipeline.run import run_variants

    base = load_scenario(EXPERIMENTS / "trajectory_tracking.yaml")

    def mode(m):
        def change(sc):
            sc.compensator.mode = m
        return change

    runs = run_variants(base, {"a": ("with", mode("adaptive")), "n": ("without", mode("none"))},
                        tmp_path, duration=0.5, progress=False)
    assert base.name == "trajectory_tracking" and base.duration == 60.0   # untouched
    for key, name, m in (("a", "with", "adaptive"), ("n", "without", "none")):
        sc, summary, log = runs[key]
        assert (sc.name, sc.compensator.mode, sc.duration) == (name, m, 0.5)
        assert summary["complete"] and (tmp_path / name / "log.npz").is_file()
        assert log["t"][-1] == pytest.approx(0.5) and len(log["t"]) == 11   # 0.5 / 0.05 + 1
    # no compensation: v_ref = v_c (eq. 27 bypassed); with it they differ
    assert np.array_equal(runs["n"][2]["v_ref"], runs["n"][2]["v_c"])
    assert not np.array_equal(runs["a"][2]["v_ref"], runs["a"][2]["v_c"])
