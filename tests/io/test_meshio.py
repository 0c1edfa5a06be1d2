"""meshio formats and interop (to_meshio/from_meshio), and splitting polyhedron blocks."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth import io
from hepsmooth.elements import regular_pyramid
from hepsmooth.io.polyhedra import polyhedron_blocks
from hepsmooth.mesh import CellBlock, Mesh
from hepsmooth.mesh.generate import honeycomb
from hepsmooth.mesh.polyfaces import PolyFaces

from ..helpers import (
    heptahedron_bipyramid_heptahedron,
    mixed_mesh,
    shuffled_face_lists,
    unit_cells,
    vtk_read,
    vtk_reference_cell,
    vtk_volumes,
)


def test_msh_round_trip_of_the_pyramids(tmp_path):
    m = honeycomb(3, 3, 2)
    pyr = Mesh(m.points, [m.blocks[1]])
    pyr.point_data = {"temperature": np.linspace(0, 1, pyr.num_points)}
    pyr.cell_data = {"quality": [hs.mean_ratio(pyr.elements("pyramid"))]}
    path = tmp_path / "p.msh"
    io.write(path, pyr)
    back = io.read(path)
    assert back.cell_types == ["pyramid"]
    np.testing.assert_array_equal(back.cells("pyramid"), pyr.cells("pyramid"))
    np.testing.assert_allclose(back.points, pyr.points)
    np.testing.assert_allclose(back.point_data["temperature"], pyr.point_data["temperature"])
    np.testing.assert_allclose(back.cell_data["quality"][0], pyr.cell_data["quality"][0])


def test_to_meshio_for_non_polyhedral_meshes(tmp_path):
    m = mixed_mesh()
    # meshio's VTU writer permutes wedges (see test_wedges_keep_vtk_node_order): left out.
    plain = Mesh(
        m.points,
        [b for b in m.blocks if b.faces is None and b.type not in ("heptahedron", "wedge")],
        point_data=m.point_data,
    )
    plain.cell_data = {"quality": [np.arange(len(b), dtype=float) for b in plain.blocks]}
    meshio.write(tmp_path / "plain.vtu", hs.to_meshio(plain))  # meshio's own VTU writer
    back = io.read(tmp_path / "plain.vtu")
    assert back.cell_types == plain.cell_types
    for t in plain.cell_types:
        np.testing.assert_array_equal(back.cells(t), plain.cells(t))
    np.testing.assert_array_equal(back.point_data["temperature"], m.point_data["temperature"])
    assert [a.tolist() for a in back.cell_data["quality"]] == [[0.0]] * len(plain.blocks)
    again = hs.from_meshio(meshio.read(tmp_path / "plain.vtu"))
    assert again.cell_types == plain.cell_types


def test_wedges_keep_vtk_node_order(tmp_path):
    """VTK 9.7's positive wedge is its parametric cell, (0, 1, 2) counter-clockwise seen
    from (3, 4, 5): gmsh's prism has the same order, so hepsmooth maps meshio wedges
    one to one. (meshio's own VTU writer swaps nodes 1/2 and 4/5, inverting them.)"""
    pts, _ = vtk_reference_cell("wedge")
    m = Mesh(pts, [CellBlock("wedge", [list(range(6))])])
    assert m.cell_volumes()[0] == pytest.approx(0.5)
    io.write(tmp_path / "w.msh", m)
    back = io.read(tmp_path / "w.msh")
    assert back.cells("wedge").tolist() == [list(range(6))]
    io.write(tmp_path / "w.vtu", back)
    assert vtk_volumes(vtk_read(tmp_path / "w.vtu"))[0] == pytest.approx(0.5)
    meshio.write(tmp_path / "meshio.vtu", hs.to_meshio(m))
    assert vtk_volumes(vtk_read(tmp_path / "meshio.vtu"))[0] == pytest.approx(-0.5)


def test_medit_round_trip_mixed_table_types(tmp_path):
    m = unit_cells()
    table = Mesh(m.points, [b for b in m.blocks if b.type in ("tetra", "pyramid", "hexahedron")])
    io.write(tmp_path / "t.mesh", table)
    back = io.read(tmp_path / "t.mesh")
    for t in table.cell_types:
        np.testing.assert_array_equal(back.cells(t), table.cells(t))


# -- meshio meshes with polyhedra ------------------------------------------------------


def test_meshio_conversion_recovers_canonical_heptahedra():
    import meshio

    rng = np.random.default_rng(5)
    n = 8
    X = regular_pyramid(6, 1.0, 0.9) + 0.1 * rng.standard_normal((n, 7, 3))
    nodes = np.arange(7 * n).reshape(n, 7)
    lists = shuffled_face_lists(rng, nodes, reverse_all=True)
    mm = meshio.Mesh(
        X.reshape(-1, 3),
        [("polyhedron7", lists), ("triangle", np.array([[0, 1, 2]]))],
        cell_data={"q": [np.arange(n, dtype=float), np.array([9.0])]},
        cell_sets={"odd": [np.arange(1, n, 2), np.array([], dtype=int)]},
    )
    m = hs.from_meshio(mm)
    assert m.cell_types == ["heptahedron", "triangle"]
    np.testing.assert_array_equal(np.sort(m.cells("heptahedron"), axis=1), nodes)
    assert (hs.volume(m.elements()) > 0).all()
    assert m.cell_data["q"][0].tolist() == list(range(n))
    back = hs.to_meshio(m)
    assert back.cells[0].type == "polyhedron7"
    first = back.cells[0].data[0]
    assert len(first) == 7 and len(first[0]) == 6  # hexagon + six triangles, hexagon first
    again = hs.from_meshio(back)
    assert np.array_equal(again.cells("heptahedron"), m.cells("heptahedron"))
    assert (again.cell_volumes()[:n] > 0).all()


def test_meshio_block_split_keeps_data_and_sets():
    import meshio

    points, lists = heptahedron_bipyramid_heptahedron()
    mm = meshio.Mesh(
        points,
        [("polyhedron7", lists)],
        cell_data={"q": [np.array([1.0, 2.0, 3.0])]},
        cell_sets={"last2": [np.array([1, 2])]},
    )
    m = hs.from_meshio(mm)
    assert [b.type for b in m.blocks] == ["heptahedron", "polyhedron7", "heptahedron"]
    assert [a.tolist() for a in m.cell_data["q"]] == [[1.0], [2.0], [3.0]]
    assert [a.tolist() for a in m.cell_sets["last2"]] == [[], [0], [0]]
    assert m.blocks[1].faces.to_lists()[0][0].tolist() == [7, 8, 12]


def test_polyhedron_blocks_split_runs():
    points, lists = heptahedron_bipyramid_heptahedron()
    runs = polyhedron_blocks(points, PolyFaces.from_lists(lists))
    assert [(a, b, blk.type) for a, b, blk in runs] == [
        (0, 1, "heptahedron"),
        (1, 2, "polyhedron7"),
        (2, 3, "heptahedron"),
    ]
    assert runs[1][2].faces.to_lists()[0][0].tolist() == [7, 8, 12]  # faces kept as given
    assert runs[1][2].cells.tolist() == [list(range(7, 14))]
