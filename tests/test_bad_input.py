"""Every class of bad input: exit status 2 and one line naming the file and the field,
nothing run; values legal but absurd for the machine refused with the estimate; output
folders and full disks named, and what was written before left whole.

The expected lines, columns, sample counts and sizes are worked out by hand in each test
(the log holds 76 numbers per sample for the robot's 3 arm joints: t 1, q 6, v 5, h 3,
h_d 3, v_hd 3, h_tilde 3, v_c 5, v_ref 5, v_ref_demand 5, v_obs 2, chi_hat 6, w, slip, d,
alpha, scaling_count, damped_count 1 each, arm_points 4 x 3 = 12, and with the safety
layer on (the default) v_s 5 and safety 6; path following adds rho and s).
"""

import errno
import io
import json
import os
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from drake_mm import cli
from drake_mm.common.atomic import atomic_write
from drake_mm.common.errors import OutputError
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline import batch_checks, budget
from drake_mm.pipeline import run as run_module
from drake_mm.pipeline import scenario as scenario_module
from drake_mm.pipeline import simulation
from drake_mm.pipeline.batch_checks import check_output_dir, load_checked
from drake_mm.pipeline.budget import MAX_WALL_S, check_run_time, estimate_run
from drake_mm.pipeline.scenario import MAX_SCENARIO_BYTES, ScenarioError, load_scenario
from drake_mm.pipeline.validation import check_scenario
from drake_mm.schema import Scenario

TRAJECTORY = SCENARIOS_DIR / "trajectory_tracking.yaml"
VALUES_PER_SAMPLE = 76  # see the module docstring


