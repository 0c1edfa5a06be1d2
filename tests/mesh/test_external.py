"""Every mesh method on meshes gmsh made and wrote (hepsmooth.testing.gmsh_meshes).

Three external meshes, each written by gmsh as ``.msh`` 4.1 and read back with
``hepsmooth.read``: hexahedra only (a sphere), hexahedra + pyramids + tets (a hybrid
box), wedges + tets (prism layers under tets). Their interiors are distorted (valid);
every method of ``MESH_METHODS`` smooths them, and the output is checked
independently of the kernels: the NumPy reference's corner Jacobians and validity,
VTK's scaled Jacobian, and the smoother's own count of invalid cells against both.
"""

from __future__ import annotations

import numpy as np
import pytest

from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh import smooth_mesh
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.smoothing import PHASE_PARAMETERS
from hepsmooth.methods import MESH_METHODS, METHODS
from hepsmooth.testing import gmsh_meshes, reference_mesh

from ..helpers import vtk_scaled_jacobian

pytest.importorskip("gmsh")

#: Mesh sizes: 1 332 hexahedra; 343 + 49 + ~1 700 hex/pyramid/tet; 726 + ~3 500 wedge/tet.
SIZES = {"hex_sphere": 0.4, "hybrid_box": 0.15, "extruded_tet_wedge": 0.1}
#: Interior nodes move by up to this × their shortest edge (``distort_interior``).
DISTORT = 0.45
SEED = 3
#: Short runs: the checks are about validity, not convergence.
LIMITS = {"max_iter": 30, "max_steps": 3000}


def volume_types(mesh) -> list[str]:
    return [t for t in mesh.cell_types if t in CELL_TYPES]


def invalid_by_reference(mesh) -> dict[str, int]:
    """Invalid cells per type by NumPy: a corner Jacobian <= 0 or the reference's verdict."""
    out = {}
    for t in volume_types(mesh):
        X = mesh.points[mesh.cells(t)]
        corners_ok = (reference_mesh.corner_determinants(X, t) > 0.0).all(axis=1)
        _, valid = reference_mesh.quality(X, t)
        out[t] = int((~(corners_ok & valid)).sum())
    return out


def reference_quality(mesh) -> np.ndarray:
    """The NumPy reference's quality of every volume cell, all types together."""
    return np.concatenate(
        [reference_mesh.quality(mesh.points[mesh.cells(t)], t)[0] for t in volume_types(mesh)]
    )


@pytest.fixture(scope="module", params=list(SIZES))
def external(request, tmp_path_factory):
    """``(name, folder, gmsh's mesh as read, its distorted copy)``."""
    name = request.param
    folder = tmp_path_factory.mktemp(name)
    mesh = gmsh_meshes.GENERATORS[name](SIZES[name], folder=folder)
    edge = gmsh_meshes.shortest_edges(mesh)
    return name, folder, mesh, distort_interior(mesh, DISTORT, seed=SEED, edge=edge)


@pytest.fixture(scope="module", params=MESH_METHODS)
def smoothed(request, external):
    """``(method, input, output, info)`` for every mesh and method."""
    method = request.param
    _, _, _, distorted = external
    used = {p for phase in METHODS[method].phases for p in PHASE_PARAMETERS[phase]}
    kwargs = {k: v for k, v in LIMITS.items() if k in used}
    out, info = smooth_mesh(distorted, method, return_info=True, **kwargs)
    return method, distorted, out, info


def test_gmsh_wrote_the_expected_cell_types(external):
    import meshio

    name, folder, mesh, _ = external
    expected = gmsh_meshes.CELL_TYPES_OF[name]
    assert sorted(volume_types(mesh)) == sorted(expected)
    assert all(len(mesh.cells(t)) > 0 for t in expected)
    # the mesh is the file gmsh wrote, as meshio reads it
    path = folder / f"{name}.msh"
    raw = meshio.read(path)
    assert raw.points.shape == mesh.points.shape
    for t in expected:
        assert sum(len(b.data) for b in raw.cells if b.type == t) == len(mesh.cells(t))
    assert "$MeshFormat\n4.1" in path.read_text()[:40]


