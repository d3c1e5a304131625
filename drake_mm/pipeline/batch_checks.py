"""Everything the command line checks before a batch of runs, in one place.

:func:`check_batch` takes each file through :func:`load_checked` (read and loaded by
:func:`drake_mm.pipeline.scenario.load_scenario`, resolved once by
:func:`drake_mm.pipeline.resolve.resolve`, its run length estimated at a stated
speed by :func:`drake_mm.pipeline.budget.check_run_time`: a warning past
:data:`~drake_mm.pipeline.budget.WARN_WALL_S`, refused past
:data:`~drake_mm.pipeline.budget.MAX_WALL_S` unless forced), makes sure the run names are
distinct, and that the output folder can take the runs (:func:`check_output_dir`: created,
writable, no file where a run's folder goes, enough free disk for the logs).

A bad file is a :class:`~drake_mm.pipeline.scenario.ScenarioError` located in the file; an
unusable output folder an :class:`~drake_mm.common.errors.OutputError` naming the path.
"""

from __future__ import annotations

import dataclasses
import errno
import math
import os
import shutil
from pathlib import Path

from drake_mm.common.errors import OutputError
from drake_mm.pipeline.budget import RunEstimate, _bytes, check_run_time
from drake_mm.pipeline.resolve import ResolvedScenario, resolve
from drake_mm.pipeline.scenario import ScenarioError, load_scenario

__all__ = [
    "CheckedRun",
    "load_checked",
    "check_output_dir",
    "check_batch",
    "OUTPUT_MARGIN_BYTES",
]

#: Disk space kept free beyond the logs, per run (bytes; ours: figures, diagrams,
#: scenario.yaml and summary.json take 1-3 MB).
OUTPUT_MARGIN_BYTES = 20e6


# ----------------------------------------------------------------------------
# before a batch of runs: files, names, the output folder
# ----------------------------------------------------------------------------
@dataclasses.dataclass
class CheckedRun:
    """A scenario file read, loaded and resolved, ready to run.

    Attributes
    ----------
    source : the file.
    resolved : the :class:`~drake_mm.pipeline.resolve.ResolvedScenario` (with the
        duration override applied before it was resolved).
    warning : the long-run and avoidance warnings, or None.
    """

    source: Path
    resolved: ResolvedScenario
    warning: str | None = None

    @property
    def scenario(self):
        """The resolved scenario."""
        return self.resolved.scenario

    @property
    def estimate(self) -> RunEstimate:
        return self.resolved.estimate


def load_checked(path, *, duration: float | None = None, force: bool = False) -> CheckedRun:
    """Read, load and resolve one scenario file (``duration`` overrides its duration).

    Raises
    ------
    ScenarioError
        Located in the file, naming the field (see :func:`load_scenario`,
        :func:`~drake_mm.pipeline.resolve.resolve`, :func:`check_run_time`).
    """
    path = Path(path)
    try:
        sc = load_scenario(path)
        if duration is not None:
            if not (isinstance(duration, (int, float)) and math.isfinite(duration)
                    and duration > 0):
                raise ScenarioError(f"--duration = {duration!r}: must be finite and > 0",
                                    field="duration")
            sc.duration = float(duration)
        resolved = resolve(sc)
        warning = check_run_time(resolved.scenario, resolved.estimate, force=force)
        if resolved.avoidance_warning:
            warning = (resolved.avoidance_warning if warning is None
                       else f"{warning}; {resolved.avoidance_warning}")
    except ScenarioError as err:
        raise (err if err.source else err.with_source(path)) from None
    return CheckedRun(source=path, resolved=resolved, warning=warning)


def _nearest_existing(path: Path) -> Path:
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output_dir(out, runs=()) -> Path:
    """Make sure the output folder ``out`` can take the runs, before anything runs.

    ``out`` is created if needed (with its parents); refused, naming the path: a file
    where a folder is needed (``out`` itself, a parent, or ``out/NAME`` of a run), a
    folder that cannot be created or written (a probe file is created and removed), and
    a disk with less free space than the runs' logs need (:class:`RunEstimate`
    ``.log_bytes`` + :data:`OUTPUT_MARGIN_BYTES` per run).

    Parameters
    ----------
    out : the output folder.
    runs : :class:`CheckedRun` s (for the run folders and the space they need).

    Returns
    -------
    The folder, as a Path.

    Raises
    ------
    OutputError
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: is a file, not a folder (give a folder to write "
                          "the runs in)")
    base = _nearest_existing(out)
    if not base.is_dir():
        raise OutputError(f"--out {out}: {base} is a file, so no folder can be made there")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"--out {out}: cannot create the folder "
                          f"({_os_reason(err)})") from None
    probe = out / f".drake_mm_write_test_{os.getpid()}"
    try:
        with open(probe, "wb") as f:
            f.write(b"x")
    except OSError as err:
        raise OutputError(f"--out {out}: cannot write in this folder "
                          f"({_os_reason(err)})") from None
    finally:
        try:
            probe.unlink()
        except OSError:
            pass
    for run in runs:
        run_dir = out / run.scenario.name
        if run_dir.exists() and not run_dir.is_dir():
            raise OutputError(f"{run_dir}: is a file, but run {run.scenario.name!r} of "
                              f"{run.source} writes its outputs in a folder of that name")
    need = sum(r.estimate.log_bytes + OUTPUT_MARGIN_BYTES for r in runs)
    if runs:
        try:
            free = shutil.disk_usage(out).free
        except OSError:
            free = None
        if free is not None and need > free:
            raise OutputError(f"--out {out}: the runs need about {_bytes(need)} of disk "
                              f"(logs and figures), only {_bytes(free)} is free there")
    return out


def _os_reason(err) -> str:
    if isinstance(err, OSError) and err.errno is not None:
        return f"{os.strerror(err.errno)} [{errno.errorcode.get(err.errno, err.errno)}]"
    return str(err)


def check_batch(files, out, *, duration: float | None = None,
                force: bool = False) -> list[CheckedRun]:
    """Everything the command line checks before a batch of runs, in one place.

    Each file through :func:`load_checked`; the run names distinct (each run writes
    ``OUT/NAME``); the output folder ``out`` through :func:`check_output_dir` (None:
    not checked, nothing created).

    Raises
    ------
    ScenarioError
        A file that cannot be read, loaded or run, or two runs with one name.
    OutputError
        An output folder that cannot take the runs.
    """
    runs = [load_checked(f, duration=duration, force=force) for f in files]
    by_name = {}
    for run in runs:
        other = by_name.setdefault(run.scenario.name, run)
        if other is not run:
            raise ScenarioError(
                f"name = {run.scenario.name!r}: also the name of {other.source}; each run "
                f"writes OUT/NAME, so the second would overwrite the first (give each "
                "scenario its own name)", field="name", source=run.source)
    if out is not None:
        check_output_dir(out, runs)
    return runs
