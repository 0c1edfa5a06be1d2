"""The finite-volume metrics of OpenFOAM's ``checkMesh``, snappyHexMesh and Fluent, for
every volume cell, general polyhedra included (docs/spec.md §9.3).

Computed from face and cell centres as OpenFOAM computes them, over the mesh's face table
(:mod:`..facetable`), by the kernels of :mod:`hepsmooth.kernels.metrics.finite_volume`.
:func:`fv_geometry` gives the geometry (face centres and area vectors, cell centres and
volumes), :func:`fv_cell_values` every per-cell value at once; the metrics registered here
share the face table (``"face_table"``), the kernels' tables and geometry (``"fv_tables"``)
and the values (``"fv_cell_values"``) through the :class:`MetricCache`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...kernels.metrics import finite_volume as K
from ..facetable import FaceTable, face_table
from ..model import Mesh
from .registry import Metric, MetricCache, register_metric


class FVGeometry(NamedTuple):
    """OpenFOAM's geometry of a mesh over its face table: ``face_centres (F, 3)``,
    ``face_areas (F, 3)`` (area vectors, outward from the owner), ``cell_centres (C, 3)``,
    ``cell_volumes (C,)`` (signed; NaN rows for cells without faces)."""

    face_centres: np.ndarray
    face_areas: np.ndarray
    cell_centres: np.ndarray
    cell_volumes: np.ndarray


def cell_faces(table: FaceTable, num_cells: int) -> K.CellFaces:
    """Each cell's faces as a CSR (the kernels' ``CellFaces``):
    ``f`` for the faces the cell owns, ``-(f + 1)`` for those it neighbours, in face order."""
    f = np.arange(table.num_faces, dtype=np.int64)
    inner = table.neighbour >= 0
    cells = np.concatenate([table.owner, table.neighbour[inner]])
    refs = np.concatenate([f, -f[inner] - 1])
    order = np.argsort(cells, kind="stable")
    ptr = np.zeros(num_cells + 1, dtype=np.int64)
    np.cumsum(np.bincount(cells, minlength=num_cells), out=ptr[1:])
    return K.CellFaces(ptr, np.ascontiguousarray(refs[order]))


def kernel_faces(table: FaceTable) -> K.Faces:
    """The face table as the kernels' ``Faces`` record (int64, C-contiguous)."""
    arrays = (table.offsets, table.nodes, table.owner, table.neighbour)
    return K.Faces(*(np.ascontiguousarray(a, dtype=np.int64) for a in arrays))


class FVTables(NamedTuple):
    """What the kernels read, built once per mesh and precision: ``points`` (in the
    computing dtype), ``faces`` (:func:`kernel_faces`), ``cell_faces`` (:func:`cell_faces`),
    ``face_geometry`` and ``cell_geometry`` (the kernels' geometry records)."""

    points: np.ndarray
    faces: K.Faces
    cell_faces: K.CellFaces
    face_geometry: K.FaceGeometry
    cell_geometry: K.CellGeometry


def fv_tables(mesh: Mesh, table: FaceTable | None = None, dtype=np.float64) -> FVTables:
    """The kernels' tables and OpenFOAM's geometry of ``mesh`` (see :func:`fv_geometry`)."""
    table = face_table(mesh) if table is None else table
    P = np.ascontiguousarray(mesh.points, dtype=dtype)
    F = kernel_faces(table)
    CF = cell_faces(table, mesh.num_cells)
    nf, nc = table.num_faces, mesh.num_cells
    G = K.FaceGeometry(np.empty((nf, 3), dtype), np.empty((nf, 3), dtype))
    K.face_geometry(P, F, G)
    CG = K.CellGeometry(np.empty((nc, 3), dtype), np.empty(nc, dtype))
    K.cell_geometry(CF, G, CG)
    return FVTables(P, F, CF, G, CG)


def fv_geometry(mesh: Mesh, table: FaceTable | None = None, dtype=np.float64) -> FVGeometry:
    """Face centres and area vectors, cell centres and volumes, as OpenFOAM computes them.

    ``table``: the mesh's :func:`face_table` if the caller has it; ``dtype``: float64 or
    float32 (the kernels compute in it).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.mesh.metrics.finite_volume import fv_geometry
    >>> g = fv_geometry(hs.honeycomb(1, 1, 1))
    >>> g.cell_volumes.shape, bool((g.cell_volumes > 0).all())
    ((7,), True)
    """
    t = fv_tables(mesh, table, dtype)
    G, CG = t.face_geometry, t.cell_geometry
    return FVGeometry(G.centre, G.area, CG.centre, CG.volume)


