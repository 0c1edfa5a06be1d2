"""Benchmarks of the mesh drivers: one ``smooth_mesh`` iteration, VTU ``read``/``write``.

Meshes are distorted honeycombs (``workloads.honeycomb_of``) of about N cells,
the sizes of the element benchmarks (``--bench-sizes``, ``--bench-large``).
Mesh points are always float64 (``hepsmooth.Mesh`` stores them so), so these
run over N and the thread count only. Baselines in the same group: the NumPy
reference of one GETMe iteration (``hepsmooth.testing.reference_mesh``) and VTK's own
XML reader/writer on the same file.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import workloads

import hepsmooth as hs
from hepsmooth.testing import reference_mesh as rm

#: Largest N (cells) for the NumPy reference GETMe iteration (~0.1 ms per cell).
MESH_REFERENCE_MAX = 10**5


@pytest.fixture(scope="session")
def mesh_case(request: pytest.FixtureRequest, tmp_path_factory) -> tuple[hs.Mesh, Path]:
    """A distorted honeycomb of about N cells, and the VTU file hepsmooth wrote of it."""
    mesh = workloads.honeycomb_of(request.param)
    path = tmp_path_factory.mktemp("mesh") / "mesh.vtu"
    hs.write(path, mesh)
    hs.smooth_mesh(mesh, "getme-simultaneous", max_iter=1)  # compile / load the kernels
    return mesh, path


def _tag(benchmark, name: str, mesh: hs.Mesh, threads: int | None = None):
    benchmark.group = f"{name} cells={mesh.num_cells}"
    benchmark.extra_info.update(cells=mesh.num_cells, points=mesh.num_points, threads=threads)


@pytest.mark.parametrize("method", ["getme-simultaneous", "laplace"])
def test_smooth_mesh_iteration(benchmark, mesh_case, threads, method):
    """``smooth_mesh(mesh, method, max_iter=1)``: one iteration, with the driver's set-up."""
    mesh, _ = mesh_case
    _tag(benchmark, f"smooth_mesh[{method}]", mesh, threads)
    benchmark(hs.smooth_mesh, mesh, method, max_iter=1)


def test_getme_iteration_numpy_reference(benchmark, mesh_case):
    """The NumPy reference of one GETMe simultaneous iteration (docs/spec.md §4 steps 1-3)."""
    mesh, _ = mesh_case
    if mesh.num_cells > MESH_REFERENCE_MAX:
        pytest.skip(f"cells > {MESH_REFERENCE_MAX}")
    _tag(benchmark, "smooth_mesh[getme-simultaneous]", mesh)
    cells = rm.mesh_cells(mesh)
    free = workloads.free_nodes(mesh)
    benchmark(rm.getme_iteration, mesh.points, cells, free, 0.5)


def test_read(benchmark, mesh_case, threads):
    """``hs.read`` of a VTU file (VTK's XML reader + hepsmooth's heptahedron recovery)."""
    mesh, path = mesh_case
    _tag(benchmark, "read", mesh, threads)
    benchmark(hs.read, path)


def test_write(benchmark, mesh_case, tmp_path, threads):
    """``hs.write`` of a VTU file (atomic: temporary file, then rename)."""
    mesh, _ = mesh_case
    _tag(benchmark, "write", mesh, threads)
    benchmark(hs.write, tmp_path / "out.vtu", mesh)


def test_vtk_read_baseline(benchmark, mesh_case):
    """VTK's own ``vtkXMLUnstructuredGridReader`` on the same file."""
    mesh, path = mesh_case
    _tag(benchmark, "read", mesh)
    benchmark(workloads.vtk_read, path)


def test_vtk_write_baseline(benchmark, mesh_case, tmp_path):
    """VTK's own ``vtkXMLUnstructuredGridWriter`` (zlib level 1, like hepsmooth)."""
    mesh, path = mesh_case
    _tag(benchmark, "write", mesh)
    grid = workloads.vtk_read(path)
    benchmark(workloads.vtk_write, grid, tmp_path / "vtk.vtu")
