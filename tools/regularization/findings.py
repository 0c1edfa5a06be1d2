"""The Findings section: each claim of the earlier draft of the spec (docs/spec.md §6.2)
against the measurement, and the advice on σ. Formatting only; the numbers are in
``r["facts"]`` (:mod:`.facts`)."""

from __future__ import annotations

import math

from ..tables import compact as fmt
from ..tables import markdown_table
from ..tables import percent as pct
from .data import (
    CURRENT_DEFAULT_SIGMA,
    DECOMPOSITION_MAX_ITER,
    FACE_NORMAL,
    PAPER_MAX_ITER,
    STALL_TOL,
    STAR_DIAGONAL,
    STRESS_SLACK_PP,
    TOL,
)


def _verdict(ok: bool) -> str:
    """The verdict on a claim, in bold."""
    return "**confirmed**" if ok else "**contradicted**"


def findings(r: dict) -> list[str]:
    """The Findings section, numbered claims first, then the other methods and the σ advice."""
    f = r["facts"]
    out = ["## Findings", ""]
    out += _face_normal(f["face_normal"])
    out += _apex(r["apex"], r["apex_regular"], f["apex"])
    out += _fixed_base(f["fixed_base"])
    out += _decomposition(r, f["decomposition"])
    out += _others(f["others"])
    out += _recommendation(r)
    return out


def _paper_limit(f: dict) -> str:
    """Finding 2: the limit of (1) in paper orientation."""
    p = f["paper"]
    valid_text = (
        "no element is valid at the end"
        if p["valid_max"] == 0.0
        else f"at most {pct(p['valid_max'])} % valid at the end"
    )
    spread = "the limit moves slightly with σ" if p["cv_max"] - p["cv_min"] > 1e-3 else "any σ"
    return (
        f"2. *(1), paper orientation, converges to one non-regular, non-planar limit with "
        f"base-edge CV ≈ 0.25* — {_verdict(f['ok_paper'])}: median base-edge CV "
        f"{p['cv_min']:.4f}–{p['cv_max']:.4f} over σ and sets (5th–95th percentile over "
        f"elements {p['p5']:.4f}–{p['p95']:.4f}: every start reaches the same shape; "
        f"{spread}), median planarity ≥ {p['planar']:.3f} (a zig-zag base, figure (c)). Not "
        f"in the earlier draft (docs/spec.md §6.2): the limit is **tangled** — {valid_text}; "
        f"{p['neg_min']}–{p['neg_max']} of the 6 BDAMe tets (median {p['neg_median']:g}) have "
        "non-positive volume although the signed volume is positive for "
        f"{pct(p['volume_positive'])} % (apex height / circumradius "
        f"{p['hr_min']:.4f}–{p['hr_max']:.4f})."
    )


def _star_limit(f: dict) -> str:
    """Finding 3: the limit of (1) in consistent orientation (the star)."""
    s = f["star"]
    return (
        f"3. *(1), consistent orientation, converges to the degenerate star* — "
        f"{_verdict(f['ok_star'])}: edges and short diagonals equal (largest median CV "
        f"{fmt(s['edges'], 2)}), diagonal-ratio measure {s['dr_min']:.4f}–{s['dr_max']:.4f} "
        f"(= 1 − 1/√3 = {STAR_DIAGONAL:.4f}: short diagonal = edge), consecutive base nodes "
        f"{s['turn_min']:.1f}–{s['turn_max']:.1f}° apart about the centroid, opposite nodes "
        f"b_i, b_(i+3) coincide (median max distance / edge {fmt(s['collapse'], 2)}), so the "
        f"base is a triangle walked twice. `hepsmooth.valid` still accepts it "
        f"({pct(s['valid_min'])} % valid): every BDAMe tet of a doubly wound triangle is "
        "positive; only the regularity measures expose it."
    )


def _face_normal(f: dict) -> list[str]:
    """Findings 1-4: transformation (1)."""
    moving = f["moving"]
    return [
        f"1. *(1) does not regularize* — {_verdict(f['converged'] == 0)}: "
        f"{pct(f['converged'])} % of the elements of either set became regular with "
        f"`{FACE_NORMAL}`, in either orientation, at any σ.",
        _paper_limit(f),
        _star_limit(f),
        "4. Both (1) limits are fixed points of the shape: one more step changes no median "
        f"measure by more than {STALL_TOL:g}"
        + (
            f", except at σ = {', '.join(moving)}, where {PAPER_MAX_ITER} steps did not "
            "quite reach the limit."
            if moving
            else " for every σ tested."
        ),
    ]


