"""Reading and writing meshes and element batches, chosen by file extension.

The formats are entries of a registry (:mod:`hepsmooth.io.registry`):

* ``.vtu`` / ``.vtk``: VTK's own XML / legacy readers and writers (mixed meshes
  with heptahedra as polyhedra; VTU 1.0 and 2.x; point, cell and field data kept); legacy
  POLYDATA files and ``.vtp`` (VTK's XML polydata) too, for surfaces.
* ``.stl`` / ``.obj`` / ``.ply`` / ``.off``: surface meshes (triangles, quads, polygons),
  :mod:`hepsmooth.io.surface_files` (STL through trimesh, OBJ and PLY through meshio, OFF
  its own reader and writer).
* ``.npy`` / ``.npz``: element batches, ``(N, n+1, 3)`` arrays (npz key ``"elements"``).
* OpenFOAM cases (a directory holding ``constant/polyMesh``, a ``polyMesh`` directory,
  or a ``*.foam`` file in the case directory): :mod:`hepsmooth.io.openfoam`.
* every other extension meshio knows (``.msh``, ``.xdmf``, ``.mesh``, ``.inp``, ...):
  through meshio; none of them can store polyhedra (heptahedra) or ``polygon`` cells.

Writes are atomic: the output goes to a temporary file in the target's directory
that is renamed over the target only when complete, and deleted on failure (an
OpenFOAM case: a temporary directory, renamed in when complete).
Problems raise ``FileNotFoundError`` (missing file or directory) or
:class:`MeshFileError` (a ``ValueError``: unknown extension, corrupt file,
content the format cannot hold) with a one-line message naming the path.
Reading and writing compile no numba kernel.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..elements.cells import CELL_TYPES, is_polyhedron
from ..errors import InputError, InputTypeError
from ..mesh.model import Mesh
from .atomic import atomic_output
from .errors import MeshFileError
from .options import FileInfo, WriteOptions
from .registry import (
    Format,
    claimed_by,
    find_format,
    format_named,
    formats,
    register_format,
    supported_extensions,
)

__all__ = [
    "FileInfo",
    "Format",
    "MeshFileError",
    "WriteOptions",
    "check_output",
    "formats",
    "from_meshio",
    "read",
    "register_format",
    "supported_extensions",
    "to_meshio",
    "write",
]


def read(path: str | os.PathLike[str]) -> Mesh | np.ndarray:
    """Read a mesh (:class:`~hepsmooth.Mesh`) or, for ``.npy``/``.npz``, an element batch.

    Batches come back as ``(N, n+1, 3)`` float arrays (``(N, 7, 3)`` for
    heptahedra); ``.npz`` files must hold an array ``"elements"`` or exactly one array.
    Heptahedra in ``.vtu``/``.vtk`` polyhedra (and meshio ``polyhedron7`` cells) are
    recognised from their faces and returned canonical and positively oriented.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its extension picks the format (:func:`supported_extensions`). An
        OpenFOAM case is a directory holding ``constant/polyMesh``, a ``polyMesh``
        directory or a ``*.foam`` file in the case directory.

    Returns
    -------
    Mesh or numpy.ndarray
        The mesh (``Mesh.file_info`` says how the file was written), or the batch of a
        ``.npy``/``.npz`` file.

    Raises
    ------
    FileNotFoundError
        No file at ``path``.
    MeshFileError
        ``path`` is a directory or an empty file, its extension is unknown, or the file
        is corrupt.

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> import hepsmooth as hs
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = os.path.join(folder, "honeycomb.vtu")
    ...     hs.write(path, hs.honeycomb(2, 2, 1))
    ...     mesh = hs.read(path)
    >>> mesh
    <hepsmooth.Mesh: 36 points; cells heptahedron: 4, pyramid: 24>
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"cannot read {p}: no such file")
    fmt = claimed_by(path, write=False)
    if fmt is None and p.is_dir():
        raise MeshFileError(
            f"cannot read {p}: it is a directory, and not an OpenFOAM case "
            f"(no {p / 'constant' / 'polyMesh'})"
        )
    if fmt is None:
        fmt = find_format(p, write=False)
        if p.stat().st_size == 0:
            raise MeshFileError(f"cannot read {p}: the file is empty")
    assert fmt.reader is not None
    try:
        return fmt.reader(p)
    except MeshFileError:
        raise
    except (ValueError, IndexError, KeyError, TypeError) as exc:
        # A reader that parsed something inconsistent (counts, ids, shapes): name the file.
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshFileError(f"cannot read {p}: {text}") from exc


