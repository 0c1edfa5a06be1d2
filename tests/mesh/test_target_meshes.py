"""The gmsh meshes of the targets benchmark (issue 25) are what their docstrings say.

Independent checks only: cell volumes by VTK (``vtkMeshQuality``'s ``Volume`` and
pyvista's ``compute_cell_sizes``), layer heights from the node columns themselves (the
cells are walked from the wall across their opposite faces, no hepsmooth layer
detection), sizes from the cells' own centroids.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.testing import gmsh_meshes as gm

pytest.importorskip("gmsh")
pv = pytest.importorskip("pyvista")

#: (builder, parameters, the volume cell types) of every new mesh, small.
MESHES = {
    "graded box": ("graded_cube", {"h_fine": 0.04}),
    "graded distance": ("graded_cube", {"field": "distance", "h_fine": 0.04}),
    "pipe": ("extruded_cylinder_layers", {"h": 0.25}),
    "hex box": ("hex_layer_box", {"h": 0.2}),
    "hybrid": ("layered_hybrid_box", {"h": 0.25}),
}
#: VTK's cell type ids of the fixed-node types.
VTK_IDS = {"tetra": 10, "hexahedron": 12, "wedge": 13, "pyramid": 14}


@pytest.fixture(scope="module", params=sorted(MESHES))
def built(request):
    name, kw = MESHES[request.param]
    return request.param, name, gm.GENERATORS[name](**kw)


def vtk_grid(mesh: hs.Mesh) -> pv.UnstructuredGrid:
    """VTK's grid of the volume cells (the node orders are VTK's, as hepsmooth reads them)."""
    conn, types = [], []
    for t, vid in VTK_IDS.items():
        if t in mesh.cell_types:
            c = mesh.cells(t)
            conn.append(np.hstack([np.full((len(c), 1), c.shape[1]), c]).ravel())
            types.append(np.full(len(c), vid, dtype=np.uint8))
    return pv.UnstructuredGrid(np.concatenate(conn), np.concatenate(types), mesh.points)


def vtk_volumes(mesh: hs.Mesh) -> np.ndarray:
    return np.asarray(vtk_grid(mesh).compute_cell_sizes(length=False, area=False)["Volume"])


def columns(mesh: hs.Mesh, cell_type: str, wall: np.ndarray) -> list[list[tuple[int, bool]]]:
    """The stacks of ``cell_type`` cells (wedges: faces 0-2 / 3-5; hexahedra: 0-3 / 4-7)
    that start on the ``wall`` nodes, each a list of ``(cell, flipped)`` from the wall up:
    the next cell is the one whose bottom (or top, flipped) face is this one's far face."""
    c = mesh.cells(cell_type)
    k = c.shape[1] // 2
    by_face: dict[tuple[int, ...], list[tuple[int, bool]]] = {}
    for i, row in enumerate(c):
        by_face.setdefault(tuple(sorted(row[:k])), []).append((i, False))
        by_face.setdefault(tuple(sorted(row[k:])), []).append((i, True))
    on_wall = np.zeros(mesh.num_points, dtype=bool)
    on_wall[wall] = True
    out = []
    for i, row in enumerate(c):
        for flipped, face in ((False, row[:k]), (True, row[k:])):
            if on_wall[face].all():
                col, seen = [(i, flipped)], {i}
                while True:
                    j, f = col[-1]
                    far = c[j][:k] if f else c[j][k:]
                    nxt = [(a, b) for a, b in by_face[tuple(sorted(far))] if a not in seen]
                    if not nxt:
                        break
                    col.append(nxt[0])
                    seen.add(nxt[0][0])
                out.append(col)
    return out


def heights(mesh: hs.Mesh, cell_type: str, col: list[tuple[int, bool]]) -> np.ndarray:
    """Each cell's height along its column: the mean length of its edges across the
    layer (node ``i`` to node ``i + k``)."""
    c = mesh.cells(cell_type)
    k = c.shape[1] // 2
    P = mesh.points
    rows = c[[i for i, _ in col]]
    return np.linalg.norm(P[rows[:, k:]] - P[rows[:, :k]], axis=2).mean(axis=1)


