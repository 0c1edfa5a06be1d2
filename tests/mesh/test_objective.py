"""Smoothing for a solver metric (docs/spec.md §9.5): ``smooth_mesh(objective=...)``."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.errors import InputError
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.metrics import METRICS, cell_metrics
from hepsmooth.testing import gmsh_meshes

pytest.importorskip("gmsh")


@pytest.fixture(scope="module")
def noisy_dual():
    tets = gmsh_meshes.tet_sphere(0.3)
    dual = median_dual(tets.points, tets.cells("tetra"))
    return distort_interior(dual, 0.3, seed=3, edge=gmsh_meshes.shortest_edges(dual))


@pytest.fixture(scope="module")
def noisy_tets():
    tets = gmsh_meshes.tet_sphere(0.3)
    return distort_interior(tets, 0.3, seed=3, edge=gmsh_meshes.shortest_edges(tets))


def _guarded(base, out, name):
    """The objective run: better worst value than getme alone, valid, the quality guard,
    held (boundary) nodes bit-identical."""
    before = cell_metrics(base, [name, "quality"])
    after = cell_metrics(out, [name, "quality"])
    ok = np.isfinite(before[name])
    if METRICS[name].better == "lower":
        assert after[name][ok].max() < before[name][ok].max()
    else:
        assert after[name][ok].min() > before[name][ok].min()
    q0, q1 = before["quality"], after["quality"]
    has = np.isfinite(q0)
    assert (q1[has] >= np.minimum(q0[has], q0[has].min()) - 1e-12).all()
    b = base.boundary_nodes()
    assert np.array_equal(out.points[b], base.points[b])


def test_non_orthogonality_of_a_noisy_dual(noisy_dual):
    base = hs.smooth_mesh(noisy_dual, "getme")
    out, info = hs.smooth_mesh(noisy_dual, "getme", objective="non-orthogonality",
                               objective_rounds=3, return_info=True)  # fmt: skip
    assert info.after["all"].invalid == 0
    _guarded(base, out, "non-orthogonality")
    o = info.objective
    assert o["name"] == "non-orthogonality" and o["rounds"] >= 1 and o["moves"] > 0
    assert o["worst_after"] < o["worst_before"]
    assert "objective non-orthogonality: worst" in info.table()


def test_scaled_jacobian_of_noisy_tets(noisy_tets):
    base = hs.smooth_mesh(noisy_tets, "getme")
    out, info = hs.smooth_mesh(noisy_tets, "getme", objective="scaled-jacobian",
                               objective_rounds=3, return_info=True)  # fmt: skip
    assert info.after["all"].invalid == 0
    _guarded(base, out, "scaled-jacobian")
    assert info.objective["better"] == "higher"


def test_defaults_unchanged(noisy_tets):
    out, info = hs.smooth_mesh(noisy_tets, "getme-simultaneous", return_info=True)
    again = hs.smooth_mesh(noisy_tets, "getme-simultaneous", objective=None)
    assert info.objective is None and np.array_equal(out.points, again.points)


def test_unknown_objective():
    with pytest.raises(InputError, match="unknown objective 'orthogonality'; known: quality"):
        hs.smooth_mesh(hs.honeycomb(1, 1, 1), objective="orthogonality")


def test_unknown_objective_on_the_command_line(tmp_path):
    src = tmp_path / "in.vtu"
    hs.write(src, hs.honeycomb(1, 1, 1))
    run = subprocess.run(
        [sys.executable, "-m", "hepsmooth", "smooth", str(src), str(tmp_path / "out.vtu"),
         "--objective", "nope", "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown objective 'nope'; known:" in lines[0]


def test_partitioned_runs_refuse_an_objective():
    pytest.importorskip("dask")
    from hepsmooth.dask.meshes import run_options

    with pytest.raises(InputError, match="is not partitioned"):
        run_options("getme", {"objective": "skewness"})


def test_leximax_order():
    from hepsmooth.mesh.objective import _lex_less, _ranked

    old = _ranked(np.array([5.0, 1.0, 3.0, 5.0, 4.0, 2.0, 5.0, 2.0]), np.array([0, 3, 6, 8]))
    assert np.array_equal(old[0], [5.0, 3.0, 1.0])  # each row worst first, -inf padded
    assert np.array_equal(old[2], [5.0, 2.0, -np.inf])
    new = np.array(
        [
            [5.0, 2.0, 1.0],  # the worst as it was, the next better by more than tol: better
            [5.0 + 1e-6, 1.0, 0.0],  # the worst worse: refused, however good the rest
            [5.0, 2.0 - 1e-5, -np.inf],  # better by less than tol: not a move
        ]
    )
    assert _lex_less(new, old, 1e-3).tolist() == [True, False, False]
    assert _lex_less(new, old, 0.0).tolist() == [True, False, True]
    assert not _lex_less(old, old, 0.0).any()  # equal rows (with -inf padding) are no move


def test_objective_names_are_checked():
    from hepsmooth.mesh.objective import check_objective

    assert check_objective(" non-orthogonality, skewness") == "non-orthogonality,skewness"
    with pytest.raises(InputError, match="names a metric twice"):
        check_objective("skewness,skewness")
    with pytest.raises(InputError, match="unknown objective 'skewnes'"):
        check_objective("non-orthogonality,skewnes")


@pytest.fixture(scope="module")
def noisy_closed_dual():
    """polyDualMesh's layout: merged faces, one boundary face per boundary node."""
    tets = gmsh_meshes.tet_sphere(0.3)
    dual = median_dual(tets.points, tets.cells("tetra"), merge_faces=True, merge_boundary=True)
    return distort_interior(dual, 0.3, seed=1, edge=gmsh_meshes.shortest_edges(dual))


