"""The decomposition GETMe ``hepsmooth.transform(H, "decomposition")`` against the NumPy reference.

docs/spec.md §1.4; reference: ``hepsmooth.testing.reference.decomposition_transform``.
"""

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.testing import reference as ref
from hepsmooth.testing.samples import mixed_elements

from ..helpers import close

NS = (3, 4, 5, 6, 8)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("N", [0, 1, 37])
def test_bdame(n, N):
    X = mixed_elements(n, N, 10 * n + N)
    for sigma in (0.0, 0.1, 0.5, 0.78):
        got = hs.transform(X, "decomposition", sigma=sigma)
        assert got.shape == X.shape
        close(got, ref.decomposition_transform(X, sigma), 1e-12)


@pytest.mark.parametrize("n", NS)
def test_bdame_single_and_float32(n):
    X = mixed_elements(n, 5, 100 + n)
    single = hs.transform(X[2], "decomposition", sigma=0.5)
    assert single.shape == (n + 1, 3)
    close(single, ref.decomposition_transform(X[2:3], 0.5)[0], 1e-12)
    X32 = X.astype(np.float32)
    got = hs.transform(X32, "decomposition", sigma=0.5)
    assert got.dtype == np.float32
    close(got, ref.decomposition_transform(X32, 0.5), 1e-4)


def test_bdame_sigma_zero_is_identity_on_base_average():
    """σ = 0: base nodes and apex are their own images' mean, i.e. unchanged."""
    X = mixed_elements(6, 9, 3)
    close(hs.transform(X, "decomposition", sigma=0.0), X, 1e-14)


def test_bdame_degenerate_tet_face():
    """A collapsed base edge gives zero normals in some tets: finite output, no move there."""
    X = regular_pyramid(6)[None].copy()
    X[0, 2] = X[0, 1]
    got = hs.transform(X, "decomposition", sigma=0.5)
    assert np.isfinite(got).all()
    close(got, ref.decomposition_transform(X, 0.5), 1e-12)
