"""OpenFOAM cases (``constant/polyMesh``) read and written, checked against VTK's own
``vtkOpenFOAMReader`` (docs/spec.md §10)."""

from __future__ import annotations

import filecmp
import gzip
import os
from pathlib import Path

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth import io
from hepsmooth.io import MeshFileError
from hepsmooth.io import foamfile as ff
from hepsmooth.io.openfoam import PATCH_ARRAY
from hepsmooth.mesh.facetable import face_table
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.model import CellBlock, Mesh
from tests.helpers import assert_user_error, cli

TOPOLOGY = ("faces", "owner", "neighbour", "boundary", "cellZones")


def hex_box(n: int = 4, distort: float = 0.25) -> Mesh:
    """``n³`` hexahedra of the unit cube, tagged like a gmsh file: patches floor (z=0),
    lid (z=1) and walls as quads with ``gmsh:physical``, regions left/right (x < 1/2)."""
    x = np.linspace(0.0, 1.0, n + 1)
    pts = np.stack(np.meshgrid(x, x, x, indexing="ij"), -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    i, j, k = (a.ravel() for a in np.meshgrid(*[np.arange(n)] * 3, indexing="ij"))
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1),
               (0, 1, 1)]  # fmt: skip
    cells = np.stack([idx[i + a, j + b, k + c] for a, b, c in corners], 1)
    quads = Mesh(pts, [CellBlock("hexahedron", cells)]).boundary_faces()[4]
    z = pts[quads].mean(axis=1)[:, 2]
    tag = np.where(np.isclose(z, 0), 1, np.where(np.isclose(z, 1), 2, 3))
    region = np.where(pts[cells].mean(axis=1)[:, 0] < 0.5, 1, 2)
    names = {"floor": [1, 2], "lid": [2, 2], "walls": [3, 2], "left": [1, 3], "right": [2, 3]}
    mesh = Mesh(
        pts,
        [CellBlock("hexahedron", cells), CellBlock("quad", quads)],
        cell_data={"gmsh:physical": [region, tag]},
        field_data={k: np.array(v) for k, v in names.items()},
    )
    return distort_interior(mesh, distort, seed=1) if distort else mesh


