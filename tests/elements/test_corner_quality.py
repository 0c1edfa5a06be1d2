"""Corner quality of hexahedra, wedges and square pyramids (docs/spec.md §4.2) against Verdict.

Verdict's hexahedron ``shape`` is the minimum over the 8 corners of ``3 det(J)^(2/3) /
||J||_F^2`` (the unit cube's corners need no target matrix): the NumPy reference's
per-corner values must reproduce it to 1e-12, and the kernels' harmonic mean must match the
reference. Verdict's wedge and pyramid ``shape`` are other metrics (measured: they disagree
with any per-corner mean ratio), so those types are checked against an independent
derivation instead: an affine image ``A`` of the regular cell has ``3 det(A)^(2/3) / ||A||^2``
at every corner.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.testing import reference_mesh as rm

from ..helpers import vtk_quality

CORNER_TYPES = ("pyramid", "wedge", "hexahedron")


def batch_mesh(name: str, X: np.ndarray) -> hs.Mesh:
    m, k = X.shape[:2]
    return hs.Mesh(X.reshape(-1, 3), [hs.CellBlock(name, np.arange(m * k).reshape(m, k))])


def perturbed(name: str, n: int, scale: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = CELL_TYPES[name].ideal(1.0)
    return X + scale * rng.standard_normal((n, *X.shape))


def affine_images(name: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(cells (n, k, 3), maps (n, 3, 3))``: random positive affine images of the ideal cell."""
    rng = np.random.default_rng(seed)
    A = np.eye(3) + 0.4 * rng.standard_normal((n, 3, 3))
    A[np.linalg.det(A) < 0, :, 0] *= -1
    X = CELL_TYPES[name].ideal(1.0) @ np.swapaxes(A, 1, 2) + rng.standard_normal((n, 1, 3))
    return X, A


def test_hex_corner_values_are_verdicts_hex_shape():
    X = np.concatenate(
        [perturbed("hexahedron", 300, 0.12, 1), perturbed("hexahedron", 100, 0.3, 2)]
    )
    per_corner = rm.corner_mean_ratios(X, "hexahedron")
    assert (per_corner == 0).any(axis=1).sum() > 5  # some folded corners are in the sample
    verdict = vtk_quality(batch_mesh("hexahedron", X), "Shape")["hexahedron"]
    np.testing.assert_allclose(per_corner.min(axis=1), verdict, rtol=0, atol=1e-12)


def test_hex_kernel_equals_verdict_on_parallelepipeds():
    """Every corner of a parallelepiped is the same: harmonic mean = minimum = Verdict."""
    X, _ = affine_images("hexahedron", 200, 3)
    got = hs.cell_quality(batch_mesh("hexahedron", X))["hexahedron"].quality
    verdict = vtk_quality(batch_mesh("hexahedron", X), "Shape")["hexahedron"]
    np.testing.assert_allclose(got, verdict, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", CORNER_TYPES)
def test_affine_images_of_the_ideal_cell_score_the_maps_mean_ratio(name):
    X, A = affine_images(name, 100, 4)
    frob2 = (A * A).sum(axis=(1, 2))
    expected = 3.0 * np.linalg.det(A) ** (2.0 / 3.0) / frob2
    got = hs.cell_quality(batch_mesh(name, X))[name].quality
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    per_corner = rm.corner_mean_ratios(X, name)
    np.testing.assert_allclose(per_corner, np.repeat(expected[:, None], per_corner.shape[1], 1))


@pytest.mark.parametrize("name", CORNER_TYPES)
def test_kernel_is_the_harmonic_mean_of_the_corners(name):
    X = perturbed(name, 400, 0.22, 5)
    got = hs.cell_quality(batch_mesh(name, X))[name]
    per_corner = rm.corner_mean_ratios(X, name)
    folded = (per_corner <= 0).any(axis=1)
    assert 0 < folded.sum() < len(X)
    assert (got.quality[folded] == 0).all() and not got.valid[folded].any()
    m = per_corner[~folded]
    harmonic = m.shape[1] / (1.0 / m).sum(axis=1)
    np.testing.assert_allclose(got.quality[~folded], harmonic, rtol=0, atol=1e-12)
    assert (m.min(axis=1) - 1e-12 <= harmonic).all() and (harmonic <= m.mean(axis=1) + 1e-12).all()


@pytest.mark.parametrize("name", CORNER_TYPES)
def test_corner_quality_ignores_rotation_scale_and_translation(name):
    X = perturbed(name, 50, 0.1, 6)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    Y = 3.5 * X @ R.T + np.array([10.0, -4.0, 2.0])
    q = hs.cell_quality(batch_mesh(name, X))[name].quality
    np.testing.assert_allclose(hs.cell_quality(batch_mesh(name, Y))[name].quality, q, atol=1e-12)


def test_a_folded_hex_corner_scores_zero_where_the_old_measure_saw_a_good_cell():
    """One node pulled inwards past its corner's plane: Verdict's scaled Jacobian is negative,
    the old decomposition measure still scores it well; the corner quality says 0, invalid."""
    X = CELL_TYPES["hexahedron"].ideal(1.0).copy()
    X[6] = [0.6, 0.6, 0.6]  # behind the plane x + y + z = 2 of its neighbours 5, 7, 2
    mesh = batch_mesh("hexahedron", X[None])
    assert vtk_quality(mesh, "ScaledJacobian")["hexahedron"][0] < 0
    old, old_valid = rm.decomposition_quality(X[None], "hexahedron")
    assert old_valid[0] and old[0] > 0.5
    got = hs.cell_quality(mesh)["hexahedron"]
    assert got.quality[0] == 0 and not got.valid[0]
