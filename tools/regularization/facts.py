"""The numbers the Findings state, each with the test of its claim (plain data).

Every function reads the results of the runs and checks (:mod:`.runs`, :mod:`.checks`)
and returns a dict; :mod:`.findings` only formats them.
"""

from __future__ import annotations

import math

import numpy as np

import hepsmooth as hs

from .data import CURRENT_DEFAULT_SIGMA, DECOMPOSITION, FACE_NORMAL, SETS, STAR_DIAGONAL
from .geometry import negative_tets, shape
from .runs import Case, StressRow, find, present_runs


def _paper_limit(paper: list[Case]) -> dict:
    """(1) in paper orientation: base-edge CV and planarity of the limit, tangling, height."""
    neg = np.concatenate([negative_tets(c.final) for c in paper])
    cvs = [c.measures[0] for c in paper]
    return {
        "cv_min": min(cvs), "cv_max": max(cvs),
        "p5": min(c.base_cv_p5_p95[0] for c in paper),
        "p95": max(c.base_cv_p5_p95[1] for c in paper),
        "planar": min(c.measures[4] for c in paper),
        "valid_max": max(c.valid for c in paper),
        "neg_min": int(np.min(neg)), "neg_max": int(np.max(neg)), "neg_median": np.median(neg),
        "volume_positive": float(np.mean([np.mean(hs.volume(c.final) > 0) for c in paper])),
        "hr_min": min(c.height_over_radius for c in paper),
        "hr_max": max(c.height_over_radius for c in paper),
    }  # fmt: skip


def _star_limit(cons: list[Case]) -> dict:
    """(1) in consistent orientation: how close the limit is to the doubly wound triangle."""
    star = [shape(c.final) for c in cons]
    dr = [c.measures[3] for c in cons]
    return {
        "edges": max(max(c.measures[0], c.measures[1], c.measures[2]) for c in cons),
        "dr_min": min(dr), "dr_max": max(dr),
        "dr_star": all(abs(d - STAR_DIAGONAL) < 1e-3 for d in dr),
        "collapse": max(float(np.median(s.pair_collapse)) for s in star),
        "turn_min": min(float(np.median(s.turn_deg)) for s in star),
        "turn_max": max(float(np.median(s.turn_deg)) for s in star),
        "valid_min": min(c.valid for c in cons),
    }  # fmt: skip


def face_normal_facts(cases: list[Case]) -> dict:
    """(1) in both orientations: share regular, the two limits, runs that had not stalled."""
    paper = [c for n in SETS for c in find(cases, n, FACE_NORMAL, "paper")]
    cons = [c for n in SETS for c in find(cases, n, FACE_NORMAL, "consistent")]
    conv = max(c.converged for c in paper + cons)
    p, s = _paper_limit(paper), _star_limit(cons)
    return {
        "converged": conv, "paper": p, "star": s,
        "ok_paper": conv == 0 and 0.2 < p["cv_min"] and p["cv_max"] < 0.3 and p["planar"] > 1e-2,
        "ok_star": conv == 0 and s["dr_star"] and s["collapse"] < 1e-3,
        "moving": sorted({f"{c.sigma:g} ({c.orientation})" for c in paper + cons
                          if not c.stalled}),
    }  # fmt: skip


def apex_facts(a: dict, cases: list[Case]) -> dict:
    """(2): largest deviation from ``k σ |ν_6|``, base movement, and the normalized needle."""
    devs = [a[f"{o}_dev_{k}"] for o in ("consistent", "paper") for k in (1, 10, a["steps"])]
    moved = max(a["consistent_base_moved"], a["paper_base_moved"])
    norm = [c for n in SETS for c in find(cases, n, "apex")]
    lb = [c.lateral_over_base for c in norm]
    needle = (min(lb), max(lb), norm[0].max_iter) if norm else None
    return {"dev": max(devs), "moved": moved, "ok": max(devs) < 1e-9 and moved == 0.0,
            "needle": needle}  # fmt: skip


def fixed_base_facts(f: dict) -> dict:
    """(5): largest idempotency residual and lateral CV after one step on regular bases."""
    idem = max(v for k, v in f.items() if k.endswith("_idem"))
    lat = max(f["regular_0.1_lateral_cv"], f["regular_1.0_lateral_cv"])
    return {"idem": idem, "lateral": lat, "ok": idem < 1e-12 and lat < 1e-12,
            "noise_lateral": f["noise_0.1_lateral_cv"]}  # fmt: skip


