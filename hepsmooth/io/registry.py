"""The format registry: one :class:`Format` entry per file format (like meshio's registry).

:func:`hepsmooth.io.read` and :func:`hepsmooth.io.write` look the path's extension
up here and call the entry's reader or writer; nothing else in ``hepsmooth.io``
branches on formats. Built in: VTK's XML and legacy formats (VTK's own reader and
writer), ``.npy``/``.npz`` element batches, the surface formats ``.stl``/``.obj``/``.ply``/
``.off`` (:mod:`hepsmooth.io.surface_files`), OpenFOAM cases (a directory format), and
every other format meshio reads or writes, registered on first use (so ``import
hepsmooth`` does not import meshio). A new format is one :func:`register_format` call.

A format whose files are directories (an OpenFOAM case) has ``directory=True`` and a
``claims(path, write)`` test: paths it claims are its own before any extension is looked
at, and its writer makes its own temporary directory (``tmp`` is then the target).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import MeshFileError
from .options import WriteOptions

#: ``reader(path) -> Mesh | ndarray``; ``writer(tmp, target, obj, options)`` writes ``obj``
#: into the temporary file ``tmp`` that becomes ``target`` (named in errors) when complete.
Reader = Callable[[Path], Any]
Writer = Callable[[Path, Path, Any, WriteOptions], None]
#: ``claims(path as typed, write) -> bool``: whether a directory format owns ``path``.
Claims = Callable[[str, bool], bool]


@dataclass(frozen=True)
class Format:
    """A file format: its extensions, reader, writer and what it can hold.

    ``batch``: the format holds ``(N, n+1, 3)`` element batches, not meshes.
    ``polyhedra``: it stores polyhedral cells (heptahedra among them).
    ``surface_only``: it stores surfaces only (writing a volume mesh there is refused).
    ``polygons``: it stores ``polygon`` cells (VTK_POLYGON, faces of five or more nodes);
    a format that stores polyhedra does too. meshio's other writers drop them silently
    (measured with meshio 5.3.5: medit, tecplot, h5m, wkt, dolfin-xml) or fail (gmsh,
    xdmf), so writing polygons there is refused before any work.
    ``directory``: a file of the format is a directory, recognised by ``claims`` (not by
    extension); its writer writes atomically itself, and its ``check`` (``check(path)``)
    raises the errors a write would, before any work.
    """

    name: str
    extensions: tuple[str, ...]
    reader: Reader | None
    writer: Writer | None
    batch: bool = False
    polyhedra: bool = False
    surface_only: bool = False
    polygons: bool = False
    directory: bool = False
    claims: Claims | None = None
    check: Callable[[Path], None] | None = None


_FORMATS: dict[str, Format] = {}
_BY_EXTENSION: dict[str, Format] = {}
_meshio_registered = False


def register_format(fmt: Format) -> None:
    """Add ``fmt``; its extensions (lower case, with the dot) then map to it."""
    _FORMATS[fmt.name] = fmt
    for ext in fmt.extensions:
        _BY_EXTENSION[ext.lower()] = fmt


def _builtin() -> None:
    from . import batch, vtk

    def vtk_format(name: str, ext: str, legacy: bool) -> Format:
        return Format(
            name,
            (ext,),
            lambda path: vtk.read_vtk(path, legacy=legacy),
            lambda tmp, target, mesh, options: vtk.write_vtk(
                tmp, target, mesh, options, legacy=legacy
            ),
            polyhedra=True,
        )

    register_format(vtk_format("vtu", ".vtu", legacy=False))
    register_format(vtk_format("vtk", ".vtk", legacy=True))
    register_format(
        Format(
            "vtp",
            (".vtp",),
            lambda path: vtk.read_vtk(path, legacy=False, polydata=True),
            lambda tmp, target, mesh, options: vtk.write_vtk(
                tmp, target, mesh, options, legacy=False, polydata=True
            ),
            surface_only=True,
            polygons=True,
        )
    )
    from . import pvtu

    register_format(Format("pvtu", (".pvtu",), pvtu.read_pvtu, pvtu.write_pvtu, polyhedra=True))
    register_format(Format("npy", (".npy", ".npz"), batch.read_batch, batch.write_batch, True))
    for fmt in _surface_formats():
        register_format(fmt)
    register_format(
        Format(
            "openfoam",
            (".foam",),
            lambda path: _openfoam().read_openfoam(path),
            lambda tmp, target, mesh, options: _openfoam().write_openfoam(
                tmp, target, mesh, options
            ),
            polyhedra=True,
            directory=True,
            claims=lambda path, write: _openfoam().claims(path, write),
            check=lambda path: _openfoam().check_target(path),
        )
    )


def _surface_formats() -> list[Format]:
    """STL (trimesh), OBJ and PLY (meshio, which keeps quads and polygons) and OFF (its
    own reader and writer): ``hepsmooth.io.surface_files``, imported on first use."""

    def surface() -> Any:
        from . import surface_files

        return surface_files

    def meshio_reader(name: str) -> Any:
        return lambda path: surface().read_meshio_surface(path, name)

    def meshio_writer(name: str) -> Any:
        return lambda tmp, target, mesh, options: surface().write_meshio_surface(
            tmp, target, mesh, name, options
        )

    def own(name: str) -> tuple[Any, Any]:
        return (
            lambda path: getattr(surface(), f"read_{name}")(path),
            lambda tmp, target, mesh, options: getattr(surface(), f"write_{name}")(
                tmp, target, mesh, options
            ),
        )

    out = []
    for name in ("stl", "obj", "ply", "off"):
        reader, writer = (
            own(name) if name in ("stl", "off") else (meshio_reader(name), meshio_writer(name))
        )
        out.append(Format(name, (f".{name}",), reader, writer, surface_only=True, polygons=True))
    return out


def _openfoam() -> Any:
    from . import openfoam

    return openfoam


def _register_meshio() -> None:
    """Every format meshio knows, for the extensions not taken already (read on first use)."""
    global _meshio_registered
    if _meshio_registered:
        return
    _meshio_registered = True
    from . import meshio as adapter

    readable, writable = adapter.meshio_extensions(False), adapter.meshio_extensions(True)
    for ext in sorted(set(readable) | set(writable)):
        if ext in _BY_EXTENSION:
            continue
        fmt = readable.get(ext) or writable[ext]
        register_format(
            Format(
                f"meshio:{fmt}",
                (ext,),
                (lambda path, f=readable[ext]: adapter.read_meshio(path, f))
                if ext in readable
                else None,
                (
                    lambda tmp, target, mesh, options, f=writable[ext]: adapter.write_meshio(
                        tmp, target, mesh, f, options
                    )
                )
                if ext in writable
                else None,
                surface_only=fmt in adapter.SURFACE_ONLY,
            )
        )


def formats() -> dict[str, Format]:
    """Every registered format, by name (meshio's included)."""
    _register_meshio()
    return dict(_FORMATS)


def supported_extensions(write: bool = False) -> list[str]:
    """File extensions :func:`~hepsmooth.io.read` (or ``write``) accepts, lower case."""
    _register_meshio()
    ok = [ext for ext, f in _BY_EXTENSION.items() if (f.writer if write else f.reader)]
    return sorted(ok)


def _match(name: str, write: bool) -> Format | None:
    """The format of the longest registered extension ``name`` ends with."""
    for ext in sorted(_BY_EXTENSION, key=len, reverse=True):
        fmt = _BY_EXTENSION[ext]
        if name.endswith(ext) and len(name) > len(ext) and (fmt.writer if write else fmt.reader):
            return fmt
    return None


def format_named(name: str) -> tuple[Format, str | None]:
    """``(format, version)`` for ``--output-format NAME``: a registry name (``"vtu"``,
    ``"vtk"``, ``"meshio:xdmf"``) or a meshio format name (``"xdmf"``, ``"gmsh"`` = msh
    4.1, ``"gmsh22"`` = msh 2.2, ``"abaqus"``, ...)."""
    _register_meshio()
    versions = {"gmsh22": ("meshio:gmsh", "2.2"), "gmsh": ("meshio:gmsh", "4.1")}
    key, version = versions.get(name, (name, None))
    for candidate in (key, f"meshio:{key}"):
        fmt = _FORMATS.get(candidate)
        if fmt is not None and fmt.writer is not None:
            return fmt, version
    known = sorted({n.removeprefix("meshio:") for n, f in _FORMATS.items() if f.writer})
    known.append("gmsh22")
    raise MeshFileError(f"unknown output format {name!r}; known: {', '.join(known)}")


def claimed_by(path: str | Path, write: bool) -> Format | None:
    """The directory format that claims ``path`` (as typed: a trailing ``/`` says
    directory), or None."""
    for fmt in _FORMATS.values():
        if fmt.directory and fmt.claims is not None and fmt.claims(str(path), write):
            return fmt
    return None


def find_format(path: Path | str, write: bool) -> Format:
    """The format of ``path``: a directory format that claims it, else by extension
    (``.vol.gz`` before ``.gz``), or ``MeshFileError``."""
    claimed = claimed_by(path, write)
    if claimed is not None:
        return claimed
    path = Path(path)
    name = path.name.lower()
    fmt = _match(name, write)  # the built-in formats need no meshio import
    if fmt is None:
        _register_meshio()
        fmt = _match(name, write)
    if fmt is None:
        got = "".join(path.suffixes) or "(none)"
        action = "write" if write else "read"
        raise MeshFileError(
            f"cannot {action} {path}: unsupported file extension {got}; "
            f"supported: {' '.join(supported_extensions(write))}"
        )
    return fmt


_builtin()
