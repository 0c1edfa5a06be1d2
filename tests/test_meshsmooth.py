"""Mesh smoothing (docs/spec.md §4): cell decompositions, q_max, kernels vs NumPy, smooth_mesh."""

from __future__ import annotations

import re
from pathlib import Path

import numba
import numpy as np
import pytest
from _mixedmesh import distort, layered_block
from scipy.optimize import minimize, minimize_scalar

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES, TYPE_NAMES, WEDGE_BEST_HEIGHT
from hepsmooth.io import read
from hepsmooth.mesh import CellBlock, Mesh, MeshInfo, cell_quality, smooth_mesh
from hepsmooth.mesh.arrays import mesh_arrays
from hepsmooth.mesh.generate import honeycomb
from hepsmooth.mesh.loops import MeshState
from hepsmooth.testing import reference_mesh as rm

DATA = Path(__file__).resolve().parents[1] / "data"
MIXED_LAYERS = ("hexahedron", "transition", "tetra", "wedge")


@pytest.fixture(scope="module")
def sample() -> Mesh:
    return read(DATA / "honeycomb_distorted.vtu")


@pytest.fixture(scope="module")
def mixed() -> Mesh:
    """A distorted conforming block of hexahedra, pyramids, tets and wedges."""
    return distort(layered_block(4, MIXED_LAYERS), 0.35, seed=2)


def interior_free(mesh: Mesh) -> np.ndarray:
    free = np.ones(mesh.num_points, dtype=bool)
    free[mesh.boundary_nodes()] = False
    return free


def single_cell_mesh(name: str, X: np.ndarray) -> Mesh:
    return Mesh(X, [CellBlock(name, np.arange(len(X))[None])])


