"""Regularization study: which transformation regularizes heptahedra, for which σ.

    python benchmarks/regularization_study.py [--n 10000] [--quick]

Regenerates ``docs/regularization.md`` and the figures ``docs/figures/regularization_*.png``
(needs matplotlib: ``pip install hepsmooth[plot]``). Every random set is seeded,
so the document is deterministic apart from one clearly marked run-time line.

Measured (SPEC §1.4, §2.4, §3):

* every method of ``hepsmooth.smooth`` × several σ on two random sets (Gaussian
  node noise on a regular pyramid; random valid star-shaped elements): share
  that becomes regular, iterations, final mean ratio and validity, and for the
  methods that do not regularize, what they converge to (median regularity
  measures, limit shape, whether the iteration stalled);
* ``normalize=False`` for ``bdame`` and for the paper's (2); idempotency of (5);
* the limit shape of ``bdame``; SPEC's quantitative claims for σ = 0.5;
* stress sets (stronger noise, many invalid inputs; 10 × N random valid elements)
  for the choice of the default σ.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs"
DOC_NAME = "regularization.md"
FIG_PREFIX = "regularization_"

#: Seeds of the random sets (numpy ``default_rng``).
SEEDS = {
    "noise": 1,
    "random_valid": 2,
    "noise_0.3": 3,
    "noise_0.4": 4,
    "random_valid_large": 5,
    "checks": 6,
}
NOISE = 0.2  # node noise standard deviation, × circumradius
STRESS_NOISE = (0.3, 0.4)
LARGE_FACTOR = 10  # the large random-valid stress set has LARGE_FACTOR × N elements

BDAME_SIGMAS = (0.1, 0.3, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 20.0, 50.0)
PAPER_SIGMAS = (0.05, 0.1, 0.3, 1.0)
STRESS_SIGMAS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)
#: The σ the SPEC's prototype used, the baseline the recommendation is compared with.
CURRENT_DEFAULT_SIGMA = 0.5
#: Largest loss in converged share on a stress set, against σ = 0.5, that the
#: recommended σ may have (percentage points).
STRESS_SLACK_PP = 0.1

BDAME_MAX_ITER = 1000
PAPER_MAX_ITER = 300
F32_MAX_ITER = 300  # float32 without normalization: overflows long before
TOL = 1e-6
STALL_TOL = 1e-6  # a run "stalled" when one more step changes no measure by more

#: (method, orientation, paper equation label) of the runs of the main table.
PAPER_RUNS = (
    ("getme", "consistent", "(1)"),
    ("getme", "paper", "(1)"),
    ("apex", "consistent", "(2)"),
    ("centroid", "consistent", "(3)"),
    ("apex-centroid", "consistent", "(4)"),
    ("apex-centroid-fixed-base", "consistent", "(5)"),
)
MEASURES = hs.Regularity._fields
MEASURE_LABELS = ("base edge CV", "short diag CV", "lateral CV", "diag ratio", "planarity",
                  "apex offset")  # fmt: skip
SETS = ("noise", "random_valid")
SET_LABELS = {"noise": "noise 0.2", "random_valid": "random valid"}


# --------------------------------------------------------------------------- sets


def noise_set(n: int, seed: int, amplitude: float = NOISE) -> np.ndarray:
    """Regular hexagonal pyramid (circumradius 1, height 1) + i.i.d. Gaussian node noise."""
    rng = np.random.default_rng(seed)
    return regular_pyramid()[None] + amplitude * rng.standard_normal((n, 7, 3))


def _random_candidates(rng: np.random.Generator, m: int) -> np.ndarray:
    """``m`` random star-shaped heptahedra (not yet filtered for validity)."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, (m, 6)), axis=1)
    radii = rng.uniform(0.5, 1.5, (m, 6))
    X = np.zeros((m, 7, 3))
    X[:, :6, 0] = radii * np.cos(angles)
    X[:, :6, 1] = radii * np.sin(angles)
    X[:, :6, 2] = rng.normal(0.0, 0.05, (m, 6))
    X[:, 6, :2] = rng.normal(0.0, 0.3, (m, 2))
    X[:, 6, 2] = rng.uniform(0.3, 2.0, m)
    return X


def random_valid_set(n: int, seed: int) -> np.ndarray:
    """``n`` random elements whose every BDAMe tet is positive (``hepsmooth.valid``).

    Base nodes at sorted uniform angles with radii U(0.5, 1.5) and z ~ N(0, 0.05),
    apex at xy ~ N(0, 0.3), height U(0.3, 2); candidates failing ``valid`` are dropped.
    """
    rng = np.random.default_rng(seed)
    parts, count = [], 0
    while count < n:
        X = _random_candidates(rng, 2 * n)
        X = X[hs.valid(X)]
        parts.append(X)
        count += X.shape[0]
    return np.concatenate(parts)[:n]


def acceptance_rate(seed: int, m: int = 20000) -> float:
    """Share of random candidates that pass ``hepsmooth.valid``."""
    return float(hs.valid(_random_candidates(np.random.default_rng(seed), m)).mean())


# ---------------------------------------------------------------------- geometry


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
    height = ((X[:, 6] - c) * nrm).sum(axis=1)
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
    """The six SPEC §2.4 measures as an ``(N, 6)`` array."""
    return np.stack(hs.regularity(X), axis=1)


# -------------------------------------------------------------------------- runs


@dataclass
class Case:
    """One ``smooth`` run on one set, summarized."""

    set_name: str
    method: str
    orientation: str
    sigma: float
    normalize: bool
    max_iter: int
    n: int
    converged: float
    it_median: float
    it_p99: float
    q_mean: float
    q_min: float
    valid: float
    invalid_in: int
    repaired: int
    broken: int  # valid on input, invalid at the end
    measures: np.ndarray  # median of each regularity measure at the end
    base_cv_p5_p95: tuple[float, float]
    height_over_radius: float
    lateral_over_base: float
    energy_change_last: float
    shape_step: float  # median max change of the 6 measures in one more step
    node_step: float  # median max node move / mean edge in one more step
    shape_step2: float  # median max change of the 6 measures over two more steps
    history: dict[str, np.ndarray] = field(repr=False)
    final: np.ndarray = field(repr=False)

    @property
    def stalled(self) -> bool:
        """True when one more step leaves the (median) shape unchanged."""
        return self.shape_step < STALL_TOL

    @property
    def end_state(self) -> str:
        """``fixed shape``, ``period 2`` (shape repeats every second step) or ``moving``."""
        if self.stalled:
            return "fixed shape"
        return "period 2" if self.shape_step2 < STALL_TOL else "moving"


def _percentiles(it: np.ndarray) -> tuple[float, float]:
    if it.size == 0:
        return math.nan, math.nan
    return float(np.median(it)), float(np.percentile(it, 99))


def _shape_change(A: np.ndarray, B: np.ndarray) -> float:
    """Median over elements of the largest change of the six regularity measures."""
    with np.errstate(invalid="ignore"):
        d = np.abs(regularity_matrix(B) - regularity_matrix(A))
    return float(np.nanmedian(np.nanmax(np.where(np.isnan(d), np.inf, d), axis=1)))


def _more_steps(R: np.ndarray, kw: dict) -> tuple[float, float, float]:
    """Shape change after one and two further (un-frozen) steps, and node move in one."""
    R1 = hs.smooth(R, **{**kw, "max_iter": 1, "tol": 0.0})
    R2 = hs.smooth(R1, **{**kw, "max_iter": 1, "tol": 0.0})
    base, lateral = mean_edges(R)
    d_node = np.linalg.norm(R1 - R, axis=2).max(axis=1) / (0.5 * (base + lateral))
    return _shape_change(R, R1), float(np.nanmedian(d_node)), _shape_change(R, R2)


