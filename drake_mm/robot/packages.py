"""Where a model's ``package://`` URLs point: Drake's ``PackageMap``, filled the ROS way.

A ROS user's URDF names its meshes ``package://NAME/meshes/...``.  :func:`fill_package_map`
makes Drake's parser find ``NAME`` through, in this order,

1. the scenario's ``robot.packages`` (``{name: folder}``), which wins over the others;
2. the ``drake_mm`` package of the shipped models;
3. every ``package.xml`` in the model file's folder and the folders above it (the URDF of a
   ROS package lives inside it, e.g. ``my_robot_description/urdf/robot.urdf``), and the
   packages in the folders beside those (a ROS workspace's ``src`` folder holds several);
4. the folders of ``ROS_PACKAGE_PATH`` and the folders directly inside them.

A package found twice keeps its first folder (the order above).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["fill_package_map", "package_name", "model_file_of"]


def package_name(package_xml: Path) -> str | None:
    """The ``<name>`` of a ROS ``package.xml``, or None if it has none or cannot be read."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(package_xml).getroot()
    except (OSError, ET.ParseError):
        return None
    name = root.findtext("name")
    return name.strip() if name and name.strip() else None


def _add(package_map, name: str, folder: Path) -> None:
    if not package_map.Contains(name):
        package_map.Add(name, str(folder))


def _packages_near(model_file: Path):
    """(name, folder) of the package.xml files in the model's folder and above, and of
    the packages one level inside each of those folders' parents (siblings)."""
    seen = set()
    for folder in [model_file.parent, *model_file.parent.parents]:
        xml = folder / "package.xml"
        if xml.is_file():
            name = package_name(xml)
            if name and name not in seen:
                seen.add(name)
                yield name, folder
            # the sibling packages of a workspace (src/pkg_a, src/pkg_b ...)
            try:
                siblings = sorted(p for p in folder.parent.iterdir() if p.is_dir())
            except OSError:
                siblings = []
            for sibling in siblings:
                sxml = sibling / "package.xml"
                if sibling != folder and sxml.is_file():
                    sname = package_name(sxml)
                    if sname and sname not in seen:
                        seen.add(sname)
                        yield sname, sibling


def model_file_of(model_url: str) -> Path | None:
    """The model's file for a file path (or ``file://`` URL), None for ``package://``."""
    if model_url.startswith("package://"):
        return None
    if model_url.startswith("file://"):
        model_url = model_url[len("file://"):]
    return Path(model_url)


def fill_package_map(package_map, model_url: str, packages=None, *,
                     drake_mm_package_xml: Path | None = None) -> None:
    """Fill ``package_map`` (a ``pydrake.multibody.parsing.PackageMap``) for ``model_url``.

    Parameters
    ----------
    package_map : the parser's package map.
    model_url : the model's file path or ``package://`` URL.
    packages : ``{name: folder}`` given by the scenario (``robot.packages``); folders
        must exist.
    drake_mm_package_xml : the shipped models' ``package.xml``.

    Raises
    ------
    ValueError
        Naming ``robot.packages`` and the folder, for a folder that does not exist.
    """
    for name, folder in (packages or {}).items():
        path = Path(folder)
        if not path.is_dir():
            raise ValueError(f"robot.packages.{name} = {folder!r}: no such folder (give the "
                             "folder of package "
                             f"{name!r}, the one that holds its package.xml)")
        _add(package_map, name, path.resolve())
    if drake_mm_package_xml is not None and not package_map.Contains("drake_mm"):
        package_map.AddPackageXml(str(drake_mm_package_xml))
    model_file = model_file_of(model_url)
    if model_file is not None:
        for name, folder in _packages_near(model_file.resolve()):
            _add(package_map, name, folder)
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry and Path(entry).is_dir():
            root = Path(entry)
            candidates = [root] + sorted(p for p in root.iterdir() if p.is_dir())
            for folder in candidates:
                xml = folder / "package.xml"
                name = package_name(xml) if xml.is_file() else None
                if name:
                    _add(package_map, name, folder)
