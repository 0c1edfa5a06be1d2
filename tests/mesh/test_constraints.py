"""Held and sliding nodes (docs/spec.md §4.3): regions, tagged cells, user nodes, sliding.

Meshes come from gmsh (``hepsmooth.testing.gmsh_meshes``) as gmsh wrote them; the checks
are geometric facts measured here (planes, box edges, volumes, distances to the input's
boundary surface by trimesh), never the smoother's own report alone.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.surface import boundary_surface
from hepsmooth.testing import gmsh_meshes as gm
from hepsmooth.testing import reference_mesh as rm

from ..helpers import assert_user_error, run, vtk_scaled_jacobian


def region_volumes(mesh: hs.Mesh) -> dict[float, float]:
    tets = mesh.cells("tetra")
    region = np.concatenate(
        [np.asarray(a) for a, b in zip(mesh.cell_data["gmsh:physical"], mesh.blocks, strict=True)
         if b.type == "tetra"]
    )  # fmt: skip
    vol = hs.Mesh(mesh.points, [hs.CellBlock("tetra", tets)]).cell_volumes()
    return {r: float(vol[region == r].sum()) for r in np.unique(region)}


def interface_nodes(mesh: hs.Mesh) -> np.ndarray:
    return np.unique(mesh.cells("triangle"))  # the physical surface 3 at x = 1


@pytest.fixture(scope="module")
def two_boxes():
    """As gmsh made it: every interface node on x = 1 (``distort_interior`` would move them)."""
    return gm.two_boxes(0.2)


def test_interfaces_are_held_by_default(two_boxes):
    out, info = hs.smooth_mesh(two_boxes, "getme", return_info=True)
    ids = interface_nodes(two_boxes)
    assert len(ids) > 20 and info.region_array == "gmsh:physical"
    np.testing.assert_array_equal(out.points[ids], two_boxes.points[ids])
    before, after = region_volumes(two_boxes), region_volumes(out)
    for r, v in before.items():
        assert after[r] == pytest.approx(v, rel=1e-12)
    assert info.held["interface"] > 0
    # without regions the same nodes move (the interface triangles are tagged: free them too)
    loose = hs.smooth_mesh(two_boxes, "getme-simultaneous", regions=False, tagged="free")
    assert not np.array_equal(loose.points[ids], two_boxes.points[ids])


def test_free_interfaces_slide_within_the_plane(two_boxes):
    out, info = hs.smooth_mesh(two_boxes, "getme", interfaces="slide", return_info=True)
    ids = interface_nodes(two_boxes)
    moved = np.linalg.norm(out.points[ids] - two_boxes.points[ids], axis=1) > 0
    assert moved.sum() > len(ids) // 4  # they do slide...
    np.testing.assert_allclose(out.points[ids, 0], 1.0, rtol=0, atol=1e-12)  # ...in x = 1
    assert info.slid_nodes > 0
    assert rm.quality(out.points[out.cells("tetra")], "tetra")[1].all()


def test_tagged_surface_nodes_are_held_by_default(two_boxes):
    ids = interface_nodes(two_boxes)
    out, info = hs.smooth_mesh(two_boxes, "getme-simultaneous", regions=False, return_info=True)
    np.testing.assert_array_equal(out.points[ids], two_boxes.points[ids])
    assert info.held["tagged"] == len(ids) - len(np.intersect1d(ids, two_boxes.boundary_nodes()))


@pytest.mark.filterwarnings("ignore:.*cannot store point_sets")
def test_fixed_holds_exactly_the_nodes_named(two_boxes, tmp_path):
    interior = np.setdiff1d(np.arange(two_boxes.num_points), two_boxes.boundary_nodes())
    interior = np.setdiff1d(interior, interface_nodes(two_boxes))
    named = interior[::7]
    src = tmp_path / "in.vtu"
    mask = np.zeros(two_boxes.num_points, dtype=np.int8)
    mask[named] = 1
    mesh = hs.Mesh(two_boxes.points, two_boxes.blocks, point_data={"keep": mask},
                   cell_data=two_boxes.cell_data)  # fmt: skip
    hs.write(src, mesh)
    (tmp_path / "ids.txt").write_text("# held\n" + "\n".join(map(str, named)) + "\n")
    np.save(tmp_path / "ids.npy", named)
    expected = hs.smooth_mesh(mesh, "getme-simultaneous", hold=named)
    for option in (["--fixed", "ids.txt"], ["--fixed", "ids.npy"], ["--fixed-mask", "keep"]):
        proc = run("smooth", "in.vtu", "out.vtu", "--method", "getme-simultaneous", "--quiet",
                   *option, cwd=tmp_path)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        out = hs.read(tmp_path / "out.vtu")
        np.testing.assert_array_equal(out.points[named], mesh.points[named])
        free = np.setdiff1d(interior, named)
        assert (np.linalg.norm(out.points[free] - mesh.points[free], axis=1) > 0).mean() > 0.9
        np.testing.assert_allclose(out.points, expected.points, rtol=0, atol=1e-12)


@pytest.mark.filterwarnings("ignore:.*cannot store point_sets")
@pytest.mark.parametrize(
    ("option", "words"),
    [
        (["--hold", "missing.txt"], ("--hold", "missing.txt")),
        (["--hold", "bad.txt"], ("--hold", "whole-number")),
        (["--hold", "big.txt"], ("--hold", "node ids must lie")),
        (["--hold-mask", "nope"], ("--hold-mask", "nope", "point-data")),
        (["--regions", "nope"], ("regions", "nope", "cell-data")),
    ],
)
def test_bad_node_options(tmp_path, option, words):
    hs.write(tmp_path / "in.vtu", gm.two_boxes(0.5))
    (tmp_path / "bad.txt").write_text("1.5\n")
    (tmp_path / "big.txt").write_text("99999999\n")
    proc = run("smooth", "in.vtu", "out.vtu", *option, cwd=tmp_path)
    assert_user_error(proc, *words)
    assert not (tmp_path / "out.vtu").exists()


def surface_distance(surface, points: np.ndarray) -> np.ndarray:
    import trimesh

    _, distance, _ = trimesh.proximity.closest_point(surface, points)
    return distance


@pytest.fixture(scope="module")
def box_with_hole():
    mesh = gm.box_with_hole(0.15)
    return distort_interior(mesh, 0.3, seed=5, edge=gm.shortest_edges(mesh))


def _hole_radius_error(points):
    """Distance from the hole's cylinder (axis x = y = 0.5, radius 0.25) of the points near it."""
    r = np.hypot(points[:, 0] - 0.5, points[:, 1] - 0.5)
    return np.abs(r[r < 0.3] - 0.25)


