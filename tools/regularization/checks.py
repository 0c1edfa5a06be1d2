"""The study's single measurements beside the main runs: the draft's claims for σ = 0.5, the
fixed point of decomposition GETMe, (2) and (5) without normalization, float32 overflow."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid

from .data import DECOMPOSITION, DECOMPOSITION_MAX_ITER, F32_MAX_ITER, TOL, smooth
from .geometry import base_frame, heights, mean_edges, shape
from .runs import Case


def draft_claim(X: np.ndarray) -> dict[str, float]:
    """The draft's claim (docs/spec.md §6.2): decomposition, σ = 0.5, normalized: base and
    lateral CV after 50 and 200 steps (tol 0): worst, median, p99, share below the bound."""
    out = {}
    for steps in (50, 200):
        R = smooth(X, method=DECOMPOSITION, sigma=0.5, max_iter=steps, tol=0.0)
        r = hs.regularity(R)
        both = np.maximum(r.base_edge_cv, r.lateral_edge_cv)
        out[f"base_{steps}"] = float(r.base_edge_cv.max())
        out[f"lateral_{steps}"] = float(r.lateral_edge_cv.max())
        out[f"median_{steps}"] = float(np.median(both))
        out[f"p99_{steps}"] = float(np.percentile(both, 99))
        out[f"all_{steps}"] = float(r.largest().max())
        out[f"share_{steps}"] = float((both < (3e-3 if steps == 50 else 1e-4)).mean())
    return out


def fixed_point(sigmas: Sequence[float]) -> list[tuple[float, float, float, float]]:
    """Fixed point of decomposition GETMe (tol 0, 3000 steps) from regular pyramids of heights
    0.3, 1, 3: ``(σ, min h/R, max h/R, lateral/base)`` per σ."""
    start = np.stack([regular_pyramid(height=h) for h in (0.3, 1.0, 3.0)])
    rows = []
    for s in sigmas:
        sh = shape(smooth(start, method=DECOMPOSITION, sigma=s, max_iter=3000, tol=0.0))
        hr = sh.height_over_radius
        rows.append((s, float(hr.min()), float(hr.max()), float(sh.lateral_over_base.mean())))
    return rows


def limit_shape(cases: list[Case]) -> dict[str, float]:
    """Limit shape of the converged decomposition elements, over all σ and both sets."""
    hr, lb, ccw, planar = [], [], [], []
    for c in cases:
        if c.method != DECOMPOSITION:
            continue
        sh = shape(c.final)
        ok = hs.is_regular(c.final, TOL)
        hr.append(sh.height_over_radius[ok])
        lb.append(sh.lateral_over_base[ok])
        ccw.append(sh.ccw_60[ok])
        planar.append(hs.regularity(c.final[ok]).planarity)
    hr, lb, ccw, planar = (np.concatenate(a) for a in (hr, lb, ccw, planar))
    return {
        "n": hr.size, "hr_min": float(hr.min()), "hr_max": float(hr.max()),
        "lb_min": float(lb.min()), "lb_max": float(lb.max()),
        "ccw": float(ccw.mean()), "planarity_max": float(planar.max()),
    }  # fmt: skip


def _apex_steps(
    X: np.ndarray, orientation: str, sigma: float, steps: int
) -> tuple[dict, np.ndarray]:
    """(2), no normalization: apex move vs ``k σ |ν_6|`` after 1, 10, ``steps`` steps; the
    last result."""
    nu = np.sqrt(np.linalg.norm(hs.normals(X, orientation=orientation)[:, 6], axis=1))
    out = {}
    for k in (1, 10, steps):
        R = smooth(X, method="apex", sigma=sigma, normalize=False, max_iter=k, tol=0.0,
                      orientation=orientation)  # fmt: skip
        moved = np.linalg.norm(R[:, 6] - X[:, 6], axis=1)
        out[f"{orientation}_dev_{k}"] = float(np.max(np.abs(moved / (k * sigma * nu) - 1.0)))
    return out, R


def apex_without_normalization(X: np.ndarray, sigma: float = 0.1, steps: int = 1000) -> dict:
    """(2) with ``normalize=False``: apex displacement vs ``k σ |ν_6|``, direction, base change."""
    out = {"sigma": sigma, "steps": steps}
    c, nrm, _ = base_frame(X)
    h0 = heights(X, c, nrm)
    for orientation in ("consistent", "paper"):
        devs, R = _apex_steps(X, orientation, sigma, steps)
        out.update(devs)
        h = heights(R, c, nrm)
        if orientation == "consistent":
            reflex = (hs.normals(X)[:, 6] * nrm).sum(axis=1) < 0  # n_6 against the base area
            out["not_away_reflex"] = float(reflex[h <= h0].mean()) if (h <= h0).any() else 1.0
        out[f"{orientation}_base_moved"] = float(np.abs(R[:, :6] - X[:, :6]).max())
        out[f"{orientation}_away"] = float((h > h0).mean())
        out[f"{orientation}_negative_volume"] = float((hs.volume(R) <= 0).mean())
        out[f"{orientation}_height_median"] = float(np.median(h))
    return out


def apex_regular_crossing(sigma: float = 0.1) -> dict:
    """(2), paper orientation, no normalization, regular pyramid: step where the apex crosses."""
    H = regular_pyramid()
    step = sigma * math.sqrt(np.linalg.norm(hs.normals(H, orientation="paper")[6]))
    k = math.floor(1.0 / step) + 1
    R = smooth(H, method="apex", sigma=sigma, normalize=False, max_iter=k, tol=0.0,
                  orientation="paper")  # fmt: skip
    return {"step": step, "k": k, "height": float(R[6, 2]), "volume": float(hs.volume(R))}


def _regular_bases(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` regular bases with a random apex around (0, 0, 1), rotated, scaled and shifted."""
    reg = np.repeat(regular_pyramid()[None], n, axis=0)
    reg[:, 6] = rng.normal(0.0, 0.5, (n, 3))  # random apex around (0, 0, 1)
    reg[:, 6, 2] += 1.0
    theta = rng.uniform(0.0, 2.0 * np.pi, n)  # random rotation about z, scale, shift
    rot = np.zeros((n, 3, 3))
    rot[:, 0, 0] = rot[:, 1, 1] = np.cos(theta)
    rot[:, 0, 1], rot[:, 1, 0], rot[:, 2, 2] = -np.sin(theta), np.sin(theta), 1.0
    reg = np.einsum("nij,nkj->nki", rot, reg) * rng.uniform(0.1, 10.0, n)[:, None, None]
    reg += rng.normal(0.0, 5.0, (n, 1, 3))
    return reg