def _apex(a: dict, reg: dict, f: dict) -> list[str]:
    """Finding 5: transformation (2) without normalization (and the normalized needle)."""
    return [
        f"5. *(2) without normalization has no fixed point; the apex moves σ|ν_6| per step* — "
        f"{_verdict(f['ok'])} (noise set, σ = {a['sigma']:g}): after 1, 10 and {a['steps']} "
        f"steps the apex has moved k·σ·|ν_6| to a relative error ≤ {fmt(f['dev'], 2)}, the "
        f"base moved by {fmt(f['moved'], 2)}. Consistent orientation: the apex moves away "
        f"from the base for {pct(a['consistent_away'])} % of the elements; of the rest "
        f"{pct(a['not_away_reflex'])} % have a reflex base angle at b5, where "
        "`n_6 = (b0−b5)×(b4−b5)` points against the base's area vector, so docs/spec.md "
        "§1.4's 'away from the base' holds for bases convex at b5. Paper orientation: it "
        f"moves towards the base for {pct(1 - a['paper_away'])} % and "
        f"{pct(a['paper_negative_volume'])} % are inverted after {a['steps']} steps; the "
        f"regular pyramid (height 1, step {reg['step']:.4f}) is inverted after {reg['k']} "
        f"steps (height {reg['height']:.4f}, volume {reg['volume']:.4f})." + _needle(f["needle"]),
    ]


def _needle(needle: tuple | None) -> str:
    """The normalized (2) runs: the element degenerates to a needle."""
    if needle is None:
        return ""
    lo, hi, max_iter = needle
    return (
        " With normalization (main table) (2) has no fixed point either: it degenerates to a "
        f"needle (median lateral/base edge {fmt(lo)}–{fmt(hi)} after {max_iter} steps, "
        "growing with σ), and it never changes the base shape (only its size), so it cannot "
        "regularize."
    )


def _fixed_base(f: dict) -> list[str]:
    """Finding 6: transformation (5) is idempotent."""
    return [
        f"6. *(5) is idempotent for a fixed base; one step equalizes the lateral edges of a "
        f"planar regular base* — {_verdict(f['ok'])}: max |T(T(H)) − T(H)| / max|H| = "
        f"{fmt(f['idem'], 2)} (regular bases with random apex, rotation, scale and shift, and "
        f"the noise set; σ = 0.1 and 1), lateral-edge CV after one step ≤ "
        f"{fmt(f['lateral'], 2)} for the regular bases (noise set: "
        f"{fmt(f['noise_lateral'], 3)}, the base stays irregular). So iterating (5) stops "
        "after one step and regularizes nothing but the apex.",
    ]


def _claim(claim: dict, f: dict) -> str:
    """Finding 7: the draft's 50/200-step claim for σ = 0.5."""
    verdict = (
        _verdict(f["ok_claim"])
        if f["ok_claim"] or not f["ok_median"]
        else ("**contradicted for the worst elements** (true for the median element)")
    )
    return (
        f"7. *`decomposition` regularizes: σ = 0.5, noise 0.2 → base and lateral CV < 3e-3 "
        f"after 50 steps and < 1e-4 after 200* — {verdict} "
        f"(tol 0, noise set): larger of base and lateral CV after 50 steps median "
        f"{fmt(claim['median_50'], 2)}, p99 {fmt(claim['p99_50'], 2)}, worst element "
        f"{fmt(max(claim['base_50'], claim['lateral_50']), 2)} ({pct(claim['share_50'])} % of "
        f"the elements below 3e-3); after 200 steps median {fmt(claim['median_200'], 2)}, "
        f"worst {fmt(max(claim['base_200'], claim['lateral_200']), 2)} "
        f"({pct(claim['share_200'])} % below 1e-4; largest of all six measures "
        f"{fmt(claim['all_200'], 2)}). 100 % of both sets become regular "
        f"(tol {TOL:g}) for σ ∈ {{{', '.join(f'{s:g}' for s in f['full_sigmas'])}}}."
    )


