"""A run's progress: a bar with the ETA on a terminal, plain lines otherwise."""

import os
import pty
import subprocess
import sys
import time

from drake_mm.scenarios import experiment_path

RUN = [sys.executable, "-m", "drake_mm", "run", str(experiment_path("trajectory_tracking")),
       "--duration", "2", "--no-figures"]


def _run_on_a_terminal(args, cwd) -> str:
    """Run ``args`` with stdout and stderr on a pseudo-terminal of 100 columns."""
    master, slave = pty.openpty()
    import fcntl
    import struct
    import termios

    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    proc = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, cwd=cwd,
                            close_fds=True)
    os.close(slave)
    chunks = []
    deadline = time.time() + 300
    while time.time() < deadline:
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=60)
    os.close(master)
    assert proc.returncode == 0, b"".join(chunks).decode(errors="replace")[-2000:]
    return b"".join(chunks).decode(errors="replace")


def test_a_terminal_gets_a_bar_with_the_eta(tmp_path):
    text = _run_on_a_terminal(RUN + ["--out", str(tmp_path / "out")], tmp_path)
    # tqdm's bar: "  trajectory_tracking: 100%|████| 2.0/2.0 s simulated [00:01<00:00]"
    assert "100%|" in text and "2.0/2.0 s simulated [" in text, text[-1500:]
    assert "<00:00]" in text
    assert "t =    2.0 / 2.0 s" not in text            # no plain progress line


def test_a_pipe_gets_plain_lines(tmp_path):
    res = subprocess.run(RUN + ["--out", str(tmp_path / "out")], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "[trajectory_tracking] t =    2.0 / 2.0 s   wall" in res.stderr
    assert "%|" not in res.stderr
