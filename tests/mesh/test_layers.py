"""Boundary layers are found and kept (docs/spec.md §4.10, issue 25 item 2).

The layer heights are checked against the node columns themselves (the z levels of a
plate's extrusion), independently of the detector's own measure."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli.app import main
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.layers import MAX_ASPECT, find_layers
from hepsmooth.testing import gmsh_meshes as gm
from hepsmooth.testing.samples import layered_block

#: gmsh's textbook prism boundary layer (the issue's case): 12 wedge layers on a plate,
#: first 0.001, growth 1.3, tets above.
LAYERS, GROWTH, FIRST = 12, 1.3, 0.001
THICKNESS = FIRST * (GROWTH**LAYERS - 1) / (GROWTH - 1)


@pytest.fixture(scope="module")
def plate():
    pytest.importorskip("gmsh")
    return gm.extruded_tet_wedge(h=0.1, layers=LAYERS, thickness=THICKNESS, growth=GROWTH)


def z_levels(mesh: hs.Mesh) -> np.ndarray:
    """The distinct z of the nodes up to the layers' top (the extrusion's node columns)."""
    z = np.unique(np.round(mesh.points[:, 2], 12))
    return z[z <= THICKNESS * (1 + 1e-9)]


def column_heights(mesh: hs.Mesh, levels: np.ndarray) -> np.ndarray:
    """``(LAYERS,)`` largest and smallest height of each layer over the wedges: each wedge's
    top and bottom triangles, by their nodes' z (no centroid, no plane)."""
    w = mesh.cells("wedge")
    z = mesh.points[:, 2]
    h = z[w[:, 3:]].mean(axis=1) - z[w[:, :3]].mean(axis=1)
    level = np.searchsorted(levels, z[w[:, :3]].mean(axis=1) + 1e-12) - 1
    return np.array([[h[level == k].min(), h[level == k].max()] for k in range(LAYERS)])


def test_the_plates_layers_are_found_with_their_design(plate):
    levels = z_levels(plate)
    assert len(levels) == LAYERS + 1
    design = gm.layer_heights(LAYERS, THICKNESS, GROWTH)
    np.testing.assert_allclose(np.diff(levels), design, rtol=1e-3)  # gmsh's file: 1e-4
    found = find_layers(plate)
    r = found.report(plate.points)
    assert found.count == LAYERS and r["count"] == LAYERS
    assert found.columns * LAYERS == len(plate.cells("wedge"))  # every wedge, once
    assert (found.level[found.level > 0] <= LAYERS).all()
    np.testing.assert_allclose(r["first_height"], np.diff(levels)[0], rtol=1e-9)
    np.testing.assert_allclose(r["growth"], GROWTH, rtol=1e-3)
    # the layer surfaces face away from the wall: +z
    (tri,) = found.surfaces
    x = plate.points[tri]
    assert (np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])[:, 2] > 0).all()


def test_isotropic_meshes_have_no_layers():
    pytest.importorskip("gmsh")
    cylinder = gm.extruded_cylinder(h=0.1, layers=16)  # thin, but from wall to wall
    sheared = cylinder.points.copy()
    top = np.isclose(sheared[:, 2], sheared[:, 2].max())
    sheared[top, 0] += 0.2  # distorted hexahedra, thin at the side wall (0.145)
    for mesh in (layered_block(4, ("hexahedron",) * 4), layered_block(3, ("wedge",) * 3),
                 gm.hex_sphere(), cylinder, cylinder.with_points(sheared),
                 gm.extruded_tet_wedge(h=0.25)):  # fmt: skip
        assert find_layers(mesh).count == 0


def test_a_graded_hex_block_has_its_thin_cells_as_layers():
    nz, first, growth = 20, 0.005, 1.2  # 13 thin levels, then thicker cells to the top
    mesh = layered_block(4, ("hexahedron",) * nz)
    z = np.concatenate([[0.0], np.cumsum(first * growth ** np.arange(nz))])
    mesh = mesh.with_points(np.column_stack([mesh.points[:, :2] * 0.1, z[mesh.points[:, 2]
                                             .astype(int)]]))  # fmt: skip
    found = find_layers(mesh)
    thin = int(np.sum(first * growth ** np.arange(nz) < MAX_ASPECT * 0.1))  # lateral 0.1
    assert found.count == thin and found.columns == 16
    np.testing.assert_allclose(found.report(mesh.points)["growth"], growth, rtol=1e-9)


def test_smoothing_keeps_the_layers_by_default_and_free_destroys_them(plate):
    levels = z_levels(plate)
    design = np.diff(levels)
    out, info = hs.smooth_mesh(plate, return_info=True)
    h = column_heights(out, levels)
    np.testing.assert_allclose(h, np.stack([design, design], 1), rtol=1e-9)  # every wedge
    assert info.layers["mode"] == "slide" and info.layers["after"]["count"] == LAYERS
    assert "12 boundary layers" in info.table()
    assert info.after["all"].invalid == 0 and info.after["all"].mean > info.before["all"].mean
    free = hs.smooth_mesh(plate, layers="free", target="regular")
    assert column_heights(free, levels)[0, 1] > 2 * design[0]  # the issue's ×2.2..×7.1


