"""Left-handed blocks (every cell inverted, as some writers produce): refused, or flipped."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from tests.helpers import assert_user_error, run, vtk_scaled_jacobian


@pytest.fixture(scope="module")
def left_handed(tmp_path_factory):
    """A structured grid whose x axis runs backwards, cast to hexahedra by VTK itself, as a
    file: every hexahedron is inverted for VTK."""
    import pyvista as pv

    rng = np.random.default_rng(0)
    x, y, z = np.linspace(1, 0, 6), np.linspace(0, 1, 6), np.linspace(0, 1, 5)
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    interior = (slice(1, -1),) * 3
    for A in (X, Y, Z):
        A[interior] += rng.uniform(-0.04, 0.04, A[interior].shape)
    path = tmp_path_factory.mktemp("left") / "left.vtu"
    pv.StructuredGrid(X, Y, Z).cast_to_unstructured_grid().save(path)
    return path


def test_vtk_finds_every_cell_inverted(left_handed):
    sj = vtk_scaled_jacobian(hs.read(left_handed))["hexahedron"]
    assert len(sj) == 100 and (sj < 0).all()


def test_refused_with_the_option_named(left_handed):
    with pytest.raises(ValueError, match=r"left-handed.*reorient=True.*--reorient"):
        hs.smooth_mesh(hs.read(left_handed))


def test_reorient_flips_and_smooths(left_handed):
    mesh = hs.read(left_handed)
    out, info = hs.smooth_mesh(mesh, reorient=True, return_info=True)
    assert info.reoriented_cells == 100 and "reoriented 100 cells" in info.table()
    assert info.before["all"].invalid == 0 == info.after["all"].invalid
    assert (vtk_scaled_jacobian(out)["hexahedron"] > 0).all()
    mirror = hs.elements.cells.CELL_TYPES["hexahedron"].mirror
    np.testing.assert_array_equal(out.cells("hexahedron"), mesh.cells("hexahedron")[:, mirror])
    assert (mesh.cells("hexahedron") == hs.read(left_handed).cells("hexahedron")).all()


def test_a_few_inverted_cells_stay_an_error_naming_them(left_handed):
    mesh = hs.smooth_mesh(hs.read(left_handed), reorient=True, max_steps=0)
    cells = mesh.cells("hexahedron").copy()
    cells[[3, 7]] = cells[[3, 7]][:, hs.elements.cells.CELL_TYPES["hexahedron"].mirror]
    bad = mesh.with_blocks([hs.CellBlock("hexahedron", cells)])
    with pytest.raises(ValueError, match=r"2 cells have a mirrored node order \(cells 3, 7\)"):
        hs.smooth_mesh(bad, reorient=True)


def test_cli_names_the_flag_and_writes_the_corrected_order(left_handed, tmp_path):
    out = tmp_path / "out.vtu"
    assert_user_error(run("smooth", str(left_handed), str(out)), "--reorient")
    assert not out.exists()
    proc = run("smooth", str(left_handed), str(out), "--reorient", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "reoriented 100 cells" in proc.stdout
    assert (vtk_scaled_jacobian(hs.read(out))["hexahedron"] > 0).all()


def test_quality_report_says_so(left_handed):
    proc = run("quality", str(left_handed))
    assert proc.returncode == 0, proc.stderr
    assert "left-handed" in proc.stdout and "--reorient" in proc.stdout