def _as_batch(path: Path, obj: Any) -> np.ndarray:
    if isinstance(obj, Mesh):
        types = [t for t in obj.cell_types if t in CELL_TYPES]
        if len(types) != 1 or CELL_TYPES[types[0]].pyramid_base is None:
            raise MeshFileError(
                f"cannot write {path}: a batch holds one pyramid-family cell type "
                f"(tetra, pyramid, heptahedron); the mesh has {obj.cell_types}"
            )
        return obj.elements(types[0])
    return np.asarray(obj)


def _as_mesh(obj: Any) -> Mesh:
    if isinstance(obj, np.ndarray):
        return Mesh.from_elements(obj)
    if not isinstance(obj, Mesh):
        raise InputTypeError(
            f"write() needs a hepsmooth Mesh or an (N, k, 3) array, got {type(obj)}"
        )
    return obj


def _check_storable(path: Path, fmt: Format, mesh: Mesh) -> None:
    """``MeshFileError`` when ``fmt`` cannot store ``mesh``'s cells (before any file)."""
    poly = [t for t in mesh.cell_types
            if is_polyhedron(t) or (t in CELL_TYPES and CELL_TYPES[t].polyhedral)]  # fmt: skip
    if poly and not fmt.polyhedra:
        stores = [e for f in formats().values() if f.polyhedra and not f.directory
                  for e in f.extensions]  # fmt: skip
        stores.append("an OpenFOAM case (case/ or case/case.foam)")
        raise MeshFileError(
            f"cannot write {path}: its format cannot store {', '.join(poly)} cells; "
            f"use {' or '.join(stores)}"
        )
    if "polygon" in mesh.cell_types and not (fmt.polygons or fmt.polyhedra):
        stores = [e for f in formats().values() if (f.polygons or f.polyhedra)
                  and not f.directory and f.writer for e in f.extensions]  # fmt: skip
        raise MeshFileError(
            f"cannot write {path}: its format cannot store polygon cells (general"
            f" polygons); use {' or '.join(stores)}"
        )
    volume = [t for t in mesh.cell_types if t in CELL_TYPES or is_polyhedron(t)]
    if volume and fmt.surface_only:
        raise MeshFileError(
            f"cannot write {path}: {fmt.name.removeprefix('meshio:')} files hold surfaces only"
            f" and the mesh's {', '.join(volume)} cells would be lost; write a volume format"
            " (.vtu, .msh, ...) or use 'hepsmooth surface' for the boundary surface"
        )


