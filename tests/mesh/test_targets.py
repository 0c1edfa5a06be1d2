"""Targets (docs/spec.md §4.11): the passes in each cell's frame against the NumPy reference,
and what each target kind keeps."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.errors import InputError
from hepsmooth.io import read
from hepsmooth.mesh.arrays import KERNEL_TYPE_NAMES, POLY_TYPE, mesh_arrays
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.loops import MeshState
from hepsmooth.mesh.targets import frames, neighbourhood_mean, spd_exp, spd_log, target_maps
from hepsmooth.testing import reference_mesh as rm
from hepsmooth.testing.samples import layered_block

from ..helpers import interior_free

DATA = Path(__file__).resolve().parents[2] / "data"


def with_point_data(mesh, **arrays):
    return dataclasses.replace(mesh, point_data={**mesh.point_data, **arrays})


def random_targets(A, P, seed: int) -> np.ndarray:
    """SPD maps ``W (C, 3, 3)``: a random rotation times stretches in [0.4, 2.5] times the
    cell's size, so that frames are neither the identity nor the regular target scaled."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(A.num_cells, 3, 3)))
    s = np.exp(rng.uniform(np.log(0.4), np.log(2.5), size=(A.num_cells, 3)))
    size = np.array([np.ptp(P[A.cnodes[A.cptr[c] : A.cptr[c + 1]]], axis=0).mean()
                     for c in range(A.num_cells)])  # fmt: skip
    return (Q * s[:, None, :]) @ np.swapaxes(Q, -1, -2) * size[:, None, None]


def poly_keys(cells: dict) -> list:
    return [k for k in cells if isinstance(k, rm.PolyType)]


def by_type(A, W: np.ndarray, cells: dict) -> dict:
    """The reference's ``{type: W}`` for the keys of ``cells`` (``rm.mesh_cells``)."""
    out = {}
    for t, (c0, c1) in A.type_ranges.items():
        if t != POLY_TYPE:
            out[KERNEL_TYPE_NAMES[t]] = W[c0:c1]
    if POLY_TYPE in A.type_ranges:
        c0, c1 = A.type_ranges[POLY_TYPE]
        keys = poly_keys(cells)
        assert len(keys) == c1 - c0
        out.update({k: W[c0 + i : c0 + i + 1] for i, k in enumerate(keys)})
    return out


@pytest.fixture(scope="module")
def dual():
    return read(DATA / "dual_sphere.vtu")


def _case(name, sample, mixed, dual):
    return {"sample": sample, "mixed": mixed, "dual": dual}[name]


@pytest.mark.parametrize("case", ["sample", "mixed", "dual"])
def test_quality_in_the_target_frame_matches_reference(case, sample, mixed, dual):
    mesh = _case(case, sample, mixed, dual)
    A = mesh_arrays(mesh)
    W = random_targets(A, mesh.points, seed=1)
    state = MeshState(A.with_frames(frames(W)), mesh.points, interior_free(mesh))
    cells = rm.mesh_cells(mesh)
    targets = by_type(A, W, cells)
    for t, (c0, c1) in A.type_ranges.items():
        if t == POLY_TYPE:
            keys = poly_keys(cells)
            got = [rm.target_quality(mesh.points[cells[k]], k, targets[k]) for k in keys]
            q = np.concatenate([g[0] for g in got])
        else:
            name = KERNEL_TYPE_NAMES[t]
            q, _ = rm.target_quality(mesh.points[cells[name]], name, targets[name])
        np.testing.assert_allclose(state.q[c0:c1], q, rtol=0, atol=1e-12)
    regular = MeshState(A, mesh.points, interior_free(mesh))
    assert np.abs(regular.q - state.q).max() > 0.05  # the frames changed what is measured


@pytest.mark.parametrize("case", ["sample", "mixed", "thin"])
def test_getme_iteration_in_target_frames_matches_reference(case, sample, mixed):
    from .test_passes import thin_layer_block

    mesh = {"sample": sample, "mixed": mixed, "thin": thin_layer_block()}[case]
    A, free = mesh_arrays(mesh), interior_free(mesh)
    W = random_targets(A, mesh.points, seed=2)
    state = MeshState(A.with_frames(frames(W)), mesh.points, free)
    resets = state.getme_step(0.6, 0.8, 1.0)
    cells = rm.mesh_cells(mesh)
    expected, ref_resets = rm.getme_iteration(
        mesh.points, cells, free, 0.6, 0.8, 1.0, targets=by_type(A, W, cells)
    )
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets
    regular = MeshState(A, mesh.points, free)
    regular.getme_step(0.6, 0.8, 1.0)
    assert np.abs(regular.P - state.P).max() > 1e-3


