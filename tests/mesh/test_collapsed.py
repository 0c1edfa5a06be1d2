"""Collapsed cells (repeated node ids) are the cell they really are (docs/spec.md §4.4)."""

from __future__ import annotations

import itertools

import meshio
import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli.app import main
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.collapsed import degenerate, recognise
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.untangle import DegenerateCellError
from hepsmooth.methods import MESH_METHODS, METHODS
from hepsmooth.testing import reference_mesh as rm
from hepsmooth.testing.samples import layered_block

from ..helpers import vtk_read, vtk_scaled_jacobian, vtk_volumes

#: How exporters write the lower cells as higher ones: stored type, slot pattern, real type.
COLLAPSES = [
    ("hexahedron", (0, 1, 2, 2, 4, 5, 6, 6), "wedge"),  # Tecplot's brick wedge
    ("hexahedron", (0, 1, 2, 3, 4, 4, 4, 4), "pyramid"),
    ("hexahedron", (0, 1, 2, 2, 4, 4, 4, 4), "tetra"),
    ("wedge", (0, 1, 2, 3, 3, 3), "tetra"),
    ("pyramid", (0, 1, 2, 2, 4), "tetra"),
    # prisms with one base collapsed are pyramids (VTK's PentaHexa.vtk, issue 26 item 12)...
    ("penta_prism", (0, 0, 0, 0, 0, 5, 6, 7, 8, 9), "penta_pyramid"),
    ("penta_prism", (0, 1, 2, 3, 4, 5, 5, 5, 5, 5), "penta_pyramid"),
    ("hexa_prism", (0, 0, 0, 0, 0, 0, 6, 7, 8, 9, 10, 11), "heptahedron"),
    ("hexa_prism", (0, 1, 2, 3, 4, 5, 6, 6, 6, 6, 6, 6), "heptahedron"),
    # ... and with one side edge collapsed, the prism over a polygon with one side less
    ("penta_prism", (0, 0, 2, 3, 4, 5, 5, 7, 8, 9), "hexahedron"),
    ("hexa_prism", (0, 0, 2, 3, 4, 5, 6, 6, 8, 9, 10, 11), "penta_prism"),
]
#: Collapses that are no table type (docs/spec.md §4.4: degenerate).
DEGENERATE = [
    ("hexahedron", (0, 1, 2, 3, 4, 5, 6, 4)),  # a knife: the repeats are on no one face
    ("penta_prism", (0, 0, 0, 0, 0, 5, 5, 5, 5, 5)),  # a segment
    ("hexa_prism", (0, 1, 2, 3, 4, 5, 6, 6, 8, 9, 10, 11)),  # one top edge: 11 nodes, no type
]


def stored_as(cells: np.ndarray, name: str, pattern: tuple[int, ...]) -> np.ndarray:
    """``cells`` of their real type rewritten as ``name`` cells with the repeats of ``pattern``."""
    target, slots = recognise(name, pattern)
    assert target in CELL_TYPES
    out = np.empty((len(cells), len(pattern)), dtype=np.int64)
    out[:, list(slots)] = cells
    first = np.array(pattern)
    return out[:, first]


@pytest.mark.parametrize(("name", "pattern", "real"), COLLAPSES)
def test_recognised_as_the_real_type_with_the_same_volume(name, pattern, real):
    target, slots = recognise(name, pattern)
    assert target == real
    X = CELL_TYPES[name].best(1.0)
    stored = hs.Mesh(X, [hs.CellBlock(name, np.array([pattern]))])  # node ids repeat
    as_real = hs.Mesh(X, [hs.CellBlock(real, np.array([slots]))])
    vol = stored.cell_volumes()[0]
    assert vol > 0 and vol == pytest.approx(as_real.cell_volumes()[0], rel=1e-12)
    cq = hs.cell_quality(stored)
    assert list(cq) == [real] and cq[real].valid.all()


@pytest.mark.parametrize(
    "pattern", [(0, 0, 2, 2, 4, 4, 6, 6), (0, 1, 2, 3, 0, 1, 2, 3), (0, 1, 2, 3, 4, 5, 6, 4)]
)
def test_flat_and_knife_cells_are_no_table_type(pattern):
    assert recognise("hexahedron", pattern) is None