def run_case(X: np.ndarray, set_name: str, method: str, orientation: str, sigma: float,
             max_iter: int, normalize: bool = True) -> Case:  # fmt: skip
    """Smooth ``X`` with one option set and summarize the outcome."""
    kw = dict(method=method, sigma=sigma, orientation=orientation, normalize=normalize)
    R, info = hs.smooth(X, max_iter=max_iter, tol=TOL, return_info=True, **kw)
    q = hs.mean_ratio(R)
    med, p99 = _percentiles(info.iterations[info.converged])
    reg = regularity_matrix(R)
    sh = shape(R)
    shape_step, node_step, shape_step2 = _more_steps(R, kw)
    hist = info.history.as_arrays()
    return Case(
        set_name=set_name, method=method, orientation=orientation, sigma=sigma,
        normalize=normalize, max_iter=max_iter, n=X.shape[0],
        converged=float(info.converged.mean()), it_median=med, it_p99=p99,
        q_mean=float(q.mean()), q_min=float(q.min()), valid=float(info.valid.mean()),
        invalid_in=int((~info.valid_input).sum()),
        repaired=int((~info.valid_input & info.valid).sum()),
        broken=int((info.valid_input & ~info.valid).sum()),
        measures=np.nanmedian(reg, axis=0),
        base_cv_p5_p95=tuple(np.nanpercentile(reg[:, 0], [5, 95]).tolist()),
        height_over_radius=float(np.nanmedian(sh.height_over_radius)),
        lateral_over_base=float(np.nanmedian(sh.lateral_over_base)),
        energy_change_last=float(hist["energy_change"][-1]),
        shape_step=shape_step, node_step=node_step, shape_step2=shape_step2,
        history={k: hist[k] for k in ("regularity_max", "mean_ratio_mean")},
        final=R,
    )  # fmt: skip


def present_runs(cases: list[Case]) -> list[tuple[str, str, str]]:
    """The entries of ``PAPER_RUNS`` that were run."""
    done = {(c.method, c.orientation) for c in cases}
    return [run for run in PAPER_RUNS if run[:2] in done]


def main_runs(sets: dict[str, np.ndarray], cfg: argparse.Namespace) -> list[Case]:
    """bdame over ``cfg.bdame_sigmas`` and the paper runs over ``cfg.paper_sigmas``, per set."""
    cases = []
    for name, X in sets.items():
        for s in cfg.bdame_sigmas:
            cases.append(run_case(X, name, "bdame", "consistent", s, BDAME_MAX_ITER))
        for method, orientation, _ in PAPER_RUNS:
            if method not in cfg.paper_methods:
                continue
            for s in cfg.paper_sigmas:
                cases.append(run_case(X, name, method, orientation, s, cfg.paper_max_iter))
    return cases


@dataclass
class StressRow:
    """bdame on one stress set at one σ."""

    set_name: str
    n: int
    sigma: float
    invalid_in: int
    failed: int
    failed_valid_in: int
    it_median: float
    star: int  # failures that ended in the star limit (diagonal ratio measure ≈ 0.4226)


STAR_DIAGONAL = 1.0 - 1.0 / math.sqrt(3.0)  # |1/√3 - 1|: short diagonal = edge


def stress_runs(sets: dict[str, np.ndarray], sigmas: Sequence[float]) -> list[StressRow]:
    """bdame (normalized, max_iter 1000) on the stress sets, per σ."""
    rows = []
    for name, X in sets.items():
        for s in sigmas:
            R, info = hs.smooth(X, sigma=s, max_iter=BDAME_MAX_ITER, tol=TOL, return_info=True)
            bad = ~info.converged
            dr = hs.regularity(R[bad]).diagonal_ratio if bad.any() else np.zeros(0)
            rows.append(StressRow(
                set_name=name, n=X.shape[0], sigma=s, invalid_in=int((~info.valid_input).sum()),
                failed=int(bad.sum()), failed_valid_in=int((bad & info.valid_input).sum()),
                it_median=_percentiles(info.iterations[info.converged])[0],
                star=int((np.abs(np.asarray(dr) - STAR_DIAGONAL) < 1e-3).sum()),
            ))  # fmt: skip
    return rows


# ------------------------------------------------------------------ extra checks


def spec_bdame_claim(X: np.ndarray) -> dict[str, float]:
    """SPEC §1.4: bdame, σ = 0.5, normalized: base/lateral CV after 50 and 200 steps (tol 0)."""
    out = {}
    for steps in (50, 200):
        R = hs.smooth(X, sigma=0.5, max_iter=steps, tol=0.0)
        r = hs.regularity(R)
        both = np.maximum(r.base_edge_cv, r.lateral_edge_cv)
        out[f"base_{steps}"] = float(r.base_edge_cv.max())
        out[f"lateral_{steps}"] = float(r.lateral_edge_cv.max())
        out[f"median_{steps}"] = float(np.median(both))
        out[f"p99_{steps}"] = float(np.percentile(both, 99))
        out[f"all_{steps}"] = float(r.largest().max())
        out[f"share_{steps}"] = float((both < (3e-3 if steps == 50 else 1e-4)).mean())
    return out


def bdame_fixed_point(sigmas: Sequence[float]) -> list[tuple[float, float, float, float]]:
    """Fixed point of bdame (tol 0, 3000 steps) from regular pyramids of heights 0.3, 1, 3.

    Returns ``(σ, min h/R, max h/R, lateral/base)`` per σ.
    """
    start = np.stack([regular_pyramid(height=h) for h in (0.3, 1.0, 3.0)])
    rows = []
    for s in sigmas:
        sh = shape(hs.smooth(start, sigma=s, max_iter=3000, tol=0.0))
        hr = sh.height_over_radius
        rows.append((s, float(hr.min()), float(hr.max()), float(sh.lateral_over_base.mean())))
    return rows


def bdame_limit(cases: list[Case]) -> dict[str, float]:
    """Limit shape of the converged bdame elements, over all σ and both sets."""
    hr, lb, ccw, planar = [], [], [], []
    for c in cases:
        if c.method != "bdame":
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


def apex_without_normalization(X: np.ndarray, sigma: float = 0.1, steps: int = 1000) -> dict:
    """(2) with ``normalize=False``: apex displacement vs ``k σ |ν_6|``, direction, base change."""
    out = {"sigma": sigma, "steps": steps}
    c, nrm, _ = base_frame(X)
    h0 = ((X[:, 6] - c) * nrm).sum(axis=1)
    for orientation in ("consistent", "paper"):
        nu = np.sqrt(np.linalg.norm(hs.normals(X, orientation=orientation)[:, 6], axis=1))
        for k in (1, 10, steps):
            R = hs.smooth(X, method="apex", sigma=sigma, normalize=False, max_iter=k, tol=0.0,
                          orientation=orientation)  # fmt: skip
            moved = np.linalg.norm(R[:, 6] - X[:, 6], axis=1)
            dev = float(np.max(np.abs(moved / (k * sigma * nu) - 1.0)))
            out[f"{orientation}_dev_{k}"] = dev
        h = ((R[:, 6] - c) * nrm).sum(axis=1)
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
    R = hs.smooth(H, method="apex", sigma=sigma, normalize=False, max_iter=k, tol=0.0,
                  orientation="paper")  # fmt: skip
    return {"step": step, "k": k, "height": float(R[6, 2]), "volume": float(hs.volume(R))}


