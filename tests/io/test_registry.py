"""The format registry: missing, corrupt and unsupported files, refused writes, lazy imports."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hepsmooth import io
from hepsmooth.io import MeshFileError
from hepsmooth.mesh import Mesh
from hepsmooth.mesh.generate import honeycomb

from ..helpers import SAMPLE


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no such file"):
        io.read("/nonexistent/x.vtu")


@pytest.mark.parametrize("ext", [".vtu", ".vtk", ".msh", ".npy", ".npz"])
def test_corrupt_files(tmp_path, ext, capfd):
    path = tmp_path / f"bad{ext}"
    path.write_bytes(b"this is not a mesh\n\x00\x01")
    with pytest.raises(MeshFileError, match=f"cannot read {path}"):
        io.read(path)
    assert "ERR" not in capfd.readouterr().err  # VTK's console noise is captured


def test_empty_file_and_directory(tmp_path):
    (tmp_path / "e.vtu").write_bytes(b"")
    with pytest.raises(MeshFileError, match="empty"):
        io.read(tmp_path / "e.vtu")
    (tmp_path / "d.vtu").mkdir()
    with pytest.raises(MeshFileError, match="directory"):
        io.read(tmp_path / "d.vtu")


def test_unsupported_extension(tmp_path):
    (tmp_path / "x.foo").write_text("hello")
    with pytest.raises(MeshFileError, match=r"unsupported file extension \.foo.*\.vtu"):
        io.read(tmp_path / "x.foo")
    with pytest.raises(MeshFileError, match="unsupported file extension"):
        io.write(tmp_path / "y.foo", honeycomb(1, 1, 1))
    assert not (tmp_path / "y.foo").exists()
    assert ".msh" in io.supported_extensions() and ".vtu" in io.supported_extensions(True)


def test_polyhedra_to_msh_refused_without_output(tmp_path):
    path = tmp_path / "h.msh"
    with pytest.raises(MeshFileError, match=r"heptahedron.*\.vtu or \.vtk"):
        io.write(path, honeycomb(1, 1, 1))
    assert list(tmp_path.iterdir()) == []


def test_unstorable_cell_type_refused_without_output(tmp_path):
    m = honeycomb(1, 1, 1)
    with pytest.raises(MeshFileError, match="cannot store pyramid"):
        io.write(tmp_path / "p.inp", Mesh(m.points, [m.blocks[1]]))
    assert list(tmp_path.iterdir()) == []


# -- lazy imports --------------------------------------------------------------------------


def test_import_hepsmooth_does_not_import_vtk():
    modules = "hepsmooth, hepsmooth.io, hepsmooth.mesh.generate, hepsmooth.testing.samples"
    code = (
        f"import sys, {modules};"
        "bad = [m for m in sys.modules if m.startswith(('vtk', 'vtkmodules', 'meshio', 'numba'))];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_reading_and_writing_compile_no_kernel(tmp_path):
    """Reading and writing VTU, legacy VTK and meshio formats never imports a numba kernel."""
    sample = SAMPLE
    code = (
        "import sys, hepsmooth as hs;"
        f"m = hs.read({str(sample)!r});"
        f"[hs.write({str(tmp_path)!r} + '/out' + e, m) for e in ('.vtu', '.vtk')];"
        f"hs.read({str(tmp_path)!r} + '/out.vtk');"
        f"t = hs.Mesh(m.points, [b for b in m.blocks if b.type == 'pyramid']);"
        f"hs.write({str(tmp_path)!r} + '/out.msh', t); hs.read({str(tmp_path)!r} + '/out.msh');"
        "light = ('hepsmooth.kernels', 'hepsmooth.kernels.mesh');"  # records only, no numba
        "bad = [k for k in sys.modules if k.startswith(('numba', 'hepsmooth.kernels'))"
        " and k not in light];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
