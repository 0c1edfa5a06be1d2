"""Surface meshes in files (issue 28): .stl/.obj/.ply/.off, VTU/VTK/VTP and .msh with
triangles, quads and polygons, written by trimesh, gmsh and pyvista, read back by them."""

from __future__ import annotations

import warnings

import meshio
import numpy as np
import pytest
import pyvista as pv
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hepsmooth as hs
from hepsmooth.io import MeshFileError, check_output
from hepsmooth.testing.gmsh_meshes import gmsh_model

from ..helpers import assert_user_error, mutated, read_or_one_line, run

SURFACE_EXTS = (".stl", ".obj", ".ply", ".off")


def faces_of(mesh: hs.Mesh) -> list[list[int]]:
    """Every face's node list, in cell order."""
    return [row for b in mesh.blocks for row in b.cells.tolist()]


def mixed() -> hs.Mesh:
    """Triangles, quads and a pentagon and a hexagon, interleaved, on a planar patch."""
    pts = np.array(
        [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0], [1.5, 2, 0],
         [0.5, 2, 0], [3, 0.5, 0], [3, 1.5, 0]], dtype=float)  # fmt: skip
    blocks = [
        hs.CellBlock("quad", [[0, 1, 4, 3]]),
        hs.CellBlock("polygon", [[1, 2, 5, 6, 4]]),
        hs.CellBlock("triangle", [[3, 4, 7], [4, 6, 7]]),
        hs.CellBlock("quad", [[2, 8, 9, 5]]),
    ]
    return hs.Mesh(pts, blocks)


@pytest.fixture(scope="module")
def gmsh_files(tmp_path_factory):
    """gmsh's own files: an OCC sphere meshed in 2-D (triangles) and a rectangle recombined
    into quads, each as .stl, .msh, .vtk, .off, .obj."""
    folder = tmp_path_factory.mktemp("gmsh")
    with gmsh_model("sphere") as gmsh:
        gmsh.model.occ.addSphere(0, 0, 0, 1)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.3)
        gmsh.model.mesh.generate(2)
        for ext in (".stl", ".msh", ".vtk", ".off", ".obj"):
            gmsh.write(str(folder / f"sphere{ext}"))
    with gmsh_model("rect") as gmsh:
        gmsh.model.occ.addRectangle(0, 0, 0, 2, 1)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.25)
        gmsh.option.setNumber("Mesh.RecombineAll", 1)
        gmsh.model.mesh.generate(2)
        for ext in (".stl", ".msh", ".vtk", ".off", ".obj"):
            gmsh.write(str(folder / f"rect{ext}"))
    return folder


# -- reading -------------------------------------------------------------------------------


@pytest.mark.parametrize("ext", SURFACE_EXTS)
def test_trimesh_primitives_read_as_trimesh_has_them(tmp_path, ext):
    box = trimesh.creation.icosphere(subdivisions=2)
    path = tmp_path / f"ico{ext}"
    box.export(path)
    mesh = hs.read(path)
    assert mesh.cell_types == ["triangle"]
    assert mesh.num_points == len(box.vertices) and mesh.num_cells == len(box.faces)
    # same triangles on the same coordinates, same winding (STL: float32 coordinates)
    np.testing.assert_allclose(mesh.elements("triangle"), box.triangles, atol=1e-6)


def test_stl_vertices_are_merged_exactly_in_order_of_first_appearance(tmp_path):
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]],
                    [[1, 0, 0], [1 + 1e-6, 1, 0], [1, 1, 0]]], dtype=np.float32)  # fmt: skip
    trimesh.Trimesh(tri.reshape(-1, 3), np.arange(9).reshape(3, 3), process=False).export(
        tmp_path / "soup.stl"
    )
    mesh = hs.read(tmp_path / "soup.stl")
    # only exactly equal vertices merge: (1+1e-6, 1, 0) stays apart from (1, 1, 0)
    assert mesh.num_points == 5
    assert faces_of(mesh) == [[0, 1, 2], [1, 3, 2], [1, 4, 3]]
    np.testing.assert_array_equal(mesh.points[mesh.blocks[0].cells], tri)  # winding kept
    assert mesh.points.dtype == np.float32 and mesh.file_info.binary


