"""The smooth sliding surface and the volume of each region (issue 26 item 18)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.constraints import node_roles
from hepsmooth.mesh.sliding import hermite, phong
from hepsmooth.mesh.volumes import volume_changes
from hepsmooth.testing import gmsh_meshes as gm

from ..helpers import DATA, run, vtk_scaled_jacobian


@pytest.mark.parametrize("theta", [0.05, 0.2, 0.4])
def test_phong_lifts_a_sphere_triangle_centroid_to_second_order(theta):
    # Three nodes on the unit sphere at angular radius theta around z, normals radial. The
    # centroid (0, 0, cos θ) lifts to cos θ (1 + ½ sin²θ) (docs/spec.md §4.3), the facet
    # leaves it at cos θ.
    phi = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    v = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi),
                  np.full(3, np.cos(theta))], axis=1)  # fmt: skip
    x = v.mean(axis=0, keepdims=True)
    lifted = phong(v, np.array([[0, 1, 2]]), v, x)
    np.testing.assert_allclose(lifted[0, :2], 0.0, atol=1e-15)
    expected = np.cos(theta) * (1 + 0.5 * np.sin(theta) ** 2)
    np.testing.assert_allclose(lifted[0, 2], expected, rtol=1e-13)
    assert abs(expected - 1) < 0.4 * theta**4 < 1 - np.cos(theta)  # 1 - 3θ⁴/8 + O(θ⁶)


def test_phong_keeps_flat_patches_and_the_nodes():
    rng = np.random.default_rng(3)
    v = np.c_[rng.random((3, 2)), np.zeros(3)]
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    b = rng.dirichlet(np.ones(3), size=20)
    x = b @ v
    np.testing.assert_allclose(phong(v, np.tile([0, 1, 2], (20, 1)), normals, x), x, atol=1e-15)
    curved = rng.standard_normal((3, 3))
    curved /= np.linalg.norm(curved, axis=1, keepdims=True)
    np.testing.assert_allclose(phong(v, np.array([[0, 1, 2]] * 3), curved, v), v, atol=1e-15)


def test_hermite_follows_a_circle_to_sixth_order():
    # segment of the unit circle from angle 0 to angle a, tangents at the ends
    for a in (0.4, 0.8, np.pi / 2):
        p0, p1 = np.array([[1.0, 0, 0]]), np.array([[np.cos(a), np.sin(a), 0]])
        t0, t1 = np.array([[0.0, 1, 0]]), np.array([[-np.sin(a), np.cos(a), 0]])
        t = np.linspace(0, 1, 11)
        y = hermite(np.repeat(p0, 11, 0), np.repeat(p1 - p0, 11, 0), np.repeat(t0, 11, 0),
                    np.repeat(t1, 11, 0), t)  # fmt: skip
        assert np.abs(np.linalg.norm(y, axis=1) - 1).max() < 3e-4 * a**6


def test_the_input_nodes_are_on_the_smooth_surface():
    mesh = gm.nested_spheres(0.3)
    roles = node_roles(mesh, boundary="slide", interfaces="slide")
    P = mesh.points.copy()
    roles.slider.project(P)
    np.testing.assert_allclose(P, mesh.points, atol=1e-14)


@pytest.fixture(scope="module")
def nested():
    return gm.nested_spheres(0.3)


def test_the_smooth_surface_loses_less_volume_and_the_correction_none(nested):
    kw = dict(boundary="slide", interfaces="slide", return_info=True)
    _, faceted = hs.smooth_mesh(nested, "getme", slide_surface="faceted", **kw)
    _, smooth = hs.smooth_mesh(nested, "getme", **kw)
    kept, info = hs.smooth_mesh(nested, "getme", preserve_volume=True, **kw)
    assert set(faceted.region_volume_change) == {"1", "2"}
    for r in ("1", "2"):  # the inner ball and the shell
        assert abs(smooth.region_volume_change[r]) < 0.5 * abs(faceted.region_volume_change[r])
        assert info.region_volume_corrected[r] == pytest.approx(smooth.region_volume_change[r])
        assert abs(info.region_volume_change[r]) < 1e-10
    # measured independently of the run's report
    got = volume_changes(nested, kept.points, "gmsh:physical")
    assert max(abs(c) for c in got.values()) < 1e-10
    assert (vtk_scaled_jacobian(kept)["tetra"] > 0).all()
    assert info.after["all"].min == pytest.approx(smooth.after["all"].min, abs=0.02)


def test_a_held_boundary_keeps_every_region_volume(nested):
    out, info = hs.smooth_mesh(nested, "getme", return_info=True)
    assert info.region_volume_change is None  # nothing slides: nothing to report
    got = volume_changes(nested, out.points, "gmsh:physical")
    assert max(abs(c) for c in got.values()) < 1e-12


def test_the_command_line_reports_each_region(tmp_path, nested):
    hs.write(tmp_path / "in.vtu", nested)
    proc = run("smooth", "in.vtu", "out.vtu", "--boundary", "slide", "--interfaces", "slide",
               "--preserve-volume", "--quiet", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    line = next(s for s in proc.stdout.splitlines() if s.startswith("volume change:"))
    assert "region 1 +0.000 %, region 2 +0.000 % (before the volume correction: region 1 -" in line


def test_a_patch_of_several_polygon_sizes_keeps_its_nodes_on_its_facets():
    # The shipped hexagonal prisms' boundary has quads and hexagons in one patch (their
    # top and bottom faces): each size's fan centres must be their own (they once shared
    # the first size's ids, and nodes slid onto triangles of the wrong centres).
    import trimesh

    from hepsmooth.mesh.surface import boundary_surface

    mesh = hs.read(DATA / "prisms_distorted.vtu")
    assert {4, 6} <= set(mesh.boundary_faces())
    out = hs.smooth_mesh(mesh, "laplace", boundary="slide", slide_surface="faceted",
                         feature_angle=180.0)  # fmt: skip
    b = mesh.boundary_nodes()
    _, distance, _ = trimesh.proximity.closest_point(boundary_surface(mesh), out.points[b])
    assert distance.max() <= 1e-9 * np.linalg.norm(np.ptp(mesh.points, axis=0))
    assert np.abs(out.points[b] - mesh.points[b]).max() > 1e-3  # they did slide