@pytest.fixture(scope="module")
def wedges():
    """A distorted block of wedges and the same mesh with every wedge stored as a hexahedron
    ``(0, 1, 2, 2, 3, 4, 5, 5)``."""
    mesh = distort_interior(layered_block(4, ("wedge",) * 4), 0.3, seed=2)
    w = mesh.cells("wedge")
    bricks = stored_as(w, "hexahedron", (0, 1, 2, 2, 4, 5, 6, 6))
    return mesh, hs.Mesh(mesh.points, [hs.CellBlock("hexahedron", bricks)])


def test_quality_and_boundary_are_those_of_the_real_cells(wedges):
    mesh, bricks = wedges
    real, stored = hs.cell_quality(mesh)["wedge"], hs.cell_quality(bricks)
    assert list(stored) == ["wedge"]
    np.testing.assert_array_equal(stored["wedge"].quality, real.quality)
    np.testing.assert_array_equal(stored["wedge"].cells, np.arange(len(real.quality)))
    assert stored["wedge"].valid.all()
    np.testing.assert_array_equal(bricks.boundary_nodes(), mesh.boundary_nodes())
    # judged as hexahedra, every one would have a zero corner
    X = bricks.points[bricks.cells("hexahedron")]
    assert (rm.corner_determinants(X, "hexahedron") <= 0).any(axis=1).all()


@pytest.mark.parametrize("method", list(MESH_METHODS))
def test_smoothing_collapsed_cells_is_smoothing_the_real_ones(wedges, method):
    mesh, bricks = wedges
    kw = {"max_steps": 2000} if "sequential" in METHODS[method].phases else {}
    expected = hs.smooth_mesh(mesh, method, **kw)
    got, info = hs.smooth_mesh(bricks, method, return_info=True, **kw)
    np.testing.assert_array_equal(got.points, expected.points)
    np.testing.assert_array_equal(got.cells("hexahedron"), bricks.cells("hexahedron"))
    assert info.after["all"].invalid == 0
    assert (vtk_scaled_jacobian(expected)["wedge"] > 0).all()


@pytest.mark.parametrize("suffix", [".vtu", ".msh", ".vtk"])
def test_written_back_with_the_original_node_lists(wedges, tmp_path, suffix):
    _, bricks = wedges
    out = tmp_path / f"bricks{suffix}"
    hs.io.write(out, hs.smooth_mesh(bricks, "getme-simultaneous"))
    back = meshio.read(out)
    np.testing.assert_array_equal(back.cells_dict["hexahedron"], bricks.cells("hexahedron"))


# --- issue 26 item 12: VTK's PentaHexa.vtk, degenerate cells ------------------------------


@pytest.mark.parametrize(("name", "pattern"), DEGENERATE)
def test_collapses_to_no_type_are_degenerate(name, pattern):
    assert recognise(name, pattern) is None
    cells = np.array([pattern, range(len(pattern))])
    np.testing.assert_array_equal(degenerate(name, cells), [True, False])


def truncated_icosahedron() -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """60 vertices on the unit sphere and 32 faces (12 pentagons first, then 20 hexagons),
    each counter-clockwise seen from outside (scipy's convex hull, coplanar triangles
    merged)."""
    from scipy.spatial import ConvexHull

    phi = (1 + 5**0.5) / 2
    pts = set()
    for b in ((0.0, 1.0, 3 * phi), (1.0, 2 + phi, 2 * phi), (phi, 2.0, 2 * phi + 1)):
        for r in range(3):  # the even permutations of b, every sign
            for signs in itertools.product((1, -1), repeat=3):
                pts.add(tuple(sg * x for sg, x in zip(signs, b[r:] + b[:r], strict=True)))
    V = np.array(sorted(pts))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    hull = ConvexHull(V)
    planes: dict[tuple, set] = {}
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        planes.setdefault(tuple(np.round(eq[:3], 6)), set()).update(simplex.tolist())
    faces = []
    for normal, nodes in planes.items():
        nodes = np.array(sorted(nodes))
        c = V[nodes].mean(axis=0)
        u = V[nodes[0]] - c
        w = np.cross(normal, u)
        order = np.argsort(np.arctan2((V[nodes] - c) @ w, (V[nodes] - c) @ u))
        faces.append(tuple(int(i) for i in nodes[order]))
    return V, sorted(faces, key=len)


