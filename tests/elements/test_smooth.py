"""hepsmooth.smooth: the facts of docs/spec.md §1.4 and §3 and the smoothing issue."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.testing.samples import noisy_pyramids, random_convex


@pytest.fixture(scope="module")
def noisy():
    H = noisy_pyramids(2000, noise=0.2, seed=7)
    S, info = hs.smooth(H, return_info=True)
    return H, S, info


def test_default_smooth_regularizes_noisy_heptahedra(noisy):
    _, S, info = noisy
    ok = hs.is_regular(S, tol=info.tol)
    assert ok.mean() >= 0.99
    np.testing.assert_array_equal(ok, info.converged)
    assert np.all(hs.valid(S)[ok])
    assert np.all(hs.volume(S)[ok] > 0)
    assert info.tol == 1e-6


def test_limit_shape_of_bdame(noisy):
    """docs/spec.md §1.4: apex height / base circumradius ≈ 1.049, lateral / base edge ≈ 1.449."""
    _, S, info = noisy
    S = S[info.converged]
    c = S[:, :6].mean(axis=1)
    radius = np.linalg.norm(S[:, :6] - c[:, None], axis=2).mean(axis=1)
    height = np.linalg.norm(S[:, 6] - c, axis=1)
    base = np.linalg.norm(S[:, 1] - S[:, 0], axis=1)
    lateral = np.linalg.norm(S[:, 6] - S[:, 0], axis=1)
    assert np.median(height / radius) == pytest.approx(1.049, abs=2e-3)
    assert np.median(lateral / base) == pytest.approx(1.449, abs=2e-3)


def test_smooth_keeps_the_input(noisy):
    H, _, _ = noisy
    np.testing.assert_array_equal(H, noisy_pyramids(2000, noise=0.2, seed=7))


def test_random_valid_elements_all_converge():
    H = random_convex(500, seed=4)
    H[:, :6, 2] += np.random.default_rng(4).normal(0, 0.05, (500, 6))  # non-planar bases
    H = H[hs.valid(H)]
    assert len(H) > 400
    S, info = hs.smooth(H, return_info=True)
    assert info.converged.all()
    assert hs.is_regular(S).all()


def test_smooth_is_scale_invariant():
    H = noisy_pyramids(200, seed=8)
    S1, i1 = hs.smooth(H, return_info=True)
    S2, i2 = hs.smooth(1000.0 * H, return_info=True)
    np.testing.assert_allclose(S2, 1000.0 * S1, rtol=1e-8, atol=1e-8 * 1000)
    assert np.mean(i1.iterations == i2.iterations) >= 0.99


@pytest.mark.parametrize("n", [3, 4, 5, 7])
def test_smooth_regularizes_pyramids_up_to_seven_base_nodes(n):
    H = noisy_pyramids(200, n=n, noise=0.1, seed=n)
    _, info = hs.smooth(H, return_info=True, max_iter=3000)
    assert info.converged.mean() >= 0.99


@pytest.mark.parametrize("n", [8, 9])
def test_bdame_folds_bases_of_eight_or_more_nodes_into_a_star(n):
    """Measured: for n >= 8 the regular base is not the attractor; the base winds
    twice around a regular star polygon {n/2} (n = 8: a doubly covered square)."""
    H = noisy_pyramids(50, n=n, noise=0.05, seed=n)
    S, info = hs.smooth(H, return_info=True, max_iter=3000)
    assert not info.converged.any()
    r = hs.regularity(S)
    assert r.base_edge_cv.max() < 1e-6 and r.lateral_edge_cv.max() < 1e-6
    star = 2 * np.cos(2 * np.pi / n) / (2 * np.cos(np.pi / n))  # short diagonal ratio of {n/2}
    np.testing.assert_allclose(r.diagonal_ratio, 1 - star, atol=1e-6)


def test_paper_getme_does_not_regularize_paper_orientation():
    """docs/spec.md §1.4: (1) with paper normals converges to a non-regular limit.

    Its base-edge CV is ≈ 0.25.
    """
    H = noisy_pyramids(50, seed=9)
    S, info = hs.smooth(
        H, method="face-normal", orientation="paper", max_iter=3000, return_info=True
    )
    assert not info.converged.any()
    assert info.history.energy_change[-1] < 1e-12  # it did converge, to something else
    r = hs.regularity(S)
    np.testing.assert_allclose(r.base_edge_cv, 0.2514, atol=1e-3)
    assert not hs.valid(S).any()  # and that limit has inverted BDAMe tets


def test_paper_getme_consistent_orientation_goes_to_the_star():
    """docs/spec.md §1.4: consistent normals give the 'star'.

    Equal edges, and the short diagonal equals the edge.
    """
    H = noisy_pyramids(50, seed=10)
    S, info = hs.smooth(H, method="face-normal", max_iter=3000, return_info=True)
    assert not info.converged.any()
    r = hs.regularity(S)
    assert r.base_edge_cv.max() < 1e-6 and r.short_diagonal_cv.max() < 1e-6
    # mean short diagonal / mean edge = 1 instead of sqrt(3)
    np.testing.assert_allclose(r.diagonal_ratio, 1 - 1 / np.sqrt(3), atol=1e-6)
    # base nodes collapse pairwise: b_i and b_{i+3} coincide
    np.testing.assert_allclose(S[:, :3], S[:, 3:6], atol=1e-5)


def test_regular_elements_are_frozen_bit_identical():
    H = noisy_pyramids(100, seed=12)
    reg = np.stack([regular_pyramid(6, 2.0, 1.3)] * 5)
    batch = np.concatenate([reg, H])
    S, info = hs.smooth(batch, return_info=True)
    np.testing.assert_array_equal(S[:5], reg)
    assert np.all(info.iterations[:5] == 0)
    assert np.all(info.iterations[5:] > 0)


def test_converged_elements_stop_changing():
    H = noisy_pyramids(100, seed=13)
    S, info = hs.smooth(H, return_info=True)
    S2, info2 = hs.smooth(S, return_info=True)
    np.testing.assert_array_equal(S2, S)
    assert np.all(info2.iterations[info.converged] == 0)


def test_float32_agrees_with_float64():
    H = noisy_pyramids(300, seed=14)
    S64 = hs.smooth(H)
    S32 = hs.smooth(H.astype(np.float32))
    assert S32.dtype == np.float32
    np.testing.assert_allclose(S32, S64, atol=1e-4)


def test_deterministic_across_thread_counts():
    H = noisy_pyramids(3000, seed=15)
    saved = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        S1, i1 = hs.smooth(H, return_info=True)
        numba.set_num_threads(saved)
        S2, i2 = hs.smooth(H, return_info=True)
    finally:
        numba.set_num_threads(saved)
    np.testing.assert_array_equal(S1, S2)
    np.testing.assert_array_equal(i1.iterations, i2.iterations)


def test_inverted_input_is_reported_not_silently_converged():
    H = regular_pyramid(6)
    mirrored = H * np.array([1.0, 1.0, -1.0])  # negatively oriented, regular shape
    assert not hs.is_regular(mirrored)  # regular shape but inverted
    S, info = hs.smooth(mirrored[None], return_info=True, untangle="off")
    assert not info.valid_input[0]
    # bdame repairs it: reported as converged only because the result is regular and positive
    assert info.converged[0] == (hs.is_regular(S[0]) and hs.volume(S[0]) > 0)
    assert info.iterations[0] > 0
    S, info = hs.smooth(mirrored[None], return_info=True)  # untangled first, then smoothed
    assert info.untangled[0] and info.converged[0] and hs.is_regular(S[0])


def test_history_and_info():
    H = noisy_pyramids(100, seed=16)
    _, info = hs.smooth(H, return_info=True, max_iter=50)
    h = info.history.as_arrays()
    assert len(h["mean_ratio_mean"]) == info.iterations.max() + 1
    assert h["active"][0] == 100
    assert h["mean_ratio_min"][-1] > h["mean_ratio_min"][0]
    assert "elements regular" in info.summary()


def test_relaxation_and_no_normalization():
    H = noisy_pyramids(50, seed=17)
    S_half = hs.smooth(H, relaxation=0.5, max_iter=2000)
    assert hs.is_regular(S_half).mean() >= 0.98
    raw = hs.smooth(H, method="apex", normalize=False, max_iter=5, tol=0.0)
    moved = np.linalg.norm(raw[:, 6] - H[:, 6], axis=1)
    assert np.all(moved > 0)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"max_iter": -1}, "max_iter"),
        ({"max_iter": 2.5}, "max_iter"),
        ({"tol": -1.0}, "tol"),
        ({"relaxation": 0.0}, "relaxation"),
        ({"relaxation": 1.5}, "relaxation"),
        ({"method": "laplace"}, "method"),
    ],
)
def test_bad_smooth_options(kwargs, words):
    with pytest.raises((ValueError, TypeError), match=words):
        hs.smooth(noisy_pyramids(2), **kwargs)


def test_overflow_without_normalization_warns():
    """Without normalization bdame grows elements; float32 overflows within a few hundred steps."""
    H = noisy_pyramids(20, seed=18).astype(np.float32)
    with pytest.warns(RuntimeWarning, match="overflowed"):
        S, info = hs.smooth(H, normalize=False, max_iter=400, return_info=True)
    assert not info.converged[~np.isfinite(S).all(axis=(1, 2))].any()


def test_result_does_not_depend_on_return_info():
    """Without info the kernel skips plane measures of elements that fail anyway."""
    H = noisy_pyramids(500, seed=19)
    S1 = hs.smooth(H)
    S2, _ = hs.smooth(H, return_info=True)
    np.testing.assert_array_equal(S1, S2)
