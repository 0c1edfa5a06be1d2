"""Independent oracle: VTK/Verdict's tet "shape" metric is the mean ratio (docs/spec.md §2.3)."""

from __future__ import annotations

import numpy as np

import hepsmooth as hs
from hepsmooth.testing.samples import noisy_pyramids
from hepsmooth.testing.vtk_oracle import vtk_tet_shape


def test_mean_ratio_equals_vtk_shape_on_bdame_tets():
    H = noisy_pyramids(2000, seed=21)
    T = hs.decompose(H).reshape(-1, 4, 3)
    ours = hs.tet_mean_ratio(T)
    positive = ours > 0  # VTK scores inverted tets differently (we give 0)
    assert positive.mean() > 0.9
    np.testing.assert_allclose(ours[positive], vtk_tet_shape(T)[positive], rtol=1e-12, atol=1e-14)
    # the element mean ratio is the mean over its six tets
    np.testing.assert_allclose(
        hs.mean_ratio(H), hs.tet_mean_ratio(T).reshape(-1, 6).mean(axis=1), rtol=1e-14
    )
