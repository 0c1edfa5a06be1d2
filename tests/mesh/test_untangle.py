"""Untangling (docs/spec.md §4.8): tangled meshes made by real tools come back valid.

Every result is checked by an independent NumPy corner and decomposition computation
(``testing.reference_mesh.quality``) and by VTK's scaled Jacobian; held nodes must be
bit-identical. The kernels are compared with the plain-NumPy reference of the spec.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli.app import EXIT_STILL_INVALID, EXIT_USER_ERROR, main
from hepsmooth.elements.cells import CELL_TYPES, TYPE_NAMES
from hepsmooth.kernels.mesh.untangle import untangle_terms
from hepsmooth.mesh import passes
from hepsmooth.mesh.arrays import mesh_arrays
from hepsmooth.mesh.constraints import node_roles
from hepsmooth.mesh.smoothing import TangledMeshError, smooth_mesh
from hepsmooth.mesh.untangle import UntangleParameters, nodes_near
from hepsmooth.testing import gmsh_meshes
from hepsmooth.testing import reference_mesh as rm

from ..helpers import DATA, interior_free, vtk_scaled_jacobian

TAU = UntangleParameters().tau


def tangled(mesh: hs.Mesh, count: int, seed: int, push: float = 1.6) -> hs.Mesh:
    """``mesh`` with ``count`` free nodes (of the default smoothing: not on the boundary nor on
    an interface between regions) each pushed ``push`` times the way to one of its edge
    neighbours, through it: the cells around them invert."""
    rng = np.random.default_rng(seed)
    A = mesh_arrays(mesh)
    nn_ptr, nn_idx = A.neighbours
    interior = np.flatnonzero(free_nodes(mesh))
    P = mesh.points.copy()
    for i in rng.choice(interior, count, replace=False):
        j = nn_idx[rng.integers(nn_ptr[i], nn_ptr[i + 1])]
        P[i] += push * (P[j] - P[i])
    return mesh.with_points(P)


def free_nodes(mesh: hs.Mesh) -> np.ndarray:
    """The nodes the default smoothing moves (``node_roles``), a mask."""
    return ~node_roles(mesh, measured=mesh_arrays(mesh).global_ids).fixed


def invalid_by_reference(mesh: hs.Mesh) -> int:
    """Invalid cells by the NumPy corner/decomposition reference (general polyhedra too)."""
    cells = rm.mesh_cells(mesh).items()
    return sum(int((~rm.quality(mesh.points[c], t)[1]).sum()) for t, c in cells)


def assert_untangled(before: hs.Mesh, after: hs.Mesh, held: np.ndarray) -> None:
    assert invalid_by_reference(after) == 0
    for name, sj in vtk_scaled_jacobian(after).items():
        assert (sj > 0).all(), name
    np.testing.assert_array_equal(after.points[held], before.points[held])


# --- the kernels against the NumPy reference ---------------------------------------------------


@pytest.mark.parametrize("name", TYPE_NAMES)
def test_cell_terms_match_the_reference(name):
    rng = np.random.default_rng(3)
    t = CELL_TYPES[name]
    noise = np.repeat([0.02, 0.4], 20)[:, None, None]  # comfortable cells, then tangled ones
    X = t.ideal(1.0)[None] + noise * rng.normal(size=(40, t.num_nodes, 3))
    theta_t, theta_c = rng.uniform(0.001, 0.01, 40), rng.uniform(0.001, 0.01, 40)
    f, st, sc = rm.untangle_terms(X, name, theta_t, theta_c)
    assert (f > 0).any() and (f == 0).any()  # inverted and comfortable cells both
    TAB = passes.all_tables()[TYPE_NAMES.index(name)]
    ext = np.zeros((1, 64, 3))
    for e in range(len(X)):
        ext[0, : t.num_nodes] = X[e]
        got = untangle_terms(ext, theta_t[e], theta_c[e], TAB)
        np.testing.assert_allclose(got, (f[e], st[e], sc[e]), rtol=1e-11, atol=1e-13)


def test_cell_energies_of_polyhedra_match_the_reference():
    mesh = tangled(hs.read(DATA / "dual_sphere.vtu"), 4, seed=5, push=0.8)
    A = mesh_arrays(mesh)
    out = np.empty(A.num_cells)
    passes.untangle_passes(A).cell_energy(mesh.points, A.topo, TAU, out)
    want = []
    for t, cells in rm.polyhedron_cells(mesh).items():
        _, st, sc = rm.untangle_terms(mesh.points[cells], t)
        want.append(rm.untangle_terms(mesh.points[cells], t, TAU * st, TAU * sc)[0][0])
    assert np.count_nonzero(want) > 0
    np.testing.assert_allclose(np.sort(out), np.sort(want), rtol=1e-10, atol=1e-12)


def test_sweeps_match_the_reference():
    mesh = tangled(gmsh_meshes.hybrid_box(h=0.34), 3, seed=2)
    A = mesh_arrays(mesh)
    assert len(A.type_ranges) == 3  # hexahedra, pyramids and tets
    free = free_nodes(mesh)

    state_valid = np.empty(A.num_cells, dtype=bool)
    q = np.empty(A.num_cells)
    for t, (c0, c1) in A.type_ranges.items():
        passes.range_kernels(A, t).evaluate(mesh.points, c0, c1, A.cptr, A.cnodes, q, state_valid)
    nodes = nodes_near(A, ~state_valid, free, 1)
    P = mesh.points.copy()
    got = passes.untangle_passes(A).sweeps(P, free, nodes, A.topo, A.neighbours, TAU, 2)
    want_P, want = rm.untangle_sweeps(mesh, mesh.points, free, nodes, TAU, 2)
    np.testing.assert_allclose(P, want_P, rtol=0, atol=1e-10)
    np.testing.assert_allclose(got, want, rtol=1e-8)
    assert not np.array_equal(P, mesh.points)


def test_basic_getme_step_matches_the_reference():
    """The untangling kick's GETMe step without the invalid-cell reset, on a tangled mesh."""
    from hepsmooth.mesh.loops import MeshState

    mesh = tangled(gmsh_meshes.hybrid_box(h=0.34), 3, seed=2)
    A = mesh_arrays(mesh)
    free = free_nodes(mesh)
    state = MeshState(A, mesh.points, free)
    assert not state.valid.all()
    assert state.getme_step(0.5, 1.0, 0.0, reset=False) == 0
    want, _ = rm.getme_iteration(mesh.points, rm.mesh_cells(mesh), free, 0.5, reset=False)
    np.testing.assert_allclose(state.P, want, rtol=0, atol=1e-12)