def test_polyhedra_getme_in_target_frames_matches_reference(dual):
    A, free = mesh_arrays(dual), interior_free(dual)
    W = random_targets(A, dual.points, seed=3)
    state = MeshState(A.with_frames(frames(W)), dual.points, free)
    Y, _ = state.transform_cells("getme", (0.5, 0.9, 0.0))
    c0, c1 = A.type_ranges[POLY_TYPE]
    cells = rm.mesh_cells(dual)
    targets = by_type(A, W, cells)
    for i, k in enumerate(poly_keys(cells)):
        c = c0 + i
        expected = rm.getme_transform(dual.points[cells[k]], k, 0.5, 0.9, targets[k])[0]
        np.testing.assert_allclose(Y[A.cptr[c] : A.cptr[c + 1]], expected, rtol=0, atol=1e-12)
    assert c1 - c0 > 10


@pytest.mark.parametrize("case", ["sample", "mixed"])
def test_laplace_pass_in_target_frames_matches_reference(case, sample, mixed):
    mesh = {"sample": sample, "mixed": mixed}[case]
    A, free = mesh_arrays(mesh), interior_free(mesh)
    W = random_targets(A, mesh.points, seed=4)
    state = MeshState(A.with_frames(frames(W)), mesh.points, free)
    resets = state.laplace_step()
    expected, ref_resets = rm.laplace_iteration(
        mesh.points, rm.mesh_cells(mesh), free, targets=by_type(A, W, rm.mesh_cells(mesh))
    )
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets


def test_tet_register_passes_take_frames_as_the_general_passes():
    from hepsmooth.mesh import passes

    m = distort_interior(layered_block(4, ("tetra", "tetra")), 0.25, seed=3)
    A = mesh_arrays(m)
    F = frames(random_targets(A, m.points, seed=5))
    (c0, c1), n_slots = A.type_ranges[0], len(A.cnodes)
    results = []
    for k in (passes.cell_kernels(0), passes.cell_kernels(0, registers=False)):
        q, ok = np.zeros(c1), np.zeros(c1, dtype=bool)
        Y, w = np.zeros((n_slots, 3)), np.zeros(c1)
        k.evaluate(m.points, c0, c1, A.cptr, A.cnodes, q, ok, F)
        k.getme(m.points, c0, c1, A.cptr, A.cnodes, q, 0.7, 0.6, 0.5, Y, w, F)
        results.append((q, ok, Y, w))
    for a, b in zip(*results, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)


# --- the target kinds ----------------------------------------------------------------------


def stretched(mesh, factors=(1.0, 1.0, 0.25)):
    return mesh.with_points(mesh.points * np.asarray(factors))


def test_an_affine_image_of_the_reference_cell_is_its_own_initial_target():
    """A single hexahedron stretched and sheared by a known map: its initial target is the
    stretch of that map (polar decomposition, computed here independently)."""
    from hepsmooth.mesh.targets import reference_cell

    R = reference_cell("hexahedron")
    M = np.array([[2.0, 0.3, 0.0], [0.0, 0.5, 0.1], [0.0, 0.0, 0.25]])
    mesh = hs.Mesh(R @ M.T + [1.0, -2.0, 0.5], [hs.CellBlock("hexahedron", np.arange(8)[None])])
    W = target_maps(mesh, mesh_arrays(mesh), "initial")[0]
    u, s, _ = np.linalg.svd(M)
    np.testing.assert_allclose(W, u @ np.diag(s) @ u.T, rtol=0, atol=1e-12)
    q = hs.cell_quality(mesh, energy=False, target="initial")["hexahedron"].quality
    np.testing.assert_allclose(q, 1.0, rtol=0, atol=1e-12)
    assert hs.cell_quality(mesh, energy=False)["hexahedron"].quality[0] < 0.5


def test_the_neighbourhood_mean_keeps_a_geometric_grading():
    """log W linear in the level (a boundary layer growing by a constant ratio) is kept by
    the averaging wherever the neighbourhood is symmetric."""
    m = layered_block(6, ("hexahedron",) * 6)
    A = mesh_arrays(m)
    level = np.arange(A.num_cells) // (A.num_cells // 6)
    L = np.zeros((A.num_cells, 3, 3))
    L[:, 2, 2] = level * np.log(1.3)
    out = spd_exp(neighbourhood_mean(A, L.reshape(-1, 9)))
    inner = (level > 0) & (level < 5)
    np.testing.assert_allclose(out[inner, 2, 2], 1.3 ** level[inner], rtol=1e-12)
    np.testing.assert_allclose(spd_log(spd_exp(L.reshape(-1, 9))), L, atol=1e-12)


def graded_block(n: int = 6, growth: float = 1.6):
    """``n`` hexahedron layers, each ``growth`` times as high as the one below (a boundary
    layer in miniature), cells ``n`` wide: undistorted, built with intent."""
    m = layered_block(n, ("hexahedron",) * n)
    z = m.points[:, 2]
    return m.with_points(np.column_stack([m.points[:, :2] * n, (growth**z - 1) / (growth - 1)]))