def vtk_case(path: Path) -> dict:
    """What VTK's OpenFOAM reader sees: cells, points, faces per patch, cells per zone,
    and the internal mesh's cell volumes."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet
    from vtkmodules.vtkFiltersVerdict import vtkCellSizeFilter
    from vtkmodules.vtkIOGeometry import vtkOpenFOAMReader

    reader = vtkOpenFOAMReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    reader.EnableAllPatchArrays()
    reader.SetReadZones(1)
    reader.Update()
    out: dict = {"patches": {}, "zones": {}}
    root = reader.GetOutput()
    for i in range(root.GetNumberOfBlocks()):
        name = root.GetMetaData(i).Get(vtkCompositeDataSet.NAME())
        block = root.GetBlock(i)
        if name == "internalMesh":
            out["cells"], out["points"] = block.GetNumberOfCells(), block.GetNumberOfPoints()
            size = vtkCellSizeFilter()
            size.SetInputData(block)
            size.Update()
            out["volumes"] = vtk_to_numpy(size.GetOutput().GetCellData().GetArray("Volume"))
        elif name == "boundary":
            for j in range(block.GetNumberOfBlocks()):
                patch = block.GetMetaData(j).Get(vtkCompositeDataSet.NAME())
                out["patches"][patch] = block.GetBlock(j).GetNumberOfCells()
        elif name == "zones":
            for j in range(block.GetNumberOfBlocks()):
                kind = block.GetBlock(j)
                for z in range(kind.GetNumberOfBlocks()):
                    zone = kind.GetMetaData(z).Get(vtkCompositeDataSet.NAME())
                    out["zones"][zone] = kind.GetBlock(z).GetNumberOfCells()
    return out


def patch_counts(mesh: Mesh) -> dict[str, int]:
    """Faces per patch of a mesh read from a case (its surface blocks' patch ids)."""
    names = {int(v[0]): k for k, v in mesh.field_data.items() if int(v[1]) == 2}
    ids = np.concatenate(
        [a for a, b in zip(mesh.cell_data[PATCH_ARRAY], mesh.blocks, strict=True)
         if b.type in ("triangle", "quad", "polygon")]
    )  # fmt: skip
    return {names[int(v)]: int(np.count_nonzero(ids == v)) for v in np.unique(ids)}


def polymesh(case: Path) -> Path:
    return case / "constant" / "polyMesh"


@pytest.mark.parametrize("binary", [True, False])
def test_a_tagged_mesh_written_as_a_case_is_what_vtk_reads(tmp_path, binary):
    mesh = hex_box()
    io.write(f"{tmp_path / 'case'}/", mesh, binary=binary)
    case = tmp_path / "case"
    assert (case / "case.foam").exists() and (case / "system" / "controlDict").exists()
    header = ff.read_file(polymesh(case) / "faces").header
    assert header["format"] == ("binary" if binary else "ascii")
    got = vtk_case(case / "case.foam")
    assert got["cells"] == 64 and got["points"] == 125
    assert got["patches"] == {"floor": 16, "lid": 16, "walls": 64}
    assert got["zones"] == {"left": 32, "right": 32}
    assert (got["volumes"] > 0).all()
    back = io.read(case)
    assert back.num_cells - 96 == 64 and patch_counts(back) == got["patches"]
    np.testing.assert_array_equal(back.points, mesh.points)  # bit for bit, ASCII too
    np.testing.assert_allclose(back.cell_volumes()[:64].sum(), 1.0)
    assert back.file_info.format == "openfoam" and back.file_info.binary is binary


def test_read_smooth_write_read_moves_only_points(tmp_path):
    io.write(f"{tmp_path / 'case'}/", hex_box(), binary=False)
    mesh = io.read(tmp_path / "case")
    smoothed = hs.smooth_mesh(mesh, boundary="slide")
    moved = np.abs(smoothed.points - mesh.points).max()
    assert moved > 1e-3
    io.write(f"{tmp_path / 'out'}/", smoothed)
    a, b = polymesh(tmp_path / "case"), polymesh(tmp_path / "out")
    assert sorted(os.listdir(a)) == sorted(os.listdir(b))
    for name in TOPOLOGY:  # every file but points byte for byte
        assert filecmp.cmp(a / name, b / name, shallow=False), name
    back = io.read(tmp_path / "out")
    np.testing.assert_array_equal(back.points, smoothed.points)
    assert [(k.type, len(k)) for k in back.blocks] == [(k.type, len(k)) for k in mesh.blocks]
    for x, y in zip(back.blocks, mesh.blocks, strict=True):
        np.testing.assert_array_equal(x.cells, y.cells)
    assert patch_counts(back) == patch_counts(mesh) == {"floor": 16, "lid": 16, "walls": 64}
    got = vtk_case(tmp_path / "out" / "out.foam")
    assert got["zones"] == {"left": 32, "right": 32} and (got["volumes"] > 0).all()


def test_hexahedra_of_a_case_smooth_with_the_hex_kernels(tmp_path):
    io.write(f"{tmp_path / 'case'}/", hex_box())
    mesh = io.read(tmp_path / "case")
    assert mesh.cell_types == ["polyhedron8", "quad"]
    from hepsmooth.mesh.arrays import mesh_arrays

    assert set(mesh_arrays(mesh).ranges_by_name) == {"hexahedron"}


def test_binary_gzip_and_float32_write_back_in_kind(tmp_path):
    io.write(f"{tmp_path / 'case'}/", hex_box(), binary=True, points_dtype="float32")
    poly = polymesh(tmp_path / "case")
    for f in list(poly.iterdir()):  # OpenFOAM's writeCompression: every file .gz
        f.with_name(f.name + ".gz").write_bytes(gzip.compress(f.read_bytes()))
        f.unlink()
    mesh = io.read(tmp_path / "case" / "case.foam")
    assert mesh.points.dtype == np.float32 and mesh.file_info.binary
    io.write(tmp_path / "out" / "out.foam", mesh.with_points(mesh.points * 2))
    out = polymesh(tmp_path / "out")
    assert sorted(os.listdir(out)) == sorted(os.listdir(poly))
    assert ff.read_file(out / "points.gz").arch() == ("<", 4, 4)
    back = io.read(tmp_path / "out")
    np.testing.assert_array_equal(back.points, mesh.points * 2)
    assert vtk_case(tmp_path / "out" / "out.foam")["cells"] == 64


def test_ascii_face_compact_list_and_an_old_padded_neighbour(tmp_path):
    io.write(f"{tmp_path / 'case'}/", hex_box(), binary=False)
    poly = polymesh(tmp_path / "case")
    faces = ff.read_file(poly / "faces")
    offsets, nodes, _ = ff.read_face_list(faces, faces.start)
    head = ff.header("faceCompactList", "faces", False)
    body = ff.label_list(offsets, False) + b"\n" + ff.label_list(nodes, False)
    (poly / "faces").write_bytes(head + body)
    owner = ff.read_file(poly / "owner")
    neighbour = ff.read_file(poly / "neighbour")
    n, _ = ff.read_list(neighbour, neighbour.start, "label", "labels")
    m, _ = ff.read_list(owner, owner.start, "label", "labels")
    padded = np.concatenate([n, -np.ones(len(m) - len(n), dtype=np.int64)])
    text = f"{len(padded)}\n(\n" + "\n".join(map(str, padded)) + "\n)\n"
    (poly / "neighbour").write_bytes(ff.header("labelList", "neighbour", False) + text.encode())
    mesh = io.read(poly)
    assert patch_counts(mesh) == {"floor": 16, "lid": 16, "walls": 64}


def test_an_encoding_asked_for_reencodes_the_topology(tmp_path):
    io.write(f"{tmp_path / 'case'}/", hex_box(), binary=True)
    mesh = io.read(tmp_path / "case")
    io.write(f"{tmp_path / 'out'}/", mesh, binary=False)
    out = polymesh(tmp_path / "out")
    for name in ("points", "faces", "owner", "neighbour"):
        assert ff.read_file(out / name).header["format"] == "ascii", name
    assert filecmp.cmp(polymesh(tmp_path / "case") / "boundary", out / "boundary")
    back = io.read(tmp_path / "out")
    np.testing.assert_array_equal(back.points, mesh.points)
    for x, y in zip(back.blocks, mesh.blocks, strict=True):
        np.testing.assert_array_equal(x.cells, y.cells)
    assert vtk_case(tmp_path / "out" / "out.foam")["patches"] == patch_counts(mesh)


def test_heptahedra_and_hexagon_faces(tmp_path):
    mesh = hs.honeycomb(2, 2, 1)  # heptahedra and pyramids: hexagonal boundary faces
    io.write(tmp_path / "comb" / "comb.foam", mesh)
    got = vtk_case(tmp_path / "comb" / "comb.foam")
    assert got["cells"] == mesh.num_cells and (got["volumes"] > 0).all()
    table = face_table(mesh)
    assert got["patches"] == {"defaultFaces": table.num_faces - table.num_internal}
    back = io.read(tmp_path / "comb" / "comb.foam")
    assert {b.type for b in back.blocks} == {
        "heptahedron",
        "polyhedron5",
        "triangle",
        "quad",
        "polygon",
    }
    np.testing.assert_allclose(
        np.sort(back.cell_volumes()[: mesh.num_cells]), np.sort(mesh.cell_volumes()), rtol=1e-12
    )


@pytest.mark.parametrize("binary", [False, True])
def test_face_and_point_zones(tmp_path, binary):
    mesh = hex_box()
    mesh.point_sets["corner"] = np.array([0, 1, 2])
    io.write(f"{tmp_path / 'case'}/", mesh, binary=binary)
    poly = polymesh(tmp_path / "case")
    labels, flips = ff.label_list([0, 1, 2], binary), ff.label_list([0, 0, 1], binary)
    if binary:  # OpenFOAM writes a binary List<bool> one byte per entry
        flips = b"3\n(" + bytes([0, 0, 1]) + b")\n"
    body = (b"1\n(\nbaffle\n{\n    type faceZone;\nfaceLabels List<label> " + labels
            + b";\nflipMap List<bool> " + flips + b";\n}\n)\n")  # fmt: skip
    (poly / "faceZones").write_bytes(ff.header("regIOobject", "faceZones", binary) + body)
    back = io.read(tmp_path / "case")
    np.testing.assert_array_equal(back.point_sets["corner"], [0, 1, 2])
    io.write(f"{tmp_path / 'out'}/", back.with_points(back.points + 1))
    for name in ("faceZones", "pointZones", "cellZones"):
        assert filecmp.cmp(poly / name, polymesh(tmp_path / "out") / name, shallow=False)
    zones = vtk_case(tmp_path / "out" / "out.foam")["zones"]
    assert zones == {"left": 32, "right": 32, "baffle": 3, "corner": 3}


def test_a_hex_dominant_gmsh_mesh_as_a_case(tmp_path):
    pytest.importorskip("gmsh")
    from hepsmooth.testing.gmsh_meshes import two_boxes

    mesh = two_boxes(0.4)  # tets in two physical volumes, an internal tagged interface
    io.write(f"{tmp_path / 'case'}/", mesh)
    volume = [b for b in mesh.blocks if b.type == "tetra"]
    got = vtk_case(tmp_path / "case" / "case.foam")
    assert got["cells"] == sum(len(b) for b in volume)
    assert (got["volumes"] > 0).all()
    table = face_table(mesh)
    assert got["patches"] == {"defaultFaces": table.num_faces - table.num_internal}
    assert sorted(got["zones"]) == ["region1", "region2"]


def test_a_hybrid_gmsh_mesh_as_a_case(tmp_path):
    pytest.importorskip("gmsh")
    from hepsmooth.testing.gmsh_meshes import hybrid_box

    mesh = hybrid_box(0.5)  # hexahedra, pyramids and tets
    io.write(f"{tmp_path / 'case'}/", mesh, binary=False)
    got = vtk_case(tmp_path / "case" / "case.foam")
    count = sum(len(b) for b in mesh.blocks if b.type in ("hexahedron", "pyramid", "tetra"))
    assert got["cells"] == count and (got["volumes"] > 0).all()
    back = io.read(tmp_path / "case")
    np.testing.assert_allclose(
        np.sort(back.cell_volumes()[:count]), np.sort(got["volumes"]), rtol=1e-5
    )  # fmt: skip  (VTK: float32)


def test_a_median_dual_mesh_as_a_case(tmp_path):
    from hepsmooth.mesh.dual import median_dual

    # six positive tets per cube of a 3x3x3 grid (Kuhn's split)
    box = hex_box(3, distort=0)
    hexes = box.blocks[0].cells
    kuhn = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
    tets = np.concatenate([hexes[:, list(t)] for t in kuhn])
    p = box.points[tets]
    vol = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])
    assert (vol > 0).all()
    dual = median_dual(box.points, tets)
    io.write(f"{tmp_path / 'dual'}/", dual)
    got = vtk_case(tmp_path / "dual" / "dual.foam")
    assert got["cells"] == dual.num_cells == len(box.points)
    assert (got["volumes"] > 0).all()
    # VTK's volumes of these non-convex cells (it sums to 1.13, not 1) are those it gives
    # the same cells read from a .vtu: the case holds the same polyhedra
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkCellSizeFilter

    from hepsmooth.io.vtk import mesh_to_grid

    size = vtkCellSizeFilter()
    size.SetInputData(mesh_to_grid(dual))
    size.Update()
    expected = vtk_to_numpy(size.GetOutput().GetCellData().GetArray("Volume"))
    np.testing.assert_allclose(np.sort(got["volumes"]), np.sort(expected), rtol=1e-6)
    back = io.read(tmp_path / "dual")
    volumes = back.cell_volumes()[: dual.num_cells]
    assert (volumes > 0).all()
    np.testing.assert_allclose(np.sort(volumes), np.sort(dual.cell_volumes()), rtol=1e-12)


