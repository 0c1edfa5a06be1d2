"""The 2-D gmsh builders of issue 28 (``hepsmooth.testing.gmsh_meshes``): planar polygon
meshes and surface meshes, 2-D cells only, jittered within the plane or the exact surface."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gmsh")

from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.testing import gmsh_meshes as gm

PLANAR_TYPES = {"triangle": {"triangle"}, "quad": {"quad"}, "mixed": {"triangle", "quad"}}


def _no_volume_cells(mesh) -> None:
    assert not [t for t in mesh.cell_types if t in CELL_TYPES]
    assert set(mesh.cell_types) <= {"triangle", "quad"}


def _invalid(mesh) -> int:
    return sum(
        int((gm.planar_signed_areas(mesh.points, b.cells) <= 0).any(axis=1).sum())
        for b in mesh.blocks
    )


def _diagonal(mesh) -> float:
    return float(np.linalg.norm(np.ptp(mesh.points, axis=0)))


@pytest.mark.parametrize("kind", sorted(PLANAR_TYPES))
def test_plate_with_holes_is_planar_2d_and_valid(kind):
    mesh = gm.plate_with_holes_2d(kind, h=0.2)
    assert set(mesh.cell_types) == PLANAR_TYPES[kind]
    _no_volume_cells(mesh)
    assert np.all(mesh.points[:, 2] == 0.0)
    assert _invalid(mesh) == 0
    # every node is used by a cell, and inside the plate
    used = np.unique(np.concatenate([b.cells.ravel() for b in mesh.blocks]))
    assert len(used) == mesh.num_points
    assert mesh.points[:, 0].min() == 0.0 and mesh.points[:, 0].max() == 2.0
    # the same size gives the same mesh
    again = gm.plate_with_holes_2d(kind, h=0.2)
    assert np.array_equal(again.points, mesh.points)


def test_plate_counts_at_h_01():
    counts = {k: [len(b) for b in gm.plate_with_holes_2d(k, h=0.1).blocks] for k in PLANAR_TYPES}
    assert counts == {"triangle": [461], "quad": [204], "mixed": [218, 133]}


@pytest.mark.parametrize("kind", ["triangle", "quad"])
def test_plate_jitter_moves_interior_nodes_only(kind):
    base = gm.plate_with_holes_2d(kind, h=0.15)
    moved = gm.plate_with_holes_2d(kind, h=0.15, jitter=0.25, seed=3)
    inside = base.point_data["gmsh:dim_tags"][:, 0] == 2
    step = np.linalg.norm(moved.points - base.points, axis=1)
    assert np.all(step[~inside] == 0.0)
    assert np.all(step[inside] > 0.0)
    assert np.all(moved.points[:, 2] == 0.0)
    for b in base.blocks:
        assert np.array_equal(b.cells, moved.cells(b.type))
    assert _invalid(moved) == 0  # a quarter edge keeps every cell valid
    other = gm.plate_with_holes_2d(kind, h=0.15, jitter=0.25, seed=4)
    assert not np.array_equal(other.points, moved.points)


def test_tangled_quads_have_a_few_inverted_cells():
    mesh = gm.plate_with_holes_2d("quad", h=0.1, tangle=3)
    assert set(mesh.cell_types) == {"quad"}
    assert 3 <= _invalid(mesh) <= 12


def test_random_quad_square():
    mesh = gm.random_quad_square(10, seed=0)
    assert mesh.cell_types == ["quad"] and mesh.num_cells == 100 and mesh.num_points == 121
    assert np.all(mesh.points[:, 2] == 0.0)
    inside = mesh.point_data["gmsh:dim_tags"][:, 0] == 2
    assert inside.sum() == 81
    offset = mesh.points[inside, :2] - np.round(mesh.points[inside, :2])  # a unit grid
    assert 0.3 < np.abs(offset).max() <= 0.4
    assert np.allclose(mesh.points[~inside, :2], np.round(mesh.points[~inside, :2]), atol=1e-12)
    assert np.abs(mesh.points[:, :2]).max() == 5.0


@pytest.mark.parametrize("shape", gm.SURFACE_SHAPES)
@pytest.mark.parametrize("quads", [False, True])
def test_surface_mesh_jitter_stays_on_the_cad_surface(shape, quads):
    base = gm.surface_mesh(shape, h=0.25, quads=quads)
    mesh = gm.surface_mesh(shape, h=0.25, jitter=0.3, seed=1, quads=quads)
    _no_volume_cells(mesh)
    assert "quad" in mesh.cell_types if quads else mesh.cell_types == ["triangle"]
    diagonal = _diagonal(base)
    assert gm.cad_distance(shape, base.points).max() <= 1e-9 * diagonal
    assert gm.cad_distance(shape, mesh.points).max() <= 1e-9 * diagonal
    feature = base.point_data["gmsh:dim_tags"][:, 0] < 2
    assert feature.any()
    step = np.linalg.norm(mesh.points - base.points, axis=1)
    assert np.all(step[feature] == 0.0)
    assert np.median(step[~feature]) > 0.0


def test_surface_mesh_is_closed_and_outward():
    for shape in gm.SURFACE_SHAPES:
        mesh = gm.surface_mesh(shape, h=0.3)
        tri = mesh.cells("triangle")
        p = mesh.points[tri]
        volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
        assert volume > 0
        edges = np.sort(np.stack([tri, np.roll(tri, -1, axis=1)], -1).reshape(-1, 2), axis=1)
        _, count = np.unique(edges, axis=0, return_counts=True)
        assert np.all(count == 2)


def test_part_cad_distance_is_exact_on_gmsh_nodes_and_positive_off():
    mesh = gm.surface_mesh("part", h=0.3)
    off = mesh.points + np.array([0.0, 0.0, 0.01])
    d = gm.cad_distance("part", off)
    assert gm.cad_distance("part", mesh.points).max() < 1e-12
    assert d.max() <= 0.01 + 1e-12 and np.median(d) > 0.0


def test_bad_arguments():
    with pytest.raises(ValueError, match="kind"):
        gm.plate_with_holes_2d("hex")
    with pytest.raises(ValueError, match="shape"):
        gm.surface_mesh("cube")
    with pytest.raises(ValueError, match="jitter"):
        gm.surface_mesh("sphere", jitter=-1.0)


def test_gmsh_optimized_runs_on_the_builders_mesh():
    base = gm.plate_with_holes_2d("quad", h=0.2, tangle=1)
    assert _invalid(base) > 0
    out, seconds = gm.gmsh_optimized("plate_with_holes_2d", "Laplace2D", niter=3, kind="quad",
                                     h=0.2, tangle=1)  # fmt: skip
    assert seconds >= 0 and out.num_points == base.num_points
    inside = base.point_data["gmsh:dim_tags"][:, 0] == 2
    assert np.array_equal(out.points[~inside], base.points[~inside])
    assert not np.array_equal(out.points[inside], base.points[inside])
    sphere, _ = gm.gmsh_optimized("surface_mesh", "Relocate2D", shape="sphere", h=0.3,
                                  jitter=0.3)  # fmt: skip
    assert gm.cad_distance("sphere", sphere.points).max() < 1e-12