def penta_hexa(path, layers: int = 3) -> None:
    """A file like VTK's ``Testing/Data/PentaHexa.vtk``, written by VTK's legacy writer:
    spherical shells over a truncated icosahedron, ``VTK_PENTAGONAL_PRISM`` (15) cells on
    its pentagons and ``VTK_HEXAGONAL_PRISM`` (16) on its hexagons; in the innermost shell
    every prism's bottom is collapsed to the centre node 0 (pentagonal and hexagonal
    pyramids stored as prisms). As in VTK's file, the pentagonal prisms are positive and the
    hexagonal ones mirrored (left-handed)."""
    import pyvista as pv

    V, F = truncated_icosahedron()
    points = np.vstack([np.zeros((1, 3))] + [V * (k + 1) / layers for k in range(layers)])
    cells, types = [], []
    for k in range(layers):
        for f in F:
            cyc = list(f) if len(f) == 5 else list(f)[::-1]
            top = [1 + k * len(V) + i for i in cyc]
            bottom = [0] * len(f) if k == 0 else [1 + (k - 1) * len(V) + i for i in cyc]
            cells.append([2 * len(f), *bottom, *top])
            types.append(15 if len(f) == 5 else 16)
    grid = pv.UnstructuredGrid(np.concatenate(cells), np.array(types, dtype=np.uint8), points)
    grid.save(str(path), binary=False)


def test_vtk_penta_hexa_file_quality_and_smooth(tmp_path, capsys):
    """Collapsed pentagonal prisms are pentagonal pyramids, as collapsed hexagonal prisms are
    heptahedra: ``quality`` and ``smooth --reorient`` run in-process on the file, and VTK
    and the NumPy reference find every written cell positive (before: 12 of them invalid,
    and ``smooth`` refused the file)."""
    src, out = tmp_path / "penta_hexa.vtk", tmp_path / "smoothed.vtk"
    penta_hexa(src)
    assert main(["quality", str(src), "--no-conformity"]) == 0
    report = capsys.readouterr().out
    row = next(line.split() for line in report.splitlines() if line.startswith("penta_pyramid"))
    assert row[1:3] == ["12", "0"]  # 12 cells, none invalid
    assert "degenerate" not in report
    assert main(["smooth", str(src), str(out), "--reorient"]) == 0, capsys.readouterr().err
    before, after = vtk_read(src), vtk_read(out)
    np.testing.assert_array_equal(
        [after.GetCellType(i) for i in range(after.GetNumberOfCells())],
        [before.GetCellType(i) for i in range(before.GetNumberOfCells())],
    )
    assert (vtk_volumes(after) > 0).all()  # VTK: every cell positive, collapsed ones too
    mesh = hs.read(out)
    assert (mesh.cells("penta_prism")[:12, :5] == 0).all()  # node lists kept, collapsed
    P = mesh.points
    for name, n in (("penta_prism", 5), ("hexa_prism", 6)):
        cells = mesh.cells(name)
        pyramids = cells[(cells[:, :n] == 0).all(axis=1)]  # base: the top, seen from node 0
        real = "penta_pyramid" if n == 5 else "heptahedron"
        X = P[np.column_stack([pyramids[:, n:][:, ::-1], pyramids[:, 0]])]
        q, valid = rm.quality(X, real)
        assert len(X) == (12 if n == 5 else 20) and valid.all() and q.min() > 0.3
        q, valid = rm.quality(P[cells[(cells[:, :n] != 0).all(axis=1)]], name)
        assert valid.all()


@pytest.fixture
def knife(tmp_path):
    """A hexahedron block with one cell a knife (a collapse that is no cell type)."""
    mesh = layered_block(3, ("hexahedron",) * 2)
    cells = mesh.cells("hexahedron").copy()
    cells[4, 7] = cells[4, 4]
    return hs.Mesh(mesh.points, [hs.CellBlock("hexahedron", cells)])


def test_degenerate_cells_are_called_degenerate(knife, tmp_path, capsys):
    """Not "invalid ... untangle": no node move can give a collapse volume."""
    with pytest.raises(DegenerateCellError, match="degenerate") as err:
        hs.smooth_mesh(knife, "getme")
    assert "tangled" not in str(err.value) and "untangl" not in str(err.value)
    np.testing.assert_array_equal(err.value.cells, [4])
    src = tmp_path / "knife.vtu"
    hs.write(src, knife)
    assert main(["smooth", str(src), str(tmp_path / "out.vtu")]) == 2
    message = capsys.readouterr().err
    assert "1 cell is degenerate (hexahedron cell 4)" in message and "untangl" not in message
    assert main(["quality", str(src), "--no-conformity"]) == 0
    assert "1 cell is degenerate" in capsys.readouterr().out