def test_gmsh_stl_sphere_merges_to_gmsh_own_nodes(gmsh_files):
    from_msh = hs.read(gmsh_files / "sphere.msh")
    from_stl = hs.read(gmsh_files / "sphere.stl")
    assert from_stl.num_points == from_msh.num_points
    tris = from_msh.elements("triangle")
    np.testing.assert_allclose(from_stl.elements("triangle"), tris, atol=1e-6)


@pytest.mark.parametrize("name", ["rect", "sphere"])
def test_gmsh_surface_files_agree(gmsh_files, name):
    """Every gmsh export reads to the same faces (quads stay quads except in STL)."""
    ref = hs.read(gmsh_files / f"{name}.msh")
    kind = "quad" if name == "rect" else "triangle"
    assert kind in ref.cell_types
    expected = ref.elements(kind)
    for ext in (".vtk", ".off", ".obj"):
        mesh = hs.read(gmsh_files / f"{name}{ext}")
        # gmsh writes OFF coordinates with 6 significant digits
        np.testing.assert_allclose(mesh.elements(kind), expected, atol=1e-5, err_msg=ext)
    stl = hs.read(gmsh_files / f"{name}.stl")
    assert stl.cell_types == ["triangle"]


@pytest.mark.parametrize("ext", [".ply", ".stl", ".vtk", ".vtp", ".vtu", ".obj"])
@pytest.mark.parametrize("shape", ["sphere", "plane"])
def test_pyvista_surfaces_saved_by_pyvista(tmp_path, ext, shape):
    surf = pv.Sphere() if shape == "sphere" else pv.Plane(i_resolution=4, j_resolution=3)
    surf.point_data["u"] = np.arange(surf.n_points, dtype=float)
    path = tmp_path / f"{shape}{ext}"
    (surf.cast_to_unstructured_grid() if ext == ".vtu" else surf).save(path)
    mesh = hs.read(path)
    kind = "triangle" if shape == "sphere" or ext == ".stl" else "quad"
    assert mesh.cell_types == [kind]
    if ext != ".stl":
        assert mesh.num_points == surf.n_points
        np.testing.assert_allclose(mesh.points, surf.points, atol=1e-6)
        faces = surf.faces.reshape(-1, 5 if kind == "quad" else 4)[:, 1:]
        np.testing.assert_array_equal(mesh.cells(kind), faces)
    if ext in (".vtk", ".vtp", ".vtu"):  # (VTK's PLY writer keeps texture u, v only)
        np.testing.assert_allclose(mesh.point_data["u"], surf.point_data["u"])


# -- writing, read back by the format's own readers ------------------------------------------


@pytest.mark.parametrize("ext", [".obj", ".ply", ".off", ".vtu", ".vtk", ".vtp"])
def test_quads_and_polygons_are_kept_in_file_order(tmp_path, ext):
    mesh = mixed()
    path = tmp_path / f"mixed{ext}"
    hs.write(path, mesh)
    back = hs.read(path)
    assert faces_of(back) == faces_of(mesh)
    assert [b.type for b in back.blocks] == [b.type for b in mesh.blocks]
    np.testing.assert_array_equal(back.points, mesh.points)
    # the format's own reader sees the same polygons
    if ext in (".obj", ".ply"):
        m = meshio.read(path)
        assert [row for c in m.cells for row in np.asarray(c.data).tolist()] == faces_of(mesh)
    if ext in (".ply", ".vtu", ".vtk", ".vtp", ".obj"):
        g = pv.read(path)
        flat = [x for f in faces_of(mesh) for x in [len(f), *f]]
        cells = g.faces if hasattr(g, "faces") else g.cells
        assert cells.tolist() == flat


def test_off_written_with_polygons_reads_in_other_readers(tmp_path):
    path = tmp_path / "mixed.off"
    hs.write(path, mixed())
    lines = path.read_text().splitlines()
    assert lines[0] == "OFF" and lines[1] == "10 5 0"
    assert lines[2 + 10 + 1] == "5 1 2 5 6 4"
    # trimesh's OFF loader fails on polygons with NumPy 2 (measured), so compare triangles
    box = trimesh.creation.box()
    box.export(tmp_path / "box.off")
    hs.write(tmp_path / "box2.off", hs.read(tmp_path / "box.off"))
    again = trimesh.load(tmp_path / "box2.off", process=False)
    np.testing.assert_array_equal(again.faces, box.faces)
    np.testing.assert_allclose(again.vertices, box.vertices)


