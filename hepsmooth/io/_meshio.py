"""Every other mesh format, through meshio (``meshio.read`` / ``meshio.write``)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

from ..cells import is_polyhedron
from ..mesh import HEPTAHEDRON, Mesh
from ._errors import MeshFileError

#: Formats that store polyhedra (heptahedra included): VTK's, handled by hepsmooth.io._vtk.
POLYHEDRAL_EXTENSIONS = (".vtu", ".vtk")

# meshio lists ".msh" for ansys first; gmsh is what ".msh" almost always means.
_PREFERRED = {".msh": "gmsh"}
# Formats that meshio spreads over several files cannot be renamed into place atomically.
_MULTI_FILE = ("tetgen",)


def meshio_extensions(write: bool) -> dict[str, str]:
    """Extension -> meshio format name for the formats meshio reads (or writes)."""
    import meshio

    out = {}
    for ext, formats in meshio.extension_to_filetypes.items():
        if ext in POLYHEDRAL_EXTENSIONS:
            continue
        fmt = _PREFERRED.get(ext, formats[0])
        if write and fmt in _MULTI_FILE:
            continue
        out[ext] = fmt
    return out


def read_meshio(path: Path, fmt: str) -> Mesh:
    """Read ``path`` with meshio as ``fmt``; corrupt files raise :class:`MeshFileError`."""
    import meshio

    chatter = io.StringIO()
    try:
        # meshio prints its ReadErrors and then calls sys.exit(1): keep both in here.
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            m = meshio.read(path, file_format=fmt)
    except (OSError, MemoryError):
        raise
    except SystemExit as exc:
        lines = [ln.strip() for ln in chatter.getvalue().splitlines() if ln.strip()]
        reason = lines[0] if lines else "meshio could not parse it"
        raise MeshFileError(f"cannot read {path} as {fmt}: {reason}") from exc
    except Exception as exc:  # meshio's readers raise anything from ReadError to IndexError
        raise MeshFileError(f"cannot read {path} as {fmt}: {_explain(exc)}") from exc
    return Mesh.from_meshio(m)


def check_storable(path: Path, mesh: Mesh) -> None:
    """Raise ``ValueError`` if ``mesh`` has polyhedral cells (no meshio format stores them)."""
    poly = [t for t in mesh.cell_types if t == HEPTAHEDRON or is_polyhedron(t)]
    if poly:
        raise MeshFileError(
            f"cannot write {path}: its format cannot store {', '.join(poly)} cells; "
            f"use {' or '.join(POLYHEDRAL_EXTENSIONS)}"
        )


def write_meshio(tmp: Path, target: Path, mesh: Mesh, fmt: str) -> None:
    """Write ``mesh`` to ``tmp`` with meshio as ``fmt`` (``target`` names it in errors)."""
    import meshio

    check_storable(target, mesh)
    kwargs = {}
    if fmt == "xdmf":
        kwargs["data_format"] = "XML"  # inline data: one file, so the rename stays atomic
    try:
        meshio.write(tmp, mesh.to_meshio(), file_format=fmt, **kwargs)
    except (OSError, MemoryError):
        raise
    except Exception as exc:
        raise MeshFileError(f"cannot write {target} as {fmt}: {_explain(exc, mesh)}") from exc


def _explain(exc: Exception, mesh: Mesh | None = None) -> str:
    """A one-line reason for a meshio failure."""
    if isinstance(exc, ModuleNotFoundError):
        return f"this format needs the optional package {exc.name!r} (pip install {exc.name})"
    if (
        isinstance(exc, KeyError)
        and mesh is not None
        and exc.args
        and exc.args[0] in mesh.cell_types
    ):
        return f"the format cannot store {exc.args[0]} cells"
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
