"""One smoothing run (issue 23): the phase registry, typed options and their old spellings."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth import methods
from hepsmooth.mesh import phases
from hepsmooth.mesh.options import NODE_MODES, NodePolicy, RunFlags, defaults
from hepsmooth.mesh.smoothing import RunOptions, smooth_mesh


def test_a_method_naming_an_unknown_phase_fails_at_import():
    table = dict(methods.METHODS)
    table["odd"] = dataclasses.replace(methods.METHODS["getme"], name="odd", phases=("nope",))
    with pytest.raises(ImportError, match="unknown phases \\['nope'\\]"):
        phases.check_methods(table)
    phases.check_methods(methods.METHODS)  # the shipped table is complete


def test_every_method_phase_is_registered_with_typed_parameters():
    for m in methods.MESH_METHODS:
        for name in methods.METHODS[m].phases:
            p = phases.PHASES[name]
            assert p.name == name and dataclasses.is_dataclass(p.Parameters)
            assert p.Parameters.__dataclass_params__.frozen


def test_phases_sharing_a_keyword_share_its_default():
    seen: dict[str, object] = {}
    for phase in phases.PHASES.values():
        for f in dataclasses.fields(phase.Parameters):
            k = phases.keyword_of(f)
            assert seen.setdefault(k, f.default) == f.default, k


def test_settings_fill_defaults_and_refuse_keywords_the_method_ignores():
    s = phases.settings("getme", {"sigma": 0.3})
    assert s.phases["simultaneous"].sigma == s.phases["sequential"].sigma == 0.3
    assert s.phases["sequential"].relaxation == 0.01 and s.phases["simultaneous"].tol == 1e-4
    assert list(s.used()) == ["sigma", "relaxation", "max_iter", "tol", "eta",
                              "sequential_relaxation", "max_steps", "sequential_tol"]  # fmt: skip
    with pytest.raises(hs.InputError, match="does not use tol"):
        phases.settings("getme-sequential", {"tol": 1e-3})
    with pytest.raises(hs.InputError, match="relaxation must"):
        phases.settings("getme", {"relaxation": 2.0})


def test_run_options_validate_once_with_one_vocabulary():
    opts = RunOptions.of("laplace", boundary="slide", interfaces="free", tagged="free")
    assert opts.policy.boundary == "slide" and opts.policy.sliding() == ("boundary",)
    assert opts.policy.roles_keywords()["regions"] is False  # free interfaces: no regions
    assert set(NODE_MODES) == {"hold", "slide", "free"}
    assert RunOptions.of().policy == NodePolicy() and RunOptions.of().flags == RunFlags()
    with pytest.raises(TypeError, match="unexpected options bogus"):
        RunOptions.of("getme", bogus=1)
    with pytest.raises(hs.InputError, match="boundary must be one of"):
        RunOptions.of("getme", boundary="sliding")


def test_smooth_mesh_defaults_are_the_options_defaults():
    import inspect

    params = inspect.signature(smooth_mesh).parameters
    for cls in (NodePolicy, RunFlags):
        for name, default in defaults(cls).items():
            if name != "progress":
                assert params[name].default == default, name
    for k in phases.PHASE_KEYWORDS:  # None: the phase's default (a dataclass field)
        assert params[k].default is None, k


def test_old_spellings_still_work_with_a_deprecation_warning(sample):
    held = sample.boundary_nodes()[:5]
    new = smooth_mesh(sample, "getme-simultaneous", hold=held, boundary="hold")
    with pytest.warns(DeprecationWarning) as seen:
        old = smooth_mesh(sample, "getme-simultaneous", fixed=held, boundary="fixed")
    assert len(seen) == 2 and np.array_equal(old.points, new.points)
    with pytest.raises(hs.InputError, match=r"hold= .* only"):
        smooth_mesh(sample, hold=held, fixed=held)


def test_free_interfaces_smooth_as_if_there_were_one_region():
    from hepsmooth.testing import gmsh_meshes

    mesh = gmsh_meshes.two_boxes(0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free, fi = smooth_mesh(mesh, "laplace", interfaces="free", return_info=True)
        none = smooth_mesh(mesh, "laplace", regions=False)
        _, hi = smooth_mesh(mesh, "laplace", return_info=True)
    assert np.array_equal(free.points, none.points)
    assert hi.held.get("interface", 0) > 0 and fi.held.get("interface", 0) == 0


def test_untangling_is_a_start_phase_that_prepare_runs():
    """Untangling is a phase class with frozen parameters (docs/adding-a-phase.md), run by
    every driver's preparation on the whole mesh; no method names it and it adds no flag."""
    from hepsmooth.mesh.untangle import Untangle, UntangleParameters

    assert isinstance(phases.START_PHASES["untangle"], Untangle)
    assert "untangle" not in phases.PHASES and "untangle" not in phases.PHASE_PARAMETERS
    assert UntangleParameters.__dataclass_params__.frozen
    assert not any("tau" in flag for flag, _ in phases.phase_flags())
    mesh = hs.honeycomb(3, 3, 2, distort=0.2)
    P = mesh.points.copy()
    inner = np.setdiff1d(np.arange(len(P)), mesh.boundary_nodes())
    P[inner[0]] += 3.0 * (P[inner[1]] - P[inner[0]])  # one node pushed through its cells
    _, info = smooth_mesh(mesh.with_points(P), "laplace", return_info=True)
    assert info.untangle.invalid_before > 0 and info.untangle.invalid_after == 0
    assert info.history.phase[1] == "untangle"


def test_the_plain_laplacian_step_equals_its_numpy_reference():
    """One ``laplace-plain`` cell step (``mixed.centroid_cells`` + node averaging): every free
    node at the mean of its cells' vertex centroids, computed here in NumPy, on a mesh of
    every table type and a general polyhedron and on a polygon mesh."""
    from hepsmooth.mesh.arrays import kernel_arrays
    from hepsmooth.mesh.loops import MeshState
    from hepsmooth.mesh.warmup import _every_type, _polygon_meshes

    for mesh in (_every_type(), *_polygon_meshes().values()):
        A = kernel_arrays(mesh)
        free = np.ones(mesh.num_points, dtype=bool)
        free[::3] = False
        state = MeshState(A, mesh.points, free)
        assert state.cell_step("centroid", (), reset=False) == 0
        acc = np.zeros_like(mesh.points)
        count = np.zeros(mesh.num_points)
        for c in range(A.num_cells):
            nodes = A.cnodes[A.cptr[c] : A.cptr[c + 1]]
            acc[nodes] += mesh.points[nodes].mean(axis=0)
            count[nodes] += 1
        want = np.where((free & (count > 0))[:, None], acc / np.maximum(count, 1)[:, None],
                        mesh.points)  # fmt: skip
        np.testing.assert_allclose(state.P, want, rtol=0, atol=1e-14)