def _decomposition(r: dict, f: dict) -> list[str]:
    """Findings 7-9: decomposition GETMe regularizes; its limit; hexahedra."""
    lim, fp, hr = r["limit"], r["fixed_point"], f["hr"]
    return [
        _claim(r["claim"], f),
        f"8. *`decomposition` limit: planar base in counter-clockwise order, h/R ≈ 1.049, "
        f"lateral/base ≈ 1.449* — {_verdict(f['ok_shape'] and lim['ccw'] == 1.0)}: fixed "
        f"point (3000 steps, tol 0, from heights 0.3, 1, 3, every σ tested) h/R = "
        f"{hr[0]:.6f}–{hr[1]:.6f}, lateral/base = {fp[0][3]:.6f}, the same for every σ. All "
        f"{lim['n']} converged elements of the main runs: h/R {lim['hr_min']:.6f}–"
        f"{lim['hr_max']:.6f}, lateral/base {lim['lb_min']:.6f}–{lim['lb_max']:.6f}, "
        f"planarity ≤ {fmt(lim['planarity_max'], 2)}, {pct(lim['ccw'])} % with the base "
        "turning +60° per node counter-clockwise seen from the apex. (A regular pyramid of "
        "another height is already regular and is returned unchanged, 0 iterations.)",
        "9. *The same idea regularizes hexahedra* — not measured here (heptahedra only).",
    ]


def _others(others: list[dict]) -> list[str]:
    """How the paper's (2)-(5) end (not claims of the draft)."""
    out = [
        "",
        "Also measured, normalized runs of the paper's (2)–(5) (summarized in docs/spec.md §1.4):",
        "",
    ]
    for m in others:
        (cv0, cv1), (pl0, pl1), (v0, v1) = m["cv"], m["planarity"], m["valid"]
        out.append(
            f"* {m['eq']} `{m['method']}`: {pct(m['converged'])} % regular at best; end "
            f"state {m['states']}; median base-edge CV {fmt(cv0, 3)}–{fmt(cv1, 3)}, "
            f"planarity {fmt(pl0, 2)}–{fmt(pl1, 2)}; valid at the end {pct(v0)}–{pct(v1)} %."
        )
    return out


def _meets(full: bool, ok: bool, loss: float) -> str:
    """Whether a σ meets the criterion (or was not run on the stress sets)."""
    if not full:
        return "no"
    if math.isnan(loss):
        return "not run on the stress sets"
    return "yes" if ok else "no"


def _criterion(best: tuple, cur_it: float) -> str:
    """The recommendation and its criterion."""
    base = CURRENT_DEFAULT_SIGMA
    return (
        f"**Recommendation: σ = {best[0]:g}** (baseline: the earlier draft's σ = {base:g}, "
        "docs/spec.md §6.2; `smooth` uses the recommendation). "
        f"Criterion: the fastest σ (smallest median iteration count, worse of the two main "
        f"sets) that (i) regularizes 100 % of both main sets within {DECOMPOSITION_MAX_ITER} "
        f"steps and (ii) on every stress set leaves at most {STRESS_SLACK_PP:g} percentage "
        f"points more elements non-regular than σ = {base:g}. σ = {best[0]:g} needs a median "
        f"{best[2]:g} iterations against {cur_it:g} for σ = {base:g} "
        f"({cur_it / best[2]:.2f}× fewer; the time per iteration does not depend on σ)."
    )


def _recommendation(r: dict) -> list[str]:
    """The default σ of ``smooth``: recommendation, criterion, breakdown, table per σ."""
    rec = r["recommendation"]
    best, fastest = rec["best"], rec["fastest_full"]
    fail, invalid, quickest = r["facts"]["breakdown"]
    lines = ["", "### Default σ of `smooth`", ""]
    if best is None:
        return [*lines, "No σ tested met the criterion below; keep σ = 0.5."]
    lines.append(_criterion(best, r["facts"]["baseline_iterations"]))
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
        + (
            " (it grows again for larger σ)."
            if quickest < max(r["cfg"].decomposition_sigmas)
            else "."
        )
    )
    lines += ["", *_sigma_table(rec["table"])]
    return lines


def _sigma_table(table: list[tuple]) -> list[str]:
    """Per σ: 100 % on both main sets, speed, stress loss, and whether it meets the criterion."""
    header = ["σ", "100 % both main sets", "median it (worse set)",
              "stress loss vs σ=0.5 (pp)", "meets criterion"]  # fmt: skip
    rows = [
        [f"{s:g}", "yes" if full else "no", fmt(speed), fmt(loss, 2), _meets(full, ok, loss)]
        for s, full, speed, loss, ok in table
    ]
    return markdown_table(header, rows)
