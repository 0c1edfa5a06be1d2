"""The cell tables of hepsmooth.elements.cells (docs/spec.md §4): faces, VTK ids, q_max.

Also the tet decompositions of each type and that no shape beats its q_max.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES, TYPE_NAMES, WEDGE_BEST_HEIGHT
from hepsmooth.io.vtk_types import VTK_POLYHEDRON, name_of_vtk_id, vtk_id_of
from hepsmooth.mesh import cell_quality
from hepsmooth.testing import reference_mesh as rm

from ..helpers import (
    VTK_CLASSES,
    outward,
    rotation_canonical,
    single_cell_mesh,
    vtk_reference_cell,
)

# --- faces and VTK ids -----------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(VTK_CLASSES))
def test_faces_are_vtks_faces_in_vtks_orientation(name):
    pts, vtk_faces = vtk_reference_cell(name)
    ours = CELL_TYPES[name].faces
    assert sorted(map(rotation_canonical, ours)) == sorted(map(rotation_canonical, vtk_faces))
    assert all(outward(pts, ours))


@pytest.mark.parametrize("name", ["tetra", "pyramid", "penta_pyramid", "heptahedron"])
def test_pyramid_family_faces_outward_on_positive_element(name):
    t = CELL_TYPES[name]
    X = regular_pyramid(t.pyramid_base, 1.0, 0.9)
    assert hs.volume(X) > 0
    assert all(outward(X, t.faces))
    assert t.faces[0][0] == 0 and len(t.faces[0]) == t.pyramid_base  # reversed base first


def test_table_ids_and_sizes():
    expect = {"tetra": (4, 10), "pyramid": (5, 14), "wedge": (6, 13), "hexahedron": (8, 12)}
    expect["heptahedron"] = (7, VTK_POLYHEDRON)
    expect |= {"penta_prism": (10, 15), "hexa_prism": (12, 16), "penta_pyramid": (6, 42)}
    assert {k: (t.num_nodes, vtk_id_of(k)) for k, t in CELL_TYPES.items()} == expect
    polyhedral = {k for k, t in CELL_TYPES.items() if t.polyhedral}
    assert polyhedral == {k for k, (_, i) in expect.items() if i == VTK_POLYHEDRON}
    assert name_of_vtk_id(12) == "hexahedron" and vtk_id_of("heptahedron") == 42
    assert name_of_vtk_id(5) == "triangle" and vtk_id_of("triangle") == 5
    assert vtk_id_of(name_of_vtk_id(200)) == 200  # unknown ids round-trip
    with pytest.raises(ValueError, match="no VTK cell type"):
        vtk_id_of("banana")


# --- decompositions and q_max ---------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "tets", "virtual", "images", "edges"),
    [
        ("tetra", 1, 0, 1, 6),
        ("pyramid", 4, 1, None, 8),
        ("wedge", 14, 4, 5, 9),
        ("hexahedron", 24, 7, 6, 12),
        ("heptahedron", 6, 1, None, 12),
        ("penta_pyramid", 5, 1, None, 10),
        ("penta_prism", 30, 8, None, 15),  # 5 quads x 4 + 2 pentagons x 5; 7 faces + cell
        ("hexa_prism", 36, 9, None, 18),
    ],
)
def test_decomposition_tables(name, tets, virtual, images, edges):
    d = CELL_TYPES[name].decomposition
    assert d.tets.shape == (tets, 4)
    assert int((d.virtual_sizes > 0).sum()) == virtual
    if images is not None:
        assert (d.images == images).all()
    assert len(CELL_TYPES[name].edges) == edges
    # every tet of the best-shaped (positive, convex) cell is positive
    T = rm.extended(CELL_TYPES[name].best(1.0)[None], name)[0][d.tets]
    det = np.linalg.det(T[:, 1:] - T[:, :1])
    assert (det > 0).all()


def test_pyramid_family_uses_bdame():
    from hepsmooth.elements.pyramids import pyramid_decomposition

    assert CELL_TYPES["pyramid"].decomposition is pyramid_decomposition(4)
    assert CELL_TYPES["heptahedron"].decomposition is pyramid_decomposition(6)
    assert CELL_TYPES["penta_pyramid"].decomposition is pyramid_decomposition(5)


def _q(name: str, X: np.ndarray) -> float:
    """The raw decomposition mean ratio (what q_max normalises; not the corner quality)."""
    return float(rm.decomposition_quality(X[None], name)[0][0]) * CELL_TYPES[name].q_max


def test_q_max_recomputed():
    """Q_MAX: the best mean ratio of each type under its decomposition (docs/spec.md §4)."""
    assert _q("tetra", CELL_TYPES["tetra"].best(1.0)) == pytest.approx(1.0, abs=1e-14)
    assert _q("hexahedron", CELL_TYPES["hexahedron"].best(1.0)) == pytest.approx(0.8, abs=1e-14)
    families = {
        "pyramid": lambda h: regular_pyramid(4, circumradius=1.0, height=h),
        "heptahedron": lambda h: regular_pyramid(6, circumradius=1.0, height=h),
        "penta_pyramid": lambda h: regular_pyramid(5, circumradius=1.0, height=h),
        "wedge": lambda h: CELL_TYPES["wedge"].best(1.0) * [1.0, 1.0, h / WEDGE_BEST_HEIGHT],
        "penta_prism": lambda h: CELL_TYPES["penta_prism"].ideal(1.0) * [1.0, 1.0, h],
        "hexa_prism": lambda h: CELL_TYPES["hexa_prism"].ideal(1.0) * [1.0, 1.0, h],
    }
    for name, shape in families.items():
        r = minimize_scalar(
            lambda h, n=name, f=shape: -_q(n, f(h)),
            bounds=(0.4, 1.8),
            method="bounded",
            options={"xatol": 1e-10},
        )
        assert -r.fun == pytest.approx(CELL_TYPES[name].q_max, abs=1e-12), name
    assert minimize_scalar(
        lambda h: -_q("pyramid", families["pyramid"](h)), bounds=(0.4, 1.6), method="bounded"
    ).x == pytest.approx(1.0, abs=1e-4)  # all eight edges equal
    from hepsmooth.elements.cells import PENTA_PYRAMID_BEST_HEIGHT

    assert minimize_scalar(
        lambda h: -_q("penta_pyramid", families["penta_pyramid"](h)),
        bounds=(0.4, 1.6),
        method="bounded",
        options={"xatol": 1e-10},
    ).x == pytest.approx(PENTA_PYRAMID_BEST_HEIGHT, abs=1e-6)


@pytest.mark.parametrize("name", [n for n in CELL_TYPES if n != "tetra"])
def test_no_shape_beats_q_max(name):
    """Free optimisation over all node coordinates, from a perturbed best cell."""
    X0 = CELL_TYPES[name].best(1.0) + 0.05 * np.random.default_rng(1).standard_normal(
        CELL_TYPES[name].best(1.0).shape
    )
    r = minimize(lambda x: -_q(name, x.reshape(-1, 3)), X0.ravel(), method="BFGS")
    assert -r.fun <= CELL_TYPES[name].q_max + 1e-9
    assert -r.fun == pytest.approx(CELL_TYPES[name].q_max, abs=1e-6)


@pytest.mark.parametrize("name", TYPE_NAMES)
def test_ideal_cells_have_normalized_quality_one(name):
    cq = cell_quality(single_cell_mesh(name, CELL_TYPES[name].ideal(2.5)))[name]
    assert cq.valid.all()
    assert cq.quality[0] == pytest.approx(1.0, abs=1e-12)
