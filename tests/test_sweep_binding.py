"""A sweep folder belongs to one sweep: another sweep into it is refused (or, with
--force, the old files are moved aside, never deleted or mixed); a sample count
beyond MAX_RUNS is refused at once."""

import contextlib
import json
import socket
import threading
import time
from types import SimpleNamespace

import pytest

from drake_mm.studies.sweep.engine import BINDING, bind_folder, sweep_key
from drake_mm.studies.sweep.results import RECORD, RUNS_DIR
from drake_mm.studies.sweep_spec import MAX_RUNS, SweepError, expand_sweep, load_sweep


def _requests(*keys):
    return [SimpleNamespace(run_id=f"run{i:04d}", key=k) for i, k in enumerate(keys)]


def _old_sweep(out, keys):
    """A finished sweep's folder: binding, records, results."""
    reqs = _requests(*keys)
    bind_folder(out, "old.yaml", reqs)
    for r in reqs:
        (out / RUNS_DIR / r.run_id).mkdir(parents=True)
        (out / RUNS_DIR / r.run_id / RECORD).write_text(json.dumps({"key": r.key, "row": {}}))
    (out / "results.csv").write_text("index,run_id\n0,run0000\n")
    return reqs


def test_the_same_sweep_binds_again(tmp_path):
    reqs = _old_sweep(tmp_path, ["a", "b"])
    bind_folder(tmp_path, "old.yaml", reqs)                      # resume: fine
    bound = json.loads((tmp_path / BINDING).read_text())
    assert bound == {"sweep": "old.yaml", "key": sweep_key(reqs), "runs": 2}
    # ... and a longer sweep whose first runs are these: the hash differs
    assert sweep_key(_requests("a", "b", "c")) != sweep_key(reqs)


def test_another_sweep_is_refused_and_nothing_touched(tmp_path):
    _old_sweep(tmp_path, ["a", "b"])
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    with pytest.raises(SweepError, match=r"holds the sweep 'old.yaml' .* --force"):
        bind_folder(tmp_path, "new.yaml", _requests("a", "x"))
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_force_moves_the_old_files_aside(tmp_path):
    _old_sweep(tmp_path, ["a", "b"])
    bind_folder(tmp_path, "new.yaml", _requests("a", "x"), force=True)
    (aside,) = tmp_path.glob("replaced-*")
    assert (aside / RUNS_DIR / "run0001" / RECORD).exists()
    assert (aside / "results.csv").exists() and (aside / BINDING).exists()
    assert not (tmp_path / RUNS_DIR).exists() and not (tmp_path / "results.csv").exists()
    assert json.loads((tmp_path / BINDING).read_text())["sweep"] == "new.yaml"


def test_a_folder_without_binding_is_judged_by_its_runs(tmp_path):
    _old_sweep(tmp_path, ["a", "b"])
    (tmp_path / BINDING).unlink()                               # an older version's folder
    bind_folder(tmp_path, "old.yaml", _requests("a", "b"))     # its own runs: fine
    (tmp_path / BINDING).unlink()
    with pytest.raises(SweepError, match=r"runs not of this sweep \(run0001\)"):
        bind_folder(tmp_path, "new.yaml", _requests("a", "other"))


def test_a_huge_sample_count_is_refused_at_once(tmp_path):
    f = tmp_path / "huge.yaml"
    f.write_text("description: huge\nbase: trajectory_tracking\nsamples: 100000000\n"
                 "random:\n  - {field: duration, distribution: uniform, low: 1, high: 2}\n")
    with pytest.raises(SweepError, match=rf"100000000 runs .* at most {MAX_RUNS}"):
        expand_sweep(load_sweep(f), tmp_path)


@contextlib.contextmanager
def _silent_server():
    """A TCP port that accepts every connection and never says a word: yields its
    ``tcp://`` address and the list of connections it accepted."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    accepted, stop = [], threading.Event()

    def accept():
        server.settimeout(0.1)
        while not stop.is_set():
            try:
                accepted.append(server.accept()[0])
            except OSError:
                pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}", accepted
    finally:
        stop.set()
        thread.join()
        server.close()


def test_a_scheduler_port_that_never_answers_is_an_error_in_bounded_time():
    from drake_mm.studies.sweep.cluster import probe_scheduler

    start = time.monotonic()
    with _silent_server() as (address, accepted):
        with pytest.raises(SweepError, match=r"no Dask scheduler answered there within 1 s"):
            probe_scheduler(address, timeout=1.0)
    assert accepted and time.monotonic() - start < 30.0      # bounded, not for ever


def test_a_scheduler_that_never_answers_leaves_no_sweep_folder(tmp_path, monkeypatch,
                                                                capsys):
    """``drake-mm sweep --scheduler`` to a port that accepts and never answers: exit 2
    with one line, and the new ``--out`` is not left behind (no sweep.json, no runs/)."""
    import drake_mm.studies.sweep.cluster as cluster
    from drake_mm.cli import main

    monkeypatch.setattr(cluster, "SCHEDULER_TIMEOUT", 1.0)
    f = tmp_path / "s.yaml"
    f.write_text("base: trajectory_tracking\n")
    out = tmp_path / "out"
    with _silent_server() as (address, accepted):
        status = main(["sweep", str(f), "--out", str(out), "--duration", "0.2",
                       "--scheduler", address])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and accepted
    assert len(err) == 1 and "no Dask scheduler answered there within 1 s" in err[0]
    assert not out.exists()


def test_a_stop_signal_while_the_sweep_expands_is_one_line(tmp_path, monkeypatch, capsys):
    # SIGTERM / SIGHUP arrive as SweepInterrupted wherever the main thread is; in the
    # expansion of the samples, before any run, the sweep ends with one line, status 1.
    import argparse

    import drake_mm.studies.sweep.engine as engine
    from drake_mm.studies.sweep.cli import main_from_args
    from drake_mm.pipeline.stop_signals import SweepInterrupted
    from drake_mm.studies.sweep_options import add_sweep_arguments

    def interrupted(*args, **kwargs):
        raise SweepInterrupted("SIGTERM")

    monkeypatch.setattr(engine, "expand_sweep", interrupted)
    (tmp_path / "s.yaml").write_text("base: trajectory_tracking\n")
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    args = parser.parse_args([str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out")])
    assert main_from_args(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["drake-mm sweep: interrupted (SIGTERM) outside the runs; run the same "
                   "command again to resume"]


def test_a_batch_keeps_an_ignored_signal_ignored():
    """Under nohup SIGHUP is ignored: a sweep started there is not stopped by it (as a
    single run is not), while SIGTERM still stops it."""
    import signal

    from drake_mm.pipeline.stop_signals import SweepInterrupted, signals_interrupt

    old_hup, old_term = signal.getsignal(signal.SIGHUP), signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with signals_interrupt():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) not in (old_term, signal.SIG_IGN)
            with pytest.raises(SweepInterrupted, match="SIGTERM"):
                signal.raise_signal(signal.SIGTERM)
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) == old_term
    finally:
        signal.signal(signal.SIGHUP, old_hup)
        signal.signal(signal.SIGTERM, old_term)
