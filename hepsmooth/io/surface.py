"""Boundary surfaces to surface files (trimesh's writers), atomically."""

from __future__ import annotations

import os
from pathlib import Path

from ..mesh.model import Mesh
from ..mesh.surface import boundary_surface
from .atomic import atomic_output
from .errors import MeshFileError

#: Export formats offered by ``hepsmooth surface`` (trimesh writes them).
SURFACE_EXTENSIONS = (".stl", ".ply", ".obj", ".glb", ".off")


def write_surface(path: str | os.PathLike[str], mesh: Mesh) -> None:
    """Write the triangulated boundary surface of ``mesh`` to ``path`` (.stl, .ply, .obj,
    .glb, .off); the file appears only when complete."""
    target = Path(path)
    ext = target.suffix.lower()
    if target.is_dir():
        raise MeshFileError(f"cannot write {target}: it is a directory")
    if ext not in SURFACE_EXTENSIONS:
        raise MeshFileError(
            f"cannot write a surface to {target}: unsupported extension {ext or '(none)'}; "
            f"use one of {', '.join(SURFACE_EXTENSIONS)}"
        )
    surface = boundary_surface(mesh)
    with atomic_output(target) as tmp:
        surface.export(str(tmp), file_type=ext[1:])