def test_a_cluster_of_tangled_nodes_needs_the_getme_kick():
    """Twenty nodes pushed through their neighbours in a gmsh tet sphere: node-by-node
    descent stalls with cells left inverted; the basic-GETMe kick unfolds them."""
    mesh = tangled(gmsh_meshes.tet_sphere(h=0.15), 20, seed=1)
    out, info = smooth_mesh(mesh, "laplace", max_iter=1, return_info=True)
    assert info.untangle.invalid_before > 100 and info.untangle.kicks >= 1
    assert_untangled(mesh, out, ~free_nodes(mesh))


# --- tangled meshes made by gmsh ------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "count"),
    [
        (lambda: gmsh_meshes.hex_sphere(h=0.7), 6),
        (lambda: gmsh_meshes.tet_sphere(h=0.3), 8),
        (lambda: gmsh_meshes.hybrid_box(h=0.25), 8),
        (lambda: gmsh_meshes.extruded_tet_wedge(h=0.25), 8),
    ],
    ids=["hexahedra", "tets", "hex-pyramid-tet", "wedge-tet"],
)
def test_tangled_gmsh_meshes_come_back_valid(build, count):
    mesh = tangled(build(), count, seed=1)
    start = invalid_by_reference(mesh)
    assert start > 0
    out, info = smooth_mesh(mesh, return_info=True)
    assert info.untangle.invalid_before == info.before["all"].invalid == start
    assert info.untangle.invalid_after == 0 == info.after["all"].invalid
    assert "untangled:" in info.table()
    assert info.history.phase[1] == "untangle"
    assert_untangled(mesh, out, ~free_nodes(mesh))