# --- decompositions and q_max ---------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "tets", "virtual", "images", "edges"),
    [
        ("tetra", 1, 0, 1, 6),
        ("pyramid", 4, 1, None, 8),
        ("wedge", 14, 4, 5, 9),
        ("hexahedron", 24, 7, 6, 12),
        ("heptahedron", 6, 1, None, 12),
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


def _q(name: str, X: np.ndarray) -> float:
    return float(rm.quality(X[None], name)[0][0]) * CELL_TYPES[name].q_max


def test_q_max_recomputed():
    """Q_MAX: the best mean ratio of each type under its decomposition (docs/spec.md §4)."""
    assert _q("tetra", CELL_TYPES["tetra"].best(1.0)) == pytest.approx(1.0, abs=1e-14)
    assert _q("hexahedron", CELL_TYPES["hexahedron"].best(1.0)) == pytest.approx(0.8, abs=1e-14)
    families = {
        "pyramid": lambda h: regular_pyramid(4, circumradius=1.0, height=h),
        "heptahedron": lambda h: regular_pyramid(6, circumradius=1.0, height=h),
        "wedge": lambda h: CELL_TYPES["wedge"].best(1.0) * [1.0, 1.0, h / WEDGE_BEST_HEIGHT],
    }
    for name, shape in families.items():
        r = minimize_scalar(
            lambda h, n=name, f=shape: -_q(n, f(h)),
            bounds=(0.4, 1.6),
            method="bounded",
            options={"xatol": 1e-10},
        )
        assert -r.fun == pytest.approx(CELL_TYPES[name].q_max, abs=1e-12), name
    assert minimize_scalar(
        lambda h: -_q("pyramid", families["pyramid"](h)), bounds=(0.4, 1.6), method="bounded"
    ).x == pytest.approx(1.0, abs=1e-4)  # all eight edges equal


@pytest.mark.parametrize("name", ["pyramid", "wedge", "hexahedron", "heptahedron"])
def test_no_shape_beats_q_max(name):
    """Free optimisation over all node coordinates, from a perturbed best cell."""
    X0 = CELL_TYPES[name].best(1.0) + 0.05 * np.random.default_rng(1).standard_normal(
        CELL_TYPES[name].best(1.0).shape
    )
    r = minimize(lambda x: -_q(name, x.reshape(-1, 3)), X0.ravel(), method="BFGS")
    assert -r.fun <= CELL_TYPES[name].q_max + 1e-9
    assert -r.fun == pytest.approx(CELL_TYPES[name].q_max, abs=1e-6)


@pytest.mark.parametrize("name", TYPE_NAMES)
def test_best_cells_have_normalized_quality_one(name):
    cq = cell_quality(single_cell_mesh(name, CELL_TYPES[name].best(2.5)))[name]
    assert cq.valid.all()
    assert cq.quality[0] == pytest.approx(1.0, abs=1e-12)


# --- cell quality ------------------------------------------------------------------------


def test_cell_quality_matches_element_api(sample):
    cq = cell_quality(sample)
    assert set(cq) == {"pyramid", "heptahedron"}
    for name, c in cq.items():
        X = sample.elements(name)
        np.testing.assert_allclose(
            c.quality * CELL_TYPES[name].q_max, hs.mean_ratio(X), rtol=0, atol=1e-14
        )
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


# --- kernels vs the NumPy reference ------------------------------------------------------


def thin_layer_block() -> Mesh:
    """A block whose first GETMe iteration inverts cells (exercises the reset, docs/spec.md §4 step 3)."""
    m = layered_block(3, ("wedge", "tetra", "tetra"))
    P = m.points.copy()
    z = P[:, 2]
    P[:, 2] = np.where(z <= 1, z * 0.01, 0.01 + (z - 1) * 0.3)
    return m.with_points(P)


@pytest.mark.parametrize("case", ["sample", "mixed", "thin"])
@pytest.mark.parametrize(("sigma", "relaxation", "eta"), [(0.5, 1.0, 0.0), (0.78, 0.7, 1.5)])
def test_getme_iteration_matches_reference(case, sigma, relaxation, eta, sample, mixed):
    mesh = {"sample": sample, "mixed": mixed, "thin": thin_layer_block()}[case]
    free = interior_free(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    resets = state.getme_step(sigma, relaxation, eta)
    expected, ref_resets = rm.getme_iteration(
        mesh.points, rm.mesh_cells(mesh), free, sigma, relaxation, eta
    )
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets
    if case == "thin" and eta == 0.0:
        assert resets > 0  # the reset path really ran
    assert state.valid.all()


@pytest.mark.parametrize("case", ["sample", "mixed"])
def test_laplace_pass_matches_reference(case, sample, mixed):
    mesh = {"sample": sample, "mixed": mixed}[case]
    free = interior_free(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    resets = state.laplace_step()
    expected, ref_resets = rm.laplace_iteration(mesh.points, rm.mesh_cells(mesh), free)
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets
    assert (state.P != mesh.points).any()


# --- smooth_mesh on the shipped sample ---------------------------------------------------


@pytest.fixture(scope="module")
def sample_runs(sample):
    return {m: smooth_mesh(sample, m, return_info=True) for m in hs_methods()}


def hs_methods():
    return ("getme", "getme-simultaneous", "getme-sequential", "laplace")


@pytest.mark.parametrize("method", hs_methods())
def test_sample_improves_and_keeps_boundary(method, sample, sample_runs):
    before = sample.points.copy()
    out, report = sample_runs[method]
    assert isinstance(report, MeshInfo) and report.method == method
    b, a = report.before["all"], report.after["all"]
    assert a.invalid == 0
    assert a.min > b.min and a.mean > b.mean
    fixed = sample.boundary_nodes()
    assert np.array_equal(out.points[fixed], sample.points[fixed])  # bit-identical
    assert np.array_equal(sample.points, before)  # input untouched
    assert out is not sample and out.points is not sample.points
    # the report's "after" is the returned mesh
    cq = cell_quality(out, energy=False)
    assert min(c.quality.min() for c in cq.values()) == pytest.approx(a.min, abs=1e-15)
    assert report.fixed_nodes == len(fixed)


def test_combined_min_at_least_simultaneous(sample_runs):
    combined = sample_runs["getme"][1]
    simultaneous = sample_runs["getme-simultaneous"][1]
    assert combined.after["all"].min >= simultaneous.after["all"].min
    assert combined.iterations == simultaneous.iterations
    assert combined.sequential_steps > 0


def test_sample_report(sample_runs):
    report = sample_runs["getme"][1]
    text = report.table()
    for word in ("pyramid", "heptahedron", "all", "before", "after", "getme"):
        assert word in text
    h = report.history
    assert h.phase[0] == "start" and h.phase.count("simultaneous") == report.iterations
    assert "sequential" in h.phase
    assert len(h.mean) == len(h.min) == len(h.step) == len(h.phase)
    assert report.parameters["sigma"] == 0.5 and report.parameters["sequential_relaxation"] == 0.01
    assert report.seconds > 0 and report.converged


def test_user_fixed_nodes_are_bit_identical(sample):
    free = np.flatnonzero(interior_free(sample))
    chosen = free[::3]
    out, report = smooth_mesh(sample, "getme", fixed=chosen, max_steps=3000, return_info=True)
    assert np.array_equal(out.points[chosen], sample.points[chosen])
    assert report.after["all"].invalid == 0
    assert report.fixed_nodes == len(sample.boundary_nodes()) + len(chosen)
    mask = np.zeros(sample.num_points, dtype=bool)
    mask[chosen] = True
    out2 = smooth_mesh(sample, "getme", fixed=mask, max_steps=3000)
    assert np.array_equal(out.points, out2.points)


def test_fix_boundary_false_with_explicit_boundary_is_the_default(sample):
    a = smooth_mesh(sample, "getme-simultaneous")
    b = smooth_mesh(
        sample,
        "getme-simultaneous",
        fix_boundary=False,
        fixed=sample.boundary_nodes(),
    )
    assert np.array_equal(a.points, b.points)
    c = smooth_mesh(sample, "getme-simultaneous", fix_boundary=False, max_iter=1)
    assert not np.array_equal(
        c.points[sample.boundary_nodes()], sample.points[sample.boundary_nodes()]
    )


# --- the distorted honeycomb -----------------------------------------------------


@pytest.fixture(scope="module")
def honeycomb_pair():
    return honeycomb(6, 6, 4), honeycomb(6, 6, 4, distort=0.5, seed=1)


@pytest.mark.parametrize("method", ["getme-simultaneous", "laplace"])
def test_distorted_honeycomb_recovers_ideal_mean(method, honeycomb_pair):
    ideal, distorted = honeycomb_pair
    ideal_mean = smooth_mesh(ideal, method, max_iter=0, return_info=True)[1].before["all"].mean
    _, report = smooth_mesh(distorted, method, return_info=True)
    assert report.before["all"].mean < 0.8 and report.before["all"].min < 0.2
    assert report.after["all"].mean == pytest.approx(ideal_mean, rel=0.01)
    assert report.after["all"].min > 0.8
    assert report.converged


# --- determinism -------------------------------------------------------------------------


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("method", ["getme", "laplace"])
def test_bit_identical_across_thread_counts(method, sample):
    old = numba.get_num_threads()
    try:
        results = []
        for n in (1, 2):
            numba.set_num_threads(n)
            limit = {"max_steps": 5000} if method == "getme" else {}
            out, report = smooth_mesh(sample, method, **limit, return_info=True)
            results.append((out.points, report.history.mean))
    finally:
        numba.set_num_threads(old)
    assert np.array_equal(results[0][0], results[1][0])
    assert results[0][1] == results[1][1]


# --- mixed meshes ------------------------------------------------------------------------


@pytest.mark.parametrize("method", hs_methods())
def test_mixed_mesh_smooths_and_stays_valid(method, mixed):
    out, report = smooth_mesh(mixed, method, return_info=True)
    assert set(report.after) == {"tetra", "pyramid", "wedge", "hexahedron", "all"}
    assert report.after["all"].invalid == 0
    assert report.after["all"].mean > report.before["all"].mean
    assert report.after["all"].min > report.before["all"].min
    assert all(c.valid.all() for c in cell_quality(out, energy=False).values())
    assert (out.cell_volumes() > 0).all()


def test_unsupported_cells_keep_their_nodes(mixed):
    """Nodes of cells hepsmooth cannot evaluate (here: a quadratic tet) are fixed."""
    interior = np.flatnonzero(interior_free(mixed))[:10]
    extra = CellBlock("tetra10", interior.reshape(1, 10))
    mesh = Mesh(mixed.points, [*mixed.blocks, extra])
    out, report = smooth_mesh(mesh, "getme-simultaneous", return_info=True)
    assert np.array_equal(out.points[interior], mixed.points[interior])
    assert report.fixed_nodes == len(mixed.boundary_nodes()) + 10
    assert out.blocks[-1] is extra


# --- errors ------------------------------------------------------------------------------


def test_invalid_start_mesh_is_refused(sample):
    P = sample.points.copy()
    node = np.flatnonzero(interior_free(sample))[7]
    P[node] += [3.0, 3.0, 0.0]  # far through its neighbours
    bad = sample.with_points(P)
    n_bad = sum(int((~c.valid).sum()) for c in cell_quality(bad, energy=False).values())
    assert n_bad > 5
    with pytest.raises(ValueError, match=rf"{n_bad} invalid cells .*cells \d+ \(\w+\), ") as exc:
        smooth_mesh(bad)
    assert len(re.findall(r"\d+ \(\w+\)", str(exc.value))) == 5  # five named, then "..."
    assert ", ...;" in str(exc.value) and "valid start mesh" in str(exc.value)
    one = sample.points.copy()
    hep = sample.cells("heptahedron")
    one[hep[5, 6]] = one[hep[5, :6]].mean(axis=0) - [0.0, 0.0, 0.5]  # apex through the base
    with pytest.raises(ValueError, match=r"has 1 invalid cell \(.*cells 5 \(heptahedron\);"):
        smooth_mesh(sample.with_points(one), "laplace")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"method": "gauss"}, ValueError, "method must be one of"),
        ({"sigma": -1.0}, ValueError, "sigma"),
        ({"relaxation": 0.0}, ValueError, "relaxation"),
        ({"max_iter": 1.5}, TypeError, "max_iter"),
        ({"eta": float("nan")}, ValueError, "eta"),
        ({"fixed": np.zeros(3, dtype=bool)}, ValueError, "boolean fixed mask"),
        ({"fixed": [10**9]}, ValueError, "fixed node indices"),
        ({"fixed": [0.5]}, TypeError, "fixed must be"),
        ({"fix_boundary": "yes"}, TypeError, "fix_boundary"),
        ({"progress": 3}, TypeError, "progress"),
        ({"method": "laplace", "sigma": 0.5}, ValueError, "does not use sigma"),
        ({"method": "getme-sequential", "max_iter": 3}, ValueError, "does not use max_iter"),
        ({"method": "getme-simultaneous", "max_steps": 3}, ValueError, "does not use max_steps"),
    ],
)
def test_bad_arguments(kwargs, error, match, sample):
    with pytest.raises(error, match=match):
        smooth_mesh(sample, **kwargs)


