"""Shape descriptors of batches of heptahedra ``(N, 7, 3)``: frames, edges, limit shapes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import hepsmooth as hs


def base_frame(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base centroid ``c``, unit base normal (area vector, CCW → up) and in-plane x axis (→ b0)."""
    b = X[:, :6]
    c = b.mean(axis=1)
    area = np.cross(b - c[:, None], np.roll(b, -1, axis=1) - c[:, None]).sum(axis=1)
    nrm = area / np.maximum(np.linalg.norm(area, axis=1), 1e-300)[:, None]
    x = b[:, 0] - c
    x -= (x * nrm).sum(axis=1)[:, None] * nrm
    x /= np.maximum(np.linalg.norm(x, axis=1), 1e-300)[:, None]
    return c, nrm, x


def heights(X: np.ndarray, c: np.ndarray, nrm: np.ndarray) -> np.ndarray:
    """Signed apex height above the plane through ``c`` with unit normal ``nrm``."""
    return ((X[:, 6] - c) * nrm).sum(axis=1)


def mean_edges(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean base edge and mean lateral edge per element."""
    b = X[:, :6]
    base = np.linalg.norm(b - np.roll(b, -1, axis=1), axis=2).mean(axis=1)
    lateral = np.linalg.norm(b - X[:, 6:7], axis=2).mean(axis=1)
    return base, lateral


@dataclass
class Shape:
    """Limit-shape descriptors, one value per element."""

    height_over_radius: np.ndarray  # signed apex height over base plane / base circumradius
    lateral_over_base: np.ndarray  # mean lateral edge / mean base edge
    ccw_60: np.ndarray  # base walked b0..b5 turns +60° (±1e-3°) per node, apex above
    pair_collapse: np.ndarray  # max_i |b_i - b_{i+3}| / mean base edge
    turn_deg: np.ndarray  # median angle between consecutive base nodes about c (degrees)


def shape(X: np.ndarray) -> Shape:
    """Descriptors of the element shapes ``X`` (see :class:`Shape`)."""
    c, nrm, x = base_frame(X)
    y = np.cross(nrm, x)
    rel = X[:, :6] - c[:, None]
    radius = np.linalg.norm(rel, axis=2).mean(axis=1)
    height = heights(X, c, nrm)
    ang = np.arctan2((rel * y[:, None]).sum(axis=2), (rel * x[:, None]).sum(axis=2))
    turn = np.degrees(np.mod(np.roll(ang, -1, axis=1) - ang, 2.0 * np.pi))
    base, lateral = mean_edges(X)
    opposite = np.linalg.norm(X[:, :3] - X[:, 3:6], axis=2).max(axis=1)
    return Shape(
        height_over_radius=height / radius,
        lateral_over_base=lateral / base,
        ccw_60=(np.abs(turn - 60.0) < 1e-3).all(axis=1) & (height > 0),
        pair_collapse=opposite / base,
        turn_deg=np.median(turn, axis=1),
    )


def negative_tets(X: np.ndarray) -> np.ndarray:
    """Number of BDAMe tets with non-positive volume, per element."""
    T = hs.decompose(X)
    e = T[:, :, 1:] - T[:, :, :1]
    det = np.einsum("nti,nti->nt", np.cross(e[:, :, 0], e[:, :, 1]), e[:, :, 2])
    return (det <= 0).sum(axis=1)


def regularity_matrix(X: np.ndarray) -> np.ndarray:
    """The six docs/spec.md §2.4 measures as an ``(N, 6)`` array."""
    return np.stack(hs.regularity(X), axis=1)


def frame_coords(P: np.ndarray) -> np.ndarray:
    """One element ``(7, 3)`` in its base frame: x → b0, z = base normal (CCW base → up)."""
    c, nrm, x = base_frame(P[None])
    y = np.cross(nrm[0], x[0])
    rel = P - c[0]
    return np.stack([rel @ x[0], rel @ y, rel @ nrm[0]], axis=1)