def test_cell_types_and_vtk_volumes_are_positive(built):
    key, name, mesh = built
    got = {t for t in mesh.cell_types if t in VTK_IDS}
    assert got == set(gm.CELL_TYPES_OF[name])
    used = np.unique(np.concatenate([mesh.cells(t).ravel() for t in got]))
    assert len(used) == mesh.num_points  # no node outside the volume cells
    vol = vtk_volumes(mesh)
    assert (vol > 0).all(), f"{key}: {(vol <= 0).sum()} cells of non-positive VTK volume"
    from hepsmooth.testing.vtk_oracle import vtk_quality

    for t, sj in vtk_quality(mesh, "ScaledJacobian").items():
        assert (sj > 0).all(), f"{key}: {t} with scaled Jacobian <= 0"
    if name == "extruded_cylinder_layers":  # a faceted pipe: a little less than pi r^2
        assert 0.95 * np.pi * 0.25 < vol.sum() < np.pi * 0.25
    else:
        assert vol.sum() == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize(
    "name, kw, cell_types",
    [
        ("hex_layer_box", {"h": 0.2, "layers": 6, "thickness": 0.3, "growth": 1.3},
         ("hexahedron",)),
        ("layered_hybrid_box", {"h": 0.25, "layers": 6, "thickness": 0.3, "growth": 1.3},
         ("hexahedron", "wedge")),
        ("extruded_cylinder_layers",
         {"h": 0.25, "layers": 5, "thickness": 0.1, "growth": 1.3}, ("wedge",)),
    ],
)  # fmt: skip
def test_layer_heights_from_node_columns_are_the_design(name, kw, cell_types):
    mesh = gm.GENERATORS[name](**kw)
    design = gm.layer_heights(kw["layers"], kw["thickness"], kw["growth"])
    P = mesh.points
    if name == "extruded_cylinder_layers":
        wall = np.flatnonzero(np.isclose(np.hypot(P[:, 0], P[:, 1]), 0.5, atol=1e-9))
    else:
        wall = np.flatnonzero(np.abs(P[:, 2]) < 1e-12)
    for t in cell_types:
        cols = columns(mesh, t, wall)
        assert cols, t
        for col in cols:
            h = heights(mesh, t, col)[: kw["layers"]]
            np.testing.assert_allclose(h, design, rtol=0, atol=1e-9)
        if name == "hex_layer_box":  # above the layers: uniform, 3 of (1 - 0.3) / 3
            assert len(cols) == 25  # one a floor quad
            for col in cols:
                np.testing.assert_allclose(heights(mesh, t, col)[6:], 0.7 / 3, atol=1e-9)
        else:
            assert len(cols) * kw["layers"] == len(mesh.cells(t))  # every cell in a column


def test_pipe_layers_grow_inward_along_the_normals():
    """Each column's nodes lie on one straight line (the wall node's normal), moving
    inward; the core's tets lie inside the last layer."""
    mesh = gm.extruded_cylinder_layers(h=0.25)
    P = mesh.points
    r = np.hypot(P[:, 0], P[:, 1])
    w = mesh.cells("wedge")
    assert (r[w[:, 3:]] < r[w[:, :3]]).all()  # nodes 0-2 on the wall side
    start, end = w[:, :3].ravel(), w[:, 3:].ravel()
    u = P[end] - P[start]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    into = dict(zip(end.tolist(), u, strict=True))  # the direction that reached a node
    pairs = [(into[s], v) for s, v in zip(start.tolist(), u, strict=True) if s in into]
    assert len(pairs) == 4 * len(w) // 5 * 3  # every edge above the first layer's
    a, b = np.array(pairs).transpose(1, 0, 2)
    np.testing.assert_allclose(a, b, atol=1e-9)
    # the normals are not quite radial (averaged over the wall's facets)
    assert r[mesh.cells("tetra")].max() <= 0.5 - 0.1 + 1e-3


def test_hybrid_box_has_a_pyramid_on_every_top_quad_of_the_hexahedra():
    mesh = gm.layered_hybrid_box(h=0.25)
    hexes, pyr = mesh.cells("hexahedron"), mesh.cells("pyramid")
    top = {tuple(sorted(f)) for f in hexes[:, 4:] if np.allclose(mesh.points[f, 2], 0.3)}
    assert top == {tuple(sorted(b)) for b in pyr[:, :4]}
    assert len(pyr) == 2 * 4  # 0.5 / 0.25 by 1 / 0.25 quads


def fine_and_coarse(mesh: hs.Mesh, field: str) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the tets deep in the refined region and far from it, by their centroids."""
    X = mesh.points[mesh.cells("tetra")].mean(axis=1)
    if field == "box":
        lo, hi = np.array(gm.GRADED_BOX).T
        inside = ((X > lo + 0.05) & (X < hi - 0.05)).all(axis=1)
        gap = np.maximum(np.maximum(lo - X, X - hi), 0.0)
        far = np.linalg.norm(gap, axis=1) > 0.3
    else:
        d = np.hypot(X[:, 0], X[:, 1])  # from the edge x = y = 0
        inside, far = d < 0.05, d > 0.6
    return inside, far


@pytest.mark.parametrize("field", ["box", "distance"])
def test_graded_cube_has_the_10_to_1_size_ratio(field):
    mesh = gm.graded_cube(h_fine=0.04, field=field)
    vol = vtk_volumes(mesh)
    inside, far = fine_and_coarse(mesh, field)
    assert inside.sum() >= 20 and far.sum() >= 5
    ratio = np.median(vol[far]) / np.median(vol[inside])
    # the field is 10:1; gmsh makes the fine edges ~1.3 h_fine and the coarse ones 0.33
    # (3 per cube edge): edges 6-8:1 and volumes 200-600:1 (box 211, distance 393 here)
    assert 150 < ratio < 4000, ratio
    # and the edges themselves: median edge length of the fine tets against the coarse
    T = mesh.points[mesh.cells("tetra")]
    edges = np.linalg.norm(T[:, [0, 0, 0, 1, 1, 2]] - T[:, [1, 2, 3, 2, 3, 3]], axis=2)
    edge_ratio = np.median(edges[far]) / np.median(edges[inside])
    assert 5 < edge_ratio < 12, edge_ratio


def test_graded_cube_refuses_bad_sizes():
    with pytest.raises(ValueError, match="h_fine"):
        gm.graded_cube(h_fine=0.5, h_coarse=0.1)
    with pytest.raises(ValueError, match="field"):
        gm.graded_cube(field="ball")
