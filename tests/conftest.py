"""Shared fixtures: the regular hexagonal pyramid, the shipped sample mesh, a mixed block."""

from __future__ import annotations

import numpy as np
import pytest

from hepsmooth.elements import regular_pyramid
from hepsmooth.io import read
from hepsmooth.mesh import Mesh
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.testing.samples import layered_block

from .helpers import SAMPLE

#: The layers of the mixed block, from z = 0.
MIXED_LAYERS = ("hexahedron", "transition", "tetra", "wedge")


@pytest.fixture
def hexpyr() -> np.ndarray:
    return regular_pyramid(6)


@pytest.fixture(scope="module")
def sample() -> Mesh:
    """The shipped distorted honeycomb (data/honeycomb_distorted.vtu)."""
    return read(SAMPLE)


@pytest.fixture(scope="module")
def mixed() -> Mesh:
    """A distorted conforming block of hexahedra, pyramids, tets and wedges."""
    return distort_interior(layered_block(4, MIXED_LAYERS), 0.35, seed=2)
