"""Mesh cell quality (hepsmooth.mesh.cell_quality) against the element API and NumPy reference."""

from __future__ import annotations

import numpy as np

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh import cell_quality
from hepsmooth.testing import reference_mesh as rm

from ..helpers import single_cell_mesh


def test_cell_quality_matches_element_api(sample):
    """Heptahedra: the mesh quality is the element API's BDAMe mean ratio; square pyramids
    are measured at their corners in a mesh, the element API keeps BDAMe (docs/spec.md §4.2)."""
    cq = cell_quality(sample)
    assert set(cq) == {"pyramid", "heptahedron"}
    for name, c in cq.items():
        X = sample.elements(name)
        q = c.quality if name == "heptahedron" else rm.decomposition_quality(X, name)[0]
        np.testing.assert_allclose(
            q * CELL_TYPES[name].q_max, hs.mean_ratio(X), rtol=0, atol=1e-14
        )
        if name == "pyramid":
            np.testing.assert_allclose(c.quality, rm.quality(X, name)[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(c.energy, hs.energy(X), rtol=0, atol=1e-14)
        assert (c.valid == hs.valid(X)).all()
        s = c.stats()
        assert s.count == len(X) and s.invalid == 0 and s.min <= s.mean <= s.max
        assert s.energy_min <= s.energy_mean <= s.energy_max


def test_cell_quality_matches_reference(mixed):
    cq = cell_quality(mixed)
    assert set(cq) == {"tetra", "pyramid", "wedge", "hexahedron"}
    for name, c in cq.items():
        X = mixed.elements(name)
        q, ok = rm.quality(X, name)
        np.testing.assert_allclose(c.quality, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.energy, rm.energy(X, name), rtol=0, atol=1e-12)
        assert (c.valid == ok).all()


def test_inverted_cell_is_invalid():
    X = CELL_TYPES["hexahedron"].best(1.0)
    X[6] = [0.2, 0.2, 0.2]  # pull a corner through the cell
    cq = cell_quality(single_cell_mesh("hexahedron", X))["hexahedron"]
    assert not cq.valid[0]
