"""float32 meshes: points kept float32, the mesh passes computing in float32.

The float64 NumPy reference (``hepsmooth.testing.reference_mesh``) run on the same
float32 coordinates is the oracle; float32 arithmetic agrees with it to a few float32
ulps of the unit edge lengths used here.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh import Mesh
from hepsmooth.mesh.arrays import mesh_arrays
from hepsmooth.mesh.loops import MeshState
from hepsmooth.testing import reference_mesh as rm

from ..helpers import SAMPLE, interior_free

#: float32 against float64 on unit-sized cells: a few float32 ulps of the coordinates.
ATOL = 2e-5


def as_float32(mesh: Mesh) -> Mesh:
    return mesh.with_points(mesh.points.astype(np.float32))


def test_mesh_keeps_float32_points_and_makes_others_float64(sample):
    m32 = as_float32(sample)
    assert m32.points.dtype == np.float32
    assert Mesh(m32.points.astype(np.float16), m32.blocks).points.dtype == np.float64
    assert Mesh(np.rint(sample.points).astype(np.int32), sample.blocks).points.dtype == np.float64
    assert m32.with_points(sample.points).points.dtype == np.float64


@pytest.mark.parametrize("case", ["sample", "mixed"])
def test_getme_iteration_in_float32_matches_the_float64_reference(case, sample, mixed):
    from hepsmooth.kernels.mesh.cell import getme_blocks

    mesh = as_float32({"sample": sample, "mixed": mixed}[case])
    free = interior_free(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    assert state.P.dtype == np.float32
    state.getme_step(0.5, 1.0, 0.0)
    assert state.P.dtype == np.float32
    assert any(str(sig[0].dtype) == "float32" for sig in getme_blocks.signatures)
    P64 = mesh.points.astype(np.float64)
    expected, _ = rm.getme_iteration(P64, rm.mesh_cells(mesh), free, 0.5, 1.0, 0.0)
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=ATOL)
    q64 = MeshState(state.A, state.P.astype(np.float64), free).q  # float64 kernels: tested
    np.testing.assert_allclose(state.q, q64, rtol=0, atol=1e-5)  # against the reference
    assert state.valid.all()
    assert (state.P != mesh.points).any()


def test_laplace_pass_in_float32_matches_the_float64_reference(mixed):
    mesh = as_float32(mixed)
    free = interior_free(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    state.laplace_step()
    expected, _ = rm.laplace_iteration(mesh.points.astype(np.float64), rm.mesh_cells(mesh), free)
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=ATOL)


@pytest.mark.parametrize("method", ["getme", "getme-simultaneous", "laplace"])
def test_smoothing_a_float32_file_stays_float32_and_matches_float64(tmp_path, method):
    import pyvista as pv

    grid = pv.read(SAMPLE)
    grid.points = np.asarray(grid.points, dtype=np.float32)
    src = tmp_path / "in32.vtu"
    grid.save(src)
    m32 = hs.read(src)
    assert m32.points.dtype == np.float32
    out32, info32 = hs.smooth_mesh(m32, method, return_info=True)
    out64, info64 = hs.smooth_mesh(m32.with_points(m32.points.astype(np.float64)), method,
                                   return_info=True)  # fmt: skip
    assert out32.points.dtype == np.float32 and out64.points.dtype == np.float64
    np.testing.assert_array_equal(m32.points, grid.points)  # the input is not touched
    a32, a64 = info32.after["all"], info64.after["all"]
    assert a32.invalid == a64.invalid == 0
    assert abs(a32.mean - a64.mean) < 1e-4 and abs(a32.min - a64.min) < 1e-3
    assert a32.mean > info32.before["all"].mean + 0.01
    hs.write(tmp_path / "out.vtu", out32)
    assert pv.read(tmp_path / "out.vtu").points.dtype == np.float32


def test_the_command_line_computes_in_the_precision_it_writes(tmp_path):
    import pyvista as pv

    from ..helpers import run

    grid = pv.read(SAMPLE)
    grid.points = np.asarray(grid.points, dtype=np.float32)
    src = tmp_path / "in32.vtu"
    grid.save(src)
    m32 = hs.read(src)
    for flag, dtype in ((None, np.float32), ("--float64", np.float64)):
        out = tmp_path / f"out_{np.dtype(dtype).name}.vtu"
        proc = run("smooth", src, out, "--method", "getme-simultaneous", "--quiet",
                   *([flag] if flag else []))  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        got = hs.read(out).points
        want = hs.smooth_mesh(m32.with_points(m32.points.astype(dtype)), "getme-simultaneous")
        assert got.dtype == dtype
        np.testing.assert_array_equal(got, want.points)


@pytest.mark.filterwarnings("ignore:smooth_mesh.*not star-shaped")  # one cell of the dual
@pytest.mark.parametrize("case", ["mixed", "dual"])
def test_mixed_types_and_general_polyhedra_in_float32(case, mixed):
    """GETMe (simultaneous, then sequential) on hexahedra, pyramids, tets and wedges, and on
    the shipped median dual (general polyhedra), in float32 against float64."""
    from ..helpers import DATA

    mesh = mixed if case == "mixed" else hs.read(DATA / "dual_sphere.vtu")
    m32 = as_float32(mesh)
    kw = {"max_steps": 300}
    out32, info32 = hs.smooth_mesh(m32, "getme", return_info=True, **kw)
    _, info64 = hs.smooth_mesh(m32.with_points(m32.points.astype(np.float64)), "getme",
                                   return_info=True, **kw)  # fmt: skip
    assert out32.points.dtype == np.float32
    a32, a64 = info32.after["all"], info64.after["all"]
    assert a32.invalid == a64.invalid == 0
    assert a32.mean > info32.before["all"].mean + 0.005
    assert abs(a32.mean - a64.mean) < 1e-4