def test_stl_triangulates_quads_and_polygons_with_one_warning(tmp_path):
    mesh = mixed()
    mesh.point_data["u"] = np.arange(mesh.num_points, dtype=float)
    path = tmp_path / "mixed.stl"
    with pytest.warns(UserWarning, match="fans of triangles") as record:
        hs.write(path, mesh)
    assert len(record) == 1 and "'u'" in str(record[0].message)
    t = trimesh.load(path, process=False)
    assert len(t.faces) == 1 * 2 + 3 + 2 + 2
    back = hs.read(path)
    # each fan triangle winds as its polygon: every normal +z, the area kept
    normals = np.cross(*(np.diff(back.elements("triangle"), axis=1).transpose(1, 0, 2)))
    assert (normals[:, 2] > 0).all()
    assert np.isclose(0.5 * normals[:, 2].sum(), 1 + 1.5 + 0.5 + 0.5 + 1)  # the faces' areas


@pytest.mark.parametrize("ext", SURFACE_EXTS)
def test_trimesh_reads_the_triangles_back(tmp_path, ext):
    ico = trimesh.creation.icosphere(subdivisions=1)
    mesh = hs.Mesh(ico.vertices, [hs.CellBlock("triangle", ico.faces)])
    hs.write(tmp_path / f"ico{ext}", mesh)
    t = trimesh.load(tmp_path / f"ico{ext}", process=ext == ".stl")
    assert t.is_watertight and t.is_winding_consistent and t.volume > 0  # outward winding
    if ext != ".stl":
        np.testing.assert_array_equal(t.faces, ico.faces)


def test_volume_meshes_are_still_refused_and_leave_no_file(tmp_path):
    for ext in (*SURFACE_EXTS, ".vtp"):
        with pytest.raises(MeshFileError, match=r"surfaces only|cannot store"):
            hs.write(tmp_path / f"h{ext}", hs.honeycomb(1, 1, 1))
    assert not list(tmp_path.iterdir())


def test_msh_refuses_polygons_but_keeps_triangles_and_quads(tmp_path):
    # gmsh and xdmf have no polygon cell; meshio's medit writer would drop them silently
    for ext in (".msh", ".xdmf", ".mesh"):
        with pytest.raises(MeshFileError, match="cannot store polygon cells"):
            hs.write(tmp_path / f"m{ext}", mixed())
        with pytest.raises(MeshFileError, match="cannot store polygon cells"):
            check_output(tmp_path / f"m{ext}", mixed())  # before any work
    assert not list(tmp_path.iterdir())
    quads = hs.Mesh(mixed().points, [b for b in mixed().blocks if b.type != "polygon"])
    hs.write(tmp_path / "m.msh", quads)
    assert faces_of(hs.read(tmp_path / "m.msh")) == faces_of(quads)


def test_point_and_cell_data_round_trip_through_vtk_formats(tmp_path):
    mesh = mixed()
    mesh.point_data["u"] = np.linspace(0, 1, mesh.num_points)
    mesh.cell_data["id"] = [np.arange(len(b)) + 10 * i for i, b in enumerate(mesh.blocks)]
    for ext in (".vtu", ".vtk", ".vtp"):
        hs.write(tmp_path / f"d{ext}", mesh)
        back = hs.read(tmp_path / f"d{ext}")
        np.testing.assert_array_equal(back.point_data["u"], mesh.point_data["u"])
        got = np.concatenate(back.cell_data["id"])
        np.testing.assert_array_equal(got, np.concatenate(mesh.cell_data["id"]))


@pytest.mark.parametrize("ext", [".msh", ".xdmf", ".vtu", ".vtk", ".vtp"])
def test_triangles_and_quads_with_data_round_trip(tmp_path, ext):
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]], float)
    blocks = [hs.CellBlock("quad", [[0, 1, 4, 3]]),
              hs.CellBlock("triangle", [[1, 2, 5], [1, 5, 4]])]  # fmt: skip
    mesh = hs.Mesh(pts, blocks, point_data={"u": np.arange(6.0)},
                   cell_data={"c": [np.array([7.0]), np.array([8.0, 9.0])]})  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # msh 2.2 instead of 4.1 (no gmsh entities)
        hs.write(tmp_path / f"m{ext}", mesh)
    back = hs.read(tmp_path / f"m{ext}")
    assert faces_of(back) == faces_of(mesh)
    np.testing.assert_array_equal(back.points, pts)
    np.testing.assert_array_equal(back.point_data["u"], mesh.point_data["u"])
    np.testing.assert_array_equal(np.concatenate(back.cell_data["c"]), [7.0, 8.0, 9.0])


