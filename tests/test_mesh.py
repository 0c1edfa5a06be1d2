"""The mesh model: cell tables (against VTK's own cells), heptahedron recognition, Mesh."""

import numpy as np
import pytest
from _meshcases import (
    VTK_CLASSES,
    heptahedron_faces,
    outward,
    pentagonal_bipyramid,
    rotation_canonical,
    unit_cells,
    vtk_reference_cell,
)

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES, VTK_POLYHEDRON
from hepsmooth.io.polyhedra import polyhedron_blocks
from hepsmooth.io.vtk_types import name_of_vtk_id, vtk_id_of
from hepsmooth.mesh import CellBlock, Mesh
from hepsmooth.mesh.polyfaces import PolyFaces, canonical_heptahedra
from hepsmooth.mesh.topology import singleton_rows, unique_rows_count

# -- cell tables ------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(VTK_CLASSES))
def test_faces_are_vtks_faces_in_vtks_orientation(name):
    pts, vtk_faces = vtk_reference_cell(name)
    ours = CELL_TYPES[name].faces
    assert sorted(map(rotation_canonical, ours)) == sorted(map(rotation_canonical, vtk_faces))
    assert all(outward(pts, ours))


@pytest.mark.parametrize("name", ["tetra", "pyramid", "heptahedron"])
def test_pyramid_family_faces_outward_on_positive_element(name):
    t = CELL_TYPES[name]
    X = regular_pyramid(t.pyramid_base, 1.0, 0.9)
    assert hs.volume(X) > 0
    assert all(outward(X, t.faces))
    assert t.faces[0][0] == 0 and len(t.faces[0]) == t.pyramid_base  # reversed base first


def test_table_ids_and_sizes():
    expect = {"tetra": (4, 10), "pyramid": (5, 14), "wedge": (6, 13), "hexahedron": (8, 12)}
    expect["heptahedron"] = (7, VTK_POLYHEDRON)
    assert {k: (t.num_nodes, t.vtk_id) for k, t in CELL_TYPES.items()} == expect
    assert name_of_vtk_id(12) == "hexahedron" and vtk_id_of("heptahedron") == 42
    assert name_of_vtk_id(5) == "triangle" and vtk_id_of("triangle") == 5
    assert vtk_id_of(name_of_vtk_id(200)) == 200  # unknown ids round-trip
    with pytest.raises(ValueError, match="no VTK cell type"):
        vtk_id_of("banana")


@pytest.mark.parametrize("name", sorted(CELL_TYPES))
def test_face_table_closed(name):
    """Every edge of a cell is used by exactly two faces, in opposite directions."""
    edges = [(f[i], f[(i + 1) % len(f)]) for f in CELL_TYPES[name].faces for i in range(len(f))]
    assert len(set(edges)) == len(edges)
    assert {(b, a) for a, b in edges} == set(edges)


# -- heptahedron recognition ----------------------------------------------------------


def shuffled_face_lists(rng, nodes, reverse_all):
    """Face lists of heptahedra with faces permuted, cycles rotated, maybe all reversed."""
    out = []
    for i, faces in enumerate(heptahedron_faces(nodes)):
        faces = [np.roll(f, rng.integers(len(f))) for f in faces]
        if reverse_all or i % 2:
            faces = [f[::-1] for f in faces]
        out.append([faces[j] for j in rng.permutation(len(faces))])
    return out


@pytest.mark.parametrize("mirror", [False, True])
def test_canonical_heptahedra_any_face_order(mirror):
    rng = np.random.default_rng(3)
    n = 60
    X = regular_pyramid(6, 1.0, 0.9) + 0.15 * rng.standard_normal((n, 7, 3))
    if mirror:  # a mirrored element: the given order is negatively oriented
        X[..., 0] *= -1
    points = X.reshape(-1, 3)
    nodes = np.arange(7 * n).reshape(n, 7)
    lists = shuffled_face_lists(rng, nodes, reverse_all=False)
    pf = PolyFaces.from_lists(lists)
    ok, got = canonical_heptahedra(points, pf)
    assert ok.all()
    assert (hs.volume(points[got]) > 0).all()
    for i in range(n):
        hexagon = next(f for f in lists[i] if len(f) == 6)
        assert got[i, 0] == hexagon[0]  # no rotation: b0 is the hexagon's first node
        assert got[i, 6] == nodes[i, 6]
        cycle = list(got[i, :6])
        assert rotation_canonical(cycle) in {
            rotation_canonical(list(hexagon)),
            rotation_canonical(list(hexagon[::-1])),
        }
    # The faces of the canonical cells use the same node set as the input.
    assert all(set(got[i]) == set(nodes[i]) for i in range(n))


