"""The mesh files a robot's visuals read, checked before anything reads them, and
where example-robot-data keeps its robots (:func:`example_robot_data_dir`).

Pinocchio (coal's assimp loader) reads every visual mesh a URDF names when it builds the visual
geometry, and the viewer sends each mesh's bytes, and a Collada file's texture images, to the
browser (an exported page embeds them). Each file is checked first, and refused in one
:class:`~mobman_pin.errors.ParameterError` line naming it:

- found where Pinocchio looks (:func:`find_mesh`, as its ``retrieveResourcePath``);
- symbolic links and ``..`` resolved, and the target inside the allowed folders
  (:func:`mesh_roots`): a URDF naming ``/home/me/.ssh/id_rsa.obj`` must not make it part of a
  page;
- a regular file (a FIFO, a device or a folder is never read) of at most
  :data:`MAX_MESH_BYTES`.

Pinocchio and meshcat then open the files by path (the Collada text the viewer rewrites is read
through :mod:`mobman_pin._reading`, which checks the opened file again).
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import os
import stat
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from mobman_pin.errors import MobmanError, ParameterError, UrdfError

__all__ = ["MAX_MESH_BYTES", "example_robot_data_dir", "mesh_roots", "find_mesh",
           "check_mesh_file", "check_urdf_meshes"]

#: Largest mesh or texture file read [bytes] (example-robot-data's largest mesh, go1's
#: trunk.dae, has 28.8 MB; the viewer queues at most 64 MB per browser).
MAX_MESH_BYTES = 64_000_000


def example_robot_data_dir() -> Path:
    """The installed ``share/example-robot-data/robots`` folder."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise UrdfError("example-robot-data is not installed: pip install example-robot-data"
                        ) from None
    for file in dist.files or ():
        parts = file.parts
        if "example-robot-data" in parts and "robots" in parts:
            index = parts.index("robots")
            return Path(str(dist.locate_file(Path(*parts[: index + 1]))))
    raise UrdfError("example-robot-data is installed but its robots folder was not found")


def mesh_roots(urdf_folder: str | os.PathLike[str] | None = None) -> tuple[Path, ...]:
    """The folders whose mesh files may be read: the URDF's own folder (when it was read from
    a file), this package's and example-robot-data's share folder (symbolic links resolved)."""
    roots = [] if urdf_folder is None else [Path(os.path.realpath(urdf_folder))]
    roots.append(Path(os.path.realpath(Path(__file__).parents[1])))
    with contextlib.suppress(MobmanError):
        roots.append(Path(os.path.realpath(example_robot_data_dir().parent)))
    return tuple(roots)


def _search_folders(package_dirs: Sequence[str]) -> list[str]:
    """Where Pinocchio looks for ``package://`` and relative paths, in its order: the folders
    given, then ROS_PACKAGE_PATH's, then AMENT_PREFIX_PATH's ``share`` folders."""
    ros = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(":") if p]
    ament = [os.path.join(p, "share") for p in os.environ.get("AMENT_PREFIX_PATH", "").split(":")
             if p]
    return [*map(str, package_dirs), *ros, *ament]


def find_mesh(filename: str, package_dirs: Sequence[str] = ()) -> str | None:
    """The file Pinocchio opens for ``<mesh filename="...">``: ``package://`` (or ``model://``)
    and relative paths in the first search folder holding them (None: in none), ``file://``
    and absolute paths as they are."""
    scheme, separator, rest = filename.partition("://")
    if separator:
        if scheme == "file":
            return rest
        if scheme not in ("package", "model"):
            raise ParameterError("mesh", filename, "a package://, file:// or plain path")
    elif os.path.isabs(filename):
        return filename
    else:
        rest = filename
    for folder in _search_folders(package_dirs):
        candidate = f"{folder}/{rest}"
        if os.path.exists(candidate):
            return candidate
    return None


def check_mesh_file(path: str | os.PathLike[str], roots: Sequence[Path], *,
                    field: str = "mesh") -> Path:
    """The resolved path of a mesh (or texture) file that may be read: inside ``roots`` once
    links and ``..`` are resolved, a regular file of at most MAX_MESH_BYTES."""
    name = str(path)
    resolved = Path(os.path.realpath(path))
    if not any(resolved.is_relative_to(root) for root in roots):
        raise ParameterError(field, name, "a file inside " + ", ".join(map(str, roots)),
                             hint="it is outside the folders the viewer reads: its bytes would "
                             "be sent to the browser; copy it into one of them")
    try:
        info = os.stat(resolved)
    except OSError as exc:
        raise ParameterError(field, name, "a readable file", hint=exc.strerror or str(exc)
                             ) from None
    if not stat.S_ISREG(info.st_mode):
        raise ParameterError(field, name, "a regular file",
                             hint="a FIFO, a device or a folder is never read")
    if info.st_size > MAX_MESH_BYTES:
        raise ParameterError(field, name, f"a file of at most {MAX_MESH_BYTES} bytes",
                             hint=f"it has {info.st_size}")
    return resolved


def check_urdf_meshes(urdf: str, *, package_dirs: Sequence[str], roots: Sequence[Path]
                      ) -> None:
    """Check every visual mesh of (checked) URDF text before Pinocchio's
    ``buildGeomFromUrdfString(..., VISUAL, package_dirs)`` reads it."""
    for mesh in ET.fromstring(urdf).iterfind("link/visual/geometry/mesh"):
        filename = mesh.get("filename", "")
        found = find_mesh(filename, package_dirs)
        if found is None:
            raise ParameterError("mesh", filename, "a mesh file that exists", hint="looked in "
                                 + (", ".join(_search_folders(package_dirs)) or "no folder"))
        check_mesh_file(found, roots)