def test_a_failed_write_leaves_no_case_and_the_old_one_intact(tmp_path, monkeypatch):
    io.write(f"{tmp_path / 'case'}/", hex_box())
    before = (polymesh(tmp_path / "case") / "points").read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(ff, "vector_list", broken)
    mesh = io.read(tmp_path / "case")
    for target in (f"{tmp_path / 'new'}/", f"{tmp_path / 'case'}/"):
        with pytest.raises(OSError, match="disk full"):
            io.write(target, mesh.with_points(mesh.points + 1))
    assert not (tmp_path / "new").exists()
    assert (polymesh(tmp_path / "case") / "points").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case"]  # no temporaries left
    assert sorted(p.name for p in (tmp_path / "case" / "constant").iterdir()) == ["polyMesh"]


# --- bad input ---------------------------------------------------------------------------


@pytest.fixture
def case(tmp_path) -> Path:
    io.write(f"{tmp_path / 'case'}/", hex_box(), binary=False)
    return tmp_path / "case"


def _replace_list(path: Path, values) -> None:
    f = ff.read_file(path)
    text = f"{len(values)}\n(\n" + "\n".join(map(str, values)) + "\n)\n"
    path.write_bytes(f.data[: f.start] + text.encode())


def _bad(case: Path, *words: str) -> None:
    with pytest.raises(MeshFileError) as info:
        io.read(case)
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message, message