def fixed_base_idempotent(X: np.ndarray, seed: int) -> dict:
    """(5): ``T(T(H)) = T(H)``; one step equalizes lateral edges for planar regular bases."""
    reg = _regular_bases(X.shape[0], np.random.default_rng(seed))
    out = {}
    for name, S in (("regular", reg), ("noise", X)):
        for s in (0.1, 1.0):
            T1 = hs.transform(S, "apex-centroid-fixed-base", sigma=s)
            T2 = hs.transform(T1, "apex-centroid-fixed-base", sigma=s)
            scale = np.abs(S).max()
            out[f"{name}_{s}_idem"] = float(np.abs(T2 - T1).max() / scale)
            out[f"{name}_{s}_lateral_cv"] = float(hs.regularity(T1).lateral_edge_cv.max())
    return out


def without_normalization(X: np.ndarray, sigmas: Sequence[float]) -> list[dict]:
    """Decomposition with ``normalize=False`` vs ``True``: convergence, iterations, growth;
    and in float32 (overflow)."""
    rows = []
    base0, _ = mean_edges(X)
    kw = dict(method=DECOMPOSITION, tol=TOL, return_info=True)
    for s in sigmas:
        _, info_n = smooth(X, sigma=s, max_iter=DECOMPOSITION_MAX_ITER, **kw)
        R, info = smooth(X, sigma=s, normalize=False, max_iter=DECOMPOSITION_MAX_ITER, **kw)
        base, _ = mean_edges(R)
        growth = np.log10(base / base0)[info.converged] / info.iterations[info.converged]
        with warnings.catch_warnings():  # the overflow is what this measures
            warnings.simplefilter("ignore", RuntimeWarning)
            R32, info32 = smooth(X.astype(np.float32), sigma=s, normalize=False,
                                    max_iter=F32_MAX_ITER, **kw)  # fmt: skip
        rows.append({
            "sigma": s, "n": X.shape[0], "converged": float(info.converged.mean()),
            "same_iterations": float((info.iterations == info_n.iterations).mean()),
            "growth_decades_per_step": float(np.median(growth)) if growth.size else math.nan,
            "size_factor_median": float(np.median(base / base0)),
            "finite": float(np.isfinite(R).all(axis=(1, 2)).mean()),
            "f32_converged": float(info32.converged.mean()),
            "f32_nonfinite": float((~np.isfinite(R32).all(axis=(1, 2))).mean()),
        })  # fmt: skip
    return rows
