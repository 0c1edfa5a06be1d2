"""Shared test code: tolerances, positively oriented reference cells, face lists, test meshes.

Sample generators (element batches, layered meshes) live in :mod:`hepsmooth.testing.samples`
and :func:`hepsmooth.mesh.generate.distort_interior`; fixtures are in ``tests/conftest.py``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh import CellBlock, Mesh
from hepsmooth.mesh.polyfaces import PolyFaces
from hepsmooth.testing.vtk_oracle import (  # noqa: F401  (the tests import them from here)
    VTK_MEASURE_PREFIX,
    vtk_quality,
    vtk_scaled_jacobian,
)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
#: The shipped distorted honeycomb (1008 heptahedra and pyramids).
SAMPLE = DATA / "honeycomb_distorted.vtu"

VTK_CLASSES = {
    "tetra": "vtkTetra",
    "pyramid": "vtkPyramid",
    "wedge": "vtkWedge",
    "hexahedron": "vtkHexahedron",
}


def close(got, expected, rtol: float, atol: float | None = None) -> None:
    """``assert_allclose``; ``atol`` (default ``rtol``) is relative to the expected size."""
    expected = np.asarray(expected, dtype=np.float64)
    scale = max(float(np.abs(expected).max()), 1.0) if expected.size else 1.0
    atol = rtol if atol is None else atol
    np.testing.assert_allclose(
        np.asarray(got, dtype=np.float64), expected, rtol=rtol, atol=atol * scale
    )


# --- cells and face lists -----------------------------------------------------------------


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


def shuffled_face_lists(rng, nodes, reverse_all):
    """Face lists of heptahedra with faces permuted, cycles rotated, maybe all reversed."""
    out = []
    for i, faces in enumerate(heptahedron_faces(nodes)):
        faces = [np.roll(f, rng.integers(len(f))) for f in faces]
        if reverse_all or i % 2:
            faces = [f[::-1] for f in faces]
        out.append([faces[j] for j in rng.permutation(len(faces))])
    return out


def pentagonal_bipyramid():
    """A 7-node polyhedron that is not a hexagonal pyramid: ``(points (7, 3), faces)``."""
    t = 2 * np.pi * np.arange(5) / 5
    pts = np.zeros((7, 3))
    pts[:5, 0], pts[:5, 1] = np.cos(t), np.sin(t)
    pts[5, 2], pts[6, 2] = 1.0, -1.0
    faces = [[i, (i + 1) % 5, 5] for i in range(5)] + [[(i + 1) % 5, i, 6] for i in range(5)]
    return pts, faces


def heptahedron_bipyramid_heptahedron():
    """Three 7-node polyhedra as face lists: a heptahedron, a bipyramid, the heptahedron again.

    Returns ``(points (14, 3), face lists)``; nodes 0..6 are the heptahedron, 7..13 the
    pentagonal bipyramid (moved by 5 in every coordinate).
    """
    hep = regular_pyramid(6, 1.0, 0.9)
    bip, bip_faces = pentagonal_bipyramid()
    points = np.vstack([hep, bip + 5.0])
    hep_faces = heptahedron_faces(np.arange(7)[None])[0]
    lists = [hep_faces, [np.array(f) + 7 for f in bip_faces], hep_faces]
    return points, lists


# --- meshes -------------------------------------------------------------------------------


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


def single_cell_mesh(name: str, X: np.ndarray) -> Mesh:
    """A mesh of one cell of type ``name`` on the nodes ``X`` (in order)."""
    return Mesh(X, [CellBlock(name, np.arange(len(X))[None])])


def interior_free(mesh: Mesh) -> np.ndarray:
    """The free-node mask of the default smoothing: every node but the boundary's."""
    free = np.ones(mesh.num_points, dtype=bool)
    free[mesh.boundary_nodes()] = False
    return free


def with_data(m):
    """``m`` with point, cell and field data of several shapes and dtypes."""
    rng = np.random.default_rng(0)
    m.point_data = {"temperature": rng.random(m.num_points), "v": rng.random((m.num_points, 3))}
    m.cell_data = {
        "quality": [rng.random(len(b)) for b in m.blocks],
        "material": [np.full(len(b), i, dtype=np.int32) for i, b in enumerate(m.blocks)],
    }
    m.field_data = {"tags": np.array([3, 7]), "scale": np.array([0.5])}
    return m


def mixed_mesh():
    """Every table type, a heptahedron, a non-pyramid polyhedron and a surface triangle."""
    m = unit_cells()
    bip, faces = pentagonal_bipyramid()
    off = m.num_points
    pf = PolyFaces.from_lists([[np.array(f) + off for f in faces]])
    blocks = [
        *m.blocks[:2],
        CellBlock("polyhedron7", np.arange(off, off + 7)[None], pf),
        *m.blocks[2:],
        CellBlock("triangle", [[0, 1, 2]]),
    ]
    return with_data(Mesh(np.vstack([m.points, bip + np.array([0.0, 10.0, 0.0])]), blocks))


