"""Round-trip fidelity (issue 12): the output keeps the input's version, encoding, point
dtype, tags and entity information; outputs that would lose cells are refused before work.

Files are written by gmsh itself and judged by gmsh (``gmsh.open``, its entities and
boundaries), VTK and meshio: the format's own tools, not hepsmooth's reader.
"""

from __future__ import annotations

import os

import meshio
import numpy as np
import pytest

import hepsmooth as hs

from ..helpers import SAMPLE, assert_user_error, run


def gmsh_box(path, version: float, binary: bool, physical: bool) -> None:
    """A tet box (with its surface triangles) written by gmsh."""
    import gmsh

    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("box")
        gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1)
        gmsh.model.occ.synchronize()
        if physical:
            gmsh.model.addPhysicalGroup(3, [1], 7)
            gmsh.model.addPhysicalGroup(2, [1, 2, 3, 4, 5, 6], 8)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.3)
        gmsh.model.mesh.generate(3)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.option.setNumber("Mesh.Binary", int(binary))
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def gmsh_opens(path) -> dict:
    """What gmsh sees in ``path``: node count, element counts by type, volumes' boundaries."""
    import gmsh

    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        types, tags, _ = gmsh.model.mesh.getElements()
        volumes = gmsh.model.getEntities(3)
        return {
            "nodes": len(gmsh.model.mesh.getNodes()[0]),
            "elements": {int(t): len(e) for t, e in zip(types, tags, strict=True)},
            "boundary": len(gmsh.model.getBoundary(volumes[:1], oriented=False)),
            "physical": sorted(gmsh.model.getPhysicalGroups()),
        }
    finally:
        gmsh.finalize()


def msh_header(path) -> tuple[str, str]:
    lines = open(path, "rb").read(64).split(b"\n")
    version, file_type = lines[1].split()[:2]
    return version.decode(), file_type.decode()


@pytest.mark.parametrize(
    ("version", "binary", "physical"),
    [(2.2, False, True), (2.2, True, False), (4.1, False, True), (4.1, True, True)],
)
def test_msh_is_written_back_as_gmsh_wrote_it(tmp_path, version, binary, physical):
    src, out = tmp_path / "in.msh", tmp_path / "out.msh"
    gmsh_box(src, version, binary, physical)
    before = gmsh_opens(src)
    mesh = hs.read(src)
    hs.write(out, hs.smooth_mesh(mesh, "getme-simultaneous"))
    assert msh_header(out) == (f"{version:.1f}", str(int(binary)))
    after = gmsh_opens(out)
    assert after["elements"] == before["elements"] and after["nodes"] == before["nodes"]
    assert after["physical"] == before["physical"]
    if version == 4.1:  # entity information intact: the volume still has its 6 faces
        assert after["boundary"] == before["boundary"] == 6
    back = meshio.read(out)
    for name in ("gmsh:physical", "gmsh:geometrical"):
        if name in mesh.cell_data:
            got = [np.asarray(a) for a in back.cell_data[name]]
            want = [np.asarray(a) for a in mesh.cell_data[name]]
            assert [g.tolist() for g in got] == [w.tolist() for w in want]


def test_bounding_entities_keep_their_signs(tmp_path):
    src = tmp_path / "in.msh"
    gmsh_box(src, 4.1, False, True)
    original = meshio.read(src).cell_sets["gmsh:bounding_entities"]
    assert any((np.asarray(b) < 0).any() for b in original if b is not None and len(b))
    kept = hs.read(src).cell_sets["gmsh:bounding_entities"]
    assert [np.asarray(b).tolist() for b in kept] == [np.asarray(b).tolist() for b in original]


def test_msh_41_without_physical_groups_becomes_22_with_a_warning(tmp_path):
    src, out = tmp_path / "in.msh", tmp_path / "out.msh"
    gmsh_box(src, 4.1, False, False)  # the gmsh Python API's default: no physical group
    with pytest.warns(UserWarning, match="written as msh 2.2"):
        hs.write(out, hs.read(src))
    assert msh_header(out) == ("2.2", "0")
    assert gmsh_opens(out)["elements"] == gmsh_opens(src)["elements"]


def test_legacy_vtk_keeps_an_old_version_and_ascii(tmp_path):
    import gmsh

    src, out = tmp_path / "in.vtk", tmp_path / "out.vtk"
    gmsh_box(tmp_path / "box.msh", 4.1, False, True)
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(tmp_path / "box.msh"))
        gmsh.write(str(src))  # gmsh's legacy VTK: version 2.0, ASCII
    finally:
        gmsh.finalize()
    assert b"DataFile Version 2.0" in src.read_bytes()[:64]
    mesh = hs.read(src)
    hs.write(out, mesh)
    head = out.read_bytes()[:80].split(b"\n")
    assert b"Version 4.2" in head[0] and head[2].strip() == b"ASCII"  # the oldest VTK writes
    back = meshio.read(out)  # meshio reads 4.2 (not VTK's default 5.1)
    np.testing.assert_array_equal(back.cells_dict["tetra"], mesh.cells("tetra"))


