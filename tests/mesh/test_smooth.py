"""Mesh smoothing with smooth_mesh (docs/spec.md §4): the shipped sample, mixed meshes, errors."""

from __future__ import annotations

import re

import numba
import numpy as np
import pytest

from hepsmooth.mesh import CellBlock, Mesh, MeshInfo, cell_quality, smooth_mesh
from hepsmooth.mesh.generate import honeycomb

from ..helpers import interior_free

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
    out, report = smooth_mesh(sample, "getme", hold=chosen, max_steps=3000, return_info=True)
    assert np.array_equal(out.points[chosen], sample.points[chosen])
    assert report.after["all"].invalid == 0
    assert report.fixed_nodes == len(sample.boundary_nodes()) + len(chosen)
    mask = np.zeros(sample.num_points, dtype=bool)
    mask[chosen] = True
    out2 = smooth_mesh(sample, "getme", hold=mask, max_steps=3000)
    assert np.array_equal(out.points, out2.points)


def test_free_boundary_with_explicit_boundary_is_the_default(sample):
    a = smooth_mesh(sample, "getme-simultaneous")
    b = smooth_mesh(
        sample,
        "getme-simultaneous",
        boundary="free",
        hold=sample.boundary_nodes(),
    )
    assert np.array_equal(a.points, b.points)
    c = smooth_mesh(sample, "getme-simultaneous", boundary="free", max_iter=1)
    assert not np.array_equal(
        c.points[sample.boundary_nodes()], sample.points[sample.boundary_nodes()]
    )


# --- the distorted honeycomb -----------------------------------------------------


@pytest.fixture(scope="module")
def honeycomb_pair():
    # Seed 2: with corner validity (every pyramid base corner positive) the distortion of
    # seed 1 redraws more moves and its worst cell is 0.31; seed 2's is 0.22.
    return honeycomb(6, 6, 4), honeycomb(6, 6, 4, distort=0.5, seed=2)


@pytest.mark.parametrize("method", ["getme-simultaneous", "laplace"])
def test_distorted_honeycomb_recovers_ideal_mean(method, honeycomb_pair):
    ideal, distorted = honeycomb_pair
    ideal_mean = smooth_mesh(ideal, method, max_iter=0, return_info=True)[1].before["all"].mean
    _, report = smooth_mesh(distorted, method, return_info=True)
    assert report.before["all"].mean < 0.8 and report.before["all"].min < 0.25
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


def test_invalid_start_mesh_is_refused_without_untangling(sample):
    P = sample.points.copy()
    node = np.flatnonzero(interior_free(sample))[7]
    P[node] += [3.0, 3.0, 0.0]  # far through its neighbours
    bad = sample.with_points(P)
    n_bad = sum(int((~c.valid).sum()) for c in cell_quality(bad, energy=False).values())
    assert n_bad > 5
    with pytest.raises(ValueError, match=rf"{n_bad} invalid cells .*cells \d+ \(\w+\), ") as exc:
        smooth_mesh(bad, untangle="off")
    assert len(re.findall(r"\d+ \(\w+\)", str(exc.value))) == 5  # five named, then "..."
    assert ", ...;" in str(exc.value) and "valid start mesh" in str(exc.value)
    one = sample.points.copy()
    hep = sample.cells("heptahedron")
    one[hep[5, 6]] = one[hep[5, :6]].mean(axis=0) - [0.0, 0.0, 0.5]  # apex through the base
    with pytest.raises(ValueError, match=r"has 1 invalid cell \(.*cells 5 \(heptahedron\);"):
        smooth_mesh(sample.with_points(one), "laplace", untangle="off")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"method": "gauss"}, ValueError, "method must be one of"),
        ({"sigma": -1.0}, ValueError, "sigma"),
        ({"relaxation": 0.0}, ValueError, "relaxation"),
        ({"max_iter": 1.5}, TypeError, "max_iter"),
        ({"eta": float("nan")}, ValueError, "eta"),
        ({"hold": np.zeros(3, dtype=bool)}, ValueError, "boolean hold= mask"),
        ({"hold": [10**9]}, ValueError, "hold= node indices"),
        ({"hold": [0.5]}, TypeError, "hold= must be"),
        ({"boundary": "yes"}, ValueError, "boundary must be one of"),
        ({"tagged": "keep"}, ValueError, "tagged must be one of"),
        ({"interfaces": True}, ValueError, "interfaces must be one of"),
        ({"regions": "no-such-array"}, ValueError, "not a cell-data array"),
        ({"feature_angle": 200}, ValueError, "feature_angle"),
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
    empty = Mesh(np.zeros((3, 3)), [CellBlock("line", np.array([[0, 1], [1, 2]]))])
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


# --- the stop rule of GETMe sequential -------------------------------------------------------


@pytest.fixture(scope="module")
def hex_block():
    """A distorted structured 12³ hexahedron block (1 728 cells)."""
    from hepsmooth.mesh.generate import distort_interior
    from hepsmooth.testing.samples import layered_block

    return distort_interior(layered_block(12, ("hexahedron",) * 12), 0.35, seed=1)


def test_sequential_stops_when_the_minimum_stops_rising(hex_block):
    """Combined GETMe on a hex block: the sequential phase stops after a few windows of
    2 000 steps (it ran all 10⁶ steps before the stop rule) and keeps the best minimum."""
    _, simultaneous = smooth_mesh(hex_block, "getme-simultaneous", return_info=True)
    _, combined = smooth_mesh(hex_block, "getme", return_info=True)
    assert combined.converged and combined.sequential_steps <= 10_000
    assert combined.after["all"].min >= simultaneous.after["all"].min
    assert combined.after["all"].invalid == 0


def test_sequential_tol_sets_the_window_rise(hex_block):
    loose = smooth_mesh(hex_block, "getme-sequential", sequential_tol=0.1, return_info=True)[1]
    tight = smooth_mesh(
        hex_block, "getme-sequential", sequential_tol=1e-3, max_steps=100_000, return_info=True
    )[1]
    # The window is 2 000 steps (20 cycles of 100): a rise of 0.1 stops it in the first few.
    assert 2000 <= loose.sequential_steps <= 4000
    assert tight.sequential_steps > loose.sequential_steps
    assert tight.after["all"].min >= loose.after["all"].min
    with pytest.raises(ValueError, match="does not use sequential_tol"):
        smooth_mesh(hex_block, "getme-simultaneous", sequential_tol=1e-3)