def fixed_base_idempotent(X: np.ndarray, seed: int) -> dict:
    """(5): ``T(T(H)) = T(H)``; one step equalizes lateral edges for planar regular bases."""
    rng = np.random.default_rng(seed)
    n = X.shape[0]
    reg = np.repeat(regular_pyramid()[None], n, axis=0)
    reg[:, 6] = rng.normal(0.0, 0.5, (n, 3))  # random apex around (0, 0, 1)
    reg[:, 6, 2] += 1.0
    theta = rng.uniform(0.0, 2.0 * np.pi, n)  # random rotation about z, scale, shift
    rot = np.zeros((n, 3, 3))
    rot[:, 0, 0] = rot[:, 1, 1] = np.cos(theta)
    rot[:, 0, 1], rot[:, 1, 0], rot[:, 2, 2] = -np.sin(theta), np.sin(theta), 1.0
    reg = np.einsum("nij,nkj->nki", rot, reg) * rng.uniform(0.1, 10.0, n)[:, None, None]
    reg += rng.normal(0.0, 5.0, (n, 1, 3))
    out = {}
    for name, S in (("regular", reg), ("noise", X)):
        for s in (0.1, 1.0):
            T1 = hs.transform(S, "apex-centroid-fixed-base", s)
            T2 = hs.transform(T1, "apex-centroid-fixed-base", s)
            scale = np.abs(S).max()
            out[f"{name}_{s}_idem"] = float(np.abs(T2 - T1).max() / scale)
            out[f"{name}_{s}_lateral_cv"] = float(hs.regularity(T1).lateral_edge_cv.max())
    return out


def bdame_without_normalization(X: np.ndarray, sigmas: Sequence[float]) -> list[dict]:
    """bdame with ``normalize=False`` vs ``True``: convergence, iterations, size growth."""
    rows = []
    base0, _ = mean_edges(X)
    for s in sigmas:
        _, info_n = hs.smooth(X, sigma=s, max_iter=BDAME_MAX_ITER, tol=TOL, return_info=True)
        R, info = hs.smooth(X, sigma=s, normalize=False, max_iter=BDAME_MAX_ITER, tol=TOL,
                            return_info=True)  # fmt: skip
        base, _ = mean_edges(R)
        growth = np.log10(base / base0)[info.converged] / info.iterations[info.converged]
        with warnings.catch_warnings():  # the overflow is what this measures
            warnings.simplefilter("ignore", RuntimeWarning)
            R32, info32 = hs.smooth(X.astype(np.float32), sigma=s, normalize=False,
                                    max_iter=F32_MAX_ITER, tol=TOL, return_info=True)  # fmt: skip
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


# ------------------------------------------------------------- recommendation


def recommend(cases: list[Case], stress: list[StressRow], sigmas: Sequence[float]) -> dict:
    """Fastest σ that regularizes 100 % of both main sets and loses ≤ slack on stress sets."""
    ref = {r.set_name: r.failed / r.n for r in stress if r.sigma == CURRENT_DEFAULT_SIGMA}
    table = []
    for s in sigmas:
        main = [c for c in cases if c.method == "bdame" and c.sigma == s]
        full = bool(main) and all(c.converged == 1.0 for c in main)
        speed = max(c.it_median for c in main) if main else math.inf
        rows = [r for r in stress if r.sigma == s]
        loss = max(((r.failed / r.n - ref.get(r.set_name, 0.0)) * 100 for r in rows), default=0.0)
        ok_stress = bool(rows) and loss <= STRESS_SLACK_PP
        table.append((s, full, speed, loss if rows else math.nan, ok_stress))
    ok = [t for t in table if t[1] and t[4]]
    full_only = [t for t in table if t[1]]
    best = min(ok, key=lambda t: (t[2], t[0])) if ok else None
    fastest_full = min(full_only, key=lambda t: (t[2], t[0])) if full_only else None
    return {"table": table, "best": best, "fastest_full": fastest_full}


def best_sigma(cases: list[Case], set_name: str, method: str, orientation: str) -> float:
    """σ of the run with the smallest median largest-measure (then fewest iterations)."""
    runs = [
        c
        for c in cases
        if (c.set_name, c.method, c.orientation) == (set_name, method, orientation)
    ]
    return min(runs, key=lambda c: (-c.converged, float(np.max(c.measures)), c.sigma)).sigma


# --------------------------------------------------------------------- figures


def _pyplot():
    """matplotlib.pyplot with the Agg backend, or a clear error if matplotlib is missing."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SystemExit(
            "regularization_study.py needs matplotlib for its figures: "
            "pip install 'hepsmooth[plot]' (or pip install matplotlib)"
        ) from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(c: Case) -> str:
    eq = {m: f" {e}" for m, _, e in PAPER_RUNS}.get(c.method, "")
    o = f", {c.orientation}" if c.method == "getme" else ""
    return f"{c.method}{eq}{o}, σ={c.sigma:g}"


def figure_history(cases: list[Case], best: dict, path: Path) -> None:
    """(a) largest regularity measure (batch max) and mean ratio vs iteration, noise set."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.6))
    runs = [("bdame", "consistent"), *[(m, o) for m, o, _ in present_runs(cases)]]
    for method, orientation in runs:
        s = best[(method, orientation)]
        c = next(c for c in cases if (c.set_name, c.method, c.orientation, c.sigma)
                 == ("noise", method, orientation, s))  # fmt: skip
        it = np.arange(c.history["regularity_max"].size)
        lw = 2.4 if method == "bdame" else 1.3
        ax1.semilogy(it, np.maximum(c.history["regularity_max"], 1e-17), lw=lw, label=_label(c))
        ax2.plot(it, c.history["mean_ratio_mean"], lw=lw, label=_label(c))
    ax1.axhline(TOL, color="k", ls=":", lw=1, label=f"tol = {TOL:g}")
    ax1.set(xlabel="iteration", ylabel="largest regularity measure, batch max",
            title="(a) convergence, noise set, each method at its best σ")  # fmt: skip
    ax2.set(xlabel="iteration", ylabel="mean ratio, batch mean", title="mean ratio")
    ax1.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plain_log_axes(axes) -> None:
    """Log axes labelled with plain numbers (0.1, 0.3, 1, ...) instead of powers of ten."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for ax in axes:
        ax.xaxis.set_major_locator(FixedLocator([0.1, 0.3, 0.5, 1, 2, 3, 5, 10, 20, 50]))
        ax.xaxis.set_major_formatter(plain)
        ax.xaxis.set_minor_formatter(NullFormatter())
    axes[1].yaxis.set_major_locator(FixedLocator([50, 70, 100, 150, 200, 300, 500, 700, 1000]))
    axes[1].yaxis.set_major_formatter(plain)
    axes[1].yaxis.set_minor_formatter(NullFormatter())


def figure_sigma(cases: list[Case], stress: list[StressRow], recommended: float | None,
                 path: Path) -> None:  # fmt: skip
    """(b) bdame: share converged, median (p99) iterations and stress failures vs σ."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for name in SETS:
        cs = sorted((c for c in cases if c.method == "bdame" and c.set_name == name),
                    key=lambda c: c.sigma)  # fmt: skip
        s = [c.sigma for c in cs]
        axes[0].semilogx(s, [100 * c.converged for c in cs], "o-", label=SET_LABELS[name])
        axes[1].loglog(s, [c.it_median for c in cs], "o-", label=f"{SET_LABELS[name]}, median")
        axes[1].loglog(s, [c.it_p99 for c in cs], "x--", label=f"{SET_LABELS[name]}, p99")
    for name in dict.fromkeys(r.set_name for r in stress):
        rs = [r for r in stress if r.set_name == name]
        axes[2].semilogx([r.sigma for r in rs], [1e4 * r.failed / r.n for r in rs], "o-",
                         label=f"{name} (N={rs[0].n})")  # fmt: skip
    if recommended is not None:
        for ax in axes:
            ax.axvline(recommended, color="gray", ls=":", lw=1.2,
                       label=f"recommended σ = {recommended:g}")  # fmt: skip
    _plain_log_axes(axes)
    axes[0].set(xlabel="σ", ylabel="% regular within 1000 steps", title="(b) bdame: converged")
    axes[1].set(xlabel="σ", ylabel="iterations (converged elements)", title="iterations")
    axes[2].set(xlabel="σ", ylabel="failures per 10 000", title="stress sets: not regular")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _frame_coords(P: np.ndarray) -> np.ndarray:
    """One element in its base frame: x → b0, z = base normal (CCW base → up)."""
    c, nrm, x = base_frame(P[None])
    y = np.cross(nrm[0], x[0])
    rel = P - c[0]
    return np.stack([rel @ x[0], rel @ y, rel @ nrm[0]], axis=1)


