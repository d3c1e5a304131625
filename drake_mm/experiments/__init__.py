"""The paper's experiments, shipped inside the package as scenario files.

``drake_mm/experiments/NAME.yaml`` are the four experiments of the paper's section 5
(every value the paper does not give is marked ``# ours`` in the file);
``drake_mm/experiments/ROBOT/NAME.yaml`` the same experiments on another shipped robot
(``cyton7/``: the 7-DOF Cyton-Alpha-like arm), named ``ROBOT/NAME``.  They are
package data: a regular ``pip install .`` or a wheel carries them, and they are
found through :mod:`importlib.resources`, so ``drake-mm run trajectory_tracking``
and ``drake-mm run-paper`` work from any directory.

This module imports nothing else of ``drake_mm``: every layer may use it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["EXPERIMENTS_DIR", "PAPER_EXPERIMENTS", "ROBOT_FOLDERS", "experiment_names",
           "experiment_path", "experiments_dir"]

#: The paper's four experiments, in the order of section 5 (what ``run-paper`` runs).
PAPER_EXPERIMENTS = ("point_stabilization", "trajectory_tracking", "path_following",
                     "obstacle_avoidance")

#: Folders of the other shipped robots' scenario files (``ROBOT/NAME``).
ROBOT_FOLDERS = ("cyton7",)


def experiments_dir() -> Path:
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
EXPERIMENTS_DIR = experiments_dir()


def experiment_names() -> list[str]:
    """Names of the packaged experiments (file names without ``.yaml``; ``ROBOT/NAME``
    for another shipped robot's), sorted."""
    names = [p.stem for p in EXPERIMENTS_DIR.glob("*.yaml")]
    for folder in ROBOT_FOLDERS:
        names += [f"{folder}/{p.stem}" for p in (EXPERIMENTS_DIR / folder).glob("*.yaml")]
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
    path = EXPERIMENTS_DIR / f"{name}.yaml" if ok else None
    if not ok or not path.is_file():
        raise FileNotFoundError(
            f"no packaged experiment named {name!r}; the packaged experiments are: "
            + ", ".join(experiment_names()))
    return path
