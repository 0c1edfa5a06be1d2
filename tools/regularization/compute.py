"""The whole study: runs, checks, the recommended σ and everything the document shows.

:func:`compute` returns a dict (plain data) that :mod:`.render`, :mod:`.findings` and
:mod:`.figures` turn into the document and the figures.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

import hepsmooth as hs

from . import checks, facts
from .data import (
    CURRENT_DEFAULT_SIGMA,
    DECOMPOSITION,
    FACE_NORMAL,
    SEEDS,
    STRESS_SLACK_PP,
    Config,
    acceptance_rate,
    main_sets,
    stress_sets,
)
from .runs import Case, StressRow, find, main_runs, present_runs, stress_runs


def recommend(cases: list[Case], stress: list[StressRow], sigmas: Sequence[float]) -> dict:
    """Fastest σ that regularizes 100 % of both main sets and loses ≤ slack on stress sets.

    ``table``: per σ ``(σ, 100 % on both, median iterations (worse set), stress loss in
    percentage points, within slack)``; ``best`` and ``fastest_full`` are rows of it.
    """
    ref = {r.set_name: r.failed / r.n for r in stress if r.sigma == CURRENT_DEFAULT_SIGMA}
    table = []
    for s in sigmas:
        main = [c for c in cases if c.method == DECOMPOSITION and c.sigma == s]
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


def figure_sigmas(cases: list[Case], recommendation: dict) -> dict[tuple[str, str], float]:
    """The σ each (method, orientation) is drawn at: its best on the noise set; the
    recommended σ for decomposition."""
    best = {(m, o): best_sigma(cases, "noise", m, o) for m, o, _ in present_runs(cases)}
    rec = recommendation["best"]
    best[(DECOMPOSITION, "consistent")] = (
        rec[0] if rec else best_sigma(cases, "noise", DECOMPOSITION, "consistent")
    )
    return best


def limit_elements(cases: list[Case], best: dict) -> list[tuple[str, np.ndarray]]:
    """First noise-set element at the end of decomposition and of (1) in both orientations,
    with its title."""
    out = []
    for method, orientation, title in (
        (DECOMPOSITION, "consistent", DECOMPOSITION),
        (FACE_NORMAL, "paper", f"(1) {FACE_NORMAL}, paper orientation"),
        (FACE_NORMAL, "consistent", f"(1) {FACE_NORMAL}, consistent (star)"),
    ):
        sigmas = {c.sigma for c in find(cases, "noise", method, orientation)}
        s = best[(method, orientation)] if method == DECOMPOSITION or 0.1 not in sigmas else 0.1
        c = find(cases, "noise", method, orientation, s)[0]
        out.append((f"{title}, σ={s:g}", c.final[0]))
    return out


def set_stats(sets: dict[str, np.ndarray]) -> dict[str, dict]:
    """Per main set: elements invalid on input, mean and min mean ratio."""
    out = {}
    for name, X in sets.items():
        q = hs.mean_ratio(X)
        out[name] = {"invalid": int((~hs.valid(X)).sum()), "q_mean": q.mean(), "q_min": q.min()}
    return out


def _facts(r: dict) -> dict:
    """The Findings' numbers (:mod:`.facts`) from the results ``r``."""
    cases = r["cases"]
    return {
        "face_normal": facts.face_normal_facts(cases),
        "apex": facts.apex_facts(r["apex"], cases),
        "fixed_base": facts.fixed_base_facts(r["fixed_base"]),
        "decomposition": facts.decomposition_facts(r["claim"], r["fixed_point"], cases),
        "others": facts.other_methods(cases),
        "breakdown": facts.breakdown(cases),
        "baseline_iterations": facts.baseline_iterations(cases),
        "stress": facts.stress_summary(r["stress"]),
    }


def compute(cfg: Config) -> dict:
    """Run every measurement of the study; returns the results the document shows."""
    sets = main_sets(cfg.n)
    cases = main_runs(sets, cfg)
    stress = stress_runs(stress_sets(cfg.n), cfg.stress_sigmas)
    noise = sets["noise"]
    r = {
        "cfg": cfg, "sets": set_stats(sets), "cases": cases, "stress": stress,
        "acceptance": acceptance_rate(SEEDS["random_valid"]),
        "claim": checks.draft_claim(noise),
        "fixed_point": checks.fixed_point((0.1, 0.5, 3.0)),
        "limit": checks.limit_shape(cases),
        "apex": checks.apex_without_normalization(noise),
        "apex_regular": checks.apex_regular_crossing(),
        "fixed_base": checks.fixed_base_idempotent(noise, SEEDS["checks"]),
        "raw": checks.without_normalization(noise[: min(cfg.n, 2000)], (0.5, 3.0)),
        "recommendation": recommend(cases, stress, cfg.decomposition_sigmas),
    }  # fmt: skip
    r["facts"] = _facts(r)
    r["figure_sigmas"] = figure_sigmas(cases, r["recommendation"])
    r["limit_elements"] = limit_elements(cases, r["figure_sigmas"])
    return r
