"""Two versions of the code side by side: a baseline revision and this working tree.

Shared by the before/after benchmarks (``before_after.py``, ``compensator_cost.py``,
``sampled_blocks_cost.py``): :func:`baseline_tree` gives the baseline's source tree (a git
revision exported with ``git archive`` into a temporary folder, or the path of a
checkout), :func:`interleaved` measures both versions alternately (baseline, this tree,
baseline, ...: a slow spell of the shared machine then spreads over both), and
:func:`this_tree` names the working tree's commit and whether it has changes.
"""

import contextlib
import io
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def git(*args) -> str:
    """``git ARGS`` in the project's checkout: its standard output, stripped."""
    return subprocess.run(["git", *args], cwd=ROOT, check=True,
                          capture_output=True).stdout.decode().strip()


@contextlib.contextmanager
def baseline_tree(baseline: str):
    """``(path, label)`` of the baseline's source tree while the block runs: the path of
    a checkout as given, or the revision ``baseline`` exported into a temporary folder
    (removed afterwards), labelled by its short hash."""
    if Path(baseline).is_dir():
        yield Path(baseline).resolve(), baseline
        return
    archive = subprocess.run(["git", "archive", baseline], cwd=ROOT, check=True,
                             capture_output=True).stdout
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        tree.mkdir()
        tarfile.open(fileobj=io.BytesIO(archive)).extractall(tree)
        yield tree, git("rev-parse", "--short", baseline)


def interleaved(baseline: Path, repeats: int, run_one) -> dict:
    """``{"baseline": [...], "this tree": [...]}``: ``run_one(tree)`` for the baseline's
    tree and this one, alternately, ``repeats`` times each."""
    runs = {"baseline": [], "this tree": []}
    for rep in range(repeats):
        for version, tree in (("baseline", baseline), ("this tree", ROOT)):
            runs[version].append(run_one(tree))
            print(f"repetition {rep + 1}/{repeats}: {version} done", file=sys.stderr,
                  flush=True)
    return runs


def this_tree() -> tuple[str, bool]:
    """(the short hash of HEAD, whether tracked files have uncommitted changes)."""
    return (git("rev-parse", "--short", "HEAD"),
            bool(git("status", "--porcelain", "--untracked-files=no")))