@pytest.mark.parametrize("surface", ["faceted", "smooth"])
def test_slide_keeps_the_box_with_a_hole(box_with_hole, surface):
    mesh = box_with_hole
    out, info = hs.smooth_mesh(mesh, "getme", boundary="slide", slide_surface=surface,
                               return_info=True)  # fmt: skip
    b = mesh.boundary_nodes()
    diagonal = np.linalg.norm(np.ptp(mesh.points, axis=0))
    off_facets = surface_distance(boundary_surface(mesh), out.points[b])
    if surface == "faceted":
        assert off_facets.max() <= 1e-9 * diagonal
    else:  # on the curved surface through the nodes: off the hole's facets, toward the cylinder
        faceted = hs.smooth_mesh(mesh, "getme", boundary="slide", slide_surface="faceted")
        assert off_facets.max() > 1e-4
        assert _hole_radius_error(out.points[b]).mean() < 0.5 * _hole_radius_error(
            faceted.points[b]).mean()  # fmt: skip
    on01 = np.isclose(mesh.points, 0.0, atol=1e-12) | np.isclose(mesh.points, 1.0, atol=1e-12)
    corners = np.flatnonzero(on01.sum(axis=1) == 3)
    assert len(corners) == 8
    np.testing.assert_array_equal(out.points[corners], mesh.points[corners])
    edges = np.flatnonzero(on01.sum(axis=1) == 2)
    np.testing.assert_array_equal(out.points[edges][on01[edges]], mesh.points[edges][on01[edges]])
    moved = np.linalg.norm(out.points[b] - mesh.points[b], axis=1) > 0
    assert moved.mean() > 0.5 and info.slid_nodes > 0
    assert abs(info.volume_change) <= 0.005
    assert (vtk_scaled_jacobian(out)["tetra"] > 0).all()
    fixed = hs.smooth_mesh(mesh, "getme", return_info=True)[1]
    assert info.after["all"].mean > fixed.after["all"].mean