def test_non_pyramids_are_not_heptahedra():
    pts, faces = pentagonal_bipyramid()
    # A hexagon plus six triangles that do not close around it.
    bad = [[0, 1, 2, 3, 4, 5], [0, 1, 6], [1, 2, 6], [2, 3, 6], [3, 4, 6], [4, 5, 6], [5, 3, 6]]
    cube = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    pf = PolyFaces.from_lists([faces, bad, cube])
    allpts = np.vstack([pts, np.random.default_rng(0).random((1, 3))])
    ok, nodes = canonical_heptahedra(allpts, pf)
    assert not ok.any() and (nodes == -1).all()


def test_polyhedron_blocks_split_runs():
    hep = regular_pyramid(6, 1.0, 0.9)
    bip, bip_faces = pentagonal_bipyramid()
    points = np.vstack([hep, bip + 5.0])
    hep_faces = heptahedron_faces(np.arange(7)[None])[0]
    lists = [hep_faces, [np.array(f) + 7 for f in bip_faces], hep_faces]
    runs = polyhedron_blocks(points, PolyFaces.from_lists(lists))
    assert [(a, b, blk.type) for a, b, blk in runs] == [
        (0, 1, "heptahedron"),
        (1, 2, "polyhedron7"),
        (2, 3, "heptahedron"),
    ]
    assert runs[1][2].faces.to_lists()[0][0].tolist() == [7, 8, 12]  # faces kept as given
    assert runs[1][2].cells.tolist() == [list(range(7, 14))]


# -- Mesh -------------------------------------------------------------------------------


def test_cell_volumes():
    m = unit_cells()
    hept = hs.volume(regular_pyramid(6, 1.0, 0.9))
    np.testing.assert_allclose(m.cell_volumes(), [1 / 6, 1 / 3, 1 / 2, 1.0, hept], rtol=1e-13)


def test_cell_volumes_match_hepsmooth_volume_for_warped_elements():
    rng = np.random.default_rng(1)
    X = regular_pyramid(6, 1.0, 0.9) + 0.2 * rng.standard_normal((50, 7, 3))
    np.testing.assert_allclose(Mesh.from_elements(X).cell_volumes(), hs.volume(X), atol=1e-13)