def test_gmsh_mesh_and_its_distortion_are_valid(external):
    _, _, mesh, distorted = external
    assert set(invalid_by_reference(mesh).values()) == {0}
    assert set(invalid_by_reference(distorted).values()) == {0}
    boundary = mesh.boundary_nodes()
    assert np.array_equal(distorted.points[boundary], mesh.points[boundary])
    moved = np.any(distorted.points != mesh.points, axis=1)
    interior = np.setdiff1d(np.arange(mesh.num_points), boundary)
    assert moved[interior].mean() > 0.9  # nearly every interior node moved
    assert reference_quality(distorted).min() < reference_quality(mesh).min()


def test_output_is_valid_by_numpy(smoothed):
    method, _, out, _ = smoothed
    assert set(invalid_by_reference(out).values()) == {0}, (method, invalid_by_reference(out))


def test_output_is_valid_by_vtk_scaled_jacobian(smoothed):
    method, _, out, _ = smoothed
    sj = vtk_scaled_jacobian(out)
    assert sorted(sj) == sorted(volume_types(out))
    for t, values in sj.items():
        assert len(values) == len(out.cells(t))
        assert (values > 0).all(), (method, t, int((values <= 0).sum()), float(values.min()))


def test_reported_invalid_cells_match_the_independent_count(smoothed):
    method, _, out, info = smoothed
    independent = invalid_by_reference(out)
    reported = {t: info.after[t].invalid for t in independent}
    assert reported == independent == dict.fromkeys(independent, 0), method
    assert info.after["all"].invalid == sum(independent.values()) == 0
    assert all(info.before[t].invalid == 0 for t in independent)
    assert {t: info.after[t].count for t in independent} == {
        t: len(out.cells(t)) for t in independent
    }


def test_smoothing_moves_only_interior_nodes_and_improves(smoothed):
    method, distorted, out, _ = smoothed
    boundary = distorted.boundary_nodes()
    assert np.array_equal(out.points[boundary], distorted.points[boundary])
    assert not np.array_equal(out.points, distorted.points)
    before, after = reference_quality(distorted), reference_quality(out)
    if method != "getme-sequential":  # raises the mean
        assert after.mean() > before.mean(), method
    if "sequential" in METHODS[method].phases:  # raises the minimum
        assert after.min() > before.min(), method


def test_the_checks_see_an_inverted_cell(external):
    """The oracles can fail: one interior node pushed out of its cells inverts some of them."""
    _, _, _, distorted = external
    interior = np.setdiff1d(np.arange(distorted.num_points), distorted.boundary_nodes())
    points = distorted.points.copy()
    points[interior[0]] += 10.0 * np.ptp(points, axis=0)
    broken = distorted.with_points(points)
    assert sum(invalid_by_reference(broken).values()) > 0
    assert any((v <= 0).any() for v in vtk_scaled_jacobian(broken).values())


def test_meshed_keeps_the_written_mesh_open_in_gmsh():
    """``meshed`` is the generator's model, nodes in the file's order (what the benchmark's
    gmsh rows rely on); the tet-only sphere has only tets; unknown names are refused."""
    mesh = gmsh_meshes.hybrid_box(0.25)
    with gmsh_meshes.meshed("hybrid_box", h=0.25) as gmsh:
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        again = gmsh_meshes.write_and_read(gmsh, "hybrid_box")
    np.testing.assert_array_equal(tags, np.arange(1, mesh.num_points + 1))
    np.testing.assert_allclose(np.reshape(xyz, (-1, 3)), mesh.points, rtol=0, atol=1e-15)
    for t in gmsh_meshes.CELL_TYPES_OF["hybrid_box"]:
        np.testing.assert_array_equal(again.cells(t), mesh.cells(t))
    assert volume_types(gmsh_meshes.tet_sphere(0.5)) == ["tetra"]
    with pytest.raises(ValueError, match="unknown gmsh mesh"):
        with gmsh_meshes.meshed("cube"):
            pass