def test_pyvista_polydata_vtk_is_written_back_as_polydata(tmp_path):
    s = pv.Sphere()
    s.save(tmp_path / "s.vtk")
    hs.write(tmp_path / "t.vtk", hs.read(tmp_path / "s.vtk"))
    assert b"DATASET POLYDATA" in (tmp_path / "t.vtk").read_bytes()[:200]
    back = pv.read(tmp_path / "t.vtk")
    assert isinstance(back, pv.PolyData)
    np.testing.assert_array_equal(back.faces, s.faces)
    np.testing.assert_array_equal(back.points, s.points)


def test_ply_keeps_vertex_properties(tmp_path):
    mesh = mixed()
    mesh.point_data["u"] = np.arange(mesh.num_points, dtype=np.float32)
    mesh.point_data["vec"] = np.ones((mesh.num_points, 3))
    with pytest.warns(UserWarning, match="'vec'"):
        hs.write(tmp_path / "m.ply", mesh)
    back = hs.read(tmp_path / "m.ply")
    np.testing.assert_array_equal(back.point_data["u"], mesh.point_data["u"])
    assert back.file_info.binary


def _binary_ply_with_face_colours(faces, points) -> bytes:
    import struct

    head = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    body = np.asarray(points, "<f4").tobytes()
    for i, f in enumerate(faces):
        body += struct.pack("<B", len(f)) + np.asarray(f, "<i4").tobytes() + bytes([i, 2, 3])
    return head.encode() + body


def test_binary_ply_with_face_colours_meshio_cannot_read(tmp_path):
    """meshio 5.3.5 fails on them ("buffer size must be a multiple of element size"), VTK's
    PLY reader crashes on such a file cut short: hepsmooth walks the file itself."""
    box = trimesh.creation.box()
    box.visual.face_colors = [255, 0, 0, 255]
    box.export(tmp_path / "box.ply")
    with pytest.raises(ValueError):
        meshio.read(tmp_path / "box.ply")
    mesh = hs.read(tmp_path / "box.ply")
    np.testing.assert_array_equal(mesh.cells("triangle"), box.faces)
    np.testing.assert_array_equal(np.concatenate(mesh.cell_data["red"]), 255)
    m = mixed()
    (tmp_path / "mixed.ply").write_bytes(_binary_ply_with_face_colours(faces_of(m), m.points))
    back = hs.read(tmp_path / "mixed.ply")
    assert faces_of(back) == faces_of(m)
    assert [b.type for b in back.blocks] == [b.type for b in m.blocks]
    np.testing.assert_array_equal(np.concatenate(back.cell_data["red"]), range(5))
    cut = (tmp_path / "mixed.ply").read_bytes()[:-7]
    (tmp_path / "cut.ply").write_bytes(cut)
    with pytest.raises(MeshFileError, match="cut short"):
        hs.read(tmp_path / "cut.ply")


def test_rewriting_a_surface_file_keeps_it_as_it_was(tmp_path):
    trimesh.creation.box().export(tmp_path / "a.stl", file_type="stl_ascii")
    mesh = hs.read(tmp_path / "a.stl")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing is lost: no warning
        hs.write(tmp_path / "b.stl", mesh)
    assert (tmp_path / "b.stl").read_bytes().lstrip().startswith(b"solid")
    assert hs.read(tmp_path / "b.stl").file_info.binary is False


# -- 2-D points -------------------------------------------------------------------------


def test_planar_points_are_held_with_z_zero_and_written_back_planar(tmp_path):
    m = meshio.Mesh(
        np.array([[0, 0], [1, 0], [1, 1], [0, 1], [2, 0.5]], dtype=float),
        [("quad", [[0, 1, 2, 3]]), ("triangle", [[1, 4, 2]])],
    )
    meshio.write(tmp_path / "p.mesh", m)  # medit: Dimension 2
    mesh = hs.read(tmp_path / "p.mesh")
    assert mesh.points.shape == (5, 3) and not mesh.points[:, 2].any()
    assert mesh.file_info.point_dim == 2
    hs.write(tmp_path / "q.mesh", mesh)
    assert meshio.read(tmp_path / "q.mesh").points.shape == (5, 2)
    moved = mesh.with_points(mesh.points + np.array([0, 0, 0.5]))
    with pytest.warns(UserWarning, match="three coordinates"):
        hs.write(tmp_path / "r.mesh", moved)
    assert meshio.read(tmp_path / "r.mesh").points.shape == (5, 3)
    assert hs.Mesh(m.points, [hs.CellBlock("quad", [[0, 1, 2, 3]])]).points.shape == (5, 3)