def test_tangled_polyhedra_come_back_valid():
    mesh = tangled(hs.read(DATA / "dual_sphere.vtu"), 6, seed=4, push=0.8)
    out, info = smooth_mesh(mesh, "getme-simultaneous", return_info=True)
    assert info.untangle.invalid_before > 0 and info.after["all"].invalid == 0
    assert invalid_by_reference(out) == 0
    np.testing.assert_array_equal(out.points[mesh.boundary_nodes()],
                                  mesh.points[mesh.boundary_nodes()])  # fmt: skip


def test_float32_and_fixed_nodes_and_sliding_boundaries():
    mesh = tangled(gmsh_meshes.hex_sphere(h=0.7), 5, seed=3)
    m32 = mesh.with_points(mesh.points.astype(np.float32))
    out = smooth_mesh(m32, "getme-simultaneous")
    assert out.points.dtype == np.float32 and invalid_by_reference(out) == 0
    fixed = np.flatnonzero(interior_free(mesh))[:5]
    out = smooth_mesh(mesh, "laplace", hold=fixed)
    assert_untangled(mesh, out, np.union1d(fixed, mesh.boundary_nodes()))
    out, info = smooth_mesh(mesh, "getme-simultaneous", boundary="slide", return_info=True)
    assert info.untangle.invalid_after == 0 and invalid_by_reference(out) == 0


# --- what cannot be untangled ----------------------------------------------------------------


@pytest.fixture(scope="module")
def stuck() -> hs.Mesh:
    """A hex/pyramid/tet box with one hexahedron inverted (a node pushed through the cell)
    whose 8 nodes the point-data mask ``held`` holds, and a tangle elsewhere that can be
    undone."""
    mesh = tangled(gmsh_meshes.hybrid_box(h=0.34), 2, seed=7)
    hexes = mesh.cells("hexahedron")
    free = free_nodes(mesh)
    c = next(c for c in range(len(hexes)) if free[hexes[c]].any())
    P = mesh.points.copy()
    i, j = hexes[c][0], hexes[c][6]
    P[i] = P[j] + 0.3 * (P[j] - P[i])
    held = np.zeros(mesh.num_points, dtype=np.int8)
    held[hexes[c]] = 1
    return hs.Mesh(P, mesh.blocks, point_data={"held": held}, cell_data=mesh.cell_data)


def test_a_cell_with_every_node_held_is_one_line_naming_it(stuck):
    held = stuck.point_data["held"] > 0
    with pytest.raises(TangledMeshError, match=r"cannot be untangled.*all 8 nodes held") as e:
        smooth_mesh(stuck, hold=held)
    assert "\n" not in str(e.value) and "allow_invalid" in str(e.value)
    out, info = smooth_mesh(stuck, hold=held, allow_invalid=True, return_info=True)
    assert info.untangle.invalid_after >= 1 and info.iterations == 0
    assert info.after["all"].invalid < info.before["all"].invalid
    assert invalid_by_reference(out) == info.untangle.invalid_after
    np.testing.assert_array_equal(out.points[held], stuck.points[held])