def test_not_a_mesh_and_no_cells():
    with pytest.raises(TypeError, match="hepsmooth Mesh"):
        smooth_mesh(np.zeros((4, 3)))
    empty = Mesh(np.zeros((3, 3)), [CellBlock("triangle", np.array([[0, 1, 2]]))])
    with pytest.raises(ValueError, match="no cells to smooth"):
        smooth_mesh(empty)
    assert cell_quality(empty) == {}


# --- progress and limits -----------------------------------------------------------------


def test_progress_and_iteration_limit(sample):
    calls = []
    _, report = smooth_mesh(
        sample,
        "getme",
        max_iter=2,
        max_steps=2500,
        progress=lambda *a: calls.append(a),
        return_info=True,
    )
    assert report.iterations == 2 and report.sequential_steps == 2500
    assert not report.converged  # stopped by max_steps
    assert [c[0] for c in calls[:2]] == [1, 2]  # simultaneous iterations
    assert [c[0] for c in calls[2:]] == [1000, 2000, 2500]  # sequential steps
    for _, mean, minimum in calls:
        assert 0 < minimum <= mean <= 1


def test_tet_register_passes_equal_the_general_passes_bit_for_bit():
    from hepsmooth.mesh import passes

    m = distort(layered_block(4, ("tetra", "tetra")), 0.25, seed=3)
    A = mesh_arrays(m)
    (c0, c1), n_slots = A.type_ranges[0], len(A.cnodes)
    fast, general = passes.cell_kernels(0), passes.cell_kernels(0, registers=False)
    assert fast.getme is not general.getme
    results = []
    for k in (fast, general):
        q, ok = np.zeros(c1), np.zeros(c1, dtype=bool)
        Y, w = np.zeros((n_slots, 3)), np.zeros(c1)
        k.evaluate(m.points, c0, c1, A.cptr, A.cnodes, q, ok)
        k.getme(m.points, c0, c1, A.cptr, A.cnodes, q, 0.7, 0.6, 0.5, Y, w)
        results.append((q, ok, Y, w))
    assert results[0][1].all() and c1 > 100
    for a, b in zip(*results, strict=True):
        np.testing.assert_array_equal(a, b)
