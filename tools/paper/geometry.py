"""The computations behind the paper's examples, on single heptahedra ``(7, 3)``.

Node numbering is the paper's ``h1 .. h7`` (``h1 .. h6`` = base ``b0 .. b5``,
``h7`` = apex); transformations are numbered by the paper's equations (1)-(5).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import hepsmooth as hs

from .data import EQUATIONS, SIGMA


def transform(
    H: np.ndarray,
    eq: int,
    orientation: str = "paper",
    scaling: str = "sqrt",
    sigma: float = SIGMA,
) -> np.ndarray:
    """One step of the paper's transformation ``(eq)`` (1-5); paper orientation, σ = 0.1."""
    return hs.transform(H, EQUATIONS[eq], sigma=sigma, orientation=orientation, scaling=scaling)


def lateral_edges(H: np.ndarray) -> np.ndarray:
    """Lengths ``|h_k h_7|``, k = 1..6."""
    return np.linalg.norm(H[:6] - H[6], axis=1)


def base_edges(H: np.ndarray) -> np.ndarray:
    """Lengths ``|h_k h_(k+1)|`` of the base, k = 1..6 (cyclic)."""
    return np.linalg.norm(np.roll(H[:6], -1, axis=0) - H[:6], axis=1)


def scaled_normals(H: np.ndarray, orientation: str, scaling: str) -> np.ndarray:
    """The seven face normals scaled as ``n/|n|`` (``unit``) or ``n/√|n|`` (``sqrt``)."""
    n = hs.normals(H, orientation)
    norm = np.linalg.norm(n, axis=1)[:, None]
    return n / (norm if scaling == "unit" else np.sqrt(norm))


def apex_plus_centroid_formula(
    H: np.ndarray, orientation: str = "paper", scaling: str = "sqrt"
) -> float:
    """z of ``a + c_7 + σν_7``: what the paper printed for the apex of (5) and (3)."""
    return float(H[6, 2] + transform(H, 5, orientation, scaling)[6, 2])


def scale_residual(H: np.ndarray, eq: int, scaling: str, s: float = 0.5) -> float:
    """``max |T(sH) - s T(H)|`` (paper §4.1), paper orientation."""
    return float(
        np.max(
            np.abs(transform(s * H, eq, scaling=scaling) - s * transform(H, eq, scaling=scaling))
        )
    )


def equal_edge_sigmas(H: np.ndarray, directions: np.ndarray) -> list[float]:
    """Nonzero σ with ``|h'_k h'_(k+1)| = |h'_(k+1) h'_(k+2)|`` for ``h' = h + σ d``, k = 1..5.

    Each condition is a quadratic in σ; for the paper's Example 8 heptahedron its
    constant term vanishes (all base edges are equal at σ = 0), so the other root is
    ``-c1 / c2``. Signed: a negative root means no σ >= 0 except 0 itself.
    """
    b, d = H[:6], directions[:6]
    out = []
    for k in range(5):
        i, j, m = k, k + 1, (k + 2) % 6
        e0, e1 = b[i] - b[j], d[i] - d[j]
        f0, f1 = b[j] - b[m], d[j] - d[m]
        c2 = e1 @ e1 - f1 @ f1
        c1 = 2.0 * (e0 @ e1 - f0 @ f1)
        c0 = e0 @ e0 - f0 @ f0
        if abs(c0) > 1e-12:
            raise ValueError("equal_edge_sigmas assumes equal edges at sigma = 0")
        out.append(float(-c1 / c2))
    return out


def tet_mean_ratio_variant(
    T: np.ndarray, W: np.ndarray, squared: bool = True, inverted: str = "zero"
) -> float:
    """Mean ratio of one tet ``(4, 3)`` under the paper's formula variants (paper §4.3).

    ``squared``: ``||S||_F²`` (standard) or ``||S||_F`` (as printed). ``inverted``:
    ``"zero"`` (a tet with det <= 0 contributes 0, the standard) or ``"abs"`` (use |det|).
    """
    A = (T[1:] - T[0]).T
    S = A @ np.linalg.inv(W)
    det = float(np.linalg.det(S))
    if det <= 0.0:
        if inverted == "zero":
            return 0.0
        det = -det
    fro2 = float(np.sum(S * S))
    return 3.0 * det ** (2.0 / 3.0) / (fro2 if squared else np.sqrt(fro2))


def regular_hexagonal_pyramid(height: float = 1.0) -> np.ndarray:
    """Positively oriented regular hexagonal pyramid, base circumradius 1, base in z = 0."""
    t = np.arange(6) * np.pi / 3
    H = np.zeros((7, 3))
    H[:6, 0], H[:6, 1] = np.cos(t), np.sin(t)
    H[6, 2] = height
    return H


def energy_iterates(
    H: np.ndarray,
    center: Any,
    steps: int = 4,
    sigma: float = SIGMA,
    orientation: str = "paper",
    scaling: str = "sqrt",
) -> list[float]:
    """Energies ``f(H_0), ..., f(H_(steps-1))`` along iterates of (2), fixed BDAMe centre."""
    out = []
    X = H
    for _ in range(steps):
        out.append(float(hs.energy(X, center=center)))
        X = transform(X, 2, orientation, scaling, sigma)
    return out