def fv_cell_values(
    mesh: Mesh,
    table: FaceTable | None = None,
    dtype=np.float64,
    tables: FVTables | None = None,
) -> K.CellValues:
    """Every finite-volume value of every cell: the kernels' ``CellValues`` record
    (:mod:`hepsmooth.kernels.metrics.finite_volume`), ``(num_cells,)`` arrays of ``dtype``,
    NaN for cells without faces (surface cells and the like). docs/spec.md §9.3 defines each.
    ``tables``: :func:`fv_tables` of the mesh if the caller has them (then ``table`` and
    ``dtype`` are theirs).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.mesh.metrics.finite_volume import fv_cell_values
    >>> v = fv_cell_values(hs.honeycomb(1, 1, 1))
    >>> float(v.non_orthogonality.max()) < 30, bool((v.face_pyramid > 0).all())
    (True, True)
    """
    t = fv_tables(mesh, table, dtype) if tables is None else tables
    P, F, CF, G, CG = t
    dtype = P.dtype
    nf, nc = len(F.owner), mesh.num_cells
    FV = K.FaceValues(*(np.empty(nf, dtype) for _ in K.FaceValues._fields))
    K.face_values(P, F, G, CG, FV)
    out = K.CellValues(*(np.empty(nc, dtype) for _ in K.CellValues._fields))
    K.cell_values(F, CF, G, CG, FV, out)
    return out


def _values(cache: MetricCache) -> K.CellValues:
    table = cache.shared("face_table", face_table)
    tables = cache.shared("fv_tables", lambda mesh: fv_tables(mesh, table))
    return cache.shared("fv_cell_values", lambda mesh: fv_cell_values(mesh, tables=tables))


def _metric(name, title, better, unit, source, field, ideal=None) -> None:
    register_metric(
        Metric(
            name,
            title,
            better,
            unit,
            source,
            lambda cache: getattr(_values(cache), field).astype(np.float64),
            ideal=ideal,
        )
    )


_OF = "OpenFOAM-dev src/meshCheck/"
_metric(
    "non-orthogonality",
    "non-orthogonality",
    "lower",
    "degrees",
    _OF + "polyMeshCheck/polyMeshCheck.C checkFaceOrthogonality (internal faces); "
    "boundary faces: face centre - cell centre vs S_f (docs/spec.md §9.3)",
    "non_orthogonality",
    ideal=0.0,
)
_metric(
    "internal-non-orthogonality",
    "internal-face non-orthogonality",
    "lower",
    "degrees",
    _OF + "polyMeshCheck/polyMeshCheck.C checkFaceOrthogonality: internal faces only, as "
    "checkMesh and snappyHexMesh (maxNonOrtho)",
    "internal_non_orthogonality",
    ideal=0.0,
)
_metric(
    "skewness",
    "skewness",
    "lower",
    "",
    _OF + "primitiveMeshCheck/primitiveMeshCheck.C faceSkewness, boundaryFaceSkewness",
    "skewness",
    ideal=0.0,
)
_metric(
    "internal-skewness",
    "internal-face skewness",
    "lower",
    "",
    _OF + "primitiveMeshCheck/primitiveMeshCheck.C faceSkewness (snappyHexMesh "
    "maxInternalSkewness)",
    "internal_skewness",
    ideal=0.0,
)
_metric(
    "boundary-skewness",
    "boundary-face skewness",
    "lower",
    "",
    _OF + "primitiveMeshCheck/primitiveMeshCheck.C boundaryFaceSkewness (snappyHexMesh "
    "maxBoundarySkewness)",
    "boundary_skewness",
    ideal=0.0,
)
_metric(
    "face-pyramid",
    "smallest face-pyramid volume",
    "higher",
    "length³",
    _OF + "primitiveMeshCheck/primitiveMeshCheck.C facePyramidVolume, checkFacePyramids",
    "face_pyramid",
)
_metric(
    "determinant",
    "cell determinant (checkMesh)",
    "higher",
    "",
    _OF + "primitiveMeshCheck/primitiveMeshCheck.C cellDeterminant (3-D)",
    "determinant",
)
_metric(
    "snappy-determinant",
    "cell determinant (snappyHexMesh)",
    "higher",
    "",
    _OF + "polyMeshCheck/polyMeshCheckQuality.C checkCellDeterminant (minDeterminant)",
    "snappy_determinant",
    ideal=1.0,
)
_metric(
    "fv-aspect-ratio",
    "cell aspect ratio (checkMesh)",
    "lower",
    "",
    _OF + "primitiveMeshCheck/primitiveMeshCheck.C cellClosedness (3-D)",
    "aspect_ratio",
    ideal=1.0,
)
_metric(
    "orthogonal-quality",
    "orthogonal quality (Fluent)",
    "higher",
    "",
    "Ansys Fluent User's Guide, Mesh Quality: orthogonal quality",
    "orthogonal_quality",
    ideal=1.0,
)


__all__ = [
    "FVGeometry",
    "FVTables",
    "cell_faces",
    "fv_cell_values",
    "fv_geometry",
    "fv_tables",
    "kernel_faces",
]
