"""Shared fixtures: seeded random heptahedra and the known regular shapes."""

from __future__ import annotations

import numpy as np
import pytest

from hepsmooth.elements import regular_pyramid


def perturbed(n_elements: int, noise: float = 0.2, n: int = 6, seed: int = 0) -> np.ndarray:
    """Regular n-gonal pyramids (circumradius 1, height 1) with Gaussian node noise."""
    rng = np.random.default_rng(seed)
    return regular_pyramid(n) + noise * rng.standard_normal((n_elements, n + 1, 3))


def random_convex(n_elements: int, n: int = 6, seed: int = 0) -> np.ndarray:
    """Random convex elements: a strictly convex planar base (counter-clockwise), apex above.

    Bases are drawn as sorted random angles with random radii and kept only
    when every turn is to the left, so the pyramid over them is convex.
    """
    rng = np.random.default_rng(seed)
    bases = np.zeros((0, n, 2))
    while len(bases) < n_elements:
        t = np.sort(rng.uniform(0, 2 * np.pi, (4 * n_elements, n)), axis=1)
        r = rng.uniform(0.7, 1.3, (4 * n_elements, n))
        b = np.stack([r * np.cos(t), r * np.sin(t)], axis=-1)
        e = np.roll(b, -1, axis=1) - b
        turn = (
            e[..., 0] * np.roll(e, -1, axis=1)[..., 1] - e[..., 1] * np.roll(e, -1, axis=1)[..., 0]
        )
        bases = np.concatenate([bases, b[np.all(turn > 1e-3, axis=1)]])
    out = np.zeros((n_elements, n + 1, 3))
    out[:, :n, :2] = bases[:n_elements]
    out[:, n, :2] = rng.uniform(-0.2, 0.2, (n_elements, 2))
    out[:, n, 2] = rng.uniform(0.3, 2.0, n_elements)
    return out


def mixed_elements(n: int, N: int, seed: int, dtype=np.float64) -> np.ndarray:
    """``N`` elements: 3/4 a perturbed regular pyramid (noise 0.2), 1/4 fully random.

    Moved off the origin and scaled so that translation/scale handling is exercised.
    """
    rng = np.random.default_rng(seed)
    m = N - N // 4
    pert = regular_pyramid(n) + 0.2 * rng.standard_normal((m, n + 1, 3))
    wild = rng.uniform(-1.0, 1.0, (N - m, n + 1, 3))
    X = np.concatenate([pert, wild]) * 2.5 + np.array([3.0, -1.0, 2.0])
    return X.astype(dtype)


def close(got, expected, rtol: float, atol: float | None = None) -> None:
    """``assert_allclose``; ``atol`` (default ``rtol``) is relative to the expected size."""
    expected = np.asarray(expected, dtype=np.float64)
    scale = max(float(np.abs(expected).max()), 1.0) if expected.size else 1.0
    atol = rtol if atol is None else atol
    np.testing.assert_allclose(
        np.asarray(got, dtype=np.float64), expected, rtol=rtol, atol=atol * scale
    )


@pytest.fixture
def hexpyr() -> np.ndarray:
    return regular_pyramid(6)