def test_boundary_nodes_and_faces():
    # Two tetrahedra sharing the face (1, 2, 3): every node is on the boundary.
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
    m = Mesh(pts, [CellBlock("tetra", [[0, 1, 2, 3], [1, 2, 3, 4]])])
    assert (m.cell_volumes() > 0).all()
    assert m.boundary_nodes().tolist() == [0, 1, 2, 3, 4]
    assert len(m.boundary_faces()[3]) == 6
    _, counts = m.face_counts()[3]
    assert sorted(counts.tolist()) == [1] * 6 + [2]
    # 2 x 2 x 2 hexahedra: only the centre node is interior.
    g = np.stack(np.meshgrid(*[np.arange(3.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = np.arange(27).reshape(3, 3, 3)
    cells = []
    for i in range(2):
        for j in range(2):
            for k in range(2):
                c = [idx[i, j, k], idx[i + 1, j, k], idx[i + 1, j + 1, k], idx[i, j + 1, k]]
                cells.append(c + [v + 1 for v in c])  # +1 in k: the layer above
    hexes = Mesh(g, [CellBlock("hexahedron", cells)])
    assert (hexes.cell_volumes() > 0).all()
    assert set(range(27)) - set(hexes.boundary_nodes().tolist()) == {idx[1, 1, 1]}


def test_surface_cells_do_not_count_as_boundary_cells():
    m = unit_cells()
    tri = CellBlock("triangle", [[0, 1, 2]])
    with_surface = Mesh(m.points, [*m.blocks, tri])
    assert np.array_equal(with_surface.boundary_nodes(), m.boundary_nodes())
    assert np.isnan(with_surface.cell_volumes()[-1])


def test_elements_cells_and_indices():
    m = unit_cells()
    assert m.num_cells == 5 and m.cell_types[-1] == "heptahedron"
    X = m.elements("heptahedron")
    assert X.shape == (1, 7, 3) and hs.valid(X).all()
    assert m.elements("pyramid").shape == (1, 5, 3)
    assert m.cell_indices("heptahedron").tolist() == [4]
    assert m.cells("tetra").shape == (1, 4)
    with pytest.raises(ValueError, match="no 'quad' cells"):
        m.cells("quad")
    moved = m.with_points(m.points + 1.0)
    assert np.allclose(moved.points - m.points, 1.0) and moved.blocks[0] is m.blocks[0]


def test_from_elements():
    X = np.stack([regular_pyramid(6), regular_pyramid(6) + 2.0])
    m = Mesh.from_elements(X)
    assert m.cell_types == ["heptahedron"] and np.array_equal(m.elements(), X)
    assert Mesh.from_elements(X[:, [0, 1, 2, 6]]).cell_types == ["tetra"]
    with pytest.raises(ValueError, match="shape"):
        Mesh.from_elements(np.zeros((2, 6, 3)))


def test_validation_errors():
    with pytest.raises(ValueError, match=r"shape \(P, 3\)"):
        Mesh(np.zeros((4, 2)), [])
    with pytest.raises(ValueError, match="outside"):
        Mesh(np.zeros((3, 3)), [CellBlock("tetra", [[0, 1, 2, 3]])])
    with pytest.raises(ValueError, match="5 nodes"):
        CellBlock("pyramid", [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="face lists"):
        CellBlock("polyhedron7", [[0, 1, 2, 3, 4, 5, 6]])
    with pytest.raises(ValueError, match="2 blocks"):
        m = unit_cells()
        Mesh(m.points, m.blocks[:2], cell_data={"q": [np.zeros(1)]})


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

    hep = regular_pyramid(6, 1.0, 0.9)
    bip, bip_faces = pentagonal_bipyramid()
    points = np.vstack([hep, bip + 5.0])
    hep_faces = heptahedron_faces(np.arange(7)[None])[0]
    lists = [hep_faces, [np.array(f) + 7 for f in bip_faces], hep_faces]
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


def test_written_layout_fast_path_agrees_with_the_general_search():
    """Cells in the layout hepsmooth writes take a fast path; it must give the same cells."""
    rng = np.random.default_rng(5)
    n = 40
    X = regular_pyramid(6, 1.0, 0.9) + 0.15 * rng.standard_normal((n, 7, 3))
    points = X.reshape(-1, 3)
    nodes = np.arange(7 * n).reshape(n, 7)
    written = PolyFaces.from_lists(heptahedron_faces(nodes))  # hepsmooth's layout
    ok_fast, fast = canonical_heptahedra(points, written)
    # the same cells with the triangles listed in another order go the general way
    lists = [[f[0], *f[:0:-1]] for f in heptahedron_faces(nodes)]
    ok_slow, slow = canonical_heptahedra(points, PolyFaces.from_lists(lists))
    assert ok_fast.all() and ok_slow.all()
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, nodes)  # positive input comes back as it was


@pytest.mark.parametrize("high", [50, 2**40])  # one int64 key per row / lexsort fallback
def test_row_grouping_matches_numpy_unique(high):
    rng = np.random.default_rng(3)
    a = rng.integers(0, high, (4000, 3))
    a = np.concatenate([a, a[:1500]])  # some rows twice
    a = np.concatenate([a, a[:100]])  # some three times
    rows, inverse, counts = unique_rows_count(a)
    ref_rows, ref_inverse, ref_counts = np.unique(
        a, axis=0, return_inverse=True, return_counts=True
    )
    np.testing.assert_array_equal(rows, ref_rows)
    np.testing.assert_array_equal(inverse, ref_inverse.ravel())
    np.testing.assert_array_equal(counts, ref_counts)
    alone = np.sort(singleton_rows(a))
    np.testing.assert_array_equal(alone, np.flatnonzero(ref_counts[ref_inverse.ravel()] == 1))
