"""Input handling of the element API: dtypes, shapes, aliasing, clear errors for bad input."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.methods import PAPER_METHODS as PAPER
from hepsmooth.testing.samples import noisy_pyramids


def test_input_never_modified_and_out_may_alias():
    H = noisy_pyramids(50)
    before = H.copy()
    T = hs.transform(H, "decomposition", sigma=0.5)
    np.testing.assert_array_equal(H, before)
    res = hs.transform(H, "decomposition", sigma=0.5, out=H)
    assert res is H
    np.testing.assert_array_equal(H, T)


@pytest.mark.parametrize("method", [*PAPER, "decomposition"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_in_place_equals_out_of_place_bit_for_bit(method, dtype):
    H = noisy_pyramids(3000, n=5).astype(dtype)
    expected = hs.transform(H, method)
    assert hs.transform(H, method, out=H) is H
    np.testing.assert_array_equal(H, expected)


def test_in_place_makes_no_copy_of_the_batch():
    import tracemalloc

    H = noisy_pyramids(200_000)
    hs.transform(H[:10], "face-normal", out=H[:10])  # compile outside the measurement
    tracemalloc.start()
    hs.transform(H, "face-normal", out=H)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 0.05 * H.nbytes  # the copy it used to make was 100 %


def test_in_place_with_non_finite_input_leaves_it_unchanged():
    H = noisy_pyramids(100)
    H[40, 2, 1] = np.nan
    before = H.copy()
    with pytest.raises(ValueError, match="NaN or infinite coordinates"):
        hs.transform(H, "decomposition", out=H)
    np.testing.assert_array_equal(H, before)


@pytest.mark.parametrize("method", [*PAPER, "decomposition"])
def test_float32_in_float32_out(method):
    H = noisy_pyramids(100)
    T32 = hs.transform(H.astype(np.float32), method)
    assert T32.dtype == np.float32
    np.testing.assert_allclose(T32, hs.transform(H, method), rtol=1e-4, atol=1e-5)
    assert hs.energy(H.astype(np.float32)).dtype == np.float32


def test_empty_and_single_batches(hexpyr):
    empty = np.zeros((0, 7, 3))
    assert hs.transform(empty).shape == (0, 7, 3)
    assert hs.energy(empty).shape == (0,)
    assert isinstance(hs.energy(hexpyr), float)
    assert hs.transform(hexpyr).shape == (7, 3)
    assert hs.decompose(hexpyr).shape == (6, 4, 3)


@pytest.mark.parametrize(
    ("bad", "exc", "words"),
    [
        (np.zeros((5, 7)), ValueError, "shape"),
        (np.zeros((5, 7, 2)), ValueError, "shape"),
        (np.zeros((5, 3, 3)), ValueError, "nodes"),
        (np.zeros((2, 7, 3), dtype=np.int64), TypeError, "int64"),
        (np.zeros((2, 7, 3), dtype=object), TypeError, "object"),
        (np.full((2, 7, 3), np.nan), ValueError, "finite"),
        ("abc", TypeError, "H must be"),
    ],
)
def test_bad_arrays_give_clear_errors(bad, exc, words):
    for f in (hs.transform, hs.energy, hs.mean_ratio, hs.regularity, hs.smooth):
        with pytest.raises(exc, match=words):
            f(bad)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"method": "nope"}, "method must be one of"),
        ({"orientation": "up"}, "orientation must be one of"),
        ({"scaling": "log"}, "scaling must be one of"),
        ({"sigma": -1.0}, "sigma must be"),
        ({"sigma": float("nan")}, "sigma must be"),
        ({"out": np.zeros((7, 3), dtype=np.float32)}, "out must have"),
    ],
)
def test_bad_options_give_clear_errors(hexpyr, kwargs, words):
    with pytest.raises((ValueError, TypeError), match=words):
        hs.transform(hexpyr, **kwargs)


def test_bad_center():
    H = noisy_pyramids(3)
    with pytest.raises(ValueError, match="center must be"):
        hs.energy(H, center=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="even number"):
        hs.energy(regular_pyramid(5), center="diagonals")


@pytest.mark.parametrize("code", [">f8", ">f4"])
def test_big_endian_arrays_work_like_native_ones(code):
    """meshio returns big-endian points for legacy VTK files: every element function takes
    them (a native copy, same precision), the input is left as it was."""
    native = noisy_pyramids(20, seed=4).astype(code[1:])
    big = native.astype(code)
    before = big.copy()
    for fn in (hs.smooth, hs.transform, hs.energy, hs.mean_ratio, hs.volume, hs.valid):
        np.testing.assert_array_equal(fn(big), fn(native))
    np.testing.assert_array_equal(big, before)
    assert hs.smooth(big).dtype == native.dtype
    with pytest.raises(ValueError, match="byte order"):
        hs.transform(native, out=big)


def test_big_endian_batch_file(tmp_path):
    path = tmp_path / "big.npy"
    np.save(path, noisy_pyramids(5, seed=2).astype(">f8"))
    X = hs.read(path)
    assert X.dtype == np.float64 and X.dtype.isnative
