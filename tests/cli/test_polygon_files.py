"""``hepsmooth smooth`` and ``quality`` on surface and planar files (issue 28): the files come
from trimesh, VTK (pyvista) and gmsh, and the outputs are read back by their own readers."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli import EXIT_USER_ERROR, main

from ..helpers import vtk_polygon_quality


def _jittered_sphere_file(path, jitter: float = 0.15):
    trimesh = pytest.importorskip("trimesh")
    s = trimesh.creation.icosphere(3)
    rng = np.random.default_rng(0)
    V = s.vertices + rng.normal(0, jitter, s.vertices.shape) * s.edges_unique_length.mean()
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    trimesh.Trimesh(V, s.faces).export(str(path))
    return V, s.faces


def test_smooth_an_stl_writes_an_stl_trimesh_reads(tmp_path, capsys):
    trimesh = pytest.importorskip("trimesh")
    src, dst = tmp_path / "sphere.stl", tmp_path / "out.stl"
    _, F = _jittered_sphere_file(src)
    assert main(["smooth", str(src), str(dst), "--quiet"]) == 0
    out = trimesh.load(str(dst))
    assert len(out.faces) == len(F) and out.is_watertight
    facets = trimesh.load(str(src))
    # slide_surface auto: a surface mesh's nodes stay on the input's facets (to the STL's
    # float32), whose chords cut this coarse sphere (642 nodes) by a few tenths of a
    # percent of its volume
    assert np.abs(trimesh.proximity.closest_point(facets, out.vertices)[1]).max() < 1e-6
    assert abs(out.volume / facets.volume - 1) < 1e-2
    assert main(["quality", str(dst)]) == 0
    text = capsys.readouterr().out
    assert "triangle" in text and "closed surface" in text and "e min" not in text


def test_smooth_a_quad_plate_vtu_keeps_it_planar_with_quads(tmp_path):
    pv = pytest.importorskip("pyvista")
    plate = pv.Plane(i_resolution=12, j_resolution=9).cast_to_unstructured_grid()
    rng = np.random.default_rng(2)
    pts = plate.points.copy()
    inner = (np.abs(pts[:, 0]) < 0.49) & (np.abs(pts[:, 1]) < 0.49)
    pts[inner, :2] += rng.uniform(-0.02, 0.02, (inner.sum(), 2))
    plate.points = pts
    src, dst = tmp_path / "plate.vtu", tmp_path / "out.vtu"
    plate.save(src)
    assert main(["smooth", str(src), str(dst), "--quiet", "--boundary", "slide"]) == 0
    out = pv.read(dst)
    assert out.n_cells == plate.n_cells and set(out.celltypes) == {pv.CellType.QUAD}
    assert np.abs(out.points[:, 2]).max() == 0.0
    assert np.abs(out.points).max() <= 0.5 + 1e-15  # the rim slid along the square's sides
    q_in = vtk_polygon_quality(hs.read(src))[1]
    q_out = vtk_polygon_quality(hs.read(dst))[1]
    assert q_out.min() > q_in.min() and q_out.min() > 0


def test_surface_only_smooths_a_gmsh_files_triangles(tmp_path, capsys):
    from hepsmooth.testing import gmsh_meshes

    pytest.importorskip("gmsh")
    src, dst = tmp_path / "s.msh", tmp_path / "o.msh"
    gmsh_meshes.tet_sphere(0.4, folder=tmp_path)  # writes the file gmsh made
    made = sorted(tmp_path.glob("*.msh"))[0]
    made.rename(src)
    assert main(["smooth", str(src), str(dst), "--surface-only"]) == 0
    out = capsys.readouterr().out
    assert "triangle" in out and "tetra" not in out.split("getme")[0]


def test_a_mesh_of_lines_only_is_refused_in_one_line(tmp_path, capsys):
    meshio = pytest.importorskip("meshio")
    src = tmp_path / "lines.vtk"
    meshio.write(src, meshio.Mesh(np.eye(3), [("line", np.array([[0, 1], [1, 2]]))]))
    assert main(["quality", str(src)]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "no volume or polygon" in err and err.count("\n") == 1


def test_render_and_the_html_report_draw_a_surface(tmp_path):
    pytest.importorskip("pyvista")
    src = tmp_path / "sphere.stl"
    _jittered_sphere_file(src)
    assert main(["render", str(src), str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 10_000
    assert main(["quality", str(src), "--report", str(tmp_path / "r.html")]) == 0
    assert "triangle" in (tmp_path / "r.html").read_text()


def test_smooth_an_obj_of_quads_keeps_its_quads(tmp_path):
    meshio = pytest.importorskip("meshio")
    pv = pytest.importorskip("pyvista")
    quads = pv.Plane(i_resolution=8, j_resolution=8)
    pts = np.asarray(quads.points).copy()
    inner = (np.abs(pts[:, 0]) < 0.49) & (np.abs(pts[:, 1]) < 0.49)
    pts[inner, :2] += np.random.default_rng(3).uniform(-0.03, 0.03, (inner.sum(), 2))
    faces = quads.faces.reshape(-1, 5)[:, 1:]
    src, dst = tmp_path / "plate.obj", tmp_path / "out.obj"
    meshio.write(src, meshio.Mesh(pts, [("quad", faces)]))
    assert main(["smooth", str(src), str(dst), "--quiet"]) == 0
    back = meshio.read(dst)  # the format's own reader
    assert [c.type for c in back.cells] == ["quad"] and len(back.cells[0].data) == len(faces)
    q_in, q_out = vtk_polygon_quality(hs.read(src))[0], vtk_polygon_quality(hs.read(dst))[0]
    assert q_out.min() > q_in.min()