def _node_labels(Q: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """One label per base position; coincident nodes share one (``b0=b3``), close ones too."""
    labels: list[tuple[list[int], np.ndarray]] = []
    for i in range(6):
        for names, p in labels:
            if np.linalg.norm(Q[i, :2] - p) < 0.1:
                names.append(i)
                break
        else:
            labels.append(([i], Q[i, :2]))
    out = []
    for names, p in labels:
        same = all(np.linalg.norm(Q[i, :2] - Q[names[0], :2]) < 1e-6 for i in names)
        out.append((("=" if same else ",").join(f"b{i}" for i in names), p))
    return out


def _draw_top(ax, Q: np.ndarray) -> None:
    ring = np.r_[np.arange(6), 0]
    ax.plot(Q[ring, 0], Q[ring, 1], "-", color="C0", lw=1.5)
    for i in range(6):
        ax.plot([Q[i, 0], Q[6, 0]], [Q[i, 1], Q[6, 1]], color="C1", lw=0.7, alpha=0.6)
    for text, p in _node_labels(Q):
        r = np.linalg.norm(p)
        at = p + (0.12 * p / r if r > 1e-9 else 0.0)
        ax.annotate(text, at, fontsize=9, ha="center", va="center")
    ax.plot(*Q[6, :2], "r^", label="apex")
    ax.annotate("", xy=Q[1, :2] * 0.55, xytext=Q[0, :2] * 0.55,
                arrowprops=dict(arrowstyle="->", color="gray"))  # fmt: skip
    lim = np.abs(Q[:, :2]).max() + 0.35
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal")


def figure_limits(limits: list[tuple[str, np.ndarray]], path: Path) -> None:
    """(c) top and side views of limit shapes, each in its own base frame."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(limits), figsize=(4.3 * len(limits), 8.2))
    for j, (title, P) in enumerate(limits):
        Q = _frame_coords(P)
        Q /= np.linalg.norm(Q[:6, :2], axis=1).mean()  # base circumradius 1
        top, side = axes[0, j], axes[1, j]
        _draw_top(top, Q)
        ring = np.r_[np.arange(6), 0]
        for i in range(6):
            side.plot([Q[i, 0], Q[6, 0]], [Q[i, 2], Q[6, 2]], color="C1", lw=0.8)
        side.plot(Q[ring, 0], Q[ring, 2], "-o", color="C0", ms=3)
        side.plot(Q[6, 0], Q[6, 2], "r^")
        top.set_title(f"{title}\ntop view (base frame; arrow b0 → b1)", fontsize=10)
        side.set(title="side view (x, height)", aspect="equal", xlabel="x", ylabel="height")
        for ax in (top, side):
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------- document


def fmt(x: float, digits: int = 3) -> str:
    """Compact number formatting for tables (``–`` for NaN)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{max(digits - 1, 1)}e}"
    return f"{x:.{digits}g}"


def pct(x: float) -> str:
    """A share as a percentage with enough digits to tell 100 % from 99.99 %."""
    if x == 1.0:
        return "100"
    if x == 0.0:
        return "0"
    return f"{100 * x:.2f}"


def _case_label(c: Case) -> str:
    eq = {m: e for m, _, e in PAPER_RUNS}.get(c.method, "")
    o = f" ({c.orientation})" if c.method == "getme" else ""
    return f"`{c.method}` {eq}{o}".strip()


