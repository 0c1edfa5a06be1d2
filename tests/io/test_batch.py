"""Element batches in .npy/.npz files and their conversion to and from meshes."""

from __future__ import annotations

import numpy as np
import pytest

from hepsmooth import io
from hepsmooth.elements import regular_pyramid
from hepsmooth.io import MeshFileError
from hepsmooth.mesh import Mesh
from hepsmooth.mesh.generate import honeycomb


@pytest.mark.parametrize("ext", [".npy", ".npz"])
def test_batch_round_trip(tmp_path, ext):
    X = regular_pyramid(6) + np.random.default_rng(0).random((5, 7, 3))
    io.write(tmp_path / f"b{ext}", X)
    Y = io.read(tmp_path / f"b{ext}")
    np.testing.assert_array_equal(X, Y)
    assert Y.shape == (5, 7, 3)


def test_npz_keys(tmp_path):
    X = np.random.default_rng(0).random((3, 7, 3))
    np.savez(tmp_path / "one.npz", anything=X)
    np.testing.assert_array_equal(io.read(tmp_path / "one.npz"), X)
    np.savez(tmp_path / "two.npz", elements=X, other=X[:1])
    np.testing.assert_array_equal(io.read(tmp_path / "two.npz"), X)
    np.savez(tmp_path / "bad.npz", a=X, b=X)
    with pytest.raises(MeshFileError, match="'elements' or a single array"):
        io.read(tmp_path / "bad.npz")
    np.save(tmp_path / "shape.npy", np.zeros((3, 7)))
    with pytest.raises(MeshFileError, match="shape"):
        io.read(tmp_path / "shape.npy")


def test_batch_and_mesh_conversions(tmp_path):
    m = honeycomb(2, 1, 1)
    hep = Mesh(m.points, [m.blocks[0]])
    io.write(tmp_path / "h.npy", hep)
    np.testing.assert_array_equal(io.read(tmp_path / "h.npy"), hep.elements())
    with pytest.raises(MeshFileError, match="one pyramid-family cell type"):
        io.write(tmp_path / "m.npy", m)
    assert not (tmp_path / "m.npy").exists()
    io.write(tmp_path / "h.vtu", hep.elements())  # a batch to a mesh format
    assert io.read(tmp_path / "h.vtu").num_cells == 2
