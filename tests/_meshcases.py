"""Shared test meshes and helpers (positively oriented reference cells, face lists)."""

import numpy as np

from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh import CellBlock, Mesh

VTK_CLASSES = {
    "tetra": "vtkTetra",
    "pyramid": "vtkPyramid",
    "wedge": "vtkWedge",
    "hexahedron": "vtkHexahedron",
}


def rotation_canonical(face):
    """A face cycle rotated to start at its smallest node (direction kept)."""
    face = list(face)
    k = int(np.argmin(face))
    return tuple(face[k:] + face[:k])


def vtk_reference_cell(name):
    """VTK's parametric cell of type ``name``: ``(points (k, 3), faces as node tuples)``."""
    from vtkmodules import vtkCommonDataModel

    cell = getattr(vtkCommonDataModel, VTK_CLASSES[name])()
    k = cell.GetNumberOfPoints()
    pts = np.array(cell.GetParametricCoords()).reshape(-1, 3)[:k]
    for j in range(k):
        cell.GetPointIds().SetId(j, j)
        cell.GetPoints().SetPoint(j, pts[j])
    faces = []
    for i in range(cell.GetNumberOfFaces()):
        f = cell.GetFace(i)
        faces.append(tuple(f.GetPointId(j) for j in range(f.GetNumberOfPoints())))
    return pts, faces


def outward(points, faces):
    """True per face when its right-hand (Newell) normal points away from the centroid."""
    centre = points.mean(axis=0)
    out = []
    for f in faces:
        p = points[list(f)]
        normal = sum(np.cross(p[i], p[(i + 1) % len(p)]) for i in range(len(p)))
        out.append(float(normal @ (p.mean(axis=0) - centre)) > 0)
    return out


def heptahedron_faces(nodes):
    """Outward face lists of canonical heptahedra ``(M, 7)``: list per cell of 7 arrays."""
    stream, sizes = CELL_TYPES["heptahedron"].face_stream
    return [np.split(row, np.cumsum(sizes)[:-1]) for row in nodes[:, stream]]


def pentagonal_bipyramid():
    """A 7-node polyhedron that is not a hexagonal pyramid: ``(points (7, 3), faces)``."""
    t = 2 * np.pi * np.arange(5) / 5
    pts = np.zeros((7, 3))
    pts[:5, 0], pts[:5, 1] = np.cos(t), np.sin(t)
    pts[5, 2], pts[6, 2] = 1.0, -1.0
    faces = [[i, (i + 1) % 5, 5] for i in range(5)] + [[(i + 1) % 5, i, 6] for i in range(5)]
    return pts, faces


def unit_cells():
    """One positively oriented cell of each table type, unconnected: a Mesh."""
    blocks, pts = [], []
    offset = 0
    for name in ("tetra", "pyramid", "wedge", "hexahedron"):
        p, _ = vtk_reference_cell(name)
        pts.append(p + 3.0 * len(blocks))
        blocks.append(CellBlock(name, np.arange(offset, offset + len(p))[None]))
        offset += len(p)
    X = regular_pyramid(6, 1.0, 0.9) + np.array([20.0, 0.0, 0.0])
    pts.append(X)
    blocks.append(CellBlock("heptahedron", np.arange(offset, offset + 7)[None]))
    return Mesh(np.vstack(pts), blocks)
