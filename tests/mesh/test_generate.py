"""The honeycomb generator: counts, validity, conformity, distortion, shipped samples."""

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth import io
from hepsmooth.mesh.generate import DEFAULT_HEIGHT, honeycomb

from ..helpers import DATA

HEX_AREA = 3 * np.sqrt(3) / 2  # unit-edge regular hexagon


def outer_edge_count(nx, ny):
    """Edges of the nx × ny offset hexagon tiling that belong to one hexagon (by floats)."""
    edges = {}
    for i in range(nx):
        for j in range(ny):
            c = np.array([np.sqrt(3) * (i + 0.5 * (j % 2)), 1.5 * j])
            t = np.pi / 6 + np.arange(6) * np.pi / 3
            corners = [tuple(np.round(c + np.array([np.cos(a), np.sin(a)]), 6)) for a in t]
            for k in range(6):
                e = frozenset((corners[k], corners[(k + 1) % 6]))
                edges[e] = edges.get(e, 0) + 1
    return sum(1 for v in edges.values() if v == 1)


@pytest.mark.parametrize("shape", [(1, 1, 1), (3, 2, 3), (4, 3, 4)])
def test_counts_validity_and_conformity(shape):
    nx, ny, nz = shape
    m = honeycomb(nx, ny, nz)
    n = nx * ny * nz
    assert m.cell_types == ["heptahedron", "pyramid"]
    assert len(m.cells("heptahedron")) == n and len(m.cells("pyramid")) == 6 * n
    H, P = m.elements("heptahedron"), m.elements("pyramid")
    assert hs.valid(H).all() and hs.valid(P).all()
    assert (hs.volume(H) > 0).all() and (hs.volume(P) > 0).all()
    # No duplicate nodes: merged corners are distinct points.
    assert len(np.unique(np.round(m.points, 9), axis=0)) == m.num_points
    # Conforming: every face is shared by one (boundary) or two (interior) cells ...
    counts = {s: c for s, (_, c) in m.face_counts().items()}
    assert all(set(np.unique(c)) <= {1, 2} for c in counts.values())
    # ... and the boundary faces are exactly the surface of the prism stack.
    height = nz * DEFAULT_HEIGHT
    area = sum(
        np.linalg.norm(
            sum(
                np.cross(m.points[f[:, i]], m.points[f[:, (i + 1) % f.shape[1]]])
                for i in range(f.shape[1])
            ),
            axis=1,
        ).sum()
        / 2
        for f in m.boundary_faces().values()
    )
    expected = 2 * nx * ny * HEX_AREA + outer_edge_count(nx, ny) * height
    assert area == pytest.approx(expected, rel=1e-12)
    assert m.cell_volumes().sum() == pytest.approx(nx * ny * HEX_AREA * height, rel=1e-12)
    # Interfaces alternate hexagon / triangle fan; the top is a fan when nz is odd.
    top_hexagons = nx * ny if nz % 2 == 0 else 0
    assert (counts[6] == 1).sum() == nx * ny + top_hexagons
    assert (counts[3] == 1).sum() == 6 * (nx * ny - top_hexagons)


def test_heptahedra_have_the_best_height():
    m = honeycomb(2, 2, 2)
    q = hs.mean_ratio(m.elements("heptahedron"))
    np.testing.assert_allclose(q, 0.8618, atol=1e-4)  # docs/spec.md §2.3: max over heights
    assert hs.mean_ratio(m.elements("pyramid")).min() > 0.73


def test_edge_and_height_scale_the_mesh():
    a = honeycomb(2, 2, 2)
    b = honeycomb(2, 2, 2, edge=2.0)
    np.testing.assert_allclose(b.points, 2 * a.points, atol=1e-12)
    c = honeycomb(2, 2, 2, height=1.5)
    assert c.points[:, 2].max() == pytest.approx(3.0)
    assert hs.valid(c.elements("pyramid")).all()


def test_distorted_copy_is_valid_and_keeps_the_boundary():
    base = honeycomb(5, 4, 4)
    d = honeycomb(5, 4, 4, distort=0.3, seed=1)
    for t in ("heptahedron", "pyramid"):
        np.testing.assert_array_equal(d.cells(t), base.cells(t))
        assert hs.valid(d.elements(t)).all()
    boundary = base.boundary_nodes()
    np.testing.assert_array_equal(d.points[boundary], base.points[boundary])
    move = np.linalg.norm(d.points - base.points, axis=1)
    interior = np.setdiff1d(np.arange(base.num_points), boundary)
    assert len(interior) > 0 and (move[interior] > 0).mean() > 0.9
    assert move.max() <= 0.3 + 1e-12
    again = honeycomb(5, 4, 4, distort=0.3, seed=1)
    np.testing.assert_array_equal(again.points, d.points)
    assert not np.array_equal(honeycomb(5, 4, 4, distort=0.3, seed=2).points, d.points)


def test_heavy_distortion_still_valid():
    d = honeycomb(3, 3, 3, distort=1.0, seed=4)
    assert hs.valid(d.elements("heptahedron")).all() and hs.valid(d.elements("pyramid")).all()


def test_bad_arguments():
    for kwargs in ({"nx": 0}, {"ny": 1.5}, {"nz": -1}):
        args = {"nx": 1, "ny": 1, "nz": 1, **kwargs}
        with pytest.raises(ValueError, match="positive integer"):
            honeycomb(**args)
    with pytest.raises(ValueError, match="edge"):
        honeycomb(1, 1, 1, edge=0.0)
    with pytest.raises(ValueError, match="height"):
        honeycomb(1, 1, 1, height=-1.0)
    with pytest.raises(ValueError, match="distort"):
        honeycomb(1, 1, 1, distort=float("nan"))


def test_shipped_samples_match_the_generator():
    plain = io.read(DATA / "honeycomb.vtu")
    distorted = io.read(DATA / "honeycomb_distorted.vtu")
    assert plain.num_cells == distorted.num_cells == 1008
    for got, want in ((plain, honeycomb(6, 6, 4)), (distorted, honeycomb(6, 6, 4, 0.3, 1))):
        assert got.cell_types == ["heptahedron", "pyramid"]
        # The generator's sin/cos take CPU-dependent SIMD paths (1 ulp apart on AVX2 and
        # AVX-512 machines): the sample matches to a few ulp, the connectivity exactly.
        np.testing.assert_allclose(got.points, want.points, rtol=0, atol=1e-14)
        for t in got.cell_types:
            np.testing.assert_array_equal(got.cells(t), want.cells(t))
            assert hs.valid(got.elements(t)).all()


def test_large_honeycomb():
    m = honeycomb(30, 30, 20)  # 126 000 cells; its speed is for benchmarks/, not a test
    assert m.num_cells == 126_000