def cli_main(*args):
    """``drake-mm ARGS`` in this process: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = cli.main([str(a) for a in args])
    return status, out.getvalue(), err.getvalue()


def assert_one_error_line(stderr, *needles):
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("drake-mm: error"), stderr
    assert "Traceback" not in stderr
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"


# ----------------------------------------------------------------------------
# files that cannot be read
# ----------------------------------------------------------------------------
def test_missing_file(tmp_path):
    f = tmp_path / "nowhere.yaml"
    with pytest.raises(ScenarioError, match="no such file") as info:
        load_scenario(f)
    assert info.value.source == str(f) and info.value.field == ""
    status, _, err = cli_main("run", f, "--out", tmp_path / "out")
    assert status == 2
    assert_one_error_line(err, str(f), "no such file")
    assert not (tmp_path / "out").exists()


def test_a_directory_is_not_a_scenario_file(tmp_path):
    (tmp_path / "a.yaml").write_text("{}\n")
    with pytest.raises(ScenarioError, match="is a directory") as info:
        load_scenario(tmp_path)
    assert "a.yaml" in str(info.value)  # what it holds, to help
    status, _, err = cli_main("run", tmp_path, "--out", tmp_path / "out")
    assert status == 2
    assert_one_error_line(err, str(tmp_path), "is a directory")


def test_a_fifo_is_not_read(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_scenario(fifo)  # would block forever if it were opened


def test_a_file_that_cannot_be_read(tmp_path, monkeypatch):
    f = tmp_path / "secret.yaml"
    f.write_text("duration: 5\n")
    if os.geteuid() != 0:  # a real permission (root reads everything)
        f.chmod(0)
    else:
        def denied(*args, **kwargs):
            raise PermissionError(errno.EACCES, "Permission denied", str(f))
        monkeypatch.setattr(scenario_module, "open", denied, raising=False)
    with pytest.raises(ScenarioError, match="permission denied") as info:
        load_scenario(f)
    assert str(f) in str(info.value)


def test_a_file_that_is_not_utf8(tmp_path):
    f = tmp_path / "latin1.yaml"
    # Line 2 is "name: caf\xe9": 9 characters before the bad byte -> column 10.
    f.write_bytes(b"duration: 5\nname: caf\xe9\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    e = info.value
    assert (e.line, e.column) == (2, 10)
    assert "not UTF-8" in str(e) and "0xe9" in str(e)


def test_random_bytes_are_not_a_scenario(tmp_path):
    f = tmp_path / "binary.yaml"
    f.write_bytes(bytes(range(256)))
    with pytest.raises(ScenarioError):
        load_scenario(f)


@pytest.mark.parametrize("text", ["", "\n\n  \n", "# only a comment\n", "---\n"])
def test_an_empty_file(tmp_path, text):
    f = tmp_path / "empty.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError, match="empty"):
        load_scenario(f)


def test_a_file_too_large_for_a_scenario(tmp_path):
    f = tmp_path / "huge.yaml"
    f.write_text("#" * (MAX_SCENARIO_BYTES + 1))
    with pytest.raises(ScenarioError, match="larger than a scenario file"):
        load_scenario(f)


def test_an_empty_mapping_is_the_default_scenario(tmp_path):
    f = tmp_path / "defaults.yaml"
    f.write_text("{}\n")
    sc = load_scenario(f)
    assert sc.name == "defaults" and sc.duration == Scenario().duration


# ----------------------------------------------------------------------------
# text that is not a scenario: (yaml, field, line, column, words of the message)
# ----------------------------------------------------------------------------
NOT_A_SCENARIO = {
    # YAML syntax: the flow sequence opened at line 2, column 6 ("  K: [") never closes;
    # the parser notices at the end of the text (line 3, column 1).
    "unclosed_bracket": ("controller:\n  K: [0.12, 0.12\n", "", 3, 1,
                         ["YAML syntax error", "expected ',' or ']'", "line 2, column 6"]),
    "tab_indent": ("controller:\n\tK: [1, 1, 1]\n", "", 2, 1,
                   ["YAML syntax error", "'\\t'"]),
    "two_documents": ("duration: 5\n---\nduration: 6\n", "", 2, 1,
                      ["YAML syntax error", "single document"]),
    # A section with nothing under it: the null value right after "controller:" (11
    # characters) -> column 12.
    "null_section": ("controller:\n", "controller", 1, 12, ["is empty (null)", "K, L_K"]),
    "null_obstacle": ("obstacles:\n  -\n", "obstacles[0]", 2, 4, ["is empty (null)"]),
    "list_for_a_section": ("controller: [1, 2]\n", "controller", 1, 13,
                           ["a section of fields is expected, got a list"]),
    "number_for_a_section": ("reference:\n  paper: 3\n", "reference.paper", 2, 10,
                             ["section", "the number 3"]),
    "null_list": ("initial_q:\n", "initial_q", 1, 11, ["a list of numbers", "null",
                                                       "write [] for none"]),
    "number_for_a_list": ("controller:\n  K: 0.12\n", "controller.K", 2, 6,
                          ["a list of numbers is expected, got the number 0.12"]),
    "section_for_a_list": ("initial_q: {x: 1}\n", "initial_q", 1, 12, ["a list"]),
    "text_in_a_list": ("controller:\n  K: [0.12, fast, 0.12]\n", "controller.K[1]", 2, 13,
                       ["a number is expected, got the text 'fast'"]),
    "null_number": ("duration:\n", "duration", 1, 10, ["a number", "null"]),
    "text_for_a_number": ("duration: long\n", "duration", 1, 11, ["the text 'long'"]),
    "quoted_number": ('duration: "60"\n', "duration", 1, 11, ["the text '60'"]),
    "bool_for_a_number": ("duration: true\n", "duration", 1, 11, ["truth value"]),
    "huge_integer": ("duration: 1" + "0" * 400 + "\n", "duration", 1, 11, ["too large"]),
    "number_for_a_string": ("name: 12\n", "name", 1, 7, ["a string is expected"]),
    "fraction_for_an_integer": ("faults:\n  noise:\n    seed: 1.5\n", "faults.noise.seed", 3,
                                11, ["an integer is expected, got the number 1.5"]),
    "text_for_a_bool": ("simulator:\n  use_error_control: maybe\n",
                        "simulator.use_error_control", 2, 22, ["true or false"]),
    "unknown_key": ("duration: 5\ncontroler:\n  K: [1, 1, 1]\n", "controler", 2, 1,
                    ["unknown key", "did you mean controller?"]),
    "unknown_nested_key": ("controller:\n  KK: [1, 1, 1]\n", "controller.KK", 2, 3,
                           ["unknown key in controller", "did you mean controller.K?"]),
    "key_given_twice": ("duration: 5\nlog_period: 0.1\nduration: 6\n", "duration", 3, 1,
                        ["given twice (lines 1 and 3)"]),
    "a_list_not_a_mapping": ("- duration: 5\n", "", 1, 1, ["a YAML mapping", "got a list"]),
    "a_word_not_a_mapping": ("hello\n", "", 1, 1, ["a YAML mapping", "the text 'hello'"]),
    "python_tag": ("duration: !!python/name:os.system 5\n", "duration", 1, 11,
                   ["YAML tag", "not allowed"]),
}


@pytest.mark.parametrize("case", sorted(NOT_A_SCENARIO))
def test_not_a_scenario_names_file_field_line_and_column(tmp_path, case):
    text, field, line, column, words = NOT_A_SCENARIO[case]
    f = tmp_path / f"{case}.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    e = info.value
    assert (e.field, e.line, e.column) == (field, line, column), str(e)
    assert str(e).startswith(f"{f}, line {line}, column {column}: {field}")
    for w in words:
        assert w in str(e), f"{w!r} not in {e}"
    # The command line: status 2, one line naming the file and the field, nothing run.
    out = tmp_path / "out"
    status, stdout, stderr = cli_main("run", f, "--out", out)
    assert status == 2
    assert_one_error_line(stderr, f"error in {f}, line {line}", field, words[0])
    assert not out.exists() and stdout == ""


@pytest.mark.parametrize("text,needle", [
    ("initial_q: &a [1, *a]\n", "initial_q[1]"),      # a list that holds itself
    ("_template: &t {K: [0.2, 0.2, 0.2]}\ncontroller:\n  <<: *t\n  period: 0.02\n", None),
])
def test_anchors_and_merge_keys(tmp_path, text, needle):
    f = tmp_path / "anchors.yaml"
    f.write_text(text)
    if needle is None:  # a YAML template and a merge key: allowed, as with pydrake
        sc = load_scenario(f)
        assert sc.controller.K == [0.2, 0.2, 0.2] and sc.controller.period == 0.02
    else:
        with pytest.raises(ScenarioError, match=needle.replace("[", r"\[")):
            load_scenario(f)


def test_the_errors_survive_pickling():
    import pickle

    e = ScenarioError("controller.K = [1]: needs 3 values", source="a.yaml", line=3,
                      column=4)
    again = pickle.loads(pickle.dumps(e))
    assert (again.field, again.source, again.line, again.column) == (
        "controller.K", "a.yaml", 3, 4)
    assert str(again) == str(e) == "a.yaml, line 3, column 4: controller.K = [1]: needs 3 values"


# ----------------------------------------------------------------------------
# the issue's cases through the real command (a process of its own)
# ----------------------------------------------------------------------------
ISSUE_CASES = {
    "unclosed_bracket": ("controller: {K: [0.12, 0.12, 0.12}\n", "line 1"),
    "empty_section": ("controller:\n", "controller"),
    "log_period_1e-7": ("log_period: 1e-7\n", "log_period"),
}


@pytest.mark.parametrize("case", sorted(ISSUE_CASES) + ["directory", "out_is_a_file"])
def test_the_issue_cases_end_in_one_line_and_status_2(tmp_path, case):
    out = tmp_path / "out"
    if case == "directory":
        target, needle = tmp_path, "is a directory"
    elif case == "out_is_a_file":
        out.write_text("not a folder\n")
        target, needle = TRAJECTORY, "is a file, not a folder"
    else:
        text, needle = ISSUE_CASES[case]
        target = tmp_path / f"{case}.yaml"
        target.write_text(text)
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run", str(target), "--out",
                          str(out)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stdout + res.stderr
    assert_one_error_line(res.stderr, needle)
    assert res.stdout == ""
    assert not out.is_dir()


# ----------------------------------------------------------------------------
# values legal but absurd for the machine
# ----------------------------------------------------------------------------
def test_log_period_shorter_than_the_plant_step_is_refused_with_the_estimate():
    sc = load_scenario(TRAJECTORY)
    sc.log_period = 1e-7
    with pytest.raises(ScenarioError) as info:
        check_scenario(sc)
    msg = str(info.value)
    # 60 s / 1e-7 s + 1 = 6e8 samples; x 76 values x 8 bytes = 3.65e11 bytes.
    assert info.value.field == "log_period"
    for needle in ("log_period = 1e-07 s", "robot.time_step = 0.001 s", "6e+08 samples",
                   "365 GB", "allowed: >= robot.time_step"):
        assert needle in msg, msg


@pytest.mark.parametrize("field", ["controller.period", "sensor.period",
                                   "guards.check_period", "faults.noise.period"])
def test_event_periods_shorter_than_the_plant_step_are_refused(field):
    sc = load_scenario(TRAJECTORY)
    if field.startswith("faults"):
        sc.faults.noise.q_sigma = [0.001] * 6
    section, name = field.rsplit(".", 1)
    obj = sc
    for part in section.split("."):
        obj = getattr(obj, part)
    setattr(obj, name, 5e-4)
    with pytest.raises(ScenarioError, match=rf"^{field} = 0.0005 s: shorter than the plant"):
        check_scenario(sc)


def test_noise_period_matters_only_with_noise():
    sc = load_scenario(TRAJECTORY)
    sc.faults.noise.period = 5e-4  # no noise: no event
    check_scenario(sc)


def test_estimate_counts_the_log_of_a_real_run():
    """The estimate from the log schema against the arrays a 2 s run really logs."""
    sc = load_scenario(TRAJECTORY)
    sc.duration, sc.log_period = 2.0, 0.01
    est = estimate_run(sc, 3)
    prepared = simulation.prepare_run(sc)
    context, _, error = simulation.simulate(prepared, progress=False)
    assert error is None
    log = simulation.collect_log(prepared, context)
    n = len(log["t"])
    assert n == 201 == est.samples  # 2 / 0.01 + 1
    per_sample = sum(a.nbytes for a in log.values() if a.shape[:1] == (n,))
    assert est.values_per_sample == VALUES_PER_SAMPLE
    assert per_sample == est.log_bytes == 201 * 76 * 8


def test_estimate_of_path_following_adds_rho_and_s():
    sc = load_scenario(SCENARIOS_DIR / "path_following.yaml")
    assert estimate_run(sc, 3).values_per_sample == VALUES_PER_SAMPLE + 2


def test_a_log_larger_than_the_memory_is_refused(monkeypatch):
    monkeypatch.setattr(budget, "available_memory_bytes", lambda: 1e9)
    sc = load_scenario(TRAJECTORY)
    sc.log_period = 0.001
    check_scenario(sc)  # 60001 samples x 76 x 8 = 36.5 MB of log: 410 MB, fits in 1 GB
    sc.duration = 6000.0
    with pytest.raises(ScenarioError) as info:
        check_scenario(sc)
    # 6e6 + 1 samples x 76 x 8 = 3.65e9 bytes of log; 0.3e9 + 3 x 3.65e9 = 11.2e9.
    msg = str(info.value)
    for needle in ("log_period = 0.001 s, duration = 6000 s", "11.2 GB of memory",
                   "6e+06 logged samples of 76 values", "log.npz 3.65 GB",
                   "1 GB this machine has available"):
        assert needle in msg, msg


def test_available_memory_is_read_from_the_machine():
    avail = budget.available_memory_bytes()
    with open("/proc/meminfo") as f:
        fields = dict(line.split(":", 1) for line in f)
    mem_available = float(fields["MemAvailable"].split()[0]) * 1024
    assert 0 < avail <= mem_available


def test_run_time_warned_then_refused_unless_forced():
    sc = Scenario()
    sc.log_period = 10.0
    # At the stated real-time factor 4 (C++ blocks, 1 ms step): wall = duration / 4.
    sc.duration = 60.0
    assert check_run_time(sc) is None                       # 15 s
    sc.duration = 20000.0
    warning = check_run_time(sc)                            # 5000 s = 1.39 h: warned
    assert "about 1.39 h of wall time" in warning and "2e+07 simulator steps" in warning
    sc.duration = 500000.0                                  # 125000 s = 1.45 days
    with pytest.raises(ScenarioError, match="about 1.45 days of wall time") as info:
        check_run_time(sc)
    assert info.value.field == "duration" and "--force" in str(info.value)
    assert "1.45 days" in check_run_time(sc, force=True)
    assert estimate_run(sc).wall_s > MAX_WALL_S


@pytest.mark.parametrize("change,wall", [
    (dict(implementation="python"), 60 / 1.5),                 # RTF 1.5
    (dict(time_step=1e-4), 60 / 4 * 10),                       # ten times the steps
    (dict(integration_scheme="runge_kutta3"), 60 / 4 * 3),     # multi-stage scheme
    (dict(target_realtime_rate=0.01), 60 / 0.01),              # paced by the simulator
])
def test_run_time_estimate_scales_with_what_costs(change, wall):
    sc = Scenario()
    for key, value in change.items():
        target = sc.robot if key == "time_step" else (
            sc.simulator if key in ("integration_scheme", "target_realtime_rate") else sc)
        setattr(target, key, value)
        if key == "time_step":
            sc.simulator.max_step_size = value
    assert estimate_run(sc).wall_s == pytest.approx(wall)


def test_cli_refuses_a_run_of_days_and_force_runs_it(tmp_path):
    f = tmp_path / "long.yaml"
    f.write_text("duration: 500000\nlog_period: 10\n")
    status, _, err = cli_main("run", f, "--out", tmp_path / "out")
    assert status == 2
    assert_one_error_line(err, str(f), "duration = 500000 s", "1.45 days", "--force")
    status, out, err = cli_main("run", f, "--check", "--force")
    assert status == 0 and "ok;" in out
    assert err.startswith("drake-mm: warning:") and "1.45 days" in err


@pytest.mark.parametrize("name", ["../elsewhere", "a/b", "", ".hidden", "x" * 101])
def test_a_name_that_is_not_a_folder_name(name):
    sc = Scenario()
    sc.name = name
    with pytest.raises(ScenarioError, match="name = .*folder name"):
        check_scenario(sc)


def test_two_runs_with_one_name_are_refused(tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    for f in (a, b):
        f.write_text("name: same\nduration: 1\n")
    status, _, err = cli_main("run", a, b, "--out", tmp_path / "out")
    assert status == 2
    assert_one_error_line(err, str(b), "name = 'same'", str(a))
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("field,value,needle", [
    ("integration_scheme", "cenic", "subsystem named 'plant'"),
    ("integration_scheme", "leapfrog", "allowed"),
    ("start_time", 1.0, "must be 0"),
    ("accuracy", 0.0, "must be > 0"),
    ("target_realtime_rate", -1.0, "must be >= 0"),
])
def test_simulator_settings_that_cannot_run(field, value, needle):
    sc = Scenario()
    setattr(sc.simulator, field, value)
    with pytest.raises(ScenarioError, match=f"simulator.{field} = .*{needle}"):
        check_scenario(sc)


@pytest.mark.parametrize("seed", [-1, 2 ** 31])
def test_noise_seed_out_of_range(seed):
    sc = Scenario()
    sc.faults.noise.seed = seed
    with pytest.raises(ScenarioError, match="faults.noise.seed"):
        check_scenario(sc)


def test_payload_off_time_nan():
    sc = Scenario()
    sc.faults.payload.off_time = float("nan")
    with pytest.raises(ScenarioError, match="faults.payload.off_time"):
        check_scenario(sc)


def test_a_file_and_its_field_for_a_value_error(tmp_path):
    f = tmp_path / "gain.yaml"
    f.write_text("controller:\n  K: [0.12, -1, 0.12]\n")
    with pytest.raises(ScenarioError) as info:
        load_checked(f)
    assert info.value.source == str(f) and info.value.field == "controller.K"


# ----------------------------------------------------------------------------
# the output folder
# ----------------------------------------------------------------------------
def test_out_that_is_a_file_or_under_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x\n")
    for out, needle in ((f, "is a file, not a folder"), (f / "sub", "is a file, so no")):
        status, _, err = cli_main("run", TRAJECTORY, "--out", out)
        assert status == 2
        assert_one_error_line(err, f"--out {out}", needle)
    assert f.read_text() == "x\n"


def test_out_that_cannot_be_written(tmp_path, monkeypatch):
    out = tmp_path / "locked"
    out.mkdir()
    if os.geteuid() != 0:
        out.chmod(0o500)
    else:  # root writes anywhere: the refusal of the operating system, simulated
        def denied(path, *args, **kwargs):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        monkeypatch.setattr(batch_checks, "open", denied, raising=False)
    try:
        status, _, err = cli_main("run", TRAJECTORY, "--out", out)
    finally:
        out.chmod(0o700)
    assert status == 2
    assert_one_error_line(err, f"--out {out}", "cannot write in this folder",
                          "Permission denied")
    assert list(out.iterdir()) == []


def test_run_folder_taken_by_a_file(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "trajectory_tracking").write_text("x\n")
    status, _, err = cli_main("run", TRAJECTORY, "--out", out)
    assert status == 2
    assert_one_error_line(err, str(out / "trajectory_tracking"), "is a file")


def test_not_enough_disk_for_the_logs(tmp_path, monkeypatch):
    import collections

    usage = collections.namedtuple("usage", "total used free")
    monkeypatch.setattr(batch_checks.shutil, "disk_usage", lambda p: usage(1e9, 1e9 - 1e6, 1e6))
    status, _, err = cli_main("run", TRAJECTORY, "--out", tmp_path / "out")
    # 1201 samples x 76 x 8 = 730208 bytes of log + 20 MB for the rest = 20.7 MB.
    assert status == 2
    assert_one_error_line(err, "need about 20.7 MB of disk", "only 1 MB is free")


def _fill_the_disk(monkeypatch, after_bytes=100):
    """np.savez writes ``after_bytes`` then finds the disk full."""
    def savez(file, **arrays):
        file.write(b"\0" * after_bytes)
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(run_module.np, "savez", savez)


def _short(tmp_path, name="short", duration=0.5):
    f = tmp_path / f"{name}.yaml"
    f.write_text(TRAJECTORY.read_text().replace("name: trajectory_tracking", f"name: {name}")
                 .replace("duration: 60.0", f"duration: {duration}"))
    return f


def test_disk_full_while_writing_the_log(tmp_path, monkeypatch):
    sc = load_scenario(_short(tmp_path))
    out = tmp_path / "out"
    run_dir = out / "short"
    _fill_the_disk(monkeypatch)
    with pytest.raises(OutputError, match=f"cannot write {run_dir / 'log.npz'}: No space"):
        run_module.run_scenario(sc, out, figures=False, progress=False)
    # A run without its log is not kept: no run folder, no half-written file, no
    # staging folder left.
    assert not run_dir.exists()
    assert [p.name for p in out.iterdir()] == [".short.lock"]


def _digests(folder):
    import hashlib

    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir())}


def test_disk_full_while_writing_a_rerun_s_log_keeps_the_old_run(tmp_path, monkeypatch):
    """A rerun whose log.npz cannot be written (the disk full) does not replace the
    complete earlier run: its files stay byte for byte, the command exits 1 with one
    line naming the file and the system's reason, and no staging folder is left."""
    out = tmp_path / "out"
    status, _, err = cli_main("run", _short(tmp_path, duration=0.3), "--out", out,
                              "--no-figures", "-q")
    assert status == 0, err
    run_dir = out / "short"
    before = _digests(run_dir)
    assert {"log.npz", "summary.json", "scenario.yaml"} <= set(before)
    _fill_the_disk(monkeypatch)
    status, _, err = cli_main("run", _short(tmp_path, duration=0.5), "--out", out,
                              "--no-figures", "-q")
    assert status == 1
    assert_one_error_line(err, f"cannot write {run_dir / 'log.npz'}: No space left on "
                               "device", f"{run_dir} is left as it was")
    assert _digests(run_dir) == before
    assert not list(out.glob(".short.staging-*"))