def test_slide_keeps_a_sphere_round():
    mesh = gm.tet_sphere(0.15)  # the faceted surface loses volume with h²: 0.4 % here
    # combined GETMe: its sequential phase moves sliding nodes in their tangent planes, and
    # they are projected back onto the surface afterwards
    out, info = hs.smooth_mesh(mesh, "getme", boundary="slide", return_info=True)
    b = mesh.boundary_nodes()
    faceted, flat = hs.smooth_mesh(mesh, "getme", boundary="slide", slide_surface="faceted",
                                   return_info=True)  # fmt: skip
    diagonal = np.linalg.norm(np.ptp(mesh.points, axis=0))
    assert surface_distance(boundary_surface(mesh), faceted.points[b]).max() <= 1e-9 * diagonal
    # the smooth surface (the default) keeps the nodes on the unit sphere (gmsh's own nodes
    # lie on it) where the facets' chords let them sink
    radius = lambda m: np.abs(np.linalg.norm(m.points[b], axis=1) - 1.0)  # noqa: E731
    assert radius(out).max() < 0.25 * radius(faceted).max()
    assert (
        abs(info.volume_change) < 0.25 * abs(flat.volume_change)
        and abs(flat.volume_change) < 0.005
    )
    assert info.boundary_displacement > 0 and info.sequential_steps > 0
    fixed = hs.smooth_mesh(mesh, "getme", return_info=True)[1]
    assert info.after["all"].min > fixed.after["all"].min
    assert rm.quality(out.points[out.cells("tetra")], "tetra")[1].all()


def test_closest_point_on_segments_matches_a_dense_sampling():
    from hepsmooth.mesh.sliding import _closest_on_segments

    rng = np.random.default_rng(7)
    a, d = rng.standard_normal((5, 3)), rng.standard_normal((5, 3))
    x = rng.standard_normal((40, 3)) * 2
    got, seg, par = _closest_on_segments(x, a, d)
    np.testing.assert_allclose(got, a[seg] + par[:, None] * d[seg], atol=1e-12)
    t = np.linspace(0.0, 1.0, 20001)
    samples = (a[:, None] + t[None, :, None] * d[:, None]).reshape(-1, 3)
    dense = np.linalg.norm(x[:, None] - samples[None], axis=-1).min(axis=1)
    exact = np.linalg.norm(x - got, axis=1)
    assert (exact <= dense + 1e-12).all() and (dense - exact < 1e-3).all()


@pytest.mark.filterwarnings("ignore:.*cannot store point_sets")
def test_free_boundary_reports_what_it_did(tmp_path):
    mesh = gm.tet_sphere(0.3)
    hs.write(tmp_path / "in.vtu", mesh)
    proc = run("smooth", "in.vtu", "out.vtu", "--boundary", "free", "--tagged", "free",
               "--method", "getme-simultaneous", "--quiet", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "volume change: " in proc.stdout and "boundary nodes moved up to" in proc.stdout
    out = hs.read(tmp_path / "out.vtu")
    change = np.nansum(out.cell_volumes()) / np.nansum(mesh.cell_volumes()) - 1
    assert f"{100 * change:+.3f} %" in proc.stdout