def test_two_metrics_at_once(noisy_closed_dual):
    """Both maxima fall below getme's, in one run; the report has a line per metric."""
    names = ("non-orthogonality", "skewness")
    base = hs.smooth_mesh(noisy_closed_dual, "getme")
    out, info = hs.smooth_mesh(noisy_closed_dual, "getme", objective="non-orthogonality, skewness",
                               objective_rounds=10, return_info=True)  # fmt: skip
    assert info.after["all"].invalid == 0
    for name in names:
        _guarded(base, out, name)
    o = info.objective
    assert o["name"] == "non-orthogonality,skewness"
    assert [m["name"] for m in o["metrics"]] == list(names)
    after = cell_metrics(out, names)
    for m in o["metrics"]:
        assert m["worst_after"] == pytest.approx(np.nanmax(after[m["name"]]), rel=1e-12)
    table = info.table()
    assert "objective non-orthogonality: worst" in table and "objective skewness: worst" in table


def test_several_metrics_are_scaled_to_their_worst():
    """z = (b - b_ideal) / (b_worst - b_ideal), the largest per cell (docs/spec.md §9.5)."""
    from hepsmooth.mesh.objective import MetricEvaluator

    ev = MetricEvaluator(None, "non-orthogonality,skewness,scaled-jacobian")
    V = np.array(
        [
            [10.0, 20.0, 40.0, np.nan],  # ideal 0, worst 40
            [0.1, 0.5, 0.2, np.nan],  # ideal 0, worst 0.5
            [0.9, np.nan, 0.2, np.nan],  # "higher": ideal 1, worst 0.2
        ]
    )
    ev.calibrate(V)
    z = ev.combine(V)
    expected = [max(10 / 40, 0.1 / 0.5, 0.1 / 0.8), max(20 / 40, 1.0), 1.0]
    assert z[:3] == pytest.approx(expected, rel=1e-15) and np.isnan(z[3])
    one = MetricEvaluator(None, "scaled-jacobian")
    one.calibrate(V[2:])
    assert np.array_equal(one.combine(V[2:]), -V[2], equal_nan=True)  # one metric: unscaled


def test_two_metrics_on_the_command_line(tmp_path, noisy_closed_dual):
    src, out = tmp_path / "dual.vtu", tmp_path / "out.vtu"
    hs.write(src, noisy_closed_dual)
    run = subprocess.run(
        [sys.executable, "-m", "hepsmooth", "smooth", str(src), str(out),
         "--objective", "non-orthogonality,skewness", "--objective-rounds", "2"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    lines = [s for s in run.stdout.splitlines() if s.startswith("objective ")]
    assert [s.split(":")[0] for s in lines] == [
        "objective non-orthogonality",
        "objective skewness",
    ]
    assert re.search(r"; [12] rounds, \d+ moves, ", lines[0]) and "rounds" not in lines[1]
    assert hs.read(out).num_cells == noisy_closed_dual.num_cells