def test_disk_full_in_a_batch_exits_1_naming_the_file(tmp_path, monkeypatch):
    first, second = _short(tmp_path, "first"), _short(tmp_path, "second")
    out = tmp_path / "out"
    _fill_the_disk(monkeypatch)
    status, _, err = cli_main("run", first, second, "--out", out, "--no-figures", "-q")
    assert status == 1
    assert f"cannot write {out / 'first' / 'log.npz'}: No space left on device" in err
    assert "Traceback" not in err and "remaining runs are not started" in err
    assert not (out / "second").exists()


def test_disk_full_while_drawing_keeps_the_log(tmp_path, monkeypatch):
    import drake_mm.analysis.figures as figures

    def make_figures(log, run_dir, name, **kwargs):
        (run_dir / f"{name}_first.png").write_bytes(b"\x89PNG")
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(figures, "make_figures", make_figures)
    sc = load_scenario(_short(tmp_path))
    out = tmp_path / "out"
    with pytest.raises(OutputError, match="cannot write the figures"):
        run_module.run_scenario(sc, out, progress=False)
    log = np.load(out / "short" / "log.npz")
    assert len(log["t"]) == 11  # 0.5 s / 0.05 s + 1, whole and readable
    summary = json.loads((out / "short" / "summary.json").read_text())
    assert "No space left on device" in summary["output_error"]


def test_a_failed_write_leaves_the_old_file(tmp_path):
    f = tmp_path / "summary.json"
    f.write_text("old\n")

    def write(tmp):
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(OutputError, match=f"cannot write {f}: No space left on device"):
        atomic_write(f, write)
    assert f.read_text() == "old\n" and list(tmp_path.iterdir()) == [f]


def test_check_output_dir_creates_the_folder_and_leaves_no_probe(tmp_path):
    out = tmp_path / "a" / "b"
    assert check_output_dir(out) == out
    assert out.is_dir() and list(out.iterdir()) == []
