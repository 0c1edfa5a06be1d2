"""Bad input files get one clear line naming the file (issue 12, item 8), and mutated real
files never crash the reader with a traceback or hang it (a hypothesis fuzz test).
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from contextlib import contextmanager

import meshio
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hepsmooth as hs
from hepsmooth.io import MeshFileError
from hepsmooth.testing.samples import layered_block

from ..helpers import SAMPLE, assert_user_error, mutated, read_or_one_line, run


def test_random_bytes_as_npy_do_not_mention_pickles(tmp_path):
    path = tmp_path / "noise.npy"
    path.write_bytes(np.random.default_rng(0).bytes(400))
    with pytest.raises(MeshFileError, match=r"noise\.npy") as err:
        hs.read(path)
    assert "pickle" not in str(err.value)


def test_an_npy_header_cut_inside_its_dict_is_a_file_error(tmp_path):
    """Found by the mutation test below: NumPy's header parser ends in the tokenizer."""
    import struct

    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (2, 7, 3"
    header += b" " * (117 - len(header)) + b"\n"
    path = tmp_path / "cut.npy"
    path.write_bytes(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + bytes(336))
    with pytest.raises(MeshFileError, match="not a valid NumPy file"):
        hs.read(path)


def test_an_empty_tetgen_ele_is_refused_not_hung(tmp_path):
    (tmp_path / "x.node").write_text("4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n")
    (tmp_path / "x.ele").write_text("")
    proc = subprocess.run(
        [sys.executable, "-m", "hepsmooth", "quality", "x.node"],
        cwd=tmp_path, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert_user_error(proc, "x.node", "x.ele")


def test_avs_ucd_in_an_inp_file_is_read_as_avs(tmp_path):
    mesh = layered_block(2, ("tetra",))
    meshio.write(tmp_path / "m.avs", hs.to_meshio(mesh), file_format="avsucd")
    shutil.copy(tmp_path / "m.avs", tmp_path / "m.inp")
    back = hs.read(tmp_path / "m.inp")
    np.testing.assert_array_equal(back.cells("tetra"), mesh.cells("tetra"))


def test_a_corrupt_med_file_is_named(tmp_path):
    pytest.importorskip("h5py")
    path = tmp_path / "broken.med"
    path.write_bytes(b"not an hdf5 file" * 20)
    proc = run("quality", str(path))
    assert_user_error(proc, "broken.med")


def test_infinite_coordinates_get_the_non_finite_message(tmp_path):
    pv = pytest.importorskip("pyvista")
    grid = pv.ImageData(dimensions=(3, 3, 3)).cast_to_unstructured_grid()
    pts = np.asarray(grid.points).copy()
    pts[5] = np.inf
    grid.points = pts
    grid.save(tmp_path / "inf.vtu")
    proc = run("quality", str(tmp_path / "inf.vtu"))
    assert_user_error(proc, "1 point with non-finite coordinates")
    assert "InformationKey" not in proc.stderr


# --- fuzzing -------------------------------------------------------------------------------


@contextmanager
def time_limit(seconds: int):
    """Fail instead of hanging: SIGALRM after ``seconds``."""

    def alarm(signum, frame):
        raise TimeoutError(f"the reader hung for {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


FUZZ_FORMATS = (".vtu", ".vtk", ".msh", ".xdmf", ".inp", ".mesh", ".med", ".vol", ".npy")


@pytest.fixture(scope="module")
def real_files(tmp_path_factory):
    """One small real file per format, as hepsmooth's writers (VTK, meshio, NumPy) make it."""
    d = tmp_path_factory.mktemp("fuzz")
    mesh = layered_block(2, ("hexahedron", "tetra"))
    files = {}
    for ext in FUZZ_FORMATS:
        path = d / f"m{ext}"
        hs.write(path, hs.read(SAMPLE).elements() if ext == ".npy" else mesh)
        files[ext] = path.read_bytes()
    return files


MUTATIONS = st.sampled_from(["truncate", "flip", "zero"])


@pytest.mark.filterwarnings("ignore::UserWarning")  # VTK notes about a mutated file
@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    ext=st.sampled_from(FUZZ_FORMATS),
    how=MUTATIONS,
    where=st.floats(0.0, 1.0),
    length=st.integers(1, 64),
    seed=st.integers(0, 2**16),
)
def test_mutated_files_give_a_clear_error_or_a_mesh(real_files, tmp_path, ext, how, where,
                                                    length, seed):  # fmt: skip
    path = tmp_path / f"fuzz{ext}"
    path.write_bytes(mutated(real_files[ext], how, where, length, seed))
    with time_limit(20):
        got = read_or_one_line(path)
    assert got is None or isinstance(got, (hs.Mesh, np.ndarray))
