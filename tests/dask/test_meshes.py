"""Partitioned mesh smoothing on Dask (issue 14, item 2): hepsmooth.dask.smooth_mesh on a
LocalCluster this test starts itself, against the single-process hepsmooth.smooth_mesh."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hepsmooth as hs

distributed = pytest.importorskip("distributed")
hd = pytest.importorskip("hepsmooth.dask")

from ..helpers import ROOT  # noqa: E402
from ..mesh.test_passes import thin_layer_block  # noqa: E402

#: What "equal" means here: parts add the partial sums of the nodes they share, which
#: rounds differently from one process; measured agreement is ~4e-15 (docs/dask.md).
TOL = 1e-12


@pytest.fixture(scope="module")
def client():
    hs.smooth_mesh(hs.honeycomb(2, 2, 1, distort=0.2), max_steps=10)  # fill numba's cache
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:  # fmt: skip
        with distributed.Client(cluster) as c:
            yield c


def _meshes():
    from hepsmooth.testing import gmsh_meshes as gm

    return {
        "honeycomb": hs.read(ROOT / "data" / "honeycomb_distorted.vtu"),
        "tets": gm.tet_sphere(0.3),
        "thin": thin_layer_block(),
        "plate": gm.plate_with_holes_2d("mixed", h=0.2, jitter=0.3),  # a polygon run
    }


@pytest.mark.parametrize("method", ["getme-simultaneous", "laplace"])
@pytest.mark.parametrize("case", ["honeycomb", "tets", "thin", "plate"])
@pytest.mark.parametrize("parts", [2, 3])
def test_partitioned_smoothing_equals_one_process(client, case, parts, method):
    mesh = _meshes()[case]
    # the thin block's wedge layer is a boundary layer: smoothed as cells here (the reset
    # rounds run), held by a partitioned run's default (test below)
    # target="regular": "auto" would keep the thin layer (its initial target), no resets
    single, si = hs.smooth_mesh(mesh, method, return_info=True, layers="free", target="regular")
    split, pi = hd.smooth_mesh(mesh, parts, client, method, return_info=True, layers="free",
                               target="regular")  # fmt: skip
    scale = np.abs(mesh.points).max()
    assert np.abs(split.points - single.points).max() <= TOL * scale
    assert pi.iterations == si.iterations and pi.reset_nodes == si.reset_nodes
    assert pi.after["all"].mean == pytest.approx(si.after["all"].mean, abs=1e-12)
    assert pi.after["all"].invalid == 0 and pi.parts == parts and pi.exchanged_bytes > 0
    if case == "thin" and method == "getme-simultaneous":
        assert si.reset_nodes > 0  # the reset rounds really ran
    held = ~np.isin(np.arange(mesh.num_points), np.flatnonzero(
        np.linalg.norm(single.points - mesh.points, axis=1) > 0))  # fmt: skip
    np.testing.assert_array_equal(split.points[held], mesh.points[held])


def test_partitioned_runs_hold_boundary_layers_by_default(client):
    mesh = thin_layer_block()
    split, info = hd.smooth_mesh(mesh, 2, client, "getme-simultaneous", return_info=True)
    single = hs.smooth_mesh(mesh, "getme-simultaneous", layers="hold")
    assert info.layers["mode"] == "hold" and info.layers["before"]["count"] == 1
    assert np.abs(split.points - single.points).max() <= TOL * np.abs(mesh.points).max()
    with pytest.raises(hs.InputError, match="sliding nodes"):
        hd.smooth_mesh(mesh, 2, client, "getme-simultaneous", layers="slide")


def test_partitioned_general_polyhedra(client):
    mesh = hs.read(ROOT / "data" / "dual_sphere.vtu")
    for untangle in ("off", "auto"):  # its one cell not star-shaped held, or untangled
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            single = hs.smooth_mesh(mesh, "getme-simultaneous", untangle=untangle)
            split = hd.smooth_mesh(mesh, 2, client, "getme-simultaneous", untangle=untangle)
        assert sum("not star-shaped" in str(w.message) for w in seen) == 2 * (untangle == "off")
        assert np.abs(split.points - single.points).max() <= TOL * np.abs(mesh.points).max()


def test_combined_getme_in_parts_improves_like_one_process(client):
    """GETMe sequential runs per part with the shared nodes held, then over the shared
    nodes: not the single-process phase, so its quality is compared, not its nodes."""
    mesh = hs.read(ROOT / "data" / "honeycomb_distorted.vtu")
    _, si = hs.smooth_mesh(mesh, "getme", return_info=True)
    _, sim = hs.smooth_mesh(mesh, "getme-simultaneous", return_info=True)
    _, pi = hd.smooth_mesh(mesh, 3, client, "getme", return_info=True)
    assert pi.after["all"].invalid == 0
    assert pi.after["all"].min > sim.after["all"].min  # the sequential phases raised it
    assert pi.after["all"].min > si.after["all"].min - 0.01
    assert pi.sequential_steps > 0


def test_a_pvtu_in_and_out(client, tmp_path):
    mesh = hs.read(ROOT / "data" / "honeycomb_distorted.vtu")
    hs.write(tmp_path / "in.pvtu", mesh, pieces=3)
    split = hd.smooth_mesh(tmp_path / "in.pvtu", 3, client, "getme-simultaneous")
    hs.write(tmp_path / "out.pvtu", split)
    back = hs.read(tmp_path / "out.pvtu")
    single = hs.smooth_mesh(mesh, "getme-simultaneous")
    assert back.file_info.pieces == 3
    assert np.abs(back.points - single.points).max() <= TOL * np.abs(mesh.points).max()


def test_what_is_not_partitioned_says_so(client):
    mesh = hs.honeycomb(2, 2, 1, distort=0.2)
    with pytest.raises(hs.InputError, match="sliding"):
        hd.smooth_mesh(mesh, 2, client, "getme-simultaneous", boundary="slide")
    with pytest.raises(ValueError, match="parts must be"):
        hd.smooth_mesh(mesh, 0, client)
    with pytest.raises(TypeError, match="unexpected options"):
        hd.smooth_mesh(mesh, 2, client, sigmaa=1.0)


def test_the_default_client_is_a_local_cluster_it_starts_and_stops():
    mesh = hs.honeycomb(3, 3, 2, distort=0.2, seed=3)
    split = hd.smooth_mesh(mesh, 2, method="getme-simultaneous")
    single = hs.smooth_mesh(mesh, "getme-simultaneous")
    assert np.abs(split.points - single.points).max() <= TOL * np.abs(mesh.points).max()


def test_smooth_in_parts_from_the_command_line(tmp_path):
    from ..helpers import run

    src = ROOT / "data" / "honeycomb_distorted.vtu"
    proc = run("smooth", str(src), str(tmp_path / "s.pvtu"), "--parts", "2",
               "--method", "getme-simultaneous", "--pieces", "2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "in 2 parts on Dask" in proc.stdout
    single = hs.smooth_mesh(hs.read(src), "getme-simultaneous")
    back = hs.read(tmp_path / "s.pvtu")
    assert np.abs(back.points - single.points).max() <= TOL * np.abs(single.points).max()


@pytest.mark.parametrize("method", ["getme-simultaneous", "laplace"])
def test_a_pvtu_smoothed_piece_by_piece_equals_one_process(client, tmp_path, method):
    """Each worker reads and writes its own piece; the border faces, the shared nodes' held
    flags and edges are exchanged instead (hepsmooth.dask.pieces)."""
    mesh = _regions_mesh()
    hs.write(tmp_path / "in.pvtu", mesh, pieces=3)
    info = hd.smooth_pvtu(tmp_path / "in.pvtu", tmp_path / "out.pvtu", client, method)
    single, si = hs.smooth_mesh(mesh, method, return_info=True)
    back = hs.read(tmp_path / "out.pvtu")
    assert back.file_info.pieces == 3 and info.parts == 3
    assert np.abs(back.points - single.points).max() <= TOL * np.abs(mesh.points).max()
    assert info.iterations == si.iterations and info.reset_nodes == si.reset_nodes
    assert info.fixed_nodes == si.fixed_nodes  # boundary and region interface, as in one piece
    assert info.after["all"].mean == pytest.approx(si.after["all"].mean, abs=1e-12)
    assert info.before["all"].count == si.before["all"].count
    np.testing.assert_array_equal(back.cell_data["material"][0], mesh.cell_data["material"][0])


def _regions_mesh() -> hs.Mesh:
    """The honeycomb sample with two materials (a region interface across the pieces)."""
    mesh = hs.read(ROOT / "data" / "honeycomb_distorted.vtu")
    material = []
    for b in mesh.blocks:
        x = mesh.points[b.cells].mean(axis=1)[:, 0]
        material.append((x > np.median(x)).astype(np.int32))
    mesh.cell_data = {"material": material}
    return mesh


def test_smooth_a_pvtu_in_its_pieces_from_the_command_line(tmp_path):
    from ..helpers import assert_user_error, run

    mesh = _regions_mesh()
    hs.write(tmp_path / "in.pvtu", mesh, pieces=2)
    proc = run("smooth", str(tmp_path / "in.pvtu"), str(tmp_path / "out.pvtu"), "--parts", "2",
               "--method", "getme-simultaneous")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "each written by its worker" in proc.stdout
    single = hs.smooth_mesh(mesh, "getme-simultaneous")
    back = hs.read(tmp_path / "out.pvtu")
    assert np.abs(back.points - single.points).max() <= TOL * np.abs(mesh.points).max()
    proc = run("smooth", str(tmp_path / "in.pvtu"), str(tmp_path / "o.pvtu"), "--parts", "3")
    assert_user_error(proc, "has 2 pieces", "--parts 2")


@pytest.fixture
def toy_method(monkeypatch):
    """A phase defined here, outside hepsmooth (half-relaxed GETMe simultaneous through the
    step API), and a method running it: registered for this test only."""
    from hepsmooth import methods
    from hepsmooth.mesh import phases

    class HalfSteps(phases.Phase):
        name = "test-half-steps"
        Parameters = phases.SimultaneousParameters

        def run(self, state, p, log):
            step = lambda: state.cell_step("getme", (p.sigma, 0.5, p.eta))  # noqa: E731
            return phases.iterate(state, step, self.name, 5, 0.0, log)

    method = methods.Method("test-half", methods.MESH, "toy", "tests", 0.5, "meshes",
                            phases=("test-half-steps",))  # fmt: skip
    monkeypatch.setitem(methods.METHODS, method.name, method)
    monkeypatch.setattr(methods, "MESH_METHODS", (*methods.MESH_METHODS, method.name))
    yield method.name
    del phases.PHASES["test-half-steps"], phases.PHASE_PARAMETERS["test-half-steps"]


def test_a_new_phase_runs_in_every_driver_unchanged(client, toy_method, tmp_path):
    """Adding a phase is one class: the one-process run, the Dask parts and the .pvtu
    pieces all run it through the same step API (docs/adding-a-phase.md)."""
    mesh = hs.read(ROOT / "data" / "prisms_distorted.vtu")
    single, si = hs.smooth_mesh(mesh, toy_method, return_info=True)
    split, pi = hd.smooth_mesh(mesh, 2, client, toy_method, return_info=True)
    hs.write(tmp_path / "in.pvtu", mesh, pieces=2)
    info = hd.smooth_pvtu(tmp_path / "in.pvtu", tmp_path / "out.pvtu", client, toy_method)
    pieces = hs.read(tmp_path / "out.pvtu")
    assert si.iterations == pi.iterations == info.iterations == 5
    assert si.after["all"].mean > si.before["all"].mean
    scale = np.abs(mesh.points).max()
    assert np.abs(split.points - single.points).max() <= TOL * scale
    assert np.abs(pieces.points - single.points).max() <= TOL * scale
    plain = hs.smooth_mesh(mesh, "getme-simultaneous", max_iter=5, tol=0.0)
    assert not np.array_equal(plain.points, single.points)  # it really ran its own step


@pytest.mark.parametrize("method", hs.methods.MESH_METHODS)
def test_every_method_runs_in_every_driver(client, method, tmp_path):
    """Every phase of every method, in one process, in Dask parts and in .pvtu pieces: the
    partitioned GETMe sequential is not the one-process phase (compared by quality)."""
    mesh = hs.read(ROOT / "data" / "prisms_distorted.vtu")
    kw = {"max_steps": 2000} if "sequential" in hs.methods.METHODS[method].phases else {}
    _, si = hs.smooth_mesh(mesh, method, return_info=True, **kw)
    _, pi = hd.smooth_mesh(mesh, 2, client, method, return_info=True, **kw)
    hs.write(tmp_path / "in.pvtu", mesh, pieces=2)
    qi = hd.smooth_pvtu(tmp_path / "in.pvtu", tmp_path / "out.pvtu", client, method, **kw)
    for info in (si, pi, qi):
        assert info.method == method and info.after["all"].invalid == 0
        assert info.after["all"].min > info.before["all"].min
        assert info.parameters == si.parameters
