"""The boundary surface of a volume mesh, as a trimesh, and the conformity check.

Boundary faces are those that belong to exactly one volume cell
(``Mesh.boundary_faces``). Polygons with more than three nodes are fanned from
their node centroid, the same triangulation ``Mesh.cell_volumes`` uses, so the
volume the surface encloses equals the sum of the cell volumes exactly (up to
rounding) when the mesh is conforming; gaps and overlaps break that equality or
the surface's watertightness.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .model import Mesh


def boundary_triangles(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3), triangles (T, 3))`` of the outward boundary surface.

    Vertices are the mesh points followed by one centroid per boundary polygon
    with more than three nodes.
    """
    vertices = [mesh.points]
    triangles = []
    next_id = mesh.num_points
    for s, faces in mesh.boundary_faces().items():
        if len(faces) == 0:
            continue
        if s == 3:
            triangles.append(faces)
            continue
        centroid_ids = next_id + np.arange(len(faces))
        next_id += len(faces)
        vertices.append(mesh.points[faces].mean(axis=1))
        a, b = faces, np.roll(faces, -1, axis=1)
        c = np.broadcast_to(centroid_ids[:, None], faces.shape)
        triangles.append(np.stack([a, b, c], axis=-1).reshape(-1, 3))
    tris = np.concatenate(triangles) if triangles else np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(vertices), tris


def boundary_surface(mesh: Mesh) -> Any:
    """The boundary surface as a ``trimesh.Trimesh`` (unused vertices removed, not merged)."""
    import trimesh

    vertices, tris = boundary_triangles(mesh)
    surface = trimesh.Trimesh(vertices=vertices, faces=tris, process=False)
    surface.remove_unreferenced_vertices()
    return surface


@dataclass
class Conformity:
    """Result of :func:`conformity`: watertightness and the volume comparison (length³)."""

    watertight: bool
    surface_volume: float
    cell_volume: float

    @property
    def relative_difference(self) -> float:
        scale = max(abs(self.cell_volume), np.finfo(float).tiny)
        return abs(self.surface_volume - self.cell_volume) / scale

    def ok(self, rtol: float = 1e-9) -> bool:
        """Watertight and the enclosed volume equals the summed cell volumes to ``rtol``."""
        return self.watertight and self.relative_difference <= rtol


def conformity(mesh: Mesh) -> Conformity:
    """Check that the boundary surface is closed and encloses exactly the cells' volume."""
    surface = boundary_surface(mesh)
    volumes = mesh.cell_volumes()
    return Conformity(
        watertight=bool(surface.is_watertight),
        surface_volume=float(surface.volume) if len(surface.faces) else 0.0,
        cell_volume=float(np.nansum(volumes)),
    )