def test_noise_across_the_layers_is_averaged_away(plate):
    """Node noise of 0.3 × the shortest edge: first-layer heights 0.0003-0.002 for a design
    of 0.001. The column edges averaged along each layer bring them back; the two top
    layers end at the regions' interface, held where the noise put it."""
    design = gm.layer_heights(LAYERS, THICKNESS, GROWTH)
    noisy = distort_interior(plate, 0.3, seed=3)
    found = find_layers(noisy)
    before = found.heights(noisy.points)
    assert np.abs(before[:, 0] / design[0] - 1).max() > 0.5
    out, info = hs.smooth_mesh(noisy, return_info=True)
    after = found.heights(out.points)
    assert np.abs(after[:, :10] / design[:10] - 1).max() < 0.05  # every wedge of 10 levels
    growth = np.median(after[:, 1:10] / after[:, :9], axis=0)
    np.testing.assert_allclose(growth, GROWTH, rtol=0.03)
    assert info.layers["moved"] > 0 and info.after["all"].invalid == 0
    assert info.after["wedge"].min > info.before["wedge"].min


def test_held_layers_do_not_move(plate):
    nodes = find_layers(plate).nodes
    out, info = hs.smooth_mesh(plate, layers="hold", return_info=True)
    np.testing.assert_array_equal(out.points[nodes], plate.points[nodes])
    assert info.held["layer"] > 0 and info.layers["mode"] == "hold"
    with pytest.raises(ValueError, match="layers must be one of"):
        hs.smooth_mesh(plate, layers="keep")


def test_the_command_line_reports_and_takes_layers(plate, tmp_path, capsys):
    src, dst = tmp_path / "plate.vtu", tmp_path / "out.vtu"
    hs.write(src, plate)
    assert main(["smooth", str(src), str(dst), "--quiet"]) == 0
    assert "12 boundary layers over" in capsys.readouterr().out
    assert main(["smooth", str(src), str(dst), "--quiet", "--layers", "free"]) == 0
    assert "boundary layers" not in capsys.readouterr().out
    assert main(["smooth", str(src), str(dst), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["layers"]["before"]["count"] == LAYERS
    assert record["layers"]["after"]["first_height"][0] == pytest.approx(FIRST, rel=1e-3)


def test_a_folded_first_layer_is_untangled_and_the_rest_kept(plate):
    """First-layer nodes pushed through the wall invert their wedges; those nodes must leave
    their layer surface to be untangled (they were held as sliding nodes: 78 of 84 invalid
    wedges could not be untangled), while the other layers stay."""
    from hepsmooth.testing.reference_mesh import quality

    levels = z_levels(plate)
    P = plate.points.copy()
    first = np.flatnonzero(np.isclose(P[:, 2], levels[1]))
    inner = first[np.all((P[first, :2] > 0.2) & (P[first, :2] < 0.8), axis=1)][:6]
    P[inner, 2] = -0.5 * levels[1]
    folded = plate.with_points(P)
    assert not quality(P[folded.cells("wedge")], "wedge")[1].all()
    out, info = hs.smooth_mesh(folded, return_info=True)
    assert info.untangle.invalid_before > 0 and info.after["all"].invalid == 0
    for t in ("wedge", "tetra"):
        assert quality(out.points[out.cells(t)], t)[1].all()  # the NumPy reference
    w = plate.cells("wedge")  # each wedge's height by its nodes' z, its level from the input
    z0, z1 = plate.points[:, 2], out.points[:, 2]
    level = np.searchsorted(levels, z0[w[:, :3]].mean(axis=1) + 1e-12) - 1
    height = z1[w[:, 3:]].mean(axis=1) - z1[w[:, :3]].mean(axis=1)
    kept = np.isclose(height, np.diff(levels)[level], rtol=1e-6)
    assert kept.mean() > 0.95  # all but the wedges around the fold


def test_noise_does_not_hide_a_column_next_to_others():
    """gmsh's pipe (first layer 0.075 of its wall face): node noise of 0.3 × each node's
    shortest edge takes some first cells over WALL_ASPECT; they still start columns next
    to the others (WALL_GROWN), so every wall face of the undistorted pipe has its column."""
    from hepsmooth.mesh.generate import shortest_edges

    pipe = gm.extruded_cylinder_layers(h=0.15)
    noisy = distort_interior(pipe, 0.3, seed=3, edge=shortest_edges(pipe))
    columns = len(pipe.cells("wedge")) // 5
    assert find_layers(pipe).columns == columns
    assert find_layers(noisy).columns == columns
