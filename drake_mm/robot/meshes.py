"""Collision meshes of a URDF that Drake cannot read, and their bounding boxes.

Drake's proximity engine reads collision meshes in ``.obj``, ``.vtk`` and ``.gltf``
(:data:`READABLE_COLLISION_MESHES`); a ROS model often ships ``.stl`` or ``.dae``
collision meshes, and Drake then stops with an error deep in the parser.  Before the
model is parsed, :func:`unreadable_collision_meshes` lists them, so the error is one
line naming the link and the file (:func:`unreadable_mesh_message`).  With
``robot.unreadable_meshes: bounding_box`` :func:`replace_unreadable_meshes` writes the
model's text with each such mesh replaced by the box bounding its vertices (read from
the file: binary or text STL, COLLADA's position arrays, OBJ), placed and scaled as the
mesh was.  Visual meshes of any format stay (the viewers read them).
"""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = ["READABLE_COLLISION_MESHES", "UNREADABLE_MESH_CHOICES", "resolve_mesh_file",
           "unreadable_collision_meshes", "unreadable_mesh_message", "mesh_vertices",
           "replace_unreadable_meshes"]

#: Collision mesh formats Drake 1.51's proximity geometry reads.
READABLE_COLLISION_MESHES = (".obj", ".vtk", ".gltf")
#: Values of ``robot.unreadable_meshes``.
UNREADABLE_MESH_CHOICES = ("error", "bounding_box")


def resolve_mesh_file(filename: str, model_dir: Path, package_map) -> Path:
    """The file a URDF mesh ``filename`` names: ``package://NAME/rest`` through
    ``package_map``, ``file://`` or a path relative to the model's folder."""
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://"):].partition("/")
        if not package_map.Contains(name):
            raise ValueError(f"mesh {filename!r} refers to unknown package {name!r}")
        return Path(package_map.GetPath(name)) / rest
    if filename.startswith("file://"):
        return Path(filename[len("file://"):])
    path = Path(filename)
    return path if path.is_absolute() else model_dir / path


def unreadable_collision_meshes(urdf_text: str):
    """``[(link, filename)]`` of the collision meshes whose format Drake cannot read."""
    root = ET.fromstring(urdf_text)
    found = []
    for link in root.iter("link"):
        for collision in link.findall("collision"):
            for mesh in collision.iter("mesh"):
                filename = mesh.get("filename", "")
                if Path(filename).suffix.lower() not in READABLE_COLLISION_MESHES:
                    found.append((link.get("name"), filename))
    return found


def unreadable_mesh_message(model_url: str, meshes) -> str:
    """One line naming the unreadable collision meshes and the way out."""
    first_link, first_file = meshes[0]
    more = f" (and {len(meshes) - 1} more)" if len(meshes) > 1 else ""
    return (f"robot.model_url = {model_url!r}: link {first_link!r} has the collision mesh "
            f"{first_file!r}{more}, a format Drake cannot read (it reads "
            f"{', '.join(READABLE_COLLISION_MESHES)}); convert it, or set "
            "robot.unreadable_meshes: bounding_box to collide with each such mesh's "
            "bounding box instead")


def _stl_vertices(data: bytes) -> np.ndarray:
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * n == len(data):  # binary STL: 50 bytes per triangle
            tri = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                       ("a", "<u2")]), count=n, offset=84)
            return tri["v"].reshape(-1, 3).astype(float)
    text = data.decode("latin-1")
    rows = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", text)
    return np.array(rows, dtype=float).reshape(-1, 3)