def _target(
    path: str | os.PathLike[str], file_format: str | None
) -> tuple[Path, Format, str | None]:
    """The output path, its format and the version a format name implies; errors for a
    directory, a missing or unwritable directory."""
    p = Path(path)
    if file_format:
        fmt, version = format_named(file_format)
    else:
        fmt, version = claimed_by(path, write=True), None
    if fmt is not None and fmt.directory:
        return p, fmt, version
    if p.is_dir():  # before the format: a folder's name has no extension to complain about
        raise MeshFileError(
            f"cannot write {p}: it is a directory (to write an OpenFOAM case there, end it with /)"
        )
    if fmt is None:
        fmt = find_format(p, True)
    directory = p.parent if str(p.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {p}: directory {directory} does not exist")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise MeshFileError(f"cannot write {p}: directory {directory} is not writable")
    return p, fmt, version


def check_output(
    path: str | os.PathLike[str], mesh: Mesh | None = None, file_format: str | None = None
) -> None:
    """Raise the error :func:`write` would raise for ``path`` (extension, directory, and
    with ``mesh`` whether the format can store its cells), before any work is done; a
    temporary file created and removed in the output's folder proves it writable."""
    p, fmt, _ = _target(path, file_format)
    if mesh is not None and not fmt.batch:
        _check_storable(p, fmt, mesh)
    if fmt.directory and fmt.check is not None:
        fmt.check(p)
        return
    _probe(p)


def _probe(p: Path) -> None:
    """Prove ``p``'s folder writable before the work (:func:`~.atomic.probe_writable`)."""
    from .atomic import probe_writable

    probe_writable(p.parent if str(p.parent) else Path("."), p, prefix=f".{p.name}.")


def write(
    path: str | os.PathLike[str],
    obj: Mesh | np.ndarray,
    *,
    file_format: str | None = None,
    binary: bool | None = None,
    points_dtype: str | None = None,
    pieces: int | None = None,
) -> None:
    """Write a :class:`~hepsmooth.Mesh` or an ``(N, n+1, 3)`` element batch to ``path``.

    The format follows the extension, or ``file_format`` (a format name: ``"vtu"``,
    ``"vtk"``, ``"gmsh"`` = msh 4.1, ``"gmsh22"``, ``"xdmf"``, any meshio writer). A mesh
    read from a file of the same format is written as that file was: its version,
    ASCII/binary encoding and point dtype (``Mesh.file_info``), unless ``binary`` or
    ``points_dtype`` (``"float32"``/``"float64"``) say otherwise. A ``.pvtu`` is written in
    ``pieces`` ``.vtu`` pieces (default: as many as the ``.pvtu`` it was read from had, else
    one per CPU core) in a folder named after it. An OpenFOAM case (a path ending in ``/``,
    a ``*.foam`` file, a ``polyMesh`` folder, or a folder holding ``constant`` or ``system``)
    gets ``constant/polyMesh``, built in a temporary folder and renamed in; a mesh read
    from a case is written back with every file but ``points`` copied (docs/spec.md §10).
    A batch written to a mesh
    format becomes unconnected cells (:meth:`Mesh.from_elements`); a mesh written to
    ``.npy``/``.npz`` must hold one pyramid-family cell type and keeps only its node
    coordinates. Formats other than ``.vtu``/``.vtk`` cannot store heptahedra or other
    polyhedra, formats other than these and ``.vtp``/``.stl``/``.obj``/``.ply``/``.off``
    cannot store ``polygon`` cells, and surface formats cannot store volume cells: writing
    them raises :class:`MeshFileError` and leaves no file. ``.stl`` holds triangles: quads
    and polygons are written as triangle fans, with a warning.

    Parameters
    ----------
    path : str or os.PathLike
        The output file (replaced atomically if it exists).
    obj : Mesh or array ``(N, n+1, 3)``
        What to write.
    file_format : str, optional
        A format name that overrides the extension.
    binary : bool, optional
        Binary (True) or ASCII (False) where the format has both; default: as the file
        the mesh was read from if it had this format, else the format's default.
    points_dtype : ``"float32"`` or ``"float64"``, optional
        The coordinate type in the file; default: the file's the mesh was read from,
        else the mesh's.
    pieces : int >= 1, optional
        The number of pieces of a ``.pvtu`` (default above).

    Returns
    -------
    None

    Raises
    ------
    FileNotFoundError
        The output's directory does not exist.
    MeshFileError
        ``path`` is a directory, its directory is not writable, the extension or
        ``file_format`` is unknown, or the format cannot store ``obj``'s cells.
    InputError
        ``points_dtype`` or ``pieces`` is not one of the values above, or ``obj`` is
        neither a mesh nor an array (then also a ``TypeError``).

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     hs.write(os.path.join(folder, "mesh.vtk"), hs.honeycomb(1, 1, 1), binary=False)
    ...     batch = np.stack([regular_pyramid(6)] * 3)
    ...     hs.write(os.path.join(folder, "batch.npy"), batch)
    ...     print(sorted(os.listdir(folder)))
    ...     print(hs.read(os.path.join(folder, "batch.npy")).shape)
    ['batch.npy', 'mesh.vtk']
    (3, 7, 3)
    """
    if points_dtype not in (None, "float32", "float64"):
        raise InputError(f"points_dtype must be 'float32' or 'float64', got {points_dtype!r}")
    if pieces is not None and (
        isinstance(pieces, bool) or not isinstance(pieces, int) or pieces < 1
    ):
        raise InputError(f"pieces must be a whole number >= 1, got {pieces!r}")
    p, fmt, version = _target(path, file_format)
    assert fmt.writer is not None
    options = WriteOptions(version, binary, points_dtype, pieces)
    if fmt.batch:
        from .batch import check_batch

        content: Any = check_batch(_as_batch(p, obj), f"cannot write {p}")
    else:
        content = _as_mesh(obj)
        _check_storable(p, fmt, content)
        options = options.resolved(fmt.name, content.file_info)
    if fmt.directory:  # it writes a temporary directory of its own and renames it in
        if fmt.check is not None:
            fmt.check(p)
        fmt.writer(p, p, content, options)
        return
    with atomic_output(p) as tmp:
        fmt.writer(tmp, p, content, options)


def _register_converters() -> None:
    """Let the mesh API take meshio meshes and pyvista/VTK unstructured grids."""
    from ..mesh.foreign import Converter, register_converter

    def is_meshio(obj: Any) -> bool:
        return type(obj).__module__.startswith("meshio") and type(obj).__name__ == "Mesh"

    def is_vtk_grid(obj: Any) -> bool:
        return callable(getattr(obj, "IsA", None)) and bool(obj.IsA("vtkUnstructuredGrid"))

    def to_grid(mesh: Mesh, original: Any) -> Any:
        from .vtk import mesh_to_grid

        grid = mesh_to_grid(mesh)
        if type(original).__module__.startswith("pyvista"):
            import pyvista

            return pyvista.wrap(grid)
        return grid

    def from_grid(grid: Any) -> Mesh:
        from .vtk import grid_to_mesh

        return grid_to_mesh(grid)

    register_converter(
        Converter("a meshio.Mesh", is_meshio, from_meshio, lambda m, _: to_meshio(m))
    )
    register_converter(
        Converter("a pyvista/VTK unstructured grid", is_vtk_grid, from_grid, to_grid)
    )


def from_meshio(m: Any) -> Mesh:
    """A :class:`~hepsmooth.Mesh` from a ``meshio.Mesh`` (see ``hepsmooth.io.meshio``).

    Parameters
    ----------
    m : meshio.Mesh
        Its ``polyhedron7`` cells that are hexagonal pyramids become heptahedra.

    Returns
    -------
    Mesh

    Raises
    ------
    ValueError
        The cells refer to points that do not exist, or a cell block has the wrong
        number of nodes for its type.

    Examples
    --------
    >>> import meshio
    >>> import hepsmooth as hs
    >>> m = meshio.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [("tetra", [[0, 1, 2, 3]])])
    >>> hs.from_meshio(m)
    <hepsmooth.Mesh: 4 points; cells tetra: 1>
    """
    from .meshio import from_meshio as convert

    return convert(m)


def to_meshio(mesh: Mesh) -> Any:
    """A ``meshio.Mesh`` from a :class:`~hepsmooth.Mesh` (heptahedra as ``polyhedron7``).

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    meshio.Mesh
        The same points, cell blocks and data.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> m = hs.to_meshio(hs.honeycomb(2, 2, 1))
    >>> [(block.type, len(block.data)) for block in m.cells]
    [('polyhedron7', 4), ('pyramid', 24)]
    >>> hs.from_meshio(m)  # and back
    <hepsmooth.Mesh: 36 points; cells heptahedron: 4, pyramid: 24>
    """
    from .meshio import to_meshio as convert

    return convert(mesh)


_register_converters()