def _tet_box():
    from hepsmooth.testing.samples import layered_block

    m = layered_block(2, ("tetra", "tetra"))
    return m.points, m.blocks


def test_float32_points_stay_float32(tmp_path):
    import pyvista as pv

    grid = pv.read(SAMPLE)
    grid.points = np.asarray(grid.points, dtype=np.float32)
    src, out = tmp_path / "in.vtu", tmp_path / "out.vtu"
    grid.save(src)
    hs.write(out, hs.smooth_mesh(hs.read(src), "getme-simultaneous"))
    assert pv.read(out).points.dtype == np.float32
    hs.write(out, hs.read(src), points_dtype="float64")
    assert pv.read(out).points.dtype == np.float64


def test_a_vtu_without_polyhedra_is_one_meshio_reads(tmp_path):
    out = tmp_path / "tets.vtu"
    hs.write(out, hs.Mesh(*_tet_box()))
    assert len(meshio.read(out).cells_dict["tetra"]) == len(_tet_box()[1][0].cells)


def test_cli_encoding_options(tmp_path):
    src = tmp_path / "in.msh"
    gmsh_box(src, 4.1, True, True)
    proc = run("smooth", "in.msh", "out.msh", "--ascii", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert msh_header(tmp_path / "out.msh") == ("4.1", "0")
    proc = run("smooth", "in.msh", "out.mesh", "--output-format", "gmsh22", "--quiet",
               cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert msh_header(tmp_path / "out.mesh")[0] == "2.2"
    proc = run("smooth", "in.msh", "o.vtu", "--output-format", "nope", cwd=tmp_path)
    assert_user_error(proc, "unknown output format", "nope")


@pytest.mark.parametrize("output", ["out.stl", "out.obj", "out.ply"])
def test_a_volume_mesh_into_a_surface_format_is_refused_before_work(tmp_path, output):
    src = tmp_path / "in.msh"
    gmsh_box(src, 4.1, False, True)
    proc = run("smooth", "in.msh", output, cwd=tmp_path)
    assert_user_error(proc, output, "surfaces only", "hepsmooth surface")
    assert "iteration" not in proc.stderr  # refused before smoothing started
    assert not (tmp_path / output).exists()


def test_heptahedra_into_msh_are_refused_before_work(tmp_path):
    proc = run("smooth", str(SAMPLE), str(tmp_path / "out.msh"))
    assert_user_error(proc, "out.msh", "heptahedron")
    assert "iteration" not in proc.stderr
    assert not list(tmp_path.iterdir())


def test_cli_warnings_are_one_line(tmp_path):
    gmsh_box(tmp_path / "in.msh", 4.1, False, False)
    proc = run("smooth", "in.msh", "out.msh", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines == [ln for ln in lines if ln.startswith("hepsmooth smooth: warning: ")]
    assert any("written as msh 2.2" in ln for ln in lines)
    assert "UserWarning" not in proc.stderr and "Appending zeros" not in proc.stdout


def test_xdmf_with_hdf5_heavy_data_stays_so(tmp_path):
    box = hs.Mesh(*_tet_box())
    box.point_data = {"temperature": np.linspace(0.0, 1.0, box.num_points)}
    src = tmp_path / "in.xdmf"
    meshio.write(src, hs.to_meshio(box))  # meshio's default: data in in.h5
    assert (tmp_path / "in.h5").exists()
    out = tmp_path / "out.xdmf"
    hs.write(out, hs.read(src))
    assert b'Format="HDF"' in out.read_bytes() and (tmp_path / "out.h5").exists()
    back = meshio.read(out)  # the format's reader follows the .xdmf to its .h5
    np.testing.assert_array_equal(back.cells_dict["tetra"], box.cells("tetra"))
    np.testing.assert_array_equal(back.point_data["temperature"], box.point_data["temperature"])
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    assert leftovers == ["in.h5", "in.xdmf", "out.h5", "out.xdmf"]
    hs.write(tmp_path / "inline.xdmf", hs.read(src), binary=False)  # --ascii: inline XML
    assert b'Format="XML"' in (tmp_path / "inline.xdmf").read_bytes()
    assert not (tmp_path / "inline.h5").exists()


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0,
    reason="root may write into a read-only directory: the check cannot be observed",
)
def test_an_unwritable_output_directory_is_refused_before_work(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        proc = run("smooth", str(SAMPLE), str(locked / "out.vtu"))
        assert_user_error(proc, "locked", "not writable")
        assert "iteration" not in proc.stderr
    finally:
        locked.chmod(0o755)
