"""hepsmooth.dask on element batches (issue 14, items 1 and 4): on a LocalCluster this test
starts itself, results equal the in-memory API bit for bit."""

from __future__ import annotations

import os

import numpy as np
import pytest

import hepsmooth as hs

da = pytest.importorskip("dask.array")
distributed = pytest.importorskip("distributed")
hd = pytest.importorskip("hepsmooth.dask")

from ..helpers import assert_user_error, run  # noqa: E402


def _batch(n=3000, nodes=7, seed=0, dtype=np.float64):
    rng = np.random.default_rng(seed)
    X = hs.elements.regular_pyramid(nodes - 1) + 0.2 * rng.standard_normal((n, nodes, 3))
    return X.astype(dtype)


@pytest.fixture(scope="module")
def client():
    X = _batch(10)  # compile (or load) the kernels here first: the workers load the cache
    hs.transform(X), hs.smooth(X), hs.energy(X), hs.mean_ratio(X), hs.regularity(X)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:  # fmt: skip
        with distributed.Client(cluster) as c:
            yield c


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_every_function_equals_the_in_memory_api_on_the_cluster(client, dtype):
    X = _batch(dtype=dtype)
    D = hd.as_batch(X, chunk=437)  # chunks of odd sizes
    pairs = [
        (hd.transform(D, "apex-centroid", sigma=0.3), hs.transform(X, "apex-centroid", sigma=0.3)),
        (hd.smooth(D), hs.smooth(X)),
        (hd.energy(D), hs.energy(X)),
        (hd.mean_ratio(D), hs.mean_ratio(X)),
        (hd.valid(D), hs.valid(X)),
    ]
    for lazy, expected in pairs:
        got = client.compute(lazy).result()
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)  # bit for bit
    columns = client.gather(client.compute(list(hd.regularity(D))))
    for got, expected in zip(columns, hs.regularity(X), strict=True):
        np.testing.assert_array_equal(got, expected)


def test_bipyramids_and_chunks_across_nodes_are_merged(client):
    X = _batch(800, nodes=6)
    D = da.from_array(X, chunks=(300, 2, 3))  # splits elements: rechunked to whole elements
    out = hd.smooth(D, family="bipyramid")
    assert out.chunks[1] == (6,) and out.chunks[2] == (3,)
    np.testing.assert_array_equal(client.compute(out).result(), hs.smooth(X, family="bipyramid"))


def test_a_killed_worker_s_chunks_are_recomputed(client, tmp_path):
    """The first task to run kills its worker process; the scheduler reruns the lost chunks
    on the restarted worker and the output is complete and identical."""
    X = _batch(4000)
    marker = str(tmp_path / "killed")

    def die_once(block):
        if block.size and not os.path.exists(marker):  # (dask may call it on a 0-size meta)
            open(marker, "w").close()
            os._exit(1)  # the worker process dies mid-batch
        return block

    meta = np.empty((0, 0, 0), X.dtype)
    D = da.from_array(X, chunks=(500, -1, -1)).map_blocks(die_once, dtype=X.dtype, meta=meta)
    got = client.compute(hd.transform(D)).result()
    assert os.path.exists(marker)
    np.testing.assert_array_equal(got, hs.transform(X))


def test_a_bad_chunk_names_the_element_in_the_whole_array(client):
    X = _batch(3000)
    X[2222, 3, 1] = np.nan
    with pytest.raises(ValueError, match=r"first at element 2222\b"):
        client.compute(hd.mean_ratio(hd.as_batch(X, chunk=500))).result()


def test_arguments_are_checked_when_the_graph_is_built():
    D = hd.as_batch(_batch(100), chunk=30)
    with pytest.raises(ValueError, match="method must be one of"):
        hd.transform(D, method="nope")
    with pytest.raises(ValueError, match="sigma must be"):
        hd.smooth(D, sigma=-1.0)
    with pytest.raises(ValueError, match="nodes per pyramid"):
        hd.as_batch(np.zeros((10, 3, 3)))
    with pytest.raises(TypeError, match="float32 or float64"):
        hd.as_batch(np.zeros((10, 7, 3), dtype=np.int64))
    with pytest.raises(ValueError, match="defined for n-gonal pyramids only"):
        hd.transform(
            hd.as_batch(_batch(10, nodes=6), family="bipyramid"), "apex", family="bipyramid"
        )


@pytest.mark.parametrize("suffix", [".npy", ".zarr"])
def test_batches_on_disk_round_trip_and_failures_leave_nothing(tmp_path, suffix):
    X = _batch(2000)
    src = tmp_path / "in.npy"
    np.save(src, X)
    out = tmp_path / f"out{suffix}"
    hd.save_batch(hd.transform(hd.open_batch(src, chunk=300)), out)
    back = hd.open_batch(out).compute()
    np.testing.assert_array_equal(back, hs.transform(X))
    bad = X.copy()
    bad[1500, 0, 0] = np.inf
    np.save(src, bad)
    out2 = tmp_path / f"failed{suffix}"
    with pytest.raises(ValueError, match="first at element 1500"):
        hd.save_batch(hd.transform(hd.open_batch(src, chunk=300)), out2)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["in.npy", out.name])


def test_smooth_batch_from_the_command_line(tmp_path):
    X = _batch(1500)
    np.save(tmp_path / "in.npy", X)
    proc = run("smooth-batch", str(tmp_path / "in.npy"), str(tmp_path / "out.zarr"),
               "--chunk", "400", "--progress")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "1500 elements in 4 chunks" in proc.stdout and "100% Completed" in proc.stderr
    np.testing.assert_array_equal(hd.open_batch(tmp_path / "out.zarr").compute(), hs.smooth(X))
    proc = run("smooth-batch", str(tmp_path / "out.zarr"), str(tmp_path / "t.npy"),
               "--iterations", "2", "--method", "apex")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    T = hs.transform(hs.transform(hs.smooth(X), "apex"), "apex")
    np.testing.assert_array_equal(np.load(tmp_path / "t.npy"), T)


def test_smooth_batch_errors(tmp_path):
    X = _batch(100)
    X[42, 1, 2] = np.nan
    np.save(tmp_path / "in.npy", X)
    proc = run("smooth-batch", str(tmp_path / "in.npy"), str(tmp_path / "out.npy"))
    assert_user_error(proc, "in.npy", "first at element 42")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.npy"]
    proc = run("smooth-batch", str(tmp_path / "in.npy"), str(tmp_path / "out.vtu"))
    assert_user_error(proc, "out.vtu", ".npy or .zarr")
    proc = run("smooth-batch", str(tmp_path / "missing.npy"), str(tmp_path / "o.npy"))
    assert_user_error(proc, "no such batch")


def test_smooth_batch_untangles_unless_told_off(tmp_path):
    from hepsmooth.cli.text import paper_heptahedra

    names, H = paper_heptahedra()
    np.save(tmp_path / "in.npy", H)
    for mode in ("auto", "off"):
        out = tmp_path / f"{mode}.npy"
        proc = run("smooth-batch", str(tmp_path / "in.npy"), str(out), "--untangle", mode)
        assert proc.returncode == 0, proc.stderr
        np.testing.assert_array_equal(np.load(out), hs.smooth(H, untangle=mode))
    regular = hs.is_regular(np.load(tmp_path / "auto.npy"))
    assert regular.all() and not hs.is_regular(np.load(tmp_path / "off.npy"))[names.index("E1")]
