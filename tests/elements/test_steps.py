"""hepsmooth.elements.steps.transform_steps: what ``hepsmooth transform`` runs."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements.steps import BeyondFloatRange, transform_steps


@pytest.fixture
def batch() -> np.ndarray:
    return hs.elements.regular_pyramid() + 0.1 * np.random.default_rng(0).standard_normal(
        (20, 7, 3)
    )


def test_normalized_steps_are_smooths_steps(batch):
    steps = transform_steps(batch, "face-normal", 5, sigma=0.2)
    S, info = hs.smooth(batch, "face-normal", sigma=0.2, max_iter=5, tol=0.0, untangle="off",
                        return_info=True)  # fmt: skip
    np.testing.assert_array_equal(steps.elements, S)
    assert steps.mean.tolist() == info.history.mean_ratio_mean[1:]
    assert steps.min.tolist() == info.history.mean_ratio_min[1:]
    np.testing.assert_allclose(steps.elements.mean(axis=1), batch.mean(axis=1), atol=1e-12)


def test_raw_steps_are_repeated_transforms(batch):
    steps = transform_steps(batch, "decomposition", 3, sigma=0.5, normalize=False)
    expected = batch
    for k in range(3):
        expected = hs.transform(expected, "decomposition", sigma=0.5)
        q = hs.mean_ratio(expected)
        assert (steps.mean[k], steps.min[k]) == (q.mean(), q.min())
    np.testing.assert_array_equal(steps.elements, expected)
    zero = transform_steps(batch, iterations=0, normalize=False)
    assert zero.elements is batch and zero.mean.shape == zero.min.shape == (0,)


def test_raw_steps_beyond_float_range_name_the_step(batch):
    with pytest.raises(BeyondFloatRange, match="beyond float range") as caught:
        transform_steps(batch, "decomposition", 1000, normalize=False)
    assert 1 < caught.value.step < 1000 and caught.value.method == "decomposition"
    assert isinstance(caught.value, hs.InputError)


def test_iterations_are_checked(batch):
    with pytest.raises(ValueError, match="iterations must be an integer >= 0"):
        transform_steps(batch, iterations=-1)
