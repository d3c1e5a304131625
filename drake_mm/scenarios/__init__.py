"""The packaged scenario files: the paper's experiments, the other shipped runs, sweeps.

``drake_mm/scenarios/NAME.yaml`` are the four experiments of the paper's section 5
(every value the paper does not give is marked ``# ours`` in the file) and the other
scenarios the project ships (the slalom, the excited tracking run, the fast line, the
narrow gap, the blocked platform, the joint limits); ``drake_mm/scenarios/ROBOT/NAME.yaml``
the same experiments on another shipped robot (``cyton7/``: the 7-DOF Cyton-Alpha-like
arm), named ``ROBOT/NAME``; ``drake_mm/scenarios/sweeps/`` the sweep files.  They are
package data: a regular ``pip install .`` or a wheel carries them, and they are found
through :mod:`importlib.resources`, so ``drake-mm run trajectory_tracking``,
``drake-mm run narrow_gap`` and ``drake-mm run-paper`` work from any directory.  The
scripts that make figures and studies from them are in the source tree's
``experiments/``.

This module imports nothing else of ``drake_mm``: every layer may use it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["SCENARIOS_DIR", "PAPER_EXPERIMENTS", "ROBOT_FOLDERS", "experiment_names",
           "experiment_path", "scenarios_dir"]

#: The paper's four experiments, in the order of section 5 (what ``run-paper`` runs).
PAPER_EXPERIMENTS = ("point_stabilization", "trajectory_tracking", "path_following",
                     "obstacle_avoidance")

#: Folders of the other shipped robots' scenario files (``ROBOT/NAME``).
ROBOT_FOLDERS = ("cyton7",)


def scenarios_dir() -> Path:
    """The folder of the packaged scenario files (a real directory on disk).

    Raises
    ------
    FileNotFoundError
        If the package is not installed as files (e.g. imported from a zip archive).
    """
    folder = resources.files(__name__)
    if not isinstance(folder, Path) or not folder.is_dir():
        raise FileNotFoundError(
            f"drake_mm experiments not found as files: {folder!r} (install drake_mm "
            "unpacked, e.g. with pip)")
    return folder


#: Folder of the packaged scenario files.
SCENARIOS_DIR = scenarios_dir()


def experiment_names() -> list[str]:
    """Names of the packaged experiments (file names without ``.yaml``; ``ROBOT/NAME``
    for another shipped robot's), sorted."""
    names = [p.stem for p in SCENARIOS_DIR.glob("*.yaml")]
    for folder in ROBOT_FOLDERS:
        names += [f"{folder}/{p.stem}" for p in (SCENARIOS_DIR / folder).glob("*.yaml")]
    return sorted(names)


def experiment_path(name: str) -> Path:
    """The scenario file of the packaged experiment ``name`` (e.g. ``"path_following"``,
    ``"cyton7/path_following"``).

    Raises
    ------
    FileNotFoundError
        Naming ``name`` and the packaged experiments, if there is no such experiment.
    """
    ok = isinstance(name, str) and bool(name)
    if ok:
        parts = name.split("/")
        ok = (len(parts) == 1 or (len(parts) == 2 and parts[0] in ROBOT_FOLDERS)) and all(
            part and Path(part).name == part and part not in (".", "..") for part in parts)
    path = SCENARIOS_DIR / f"{name}.yaml" if ok else None
    if not ok or not path.is_file():
        raise FileNotFoundError(
            f"no packaged experiment named {name!r}; the packaged experiments are: "
            + ", ".join(experiment_names()))
    return path