def table_main(cases: list[Case], set_name: str) -> list[str]:
    """Markdown rows of the main table for one set."""
    lines = [
        "| method | σ | max_iter | % regular | median it | p99 it | q mean | q min | % valid "
        "| invalid in → valid out |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in (c for c in cases if c.set_name == set_name):
        lines.append(
            f"| {_case_label(c)} | {c.sigma:g} | {c.max_iter} | {pct(c.converged)} "
            f"| {fmt(c.it_median)} | {fmt(c.it_p99)} | {c.q_mean:.4f} | {c.q_min:.4f} "
            f"| {pct(c.valid)} | {c.repaired}/{c.invalid_in} |"
        )
    return lines


def table_limits(cases: list[Case], set_name: str) -> list[str]:
    """Markdown rows: what each run converges to (medians at the end, stall test)."""
    head = " | ".join(MEASURE_LABELS)
    lines = [
        f"| method | σ | {head} | base CV p5–p95 | h/R | lateral/base | last Δf "
        "| Δshape 1 step | Δshape 2 steps | Δnode 1 step | end state |",
        "|" + "---|" * (2 + len(MEASURES) + 8),
    ]
    for c in (c for c in cases if c.set_name == set_name):
        ms = " | ".join(fmt(m, 4) for m in c.measures)
        p5, p95 = c.base_cv_p5_p95
        lines.append(
            f"| {_case_label(c)} | {c.sigma:g} | {ms} | {fmt(p5, 4)}–{fmt(p95, 4)} "
            f"| {fmt(c.height_over_radius, 4)} | {fmt(c.lateral_over_base, 4)} "
            f"| {fmt(c.energy_change_last, 2)} | {fmt(c.shape_step, 2)} "
            f"| {fmt(c.shape_step2, 2)} | {fmt(c.node_step, 2)} | {c.end_state} |"
        )
    return lines


def table_stress(stress: list[StressRow]) -> list[str]:
    """Markdown rows of the stress-set table."""
    lines = [
        "| set | N | invalid on input | σ | not regular | of them valid on input "
        "| of them star limit | median it |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in stress:
        lines.append(
            f"| {r.set_name} | {r.n} | {r.invalid_in} | {r.sigma:g} | {r.failed} "
            f"| {r.failed_valid_in} | {r.star} | {fmt(r.it_median)} |"
        )
    return lines


def _find(cases, set_name, method, orientation="consistent", sigma=None) -> list[Case]:
    return [c for c in cases if (c.set_name, c.method, c.orientation) == (set_name, method,
            orientation) and (sigma is None or c.sigma == sigma)]  # fmt: skip


def _verdict(ok: bool) -> str:
    return "**confirmed**" if ok else "**contradicted**"


def findings(r: dict) -> list[str]:
    """The Findings section: each SPEC §1.4 fact against the measurement, and the σ advice."""
    cases = r["cases"]
    out = ["## Findings", ""]
    out += _finding_getme(cases)
    out += _finding_apex(r["apex"], r["apex_regular"], cases)
    out += _finding_fixed_base(r["fixed_base"])
    out += _finding_bdame(r)
    out += _finding_others(cases)
    out += _finding_recommendation(r)
    return out


def _finding_getme(cases: list[Case]) -> list[str]:
    paper = [c for n in SETS for c in _find(cases, n, "getme", "paper")]
    cons = [c for n in SETS for c in _find(cases, n, "getme", "consistent")]
    conv = max(c.converged for c in paper + cons)
    cvs = [c.measures[0] for c in paper]
    lo = min(c.base_cv_p5_p95[0] for c in paper)
    hi = max(c.base_cv_p5_p95[1] for c in paper)
    planar = min(c.measures[4] for c in paper)
    ok_paper = conv == 0 and 0.2 < min(cvs) and max(cvs) < 0.3 and planar > 1e-2
    dr = [c.measures[3] for c in cons]
    edges = max(max(c.measures[0], c.measures[1], c.measures[2]) for c in cons)
    star = [shape(c.final) for c in cons]
    collapse = max(float(np.median(s.pair_collapse)) for s in star)
    turn = [float(np.median(s.turn_deg)) for s in star]
    ok_star = conv == 0 and all(abs(d - STAR_DIAGONAL) < 1e-3 for d in dr) and collapse < 1e-3
    valid_paper = max(c.valid for c in paper)
    neg = np.concatenate([negative_tets(c.final) for c in paper])
    vol_pos = float(np.mean([np.mean(hs.volume(c.final) > 0) for c in paper]))
    hr = [c.height_over_radius for c in paper]
    valid_text = (
        "no element is valid at the end"
        if valid_paper == 0.0
        else f"at most {pct(valid_paper)} % valid at the end"
    )
    spread = "the limit moves slightly with σ" if max(cvs) - min(cvs) > 1e-3 else "any σ"
    valid_cons = min(c.valid for c in cons)
    moving = sorted({f"{c.sigma:g} ({c.orientation})" for c in paper + cons if not c.stalled})
    return [
        f"1. *(1) does not regularize* — {_verdict(conv == 0)}: {pct(conv)} % of the elements "
        "of either set became regular with `getme`, in either orientation, at any σ.",
        f"2. *(1), paper orientation, converges to one non-regular, non-planar limit with "
        f"base-edge CV ≈ 0.25* — {_verdict(ok_paper)}: median base-edge CV "
        f"{min(cvs):.4f}–{max(cvs):.4f} over σ and sets (5th–95th percentile over elements "
        f"{lo:.4f}–{hi:.4f}: every start reaches the same shape; {spread}), median planarity "
        f"≥ {planar:.3f} (a zig-zag base, figure (c)). Not in the SPEC: the limit is "
        f"**tangled** — {valid_text}; "
        f"{int(np.min(neg))}–{int(np.max(neg))} of the 6 BDAMe tets "
        f"(median {np.median(neg):g}) have non-positive volume although the signed volume is "
        f"positive for {pct(vol_pos)} % (apex height / circumradius "
        f"{min(hr):.4f}–{max(hr):.4f}).",
        f"3. *(1), consistent orientation, converges to the degenerate star* — "
        f"{_verdict(ok_star)}: edges and short diagonals equal (largest median CV "
        f"{fmt(edges, 2)}), diagonal-ratio measure {min(dr):.4f}–{max(dr):.4f} "
        f"(= 1 − 1/√3 = {STAR_DIAGONAL:.4f}: short diagonal = edge), consecutive base nodes "
        f"{min(turn):.1f}–{max(turn):.1f}° apart about the centroid, opposite nodes "
        f"b_i, b_(i+3) coincide (median max distance / edge {fmt(collapse, 2)}), so the base "
        f"is a triangle walked twice. `hepsmooth.valid` still accepts it ({pct(valid_cons)} % "
        "valid): every BDAMe tet of a doubly wound triangle is positive; only the regularity "
        "measures expose it.",
        "4. Both (1) limits are fixed points of the shape: one more step changes no median "
        f"measure by more than {STALL_TOL:g}"
        + (
            f", except at σ = {', '.join(moving)}, where {PAPER_MAX_ITER} steps did not "
            "quite reach the limit."
            if moving
            else " for every σ tested."
        ),
    ]


def _finding_apex(a: dict, reg: dict, cases: list[Case]) -> list[str]:
    devs = [a[f"{o}_dev_{k}"] for o in ("consistent", "paper") for k in (1, 10, a["steps"])]
    moved = max(a["consistent_base_moved"], a["paper_base_moved"])
    ok = max(devs) < 1e-9 and moved == 0.0
    norm = [c for n in SETS for c in _find(cases, n, "apex")]
    return [
        f"5. *(2) without normalization has no fixed point; the apex moves σ|ν_6| per step* — "
        f"{_verdict(ok)} (noise set, σ = {a['sigma']:g}): after 1, 10 and {a['steps']} steps "
        f"the apex has moved k·σ·|ν_6| to a relative error ≤ {fmt(max(devs), 2)}, the base "
        f"moved by {fmt(moved, 2)}. Consistent orientation: the apex moves away from the base "
        f"for {pct(a['consistent_away'])} % of the elements; of the rest "
        f"{pct(a['not_away_reflex'])} % have a reflex base angle at b5, where "
        "`n_6 = (b0−b5)×(b4−b5)` points against the base's area vector, so SPEC's 'away from "
        "the base' holds for bases convex at b5. Paper orientation: it moves towards the base for "
        f"{pct(1 - a['paper_away'])} % and {pct(a['paper_negative_volume'])} % are inverted "
        f"after {a['steps']} steps; the regular pyramid (height 1, step "
        f"{reg['step']:.4f}) is inverted after {reg['k']} steps (height {reg['height']:.4f}, "
        f"volume {reg['volume']:.4f})." + _needle(norm),
    ]


def _needle(norm: list[Case]) -> str:
    """The normalized (2) runs: the element degenerates to a needle."""
    if not norm:
        return ""
    lb = [c.lateral_over_base for c in norm]
    return (
        " With normalization (main table) (2) has no fixed point either: it degenerates to a "
        f"needle (median lateral/base edge {fmt(min(lb))}–{fmt(max(lb))} after "
        f"{norm[0].max_iter} steps, growing with σ), and it never changes the base shape (only "
        "its size), so it cannot regularize."
    )


def _finding_fixed_base(f: dict) -> list[str]:
    idem = max(v for k, v in f.items() if k.endswith("_idem"))
    lat = max(f["regular_0.1_lateral_cv"], f["regular_1.0_lateral_cv"])
    ok = idem < 1e-12 and lat < 1e-12
    return [
        f"6. *(5) is idempotent for a fixed base; one step equalizes the lateral edges of a "
        f"planar regular base* — {_verdict(ok)}: max |T(T(H)) − T(H)| / max|H| = "
        f"{fmt(idem, 2)} (regular bases with random apex, rotation, scale and shift, and the "
        f"noise set; σ = 0.1 and 1), lateral-edge CV after one step ≤ {fmt(lat, 2)} for the "
        f"regular bases (noise set: {fmt(f['noise_0.1_lateral_cv'], 3)}, the base stays "
        "irregular). So iterating (5) stops after one step and regularizes nothing but the "
        "apex.",
    ]


def _finding_bdame(r: dict) -> list[str]:
    claim, lim, fp = r["claim"], r["limit"], r["fixed_point"]
    ok_claim = (max(claim["base_50"], claim["lateral_50"]) < 3e-3
                and max(claim["base_200"], claim["lateral_200"]) < 1e-4)  # fmt: skip
    ok_median = claim["median_50"] < 3e-3 and claim["median_200"] < 1e-4
    verdict = (
        _verdict(ok_claim)
        if ok_claim or not ok_median
        else ("**contradicted for the worst elements** (true for the median element)")
    )
    hr = (min(x[1] for x in fp), max(x[2] for x in fp))
    ok_shape = abs(hr[0] - 1.049) < 5e-4 and abs(hr[1] - 1.049) < 5e-4
    bd = [c for c in r["cases"] if c.method == "bdame"]
    sig = sorted({c.sigma for c in bd} - {c.sigma for c in bd if c.converged < 1.0})
    return [
        f"7. *bdame regularizes: σ = 0.5, noise 0.2 → base and lateral CV < 3e-3 after 50 "
        f"steps and < 1e-4 after 200* — {verdict} "
        f"(tol 0, noise set): larger of base and lateral CV after 50 steps median "
        f"{fmt(claim['median_50'], 2)}, p99 {fmt(claim['p99_50'], 2)}, worst element "
        f"{fmt(max(claim['base_50'], claim['lateral_50']), 2)} ({pct(claim['share_50'])} % of "
        f"the elements below 3e-3); after 200 steps median {fmt(claim['median_200'], 2)}, "
        f"worst {fmt(max(claim['base_200'], claim['lateral_200']), 2)} "
        f"({pct(claim['share_200'])} % below 1e-4; largest of all six measures "
        f"{fmt(claim['all_200'], 2)}). 100 % of both sets become regular "
        f"(tol {TOL:g}) for σ ∈ {{{', '.join(f'{s:g}' for s in sig)}}}.",
        f"8. *bdame limit: planar base in counter-clockwise order, h/R ≈ 1.049, lateral/base "
        f"≈ 1.449* — {_verdict(ok_shape and lim['ccw'] == 1.0)}: fixed point (3000 steps, "
        f"tol 0, from heights 0.3, 1, 3, every σ tested) h/R = {hr[0]:.6f}–{hr[1]:.6f}, "
        f"lateral/base = {fp[0][3]:.6f}, the same for every σ. All {lim['n']} converged "
        f"elements of the main runs: h/R {lim['hr_min']:.6f}–{lim['hr_max']:.6f}, "
        f"lateral/base {lim['lb_min']:.6f}–{lim['lb_max']:.6f}, planarity ≤ "
        f"{fmt(lim['planarity_max'], 2)}, {pct(lim['ccw'])} % with the base turning +60° per "
        "node counter-clockwise seen from the apex. (A regular pyramid of another height is "
        "already regular and is returned unchanged, 0 iterations.)",
        "9. *The same idea regularizes hexahedra* — not measured here (heptahedra only).",
    ]


def _breakdown(cases: list[Case]) -> tuple[float, float, float]:
    """bdame: smallest σ failing a main set, smallest σ with an invalid output, fastest σ."""
    bd = sorted((c for c in cases if c.method == "bdame"), key=lambda c: c.sigma)
    fail = next((c.sigma for c in bd if c.converged < 1.0), math.nan)
    invalid = next((c.sigma for c in bd if c.broken > 0), math.nan)
    by_sigma: dict[float, float] = {}
    for c in bd:
        by_sigma[c.sigma] = max(by_sigma.get(c.sigma, 0.0), c.it_median)
    fastest = min(by_sigma, key=lambda s: (by_sigma[s], s)) if by_sigma else math.nan
    return fail, invalid, fastest


def _finding_others(cases: list[Case]) -> list[str]:
    """Not SPEC facts: how the paper's (2)-(5) end, per method over all σ and both sets."""
    out = ["", "Also measured (not in SPEC §1.4), normalized runs of the paper's (2)–(5):", ""]
    for method, _, eq in present_runs(cases):
        cs = [c for c in cases if c.method == method]
        if method == "getme":
            continue
        states = ", ".join(sorted({c.end_state for c in cs}))
        cv = [c.measures[0] for c in cs]
        pl = [c.measures[4] for c in cs]
        out.append(
            f"* {eq} `{method}`: {pct(max(c.converged for c in cs))} % regular at best; end "
            f"state {states}; median base-edge CV {fmt(min(cv), 3)}–{fmt(max(cv), 3)}, "
            f"planarity {fmt(min(pl), 2)}–{fmt(max(pl), 2)}; valid "
            f"at the end {pct(min(c.valid for c in cs))}–{pct(max(c.valid for c in cs))} %."
        )
    return out


def _meets(full: bool, ok: bool, loss: float) -> str:
    if not full:
        return "no"
    if math.isnan(loss):
        return "not run on the stress sets"
    return "yes" if ok else "no"


def _finding_recommendation(r: dict) -> list[str]:
    rec = r["recommendation"]
    best, fastest = rec["best"], rec["fastest_full"]
    fail, invalid, quickest = _breakdown(r["cases"])
    cur = [c for c in r["cases"] if c.method == "bdame" and c.sigma == CURRENT_DEFAULT_SIGMA]
    cur_it = max(c.it_median for c in cur) if cur else math.nan
    lines = ["", "### Default σ of `smooth`", ""]
    if best is None:
        return [*lines, "No σ tested met the criterion below; keep σ = 0.5."]
    lines += [
        f"**Recommendation: σ = {best[0]:g}** (baseline: the SPEC's "
        f"σ = {CURRENT_DEFAULT_SIGMA:g}; `smooth` uses the recommendation). "
        f"Criterion: the fastest σ (smallest median iteration count, worse of the two main "
        f"sets) that (i) regularizes 100 % of both main sets within {BDAME_MAX_ITER} steps "
        f"and (ii) on every stress set leaves at most {STRESS_SLACK_PP:g} percentage points "
        f"more elements non-regular than σ = {CURRENT_DEFAULT_SIGMA:g}. σ = {best[0]:g} "
        f"needs a median {best[2]:g} iterations against {cur_it:g} for σ = "
        f"{CURRENT_DEFAULT_SIGMA:g} ({cur_it / best[2]:.2f}× fewer; the time per iteration "
        f"does not depend on σ).",
    ]
    if fastest is not None and fastest[0] != best[0]:
        lines.append(
            f"The fastest σ with 100 % on both main sets alone is {fastest[0]:g} (median "
            f"{fastest[2]:g} iterations), but larger σ untangles fewer invalid inputs: on the "
            f"stress sets it leaves {fastest[3]:+.3f} percentage points more elements "
            "non-regular than σ = 0.5 (stress table)."
        )
    lines.append(
        f"In the main runs the first σ where a main set is not 100 % regular is {fmt(fail)}, "
        f"the first σ that leaves an element invalid that was valid on input is "
        f"{fmt(invalid)}, and the median iteration count is smallest at σ = {fmt(quickest)}"
        + (" (it grows again for larger σ)." if quickest < max(r["cfg"].bdame_sigmas) else ".")
    )
    lines += [
        "",
        "| σ | 100 % both main sets | median it (worse set) | stress loss vs σ=0.5 (pp) "
        "| meets criterion |",
        "|---|---|---|---|---|",
    ]
    for s, full, speed, loss, ok in rec["table"]:
        lines.append(
            f"| {s:g} | {'yes' if full else 'no'} | {fmt(speed)} | {fmt(loss, 2)} "
            f"| {_meets(full, ok, loss)} |"
        )
    return lines


def _section_header(r: dict) -> list[str]:
    cfg = r["cfg"]
    return [
        "Generated by `python benchmarks/regularization_study.py` — do not edit by hand.",
        "",
        "# Regularization study",
        "",
        f"* Command: `{r['command']}`",
        f"* N = {cfg.n} per main set{' (quick mode)' if cfg.quick else ''}; seeds "
        + ", ".join(f"{k} {v}" for k, v in SEEDS.items())
        + " (numpy `default_rng`).",
        f"* Versions: hepsmooth {hs.__version__}, numba {numba.__version__}, numpy "
        f"{np.__version__}, Python {platform.python_version()}; float64 throughout.",
        f"* Smoothing: `hepsmooth.smooth(..., normalize=True, tol={TOL:g})` unless stated; "
        f"`bdame` max_iter {BDAME_MAX_ITER}; the paper's methods max_iter {cfg.paper_max_iter} "
        "(enough to reach their limits or show they have none; see the end-state column).",
        f"* Run time (the only non-deterministic line): {r['seconds']:.0f} s with "
        f"{numba.get_num_threads()} numba threads.",
        "",
    ]


def _section_sets(r: dict) -> list[str]:
    cfg, sets = r["cfg"], r["sets"]
    inv = {k: int((~hs.valid(X)).sum()) for k, X in sets.items()}
    q = {k: hs.mean_ratio(X) for k, X in sets.items()}
    return [
        "## Distortion model",
        "",
        f"* **noise 0.2** (seed {SEEDS['noise']}): {cfg.n} regular hexagonal pyramids "
        "(`regular_pyramid()`: circumradius 1, height 1) with i.i.d. Gaussian noise of "
        f"standard deviation {NOISE:g} × circumradius on every coordinate of every node. "
        f"**{inv['noise']} of {cfg.n} are invalid on input** (some BDAMe tet non-positive).",
        f"* **random valid** (seed {SEEDS['random_valid']}): base nodes at sorted uniform "
        "random angles, radii U(0.5, 1.5), z ~ N(0, 0.05); apex at xy ~ N(0, 0.3), height "
        "U(0.3, 2); kept only if `hepsmooth.valid` (every BDAMe tet positive; acceptance "
        f"{pct(r['acceptance'])} %). These are star-shaped, not necessarily convex, often "
        f"badly shaped: mean ratio mean {q['random_valid'].mean():.4f}, min "
        f"{q['random_valid'].min():.4f} (noise set: {q['noise'].mean():.4f}, "
        f"{q['noise'].min():.4f}).",
        f"* **stress sets** (bdame only, for the choice of σ): noise 0.3 and 0.4 (seeds "
        f"{SEEDS['noise_0.3']}, {SEEDS['noise_0.4']}, N = {cfg.n}; many elements inverted on "
        f"input) and random valid with {LARGE_FACTOR} × N = {LARGE_FACTOR * cfg.n} elements "
        f"(seed {SEEDS['random_valid_large']}), to see rare failures.",
        "* Regular = all six SPEC §2.4 measures (base-edge CV, short-diagonal CV, lateral-edge "
        f"CV, diagonal-ratio deviation, planarity, apex offset) below tol = {TOL:g} and "
        "positive volume (`SmoothInfo.converged`). Iterations: of the converged elements. "
        "q: BDAMe mean ratio at the end. % valid: every BDAMe tet positive at the end.",
        "",
    ]


def _section_main(r: dict) -> list[str]:
    out = ["## Results per method and σ", ""]
    for name in SETS:
        out += [f"### {SET_LABELS[name]}", "", *table_main(r["cases"], name), ""]
    out += [
        "## What the iterations converge to",
        "",
        "Medians over the elements at the end of each run. `h/R`: signed apex height above "
        "the base plane (normal from the base's area vector, so negative = apex below a "
        "counter-clockwise base = inverted) over the base circumradius; `lateral/base`: mean "
        "lateral over mean base edge. `last Δf`: the history's last `energy_change` (batch "
        "mean |f(H_k) − f(H_k+1)|; frozen converged elements count as 0). `Δshape 1 step` / "
        "`2 steps`: median over elements of the largest change of the six measures after "
        "one / two more (unfrozen) steps; `Δnode`: largest node move / mean edge in one "
        f"step. `end state`: *fixed shape* if Δshape 1 step < {STALL_TOL:g} (the iteration "
        "stalled; the nodes may still move rigidly), *period 2* if only Δshape 2 steps is "
        "below it, else *moving* (no limit reached, or none exists).",
        "",
    ]
    for name in SETS:
        out += [f"### {SET_LABELS[name]}", "", *table_limits(r["cases"], name), ""]
    return out


def _section_checks(r: dict) -> list[str]:
    out = [
        "## bdame: limit shape and fixed point",
        "",
        "| σ | h/R min | h/R max | lateral/base |",
        "|---|---|---|---|",
    ]
    out += [f"| {s:g} | {a:.6f} | {b:.6f} | {c:.6f} |" for s, a, b, c in r["fixed_point"]]
    lim = r["limit"]
    out += [
        "",
        f"Fixed point from regular pyramids of height 0.3, 1 and 3 (3000 steps, tol 0). "
        f"Converged elements of all bdame runs ({lim['n']}): h/R {lim['hr_min']:.6f}–"
        f"{lim['hr_max']:.6f}, lateral/base {lim['lb_min']:.6f}–{lim['lb_max']:.6f}, "
        f"planarity ≤ {fmt(lim['planarity_max'], 2)}, {pct(lim['ccw'])} % counter-clockwise "
        "with +60° per node.",
        "",
        "## bdame without normalization",
        "",
        "| σ | % regular | same iteration count as normalized | size growth per step "
        "(decades) | median size factor at the end | % finite | float32: % regular "
        "| float32: % non-finite |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for b in r["bdame_raw"]:
        out.append(
            f"| {b['sigma']:g} | {pct(b['converged'])} | {pct(b['same_iterations'])} % "
            f"| {fmt(b['growth_decades_per_step'])} | {fmt(b['size_factor_median'], 3)} "
            f"| {pct(b['finite'])} | {pct(b['f32_converged'])} | {pct(b['f32_nonfinite'])} |"
        )
    out += [
        "",
        f"First {r['bdame_raw'][0]['n']} elements of the noise set, max_iter {BDAME_MAX_ITER} "
        f"(float32: {F32_MAX_ITER}). bdame is scale invariant (ν = n/√|n|), so without "
        "normalization it takes the same steps up to a similarity, but the element grows "
        "geometrically. In float64 that is harmless within 1000 steps; in **float32 the "
        "coordinates overflow**: the elements never become regular and end as inf/NaN "
        "(`smooth` now warns when that happens).",
        "",
        "## Stress sets (bdame, normalized, max_iter 1000)",
        "",
        *table_stress(r["stress"]),
        "",
        *_stress_summary(r["stress"]),
        "",
    ]
    return out


def _stress_summary(stress: list[StressRow]) -> list[str]:
    """One paragraph on who fails in the stress sets and how."""
    noise = [x for x in stress if x.set_name.startswith("noise")]
    failed = sum(x.failed for x in noise)
    valid_in = sum(x.failed_valid_in for x in noise)
    valid_rows = [x for x in stress if not x.set_name.startswith("noise")]
    per = [x.failed_valid_in for x in valid_rows]
    star = sum(x.star for x in stress)
    total = sum(x.failed for x in stress)
    trend = []
    for name in dict.fromkeys(x.set_name for x in noise):
        rows = sorted((x for x in noise if x.set_name == name), key=lambda x: x.sigma)
        trend.append(f"{name}: " + ", ".join(f"{x.failed} at σ={x.sigma:g}" for x in rows))
    return [
        f"Of the {failed} failures on the noise stress sets (all σ together), "
        f"{failed - valid_in} were invalid on input ({'; '.join(trend)}). "
        f"The random valid ×{LARGE_FACTOR} set fails {min(per, default=0)}–"
        f"{max(per, default=0)} of {valid_rows[0].n if valid_rows else 0} elements at every "
        f"σ tested."
        + (
            f" {star} of all {total} failures ended in the star limit (diagonal ratio "
            "measure 1 − 1/√3, base a triangle wound twice), the limit of (1) with "
            "consistent orientation, which is thus also a (rarely reached) fixed point of "
            "bdame."
            if total
            else ""
        ),
    ]


def _section_figures(figs: dict[str, Path], doc_dir: Path) -> list[str]:
    rel = {k: p.relative_to(doc_dir).as_posix() for k, p in figs.items()}
    return [
        "## Figures",
        "",
        f"![convergence history]({rel['history']})",
        "",
        "(a) Largest regularity measure over the batch (log scale) and batch-mean mean ratio "
        "per iteration, noise set, each method at its best σ (the σ with the smallest median "
        "final largest measure). Converged bdame elements are frozen below tol.",
        "",
        f"![bdame vs sigma]({rel['sigma']})",
        "",
        "(b) bdame: share regular within 1000 steps, median and 99th-percentile iterations, "
        "and stress-set failures per 10 000, vs σ; dotted: the recommended σ.",
        "",
        f"![limit shapes]({rel['limits']})",
        "",
        "(c) Limit shapes of the first element of the noise set ((1) at σ = 0.1, bdame at "
        "the recommended σ), each in its base frame "
        "(x towards b0, z along the base's area vector, circumradius 1; arrow b0 → b1): "
        "bdame (regular pyramid), (1) paper orientation (non-regular zig-zag base, "
        "tangled: some BDAMe tets negative), (1) consistent orientation (star: "
        "b_i = b_(i+3), a triangle walked twice).",
        "",
    ]


def render(r: dict, figs: dict[str, Path], doc_dir: Path) -> str:
    """The whole markdown document."""
    lines = [
        *_section_header(r),
        *_section_sets(r),
        *_section_main(r),
        *_section_checks(r),
        *_section_figures(figs, doc_dir),
        *findings(r),
    ]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------- main


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Command-line options (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=None, help="elements per main set (default 10000)")
    p.add_argument("--quick", action="store_true", help="smoke test: N = 1000")
    p.add_argument("--out-dir", type=Path, default=DEFAULT_OUT,
                   help="directory of the document; figures go to OUT_DIR/figures")  # fmt: skip
    p.add_argument("--bdame-sigmas", type=_floats, default=BDAME_SIGMAS)
    p.add_argument("--paper-sigmas", type=_floats, default=PAPER_SIGMAS)
    p.add_argument("--stress-sigmas", type=_floats, default=STRESS_SIGMAS)
    p.add_argument("--paper-max-iter", type=int, default=PAPER_MAX_ITER)
    p.add_argument(
        "--paper-methods",
        type=_names,
        default=tuple(dict.fromkeys(m for m, _, _ in PAPER_RUNS)),
        help="comma list of the paper's methods to run (getme always runs)",
    )
    cfg = p.parse_args(argv)
    if cfg.n is None:
        cfg.n = 1000 if cfg.quick else 10000
    if CURRENT_DEFAULT_SIGMA not in cfg.stress_sigmas:
        cfg.stress_sigmas = (CURRENT_DEFAULT_SIGMA, *cfg.stress_sigmas)
    return cfg


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(t) for t in text.split(",") if t.strip())


def _names(text: str) -> tuple[str, ...]:
    names = {m for m, _, _ in PAPER_RUNS}
    chosen = tuple(t.strip() for t in text.split(",") if t.strip())
    unknown = set(chosen) - names
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown method(s) {sorted(unknown)}; use {names}")
    return tuple(dict.fromkeys(("getme", *chosen)))


def _limit_elements(cases: list[Case], best: dict) -> list[tuple[str, np.ndarray]]:
    """First noise-set element at the end of bdame and of (1) in both orientations."""
    out = []
    for method, orientation, title in (
        ("bdame", "consistent", "bdame"),
        ("getme", "paper", "(1) getme, paper orientation"),
        ("getme", "consistent", "(1) getme, consistent (star)"),
    ):
        sigmas = {c.sigma for c in _find(cases, "noise", method, orientation)}
        s = best[(method, orientation)] if method == "bdame" or 0.1 not in sigmas else 0.1
        c = _find(cases, "noise", method, orientation, s)[0]
        out.append((f"{title}, σ={s:g}", c.final[0]))
    return out


def compute(cfg: argparse.Namespace) -> dict:
    """Run every measurement; returns the results used by :func:`render`."""
    sets = {"noise": noise_set(cfg.n, SEEDS["noise"]),
            "random_valid": random_valid_set(cfg.n, SEEDS["random_valid"])}  # fmt: skip
    cases = main_runs(sets, cfg)
    stress_sets = {f"noise {a:g}": noise_set(cfg.n, SEEDS[f"noise_{a:g}"], a)
                   for a in STRESS_NOISE}  # fmt: skip
    stress_sets["random valid ×10"] = random_valid_set(
        LARGE_FACTOR * cfg.n, SEEDS["random_valid_large"]
    )
    stress = stress_runs(stress_sets, cfg.stress_sigmas)
    noise = sets["noise"]
    return {
        "cfg": cfg, "sets": sets, "cases": cases, "stress": stress,
        "acceptance": acceptance_rate(SEEDS["random_valid"]),
        "claim": spec_bdame_claim(noise),
        "fixed_point": bdame_fixed_point((0.1, 0.5, 3.0)),
        "limit": bdame_limit(cases),
        "apex": apex_without_normalization(noise),
        "apex_regular": apex_regular_crossing(),
        "fixed_base": fixed_base_idempotent(noise, SEEDS["checks"]),
        "bdame_raw": bdame_without_normalization(noise[: min(cfg.n, 2000)], (0.5, 3.0)),
        "recommendation": recommend(cases, stress, cfg.bdame_sigmas),
    }  # fmt: skip


def write_figures(r: dict, fig_dir: Path) -> dict[str, Path]:
    """Write the three figures; returns their paths by key."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    cases = r["cases"]
    rec = r["recommendation"]["best"]
    best = {(m, o): best_sigma(cases, "noise", m, o) for m, o, _ in present_runs(cases)}
    best[("bdame", "consistent")] = rec[0] if rec else best_sigma(cases, "noise", "bdame",
                                                                  "consistent")  # fmt: skip
    figs = {k: fig_dir / f"{FIG_PREFIX}{k}.png" for k in ("history", "sigma", "limits")}
    figure_history(cases, best, figs["history"])
    figure_sigma(cases, r["stress"], rec[0] if rec else None, figs["sigma"])
    figure_limits(_limit_elements(cases, best), figs["limits"])
    return figs


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study and write the document and figures; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cfg = parse_args(argv)
    _pyplot()  # fail early, before the long computation, if matplotlib is missing
    t0 = time.perf_counter()
    r = compute(cfg)
    doc_dir = cfg.out_dir
    figs = write_figures(r, doc_dir / "figures")
    r["seconds"] = time.perf_counter() - t0
    r["command"] = " ".join(["python benchmarks/regularization_study.py", *argv])
    doc = doc_dir / DOC_NAME
    doc.write_text(render(r, figs, doc_dir), encoding="utf-8")
    print(f"wrote {doc} and {len(figs)} figures in {r['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
