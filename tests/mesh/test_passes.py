"""One mesh-smoothing pass (hepsmooth.mesh.loops, passes) against the NumPy reference."""

from __future__ import annotations

import numpy as np
import pytest

from hepsmooth.mesh import Mesh
from hepsmooth.mesh.arrays import mesh_arrays
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.loops import MeshState
from hepsmooth.testing import reference_mesh as rm
from hepsmooth.testing.samples import layered_block

from ..helpers import interior_free


def thin_layer_block() -> Mesh:
    """A block whose first GETMe iteration inverts cells.

    It exercises the reset of docs/spec.md §4 step 3.
    """
    m = layered_block(3, ("wedge", "tetra", "tetra"))
    P = m.points.copy()
    z = P[:, 2]
    P[:, 2] = np.where(z <= 1, z * 0.01, 0.01 + (z - 1) * 0.3)
    return m.with_points(P)


@pytest.mark.parametrize("case", ["sample", "mixed", "thin"])
@pytest.mark.parametrize(("sigma", "relaxation", "eta"), [(0.5, 1.0, 0.0), (0.78, 0.7, 1.5)])
def test_getme_iteration_matches_reference(case, sigma, relaxation, eta, sample, mixed):
    mesh = {"sample": sample, "mixed": mixed, "thin": thin_layer_block()}[case]
    free = interior_free(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    resets = state.getme_step(sigma, relaxation, eta)
    expected, ref_resets = rm.getme_iteration(
        mesh.points, rm.mesh_cells(mesh), free, sigma, relaxation, eta
    )
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets
    if case == "thin" and eta == 0.0:
        assert resets > 0  # the reset path really ran
    assert state.valid.all()


@pytest.mark.parametrize("case", ["sample", "mixed"])
def test_laplace_pass_matches_reference(case, sample, mixed):
    mesh = {"sample": sample, "mixed": mixed}[case]
    free = interior_free(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    resets = state.laplace_step()
    expected, ref_resets = rm.laplace_iteration(mesh.points, rm.mesh_cells(mesh), free)
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets
    assert (state.P != mesh.points).any()


def test_tet_register_passes_equal_the_general_passes_bit_for_bit():
    from hepsmooth.mesh import passes

    m = distort_interior(layered_block(4, ("tetra", "tetra")), 0.25, seed=3)
    A = mesh_arrays(m)
    (c0, c1), n_slots = A.type_ranges[0], len(A.cnodes)
    fast, general = passes.cell_kernels(0), passes.cell_kernels(0, registers=False)
    assert fast.getme is not general.getme
    results = []
    for k in (fast, general):
        q, ok = np.zeros(c1), np.zeros(c1, dtype=bool)
        Y, w = np.zeros((n_slots, 3)), np.zeros(c1)
        k.evaluate(m.points, c0, c1, A.cptr, A.cnodes, q, ok)
        k.getme(m.points, c0, c1, A.cptr, A.cnodes, q, 0.7, 0.6, 0.5, Y, w)
        results.append((q, ok, Y, w))
    assert results[0][1].all() and c1 > 100
    for a, b in zip(*results, strict=True):
        np.testing.assert_array_equal(a, b)


def test_mixed_passes_are_compiled_for_the_types_present_or_for_all():
    from hepsmooth.elements.cells import TYPE_NAMES
    from hepsmooth.mesh import arrays

    def types(*layers):
        return mesh_arrays(layered_block(2, layers)).kernel_types

    tet, wedge, hexa = (TYPE_NAMES.index(n) for n in ("tetra", "wedge", "hexahedron"))
    assert types("tetra", "tetra") == (tet,)
    assert types("wedge", "tetra") == (tet, wedge)
    assert types("hexahedron", "transition", "tetra", "wedge") == tuple(range(len(TYPE_NAMES)))
    assert hexa in types("hexahedron", "hexahedron") and arrays.EXACT_TYPES == 2


def test_results_do_not_depend_on_which_types_the_passes_are_compiled_for(sample, monkeypatch):
    """The sample's two types against the all-type passes, bit for bit (sequential and reset)."""
    import hepsmooth as hs
    from hepsmooth.mesh import arrays

    exact = hs.smooth_mesh(sample, "getme", max_steps=500)
    monkeypatch.setattr(arrays, "EXACT_TYPES", 0)
    assert len(mesh_arrays(sample).kernel_types) == len(arrays.TYPE_NAMES)
    every = hs.smooth_mesh(sample, "getme", max_steps=500)
    np.testing.assert_array_equal(exact.points, every.points)


def test_kernel_records_are_built_by_name(sample):
    """The cell tables, ``topo`` and the polyhedra's tables reach the kernels as records whose
    fields are what their names say (an added field cannot shift the others)."""
    from hepsmooth.elements.cells import CELL_TYPES, TYPE_NAMES
    from hepsmooth.kernels.mesh import Topology
    from hepsmooth.kernels.mesh.cell import CellTables
    from hepsmooth.kernels.mesh.polyhedra import PolyTables
    from hepsmooth.mesh import passes
    from hepsmooth.mesh.warmup import _every_type

    for name, tab in zip(TYPE_NAMES, passes.all_tables(), strict=True):
        cell = CELL_TYPES[name]
        assert isinstance(tab, CellTables) and tab.num_nodes == cell.num_nodes
        np.testing.assert_array_equal(tab.tets, cell.decomposition.tets)
        np.testing.assert_array_equal(tab.edges, cell.edges)
        assert tab.num_corners == len(cell.jacobian_corners) and tab.q_max == cell.q_max
    A = mesh_arrays(sample)
    assert isinstance(A.topo, Topology) and A.topo.poly is None
    assert A.topo.cptr is A.cptr and A.topo.slot_cell is A.slot_cell
    A = mesh_arrays(_every_type())
    poly = A.topo.poly
    assert isinstance(poly, PolyTables) and poly.first_cell == A.num_cells - 1
    assert poly.max_nodes == 8 and len(poly.cell_faces) == 2