# -- bad input --------------------------------------------------------------------------


BAD = {
    "empty.obj": "",
    "no_faces.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
    "no_faces.off": "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n",
    "missing_vertex.off": "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
    "short.off": "OFF\n3 1 0\n0 0 0\n1 0 0\n",
    "not.off": "hello\n1 2 3\n",
    "nan.off": "OFF\n3 1 0\n0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n",
    "relative.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",
    "junk.stl": "solid x\nthis is no facet\nendsolid x\n",
    "empty.stl": "",
    "junk.ply": "ply\nformat ascii 1.0\nelement vertex 2\nend_header\n1 2\n",
    # meshio 5.3.5 loops forever on a PLY header cut short
    "cut_header.ply": "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty double x",
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_surface_files_get_one_line_naming_the_file(tmp_path, name):
    path = tmp_path / name
    path.write_text(BAD[name])
    with pytest.raises(MeshFileError) as err:
        hs.read(path)
    text = str(err.value)
    assert name in text and "\n" not in text


def test_non_manifold_edges_and_zero_area_faces_are_read_with_a_warning(tmp_path):
    t = trimesh.creation.box()
    soup = trimesh.Trimesh(t.vertices, np.concatenate([t.faces, t.faces[:1]]), process=False)
    soup.export(tmp_path / "twice.stl")
    with pytest.warns(RuntimeWarning, match="not a manifold surface"):
        assert hs.read(tmp_path / "twice.stl").num_cells == len(t.faces) + 1
    (tmp_path / "repeated.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1\n")
    with pytest.warns(RuntimeWarning, match="repeat a vertex"):
        mesh = hs.read(tmp_path / "repeated.off")
    with pytest.raises(hs.InputError, match="degenerate"):  # smoothing names it
        hs.smooth_mesh(mesh)


def test_cli_info_reads_surfaces_and_refuses_bad_ones(tmp_path):
    hs.write(tmp_path / "m.off", mixed())
    proc = run("info", str(tmp_path / "m.off"))
    assert proc.returncode == 0, proc.stderr
    assert "polygon" in proc.stdout
    (tmp_path / "bad.stl").write_text("")
    assert_user_error(run("info", str(tmp_path / "bad.stl")), "bad.stl")
    (tmp_path / "bad.off").write_text(BAD["missing_vertex.off"])
    assert_user_error(run("info", str(tmp_path / "bad.off")), "bad.off", "vertex 7")


# -- mutated files ------------------------------------------------------------------------

FUZZ = ("a.stl", "b.stl", "m.obj", "m.ply", "a.ply", "c.ply", "m.off", "m.vtp", "p.vtk")


@pytest.fixture(scope="module")
def real_surface_files(tmp_path_factory):
    """One small real file per surface format and encoding."""
    d = tmp_path_factory.mktemp("fuzz")
    ico = trimesh.creation.icosphere(subdivisions=1)
    ico.export(d / "a.stl", file_type="stl_ascii")
    ico.export(d / "b.stl")
    ico.visual.face_colors = [10, 20, 30, 255]
    ico.export(d / "c.ply")
    m = mixed()
    for name in ("m.obj", "m.ply", "m.off", "m.vtp"):
        hs.write(d / name, m)
    hs.write(d / "a.ply", m, binary=False)
    pv.Sphere(theta_resolution=6, phi_resolution=6).save(d / "p.vtk")
    return {name: (d / name).read_bytes() for name in FUZZ}


@pytest.mark.filterwarnings("ignore::UserWarning")
@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    name=st.sampled_from(FUZZ),
    how=st.sampled_from(["truncate", "flip", "zero"]),
    where=st.floats(0.0, 1.0),
    length=st.integers(1, 32),
    seed=st.integers(0, 2**16),
)
def test_mutated_surface_files_give_a_clear_error_or_a_mesh(
    real_surface_files, tmp_path, name, how, where, length, seed
):
    path = tmp_path / f"fuzz_{name}"
    path.write_bytes(mutated(real_surface_files[name], how, where, length, seed))
    got = read_or_one_line(path)
    assert got is None or (isinstance(got, hs.Mesh) and got.num_cells)