def _dae_vertices(data: bytes) -> np.ndarray:
    root = ET.fromstring(data)
    ns = root.tag[:root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    arrays = {a.get("id"): a.text or "" for a in root.iter(f"{ns}float_array")}
    points = []
    for vertices in root.iter(f"{ns}vertices"):
        for inp in vertices.findall(f"{ns}input"):
            if inp.get("semantic") != "POSITION":
                continue
            source_id = inp.get("source", "").lstrip("#")
            for source in root.iter(f"{ns}source"):
                if source.get("id") == source_id:
                    array = source.find(f"{ns}float_array")
                    if array is not None:
                        points.append(np.array(arrays.get(array.get("id"), "").split(),
                                               dtype=float).reshape(-1, 3))
    # (the COLLADA node transforms are not applied: the box is of the raw positions)
    return np.concatenate(points) if points else np.empty((0, 3))


def _obj_vertices(data: bytes) -> np.ndarray:
    rows = re.findall(rb"^v\s+(\S+)\s+(\S+)\s+(\S+)", data, flags=re.M)
    return np.array(rows, dtype=float).reshape(-1, 3)


def mesh_vertices(path: Path) -> np.ndarray:
    """The vertices (N, 3) of a mesh file: STL (binary or text), COLLADA, OBJ.

    Raises
    ------
    ValueError
        Naming the file: it cannot be read, is of another format, or has no vertex.
    """
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise ValueError(f"cannot read the mesh file {str(path)!r} ({err.strerror})") from None
    suffix = Path(path).suffix.lower()
    readers = {".stl": _stl_vertices, ".dae": _dae_vertices, ".obj": _obj_vertices}
    if suffix not in readers:
        raise ValueError(f"mesh file {str(path)!r}: no bounding box for the format "
                         f"{suffix!r} (read: {', '.join(readers)})")
    try:
        vertices = readers[suffix](data)
    except (ET.ParseError, ValueError) as err:
        raise ValueError(f"mesh file {str(path)!r}: cannot read its vertices ({err})") from None
    if not len(vertices) or not np.all(np.isfinite(vertices)):
        raise ValueError(f"mesh file {str(path)!r}: no finite vertex in it")
    return vertices


def _absolute_filenames(root, model_dir: Path) -> None:
    """Relative mesh filenames made absolute (the text is parsed from a string)."""
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename and "://" not in filename and not Path(filename).is_absolute():
            mesh.set("filename", str((model_dir / filename).resolve()))


def replace_unreadable_meshes(urdf_text: str, model_dir: Path, package_map):
    """The URDF text with each unreadable collision mesh replaced by its bounding box.

    Returns
    -------
    (text, replaced) : the new URDF text (relative mesh paths made absolute) and
        ``[(link, filename, size)]`` of the replaced meshes (size the box's, m).
    """
    root = ET.fromstring(urdf_text)
    replaced = []
    for link in root.iter("link"):
        for collision in link.findall("collision"):
            geometry = collision.find("geometry")
            mesh = None if geometry is None else geometry.find("mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            if Path(filename).suffix.lower() in READABLE_COLLISION_MESHES:
                continue
            vertices = mesh_vertices(resolve_mesh_file(filename, model_dir, package_map))
            scale = np.array(mesh.get("scale", "1 1 1").split(), dtype=float)
            lo, hi = vertices.min(axis=0) * scale, vertices.max(axis=0) * scale
            lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
            size, centre = hi - lo, (hi + lo) / 2
            origin = collision.find("origin")
            if origin is None:
                origin = ET.SubElement(collision, "origin")
            xyz = np.array(origin.get("xyz", "0 0 0").split(), dtype=float)
            roll, pitch, yaw = np.array(origin.get("rpy", "0 0 0").split(), dtype=float)
            from pydrake.math import RollPitchYaw

            R = RollPitchYaw(roll, pitch, yaw).ToRotationMatrix().matrix()
            origin.set("xyz", " ".join(f"{v:.9g}" for v in xyz + R @ centre))
            geometry.remove(mesh)
            ET.SubElement(geometry, "box", size=" ".join(f"{max(v, 1e-6):.9g}" for v in size))
            replaced.append((link.get("name"), filename, size.tolist()))
    _absolute_filenames(root, model_dir)
    ET.register_namespace("drake", "http://drake.mit.edu")  # keep the drake: tags' prefix
    return ET.tostring(root, encoding="unicode"), replaced
