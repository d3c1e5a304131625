"""Every command checks its arguments like ``run`` checks a scenario: exit 2, one line
naming the option and the value, no traceback, nothing run or written; ``sweep`` and
``fault-table`` have ``--check``."""

import pytest

from drake_mm.cli import main
from drake_mm.common.arguments import ArgumentError, non_negative, positive


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf"), "3"])
def test_positive_refuses_by_name(value):
    with pytest.raises(ArgumentError, match=r"--duration = .*: must be a finite number > 0"):
        positive("--duration", value)


def test_the_checks_accept_what_they_should():
    assert positive("--duration", 0.5) == 0.5 and positive("--duration", None) is None
    assert non_negative("--seed", 0) == 0
    with pytest.raises(ArgumentError, match="--seed = -1"):
        non_negative("--seed", -1)


@pytest.mark.parametrize("argv, words", [
    (["identify", "--duration", "-1"], ["--duration = -1.0"]),
    (["identify", "--duration", "inf"], ["--duration = inf"]),
    (["identify", "--payload-mass", "nan"], ["--payload-mass = nan"]),
    (["identify", "--seed", "-2"], ["--seed = -2"]),
    (["identify", "--scenario", "no_such_file.yaml"], ["no_such_file.yaml", "no such file"]),
    (["error-budget", "--duration", "0"], ["--duration = 0.0"]),
    (["fault-table", "--duration", "-1"], ["--duration = -1.0"]),
    (["run", "trajectory_tracking", "--duration", "nan"], ["--duration = nan"]),
    # 1e9 s of 1 ms samples would be 8 TB per array: refused before any allocation
    (["identify", "--duration", "1e9"], ["--duration = 1e+09", "at most 3600 s"]),
    (["error-budget", "--duration", "3601"], ["--duration = 3601", "at most 3600 s"]),
])
def test_bad_arguments_exit_2_with_one_line_and_touch_nothing(argv, words, tmp_path,
                                                              capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    argv = argv + (["--out", str(out)] if argv[0] in ("error-budget", "fault-table", "run")
                   else [])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [["error-budget"], ["fault-table"],
                                     ["sweep", "SWEEP"]], ids=lambda c: c[0])
@pytest.mark.parametrize("where", ["itself", "a parent"])
def test_an_out_that_is_a_file_exits_2_with_one_line(command, where, tmp_path, capsys):
    """``--out`` a file (or under one): refused like run's, the file untouched."""
    blocker = tmp_path / "results"
    blocker.write_text("keep me\n")
    out = blocker if where == "itself" else blocker / "sub"
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    argv = [str(sweep) if a == "SWEEP" else a for a in command]
    assert main(argv + ["--out", str(out), "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"--out {out}" in err and str(blocker) in err
    assert blocker.read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results", "s.yaml"]


def test_at_most_refuses_above_its_limit():
    from drake_mm.common.arguments import at_most

    test = at_most(10.0, "s (a reason)")
    assert test("--duration", 10.0) == 10.0 and test("--duration", None) is None
    with pytest.raises(ArgumentError, match=r"--duration = 10.5: at most 10 s \(a reason\)"):
        test("--duration", 10.5)
    with pytest.raises(ArgumentError, match="must be a finite number > 0"):
        test("--duration", -1.0)


SWEEP = """\
description: "two cases, one refused"
base: trajectory_tracking
cases:
  - {name: good}
  - name: bad
    set:
      - {field: controller.K, value: [-0.1, 0.12, 0.12]}
"""


def test_sweep_check_lists_the_refused_runs_and_writes_nothing(tmp_path, capsys):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--check"]) == 2
    text = capsys.readouterr().out
    assert "2 run(s), 1 valid, 1 refused" in text
    assert "run0001: controller.K = [-0.1, 0.12, 0.12]" in text
    assert not out.exists()
    sweep.write_text(SWEEP.split("  - name: bad")[0])
    assert main(["sweep", str(sweep), "--out", str(out), "--check"]) == 0
    assert "1 run(s), 1 valid, 0 refused" in capsys.readouterr().out
    assert not out.exists()


def test_fault_table_check_validates_the_packaged_sweep(tmp_path, capsys):
    out = tmp_path / "ft"
    assert main(["fault-table", "--out", str(out), "--check"]) == 0
    assert "30 run(s), 30 valid, 0 refused" in capsys.readouterr().out
    assert not out.exists()


def test_a_sweep_whose_every_run_is_refused_exits_2_and_writes_nothing(tmp_path, capsys):
    """``--duration 1e9`` makes every run too large for the memory: bad input, not a
    sweep of failed rows; an earlier result in the folder stays as it was."""
    sweep = tmp_path / "s.yaml"
    sweep.write_text("base: trajectory_tracking\ngrid:\n"
                     "  - {field: compensator.mode, values: [adaptive, none]}\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text("an earlier result\n")
    assert main(["sweep", str(sweep), "--out", str(out), "--duration", "1e9"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "every run" in err and "(2 of 2; run0000: " in err and "duration = 1e+09" in err
    assert sorted(p.name for p in out.iterdir()) == ["results.csv"]
    assert (out / "results.csv").read_text() == "an earlier result\n"


@pytest.mark.parametrize("command", ["sweep", "fault-table"])
def test_a_refused_study_leaves_no_new_out_folder(command, tmp_path, capsys):
    """Every run refused (``--duration 1e9``): exit 2, and the new ``--out`` that the
    check of ``--out`` made is not left behind (its lock file beside it stays: removing
    it would race with the next locker)."""
    sweep = tmp_path / "s.yaml"
    sweep.write_text("base: trajectory_tracking\ngrid:\n"
                     "  - {field: compensator.mode, values: [adaptive, none]}\n")
    out = tmp_path / "out"
    argv = ([command, str(sweep)] if command == "sweep" else [command]) + [
        "--out", str(out), "--duration", "1e9"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "every run" in err, err
    assert not out.exists()
    assert {p.name for p in tmp_path.iterdir()} <= {"s.yaml", ".out.lock"}