def test_cli_untangles_refuses_and_allows(stuck, tmp_path, capsys):
    src = tmp_path / "tangled.vtu"
    hs.write(src, tangled(gmsh_meshes.hex_sphere(h=0.7), 4, seed=9))
    out = tmp_path / "out.vtu"
    assert main(["smooth", str(src), str(out), "--quiet"]) == 0
    assert "untangled:" in capsys.readouterr().out
    assert invalid_by_reference(hs.read(out)) == 0
    out.unlink()
    assert main(["smooth", str(src), str(out), "--untangle", "off"]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "invalid cells" in err and "--untangle off" in err and not out.exists()
    bad = tmp_path / "stuck.vtu"
    hs.write(bad, stuck)
    args = ["smooth", str(bad), str(out), "--quiet", "--fixed-mask", "held"]
    assert main(args) == EXIT_USER_ERROR
    assert "all 8 nodes held" in capsys.readouterr().err and not out.exists()
    assert main([*args, "--allow-invalid"]) == EXIT_STILL_INVALID and out.exists()
    assert "still invalid" in capsys.readouterr().err


def test_a_partitioned_run_untangles_in_the_client():
    import hepsmooth.dask as hd

    mesh = tangled(gmsh_meshes.hex_sphere(h=0.7), 4, seed=11)
    out, info = hd.smooth_mesh(mesh, 2, method="getme-simultaneous", return_info=True)
    assert info.untangle.invalid_before > 0 and info.after["all"].invalid == 0
    assert_untangled(mesh, out, ~free_nodes(mesh))


# --- folds: cells that overlap by their topology ---------------------------------------------


def folded_tet_mesh() -> tuple[hs.Mesh, tuple[int, int]]:
    """A gmsh tet sphere in which tet B, a neighbour of tet A across face (a, b, c), is
    replaced by ``(a, b, c, d)``: A's own orientation of the face and B's apex ``d`` mirrored
    to A's side, so both tets are positive and overlap."""
    mesh = gmsh_meshes.tet_sphere(h=0.3)
    tets, P = mesh.cells("tetra").copy(), mesh.points.copy()
    free = free_nodes(mesh)
    faces = {}
    for t, row in enumerate(tets):
        for f in ((0, 2, 1), (1, 2, 3), (2, 0, 3), (0, 1, 3)):
            faces.setdefault(frozenset(row[list(f)]), []).append((t, [row[i] for i in f]))
    for holders in faces.values():
        (a_cell, cycle), (b_cell, _) = holders if len(holders) == 2 else (holders[0], (None, 0))
        d = next((n for n in tets[b_cell] if n not in cycle), None) if b_cell is not None else None
        if d is not None and free[d]:
            break
    x0, x1, x2 = P[cycle]
    n = np.cross(x1 - x0, x2 - x0)
    n /= np.linalg.norm(n)
    P[d] -= 2 * np.dot(P[d] - x0, n) * n  # mirrored through the face's plane
    tets[b_cell] = [cycle[0], cycle[2], cycle[1], d]  # (a, c, b) outward for A: A's side
    k = next(i for i, blk in enumerate(mesh.blocks) if blk.type == "tetra")
    blocks = [hs.CellBlock("tetra", tets) if i == k else blk for i, blk in enumerate(mesh.blocks)]
    offset = int(mesh.block_offsets()[k])
    return hs.Mesh(P, blocks), (a_cell + offset, b_cell + offset)


def test_overlapping_cells_are_named_and_refused():
    from hepsmooth.mesh.topology import folded_faces

    mesh, (a, b) = folded_tet_mesh()
    pairs = folded_faces(mesh.faces())
    assert sorted((a, b)) in pairs.tolist() and (pairs == b).any(axis=1).all()  # B's 4 faces
    assert folded_faces(gmsh_meshes.tet_sphere(h=0.3).faces()).shape == (0, 2)
    with pytest.raises(TangledMeshError, match=rf"1 cell has a mirrored node order \(cells {b}\)"):
        smooth_mesh(mesh)  # B's four faces all disagree with its neighbours
    extra = hs.Mesh(mesh.points, [*mesh.blocks, hs.CellBlock("tetra", mesh.cells("tetra")[:1])])
    with pytest.raises(TangledMeshError, match=r"pairs of cells overlap.*a third cell"):
        smooth_mesh(extra, untangle="off")  # a copy of a tet: its faces held three times
    with pytest.warns(RuntimeWarning, match="mirrored"):
        smooth_mesh(mesh, "laplace", allow_invalid=True)


# --- morphing (docs/spec.md §4.9) -------------------------------------------------------------


@pytest.fixture(scope="module")
def body_in_box() -> tuple[hs.Mesh, np.ndarray]:
    """A gmsh box with a ball cut out, and the mask of the ball's surface nodes."""
    mesh = gmsh_meshes.sphere_in_box(h=0.5)
    body = np.zeros(mesh.num_points, dtype=bool)
    b = mesh.boundary_nodes()
    body[b[np.linalg.norm(mesh.points[b], axis=1) < 0.5]] = True
    return mesh, body


def moved_body(mesh: hs.Mesh, body: np.ndarray, shift: float, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    d = np.zeros_like(mesh.points)
    d[body] = mesh.points[body] @ R.T - mesh.points[body] + [shift, 0.0, 0.0]
    return d


def test_harmonic_extension_matches_a_dense_solve(body_in_box):
    from hepsmooth.mesh.morph import harmonic_extension

    mesh, body = body_in_box
    A = mesh_arrays(mesh)
    prescribed = ~free_nodes(mesh)
    d = moved_body(mesh, body, 0.1, 15.0)
    u = harmonic_extension(A.neighbours, prescribed, d)
    # the graph Laplace equation, dense: sum over neighbours of (u_j - u_i) = 0 at free nodes
    n = mesh.num_points
    L = np.zeros((n, n))
    for i, j in A.edge_pairs:
        L[i, j] = L[j, i] = -1.0
    L[np.arange(n), np.arange(n)] = -L.sum(axis=1)
    f = np.flatnonzero(~prescribed)
    want = d.copy()
    want[f] = np.linalg.solve(
        L[np.ix_(f, f)], -L[np.ix_(f, np.flatnonzero(prescribed))] @ d[prescribed]
    )
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-8)


def test_a_moved_and_turned_body_morphs_to_a_valid_mesh(body_in_box):
    mesh, body = body_in_box
    d = moved_body(mesh, body, 0.6, 15.0)  # more than the body's cell size: tangles
    plain = mesh.with_points(mesh.points + d)
    assert invalid_by_reference(plain) > 0
    for steps in (1, 4):
        out, info = smooth_mesh(mesh, "getme-simultaneous", displace=d, steps=steps,
                                return_info=True)  # fmt: skip
        assert info.morph["steps_done"] == steps and info.after["all"].invalid == 0
        assert invalid_by_reference(out) == 0
        held = ~free_nodes(mesh) | body
        np.testing.assert_array_equal(out.points[held], (mesh.points + d)[held])
    assert "morphed in 4 of 4 steps" in info.table()


def test_morphing_from_the_cli_and_its_errors(body_in_box, tmp_path, capsys):
    mesh, body = body_in_box
    src, out = tmp_path / "body.vtu", tmp_path / "out.vtu"
    moved = hs.Mesh(mesh.points, mesh.blocks, point_data={"d": moved_body(mesh, body, 0.3, 0)})
    hs.write(src, moved)
    assert main(["smooth", str(src), str(out), "--displace", "d", "--steps", "2", "--quiet"]) == 0
    assert "morphed in 2 of 2 steps" in capsys.readouterr().out
    assert invalid_by_reference(hs.read(out)) == 0
    assert main(["smooth", str(src), str(out), "--displace", "e"]) == EXIT_USER_ERROR
    assert "--displace e: no such point-data array (the mesh has d)" in capsys.readouterr().err
    assert main(["smooth", str(src), str(out), "--steps", "3"]) == EXIT_USER_ERROR
    assert "--steps goes with --displace" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"shape \(\d+, 3\)"):
        smooth_mesh(mesh, displace=np.zeros(3))
    with pytest.raises(ValueError, match="sliding"):
        smooth_mesh(mesh, displace=np.zeros_like(mesh.points), boundary="slide")