def assert_same_mesh(a, b, data=True):
    """Same blocks, cells, faces and points (bit for bit); with ``data`` also all arrays."""
    assert [(x.type, len(x)) for x in a.blocks] == [(x.type, len(x)) for x in b.blocks]
    np.testing.assert_array_equal(a.points, b.points)
    for x, y in zip(a.blocks, b.blocks, strict=True):
        np.testing.assert_array_equal(x.cells, y.cells)
        assert (x.faces is None) == (y.faces is None)
        if x.faces is not None:
            assert x.faces.equals(y.faces)
    if data:
        assert a.point_data.keys() == b.point_data.keys()
        for k in a.point_data:
            np.testing.assert_array_equal(a.point_data[k], b.point_data[k])
        assert a.cell_data.keys() == b.cell_data.keys()
        for k in a.cell_data:
            for x, y in zip(a.cell_data[k], b.cell_data[k], strict=True):
                np.testing.assert_array_equal(x, y)
        assert a.field_data.keys() == b.field_data.keys()
        for k in a.field_data:
            np.testing.assert_array_equal(a.field_data[k], b.field_data[k])


# --- VTK as an oracle for files -----------------------------------------------------------


def vtk_read(path):
    """A file through VTK's own reader: ``vtkUnstructuredGrid``."""
    if str(path).endswith(".vtu"):
        from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader as Reader
    else:
        from vtkmodules.vtkIOLegacy import vtkUnstructuredGridReader as Reader
    r = Reader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def vtk_volumes(grid):
    """VTK's (Verdict's) cell volumes of a ``vtkUnstructuredGrid``."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkCellSizeFilter

    f = vtkCellSizeFilter()
    f.SetInputData(grid)
    f.Update()
    return vtk_to_numpy(f.GetOutput().GetCellData().GetArray("Volume"))


def run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hepsmooth", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def cli(*args: str) -> subprocess.CompletedProcess:
    """``hepsmooth ARGS`` in this process, through :func:`hepsmooth.cli.main`: its exit
    status and what it printed, as :func:`run` returns them from a subprocess."""
    import contextlib
    import io

    from hepsmooth.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's usage errors and --help
            code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
    return subprocess.CompletedProcess(["hepsmooth", *args], code, out.getvalue(), err.getvalue())


def assert_user_error(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr  # one line, no traceback
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0]


def vtk_polygon_quality(mesh) -> tuple[np.ndarray, np.ndarray]:
    """``(shape, scaled Jacobian)`` of every cell of a one-block triangle or quad mesh by VTK's
    ``vtkMeshQuality`` (Verdict): the field's oracle for polygon runs."""
    pv = pytest.importorskip("pyvista")
    vtk = pytest.importorskip("vtk")
    cells = mesh.blocks[0].cells
    vtk_type = {3: pv.CellType.TRIANGLE, 4: pv.CellType.QUAD}[cells.shape[1]]
    grid_ = pv.UnstructuredGrid({vtk_type: cells}, mesh.points)
    f = vtk.vtkMeshQuality()
    f.SetInputData(grid_)
    out = {}
    for name in ("Shape", "ScaledJacobian"):
        kind = "Triangle" if cells.shape[1] == 3 else "Quad"
        getattr(f, f"Set{kind}QualityMeasureTo{name}")()
        f.Update()
        out[name] = pv.wrap(f.GetOutput()).cell_data["Quality"].copy()
    return out["Shape"], out["ScaledJacobian"]


def mutated(data: bytes, how: str, where: float, length: int, seed: int) -> bytes:
    """``data`` cut short at ``where`` (a fraction of its length, ``how="truncate"``), with
    ``length`` bytes from there flipped at random (``"flip"``) or zeroed (else): the fuzz
    tests' one mutation of a real file."""
    data = bytearray(data)
    at = int(where * (len(data) - 1))
    if how == "truncate":
        data = data[:at]
    elif how == "flip":
        rng = np.random.default_rng(seed)
        for i in range(at, min(at + length, len(data))):
            data[i] ^= int(rng.integers(1, 256))
    else:
        data[at : at + length] = bytes(min(length, len(data) - at))
    return bytes(data)


def read_or_one_line(path):
    """``hepsmooth.read(path)``, or None when it refused the file with a one-line error
    naming it (a ``MeshFileError`` or ``ValueError``); any other outcome fails the test."""
    import hepsmooth as hs

    try:
        return hs.read(path)
    except ValueError as exc:  # MeshFileError is a ValueError
        message = str(exc)
        assert "\n" not in message.strip() and path.name in message, message
        return None