def test_initial_target_keeps_a_graded_undistorted_mesh():
    """The regular target pulls the layers toward cubes; the initial one (a linear grading:
    the fit of docs/spec.md §4.11 keeps it exactly) leaves every cell where it is."""
    m = graded_block()
    vol = m.cell_volumes()
    err = {}
    for target in ("regular", "initial-size", "initial"):
        out, info = hs.smooth_mesh(m, "getme", target=target, return_info=True)
        err[target] = np.abs(out.cell_volumes() / vol - 1).max()
        assert info.target == target and info.after["all"].invalid == 0
    assert err["regular"] > 0.5
    assert err["initial"] < 1e-9
    assert err["initial-size"] < err["regular"]


def test_initial_target_improves_a_noisy_graded_mesh_against_its_design():
    design = graded_block()
    noisy = distort_interior(design, 0.3, seed=4)
    truth = hs.cell_targets(design, "initial")

    def worst(mesh):
        return min(c.quality.min() for c in hs.cell_quality(mesh, False, truth).values())

    out, info = hs.smooth_mesh(noisy, "getme", target="initial", return_info=True)
    assert 1 - worst(out) < 0.25 * (1 - worst(noisy))  # measured: 0.964 -> 0.997
    assert info.after["all"].min > info.before["all"].min
    assert worst(out) > worst(hs.smooth_mesh(noisy, "getme", target="regular"))
    vol = np.abs(out.cell_volumes() / design.cell_volumes() - 1)
    assert np.median(vol) < np.median(np.abs(noisy.cell_volumes() / design.cell_volumes() - 1))


def test_field_target_of_a_size_and_of_a_metric(sample):
    mesh = with_point_data(sample, h=np.full(len(sample.points), 0.5))
    W = target_maps(mesh, mesh_arrays(mesh), "field", "h")
    np.testing.assert_allclose(W, 0.5 * np.eye(3)[None].repeat(len(W), 0), atol=1e-15)
    M = np.zeros((len(sample.points), 6))
    M[:, :3] = [1.0, 4.0, 16.0]  # xx, yy, zz: unit lengths 1, 1/2, 1/4
    mesh = with_point_data(sample, metric=M)
    W = target_maps(mesh, mesh_arrays(mesh), "field", "metric")
    np.testing.assert_allclose(W[0], np.diag([1.0, 0.5, 0.25]), atol=1e-14)
    _, info = hs.smooth_mesh(mesh, "getme-simultaneous", target_field="metric",
                               return_info=True)  # fmt: skip
    assert info.target == "field" and info.after["all"].invalid == 0


@pytest.mark.parametrize(
    ("keywords", "words"),
    [
        ({"target": "round"}, "target must be one of"),
        ({"target": "field"}, "needs target_field"),
        ({"target": "initial", "target_field": "h"}, "target_field names the field"),
        ({"target_field": "nope"}, "neither point nor cell data"),
        ({"target_field": "bad"}, "positive"),
        ({"target_field": "two"}, "2 components"),
    ],
)
def test_bad_targets_are_one_line_errors(keywords, words, sample):
    n = len(sample.points)
    mesh = with_point_data(sample, bad=np.full(n, -1.0), two=np.ones((n, 2)))
    with pytest.raises(InputError, match=words):
        hs.smooth_mesh(mesh, **keywords)


def test_targets_in_dask_parts_equal_one_process(sample):
    pytest.importorskip("distributed")
    from hepsmooth.dask import smooth_mesh as dask_smooth

    noisy = distort_interior(stretched(sample), 0.1, seed=1)
    one = hs.smooth_mesh(noisy, "getme-simultaneous", target="initial")
    parts = dask_smooth(noisy, parts=2, method="getme-simultaneous", target="initial")
    np.testing.assert_allclose(parts.points, one.points, rtol=0, atol=1e-12)


def test_the_command_line_smooths_and_measures_against_a_target(tmp_path):
    import json

    from hepsmooth.io import write

    from ..helpers import assert_user_error, cli

    src, out = tmp_path / "graded.vtu", tmp_path / "out.vtu"
    write(src, distort_interior(graded_block(), 0.2, seed=1))
    proc = cli("smooth", str(src), str(out), "--quiet", "--json")
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["target"] == "initial" and "layer cells" in record["target_reason"]
    proc = cli("smooth", str(src), str(out), "--quiet", "--target", "regular")
    assert proc.returncode == 0 and "target" not in proc.stdout
    proc = cli("quality", str(out), "--target", "initial", "--no-conformity", "--json")
    assert json.loads(proc.stdout)["target"] == "initial"
    assert_user_error(cli("smooth", str(src), str(out), "--target-field", "nope"), "nope")
