"""Reading and writing meshes and element batches, chosen by file extension.

* ``.vtu`` / ``.vtk``: VTK's own XML / legacy readers and writers (mixed meshes
  with heptahedra as polyhedra; VTU 1.0 and 2.x; point, cell and field data kept).
* ``.npy`` / ``.npz``: element batches, ``(N, n+1, 3)`` arrays (npz key ``"elements"``).
* every other extension meshio knows (``.msh``, ``.xdmf``, ``.mesh``, ``.inp``, ...):
  through meshio; none of them can store polyhedra (heptahedra).

Writes are atomic: the output goes to a temporary file in the target's directory
that is renamed over the target only when complete, and deleted on failure.
Problems raise ``FileNotFoundError`` (missing file or directory) or
:class:`MeshFileError` (a ``ValueError``: unknown extension, corrupt file,
content the format cannot hold) with a one-line message naming the path.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..mesh import Mesh
from ._atomic import atomic_output
from ._errors import MeshFileError

VTK_EXTENSIONS = (".vtu", ".vtk")
BATCH_EXTENSIONS = (".npy", ".npz")

__all__ = [
    "BATCH_EXTENSIONS",
    "VTK_EXTENSIONS",
    "MeshFileError",
    "check_output",
    "read",
    "supported_extensions",
    "write",
]


def supported_extensions(write: bool = False) -> list[str]:
    """File extensions :func:`read` (or :func:`write`) accepts, lower case with the dot."""
    from ._meshio import meshio_extensions

    return [*VTK_EXTENSIONS, *BATCH_EXTENSIONS, *sorted(meshio_extensions(write))]


def _extension(path: Path, write: bool) -> str:
    """The longest known extension ``path`` ends with (``.vol.gz`` before ``.gz``)."""
    name = path.name.lower()
    for ext in (*VTK_EXTENSIONS, *BATCH_EXTENSIONS):  # no meshio import for these
        if name.endswith(ext) and len(name) > len(ext):
            return ext
    for ext in sorted(supported_extensions(write), key=len, reverse=True):
        if name.endswith(ext) and len(name) > len(ext):
            return ext
    got = "".join(path.suffixes) or "(none)"
    action = "write" if write else "read"
    raise MeshFileError(
        f"cannot {action} {path}: unsupported file extension {got}; "
        f"supported: {' '.join(supported_extensions(write))}"
    )


def read(path: str | os.PathLike[str]) -> Mesh | np.ndarray:
    """Read a mesh (:class:`~hepsmooth.mesh.Mesh`) or, for ``.npy``/``.npz``, an element batch.

    Batches come back as ``(N, n+1, 3)`` float arrays (``(N, 7, 3)`` for
    heptahedra); ``.npz`` files must hold an array ``"elements"`` or exactly one array.
    Heptahedra in ``.vtu``/``.vtk`` polyhedra (and meshio ``polyhedron7`` cells) are
    recognised from their faces and returned canonical and positively oriented.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"cannot read {p}: no such file")
    if p.is_dir():
        raise MeshFileError(f"cannot read {p}: it is a directory")
    ext = _extension(p, write=False)
    if p.stat().st_size == 0:
        raise MeshFileError(f"cannot read {p}: the file is empty")
    if ext in BATCH_EXTENSIONS:
        from ._batch import read_batch

        return read_batch(p)
    if ext in VTK_EXTENSIONS:
        from ._vtk import read_vtk

        return read_vtk(p, legacy=ext == ".vtk")
    from ._meshio import meshio_extensions, read_meshio

    return read_meshio(p, meshio_extensions(write=False)[ext])


def _as_batch(path: Path, obj: Any) -> np.ndarray:
    if isinstance(obj, Mesh):
        from ..cells import CELL_TYPES

        types = [t for t in obj.cell_types if t in CELL_TYPES]
        if len(types) != 1 or CELL_TYPES[types[0]].pyramid_base is None:
            raise MeshFileError(
                f"cannot write {path}: a batch holds one pyramid-family cell type "
                f"(tetra, pyramid, heptahedron); the mesh has {obj.cell_types}"
            )
        return obj.elements(types[0])
    return np.asarray(obj)


def check_output(path: str | os.PathLike[str]) -> None:
    """Raise the error :func:`write` would raise for ``path`` itself (extension, directory).

    Lets a long job fail before it starts rather than after.
    """
    p = Path(path)
    _extension(p, write=True)
    if p.is_dir():
        raise MeshFileError(f"cannot write {p}: it is a directory")
    directory = p.parent if str(p.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {p}: directory {directory} does not exist")


def write(path: str | os.PathLike[str], obj: Mesh | np.ndarray) -> None:
    """Write a :class:`~hepsmooth.mesh.Mesh` or an ``(N, n+1, 3)`` element batch to ``path``.

    The format follows the extension. A batch written to a mesh format becomes
    unconnected cells (:meth:`Mesh.from_elements`); a mesh written to
    ``.npy``/``.npz`` must hold one pyramid-family cell type and keeps only its
    node coordinates. Formats other than ``.vtu``/``.vtk`` cannot store heptahedra
    or other polyhedra: writing them raises :class:`MeshFileError` and leaves no file.
    """
    p = Path(path)
    ext = _extension(p, write=True)
    if p.is_dir():
        raise MeshFileError(f"cannot write {p}: it is a directory")
    if ext in BATCH_EXTENSIONS:
        from ._batch import check_batch, write_batch

        X = check_batch(_as_batch(p, obj), f"cannot write {p}")
        with atomic_output(p) as tmp:
            write_batch(tmp, p, X)
        return
    if isinstance(obj, np.ndarray):
        obj = Mesh.from_elements(obj)
    if not isinstance(obj, Mesh):
        raise TypeError(f"write() needs a hepsmooth Mesh or an (N, k, 3) array, got {type(obj)}")
    if ext in VTK_EXTENSIONS:
        from ._vtk import write_vtk

        with atomic_output(p) as tmp:
            write_vtk(tmp, p, obj, legacy=ext == ".vtk")
        return
    from ._meshio import check_storable, meshio_extensions, write_meshio

    check_storable(p, obj)  # before creating any file
    with atomic_output(p) as tmp:
        write_meshio(tmp, p, obj, meshio_extensions(write=True)[ext])
