"""The smoothing runs of the study: the main table (:class:`Case`) and the stress sets
(:class:`StressRow`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

import hepsmooth as hs

from .data import (
    DECOMPOSITION,
    DECOMPOSITION_MAX_ITER,
    PAPER_RUNS,
    STALL_TOL,
    STAR_DIAGONAL,
    TOL,
    Config,
    smooth,
)
from .geometry import mean_edges, regularity_matrix, shape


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


def percentiles(it: np.ndarray) -> tuple[float, float]:
    """Median and 99th percentile of iteration counts (NaN if there are none)."""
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
    R1 = smooth(R, **{**kw, "max_iter": 1, "tol": 0.0})
    R2 = smooth(R1, **{**kw, "max_iter": 1, "tol": 0.0})
    base, lateral = mean_edges(R)
    d_node = np.linalg.norm(R1 - R, axis=2).max(axis=1) / (0.5 * (base + lateral))
    return _shape_change(R, R1), float(np.nanmedian(d_node)), _shape_change(R, R2)


def run_case(X: np.ndarray, set_name: str, method: str, orientation: str, sigma: float,
             max_iter: int, normalize: bool = True) -> Case:  # fmt: skip
    """Smooth ``X`` with one option set and summarize the outcome."""
    kw = dict(method=method, sigma=sigma, orientation=orientation, normalize=normalize)
    R, info = smooth(X, max_iter=max_iter, tol=TOL, return_info=True, **kw)
    q = hs.mean_ratio(R)
    med, p99 = percentiles(info.iterations[info.converged])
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


def main_runs(sets: dict[str, np.ndarray], cfg: Config) -> list[Case]:
    """Decomposition over ``cfg.decomposition_sigmas`` and the paper runs over
    ``cfg.paper_sigmas``, per set."""
    cases = []
    for name, X in sets.items():
        for s in cfg.decomposition_sigmas:
            cases.append(run_case(X, name, DECOMPOSITION, "consistent", s, DECOMPOSITION_MAX_ITER))
        for method, orientation, _ in PAPER_RUNS:
            if method not in cfg.paper_methods:
                continue
            for s in cfg.paper_sigmas:
                cases.append(run_case(X, name, method, orientation, s, cfg.paper_max_iter))
    return cases


def present_runs(cases: list[Case]) -> list[tuple[str, str, str]]:
    """The entries of ``PAPER_RUNS`` that were run."""
    done = {(c.method, c.orientation) for c in cases}
    return [run for run in PAPER_RUNS if run[:2] in done]


def find(cases: list[Case], set_name: str, method: str, orientation: str = "consistent",
         sigma: float | None = None) -> list[Case]:  # fmt: skip
    """The cases of one set, method and orientation (and σ, if given)."""
    return [c for c in cases if (c.set_name, c.method, c.orientation) == (set_name, method,
            orientation) and (sigma is None or c.sigma == sigma)]  # fmt: skip


@dataclass
class StressRow:
    """Decomposition GETMe on one stress set at one σ."""

    set_name: str
    n: int
    sigma: float
    invalid_in: int
    failed: int
    failed_valid_in: int
    it_median: float
    star: int  # failures that ended in the star limit (diagonal ratio measure ≈ 0.4226)


def stress_runs(sets: dict[str, np.ndarray], sigmas: Sequence[float]) -> list[StressRow]:
    """Decomposition GETMe (normalized, max_iter 1000) on the stress sets, per σ."""
    rows = []
    for name, X in sets.items():
        for s in sigmas:
            R, info = smooth(X, method=DECOMPOSITION, sigma=s, max_iter=DECOMPOSITION_MAX_ITER,
                                tol=TOL, return_info=True)  # fmt: skip
            bad = ~info.converged
            dr = hs.regularity(R[bad]).diagonal_ratio if bad.any() else np.zeros(0)
            rows.append(StressRow(
                set_name=name, n=X.shape[0], sigma=s, invalid_in=int((~info.valid_input).sum()),
                failed=int(bad.sum()), failed_valid_in=int((bad & info.valid_input).sum()),
                it_median=percentiles(info.iterations[info.converged])[0],
                star=int((np.abs(np.asarray(dr) - STAR_DIAGONAL) < 1e-3).sum()),
            ))  # fmt: skip
    return rows