def test_a_missing_owner_file(case):
    (polymesh(case) / "owner").unlink()
    _bad(case, str(polymesh(case) / "owner"), "no such file")


@pytest.mark.parametrize("binary", [False, True])
def test_truncated_faces(tmp_path, binary):
    io.write(f"{tmp_path / 'case'}/", hex_box(), binary=binary)
    faces = polymesh(tmp_path / "case") / "faces"
    data = faces.read_bytes()
    faces.write_bytes(data[: len(data) * 2 // 3])
    _bad(tmp_path / "case", str(faces), "truncated")


def test_owner_and_faces_disagree(case):
    owner = polymesh(case) / "owner"
    f = ff.read_file(owner)
    labels, _ = ff.read_list(f, f.start, "label", "labels")
    _replace_list(owner, labels[:-5])
    _bad(case, str(owner), f"{len(labels) - 5} owners", f"{len(labels)} faces")


def test_a_face_refers_to_a_missing_point(case):
    faces = polymesh(case) / "faces"
    text = faces.read_bytes()
    at = text.index(b"4(") + 2
    faces.write_bytes(text[:at] + b"999" + text[at + 1 :])
    _bad(case, str(faces), "face 0 refers to point 999", "has 125")


def test_a_neighbour_out_of_order(case):
    neighbour = polymesh(case) / "neighbour"
    f = ff.read_file(neighbour)
    labels, _ = ff.read_list(f, f.start, "label", "labels")
    labels[0] = 0
    _replace_list(neighbour, labels)
    _bad(case, str(neighbour), "owner < neighbour")


def test_patches_that_do_not_cover_the_boundary(case):
    boundary = polymesh(case) / "boundary"
    boundary.write_bytes(boundary.read_bytes().replace(b"nFaces          64", b"nFaces 60"))
    _bad(case, str(boundary), "the patches end at face")


def test_a_directory_that_is_no_case(tmp_path):
    (tmp_path / "empty").mkdir()
    _bad(tmp_path / "empty", "it is a directory", "not an OpenFOAM case")
    (tmp_path / "x.foam").write_bytes(b"")
    _bad(tmp_path / "x.foam", "no OpenFOAM case there")


def test_not_a_foam_file(case):
    (polymesh(case) / "points").write_bytes(b"garbage\n")
    _bad(case, str(polymesh(case) / "points"), "no FoamFile header")


# --- the command line --------------------------------------------------------------------


def test_the_command_line_reads_and_writes_cases(tmp_path, case):
    proc = cli("quality", f"{case}/")
    assert proc.returncode == 0, proc.stderr
    assert "hexahedron" in proc.stdout
    proc = cli("smooth", f"{case}/", f"{tmp_path / 'out'}/", "--quiet")
    assert proc.returncode == 0, proc.stderr
    for name in TOPOLOGY:
        assert filecmp.cmp(polymesh(case) / name, polymesh(tmp_path / "out") / name)
    proc = cli("smooth", str(case / "case.foam"), str(tmp_path / "out.vtu"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert io.read(tmp_path / "out.vtu").num_cells == 64 + 96


def test_the_command_line_says_one_line_for_a_bad_case(tmp_path, case):
    (polymesh(case) / "owner").unlink()
    assert_user_error(cli("quality", str(case)), "owner", "no such file")
    (tmp_path / "plain").mkdir()
    assert_user_error(cli("quality", str(tmp_path / "plain")), "not an OpenFOAM case")
    assert_user_error(cli("smooth", str(tmp_path / "plain"), str(tmp_path / "o.vtu")), "plain")


def test_the_command_line_refuses_to_overwrite_the_input_case(case):
    io.write(case / "case.foam", hex_box())  # owner back
    before = (polymesh(case) / "points").read_bytes()
    for out in (f"{case}/", str(case / "case.foam"), str(polymesh(case))):
        assert_user_error(cli("smooth", str(case), out, "--quiet"), "is the input")
    assert (polymesh(case) / "points").read_bytes() == before