def decomposition_facts(claim: dict, fixed_point: list, cases: list[Case]) -> dict:
    """Decomposition: the draft's 50/200-step claim, the fixed point's h/R, the σ that
    regularize 100 % of both main sets."""
    ok_claim = (max(claim["base_50"], claim["lateral_50"]) < 3e-3
                and max(claim["base_200"], claim["lateral_200"]) < 1e-4)  # fmt: skip
    ok_median = claim["median_50"] < 3e-3 and claim["median_200"] < 1e-4
    hr = (min(x[1] for x in fixed_point), max(x[2] for x in fixed_point))
    dc = [c for c in cases if c.method == DECOMPOSITION]
    full = sorted({c.sigma for c in dc} - {c.sigma for c in dc if c.converged < 1.0})
    return {
        "ok_claim": ok_claim, "ok_median": ok_median, "hr": hr,
        "ok_shape": abs(hr[0] - 1.049) < 5e-4 and abs(hr[1] - 1.049) < 5e-4,
        "full_sigmas": full,
    }  # fmt: skip


def breakdown(cases: list[Case]) -> tuple[float, float, float]:
    """Decomposition: smallest σ failing a main set, smallest σ leaving an element invalid,
    fastest σ."""
    dc = sorted((c for c in cases if c.method == DECOMPOSITION), key=lambda c: c.sigma)
    fail = next((c.sigma for c in dc if c.converged < 1.0), math.nan)
    invalid = next((c.sigma for c in dc if c.broken > 0), math.nan)
    by_sigma: dict[float, float] = {}
    for c in dc:
        by_sigma[c.sigma] = max(by_sigma.get(c.sigma, 0.0), c.it_median)
    fastest = min(by_sigma, key=lambda s: (by_sigma[s], s)) if by_sigma else math.nan
    return fail, invalid, fastest


def other_methods(cases: list[Case]) -> list[dict]:
    """How the paper's (2)-(5) end, per method over all σ and both sets (ranges)."""
    out = []
    for method, _, eq in present_runs(cases):
        if method == FACE_NORMAL:
            continue
        cs = [c for c in cases if c.method == method]
        out.append({
            "method": method, "eq": eq, "converged": max(c.converged for c in cs),
            "states": ", ".join(sorted({c.end_state for c in cs})),
            "cv": (min(c.measures[0] for c in cs), max(c.measures[0] for c in cs)),
            "planarity": (min(c.measures[4] for c in cs), max(c.measures[4] for c in cs)),
            "valid": (min(c.valid for c in cs), max(c.valid for c in cs)),
        })  # fmt: skip
    return out


def baseline_iterations(cases: list[Case]) -> float:
    """Median iterations (worse main set) of decomposition at the baseline σ = 0.5."""
    cur = [c for c in cases if c.method == DECOMPOSITION and c.sigma == CURRENT_DEFAULT_SIGMA]
    return max(c.it_median for c in cur) if cur else math.nan


def stress_summary(stress: list[StressRow]) -> dict:
    """Failures on the stress sets: on the noise sets (and how many were invalid on input,
    per σ), per σ on the random valid set, and how many ended in the star limit."""
    noise = [x for x in stress if x.set_name.startswith("noise")]
    valid_rows = [x for x in stress if not x.set_name.startswith("noise")]
    trend = {}
    for name in dict.fromkeys(x.set_name for x in noise):
        rows = sorted((x for x in noise if x.set_name == name), key=lambda x: x.sigma)
        trend[name] = [(x.failed, x.sigma) for x in rows]
    per = [x.failed_valid_in for x in valid_rows]
    return {
        "noise_failed": sum(x.failed for x in noise),
        "noise_valid_in": sum(x.failed_valid_in for x in noise),
        "trend": trend,
        "valid_min": min(per, default=0), "valid_max": max(per, default=0),
        "valid_n": valid_rows[0].n if valid_rows else 0,
        "star": sum(x.star for x in stress), "total": sum(x.failed for x in stress),
    }  # fmt: skip
