"""Paper §4.3 and §4.4: the mean ratio of E7 (Ex. 7), the direction vectors of (1) on E4
and the σ for equal consecutive base edges (Ex. 8)."""

from __future__ import annotations

import numpy as np

import hepsmooth as hs

from ..data import W_PRINTED, W_REGULAR
from ..geometry import base_edges, equal_edge_sigmas, scaled_normals, tet_mean_ratio_variant
from ..rows import close, node_rows, options, row, section


def _formula_variants(tets: dict[str, np.ndarray]) -> tuple[list[list], float]:
    """Mean ratio of E7 under the 16 variants of the printed formula, and the one nearest 0.417.

    Variants: BDAMe centre (centroid, diagonals) × W[2,2] (regular, printed) × norm
    (squared, unsquared) × inverted tets (0, |det|).
    """
    variants = []
    best = None
    for cname, T in tets.items():
        for wname, W in (("√2/√3 (regular)", W_REGULAR), ("√3/√2 (printed)", W_PRINTED)):
            for squared, nname in ((True, "‖S‖_F² (standard)"), (False, "‖S‖_F (printed)")):
                for inv in ("zero", "abs"):
                    val = float(np.mean([tet_mean_ratio_variant(t, W, squared, inv) for t in T]))
                    variants.append([cname, wname, nname, "0" if inv == "zero" else "|det|", val])
                    if best is None or abs(val - 0.417) < abs(best - 0.417):
                        best = val
    return variants, best


def ex7(ex: dict, E: dict) -> dict:
    """Ex. 7: the mean ratio of E7 against the printed 0.417, and the formula variants tried."""
    H = E["E7"]
    q = hs.mean_ratio(H)
    tets = {"centroid": hs.decompose(H), "diagonals": hs.decompose(H, center="diagonals")}
    dets = np.linalg.det(np.swapaxes(tets["centroid"][:, 1:] - tets["centroid"][:, :1], 1, 2))
    n_bad = int(np.sum(dets <= 0))
    variants, best = _formula_variants(tets)
    rows = [
        row(
            "q(H)",
            [ex["printed_mean_ratio"]],
            [q],
            0.001,
            digits=4,
            note=f"{n_bad} of the 6 BDAMe tets are inverted (E7's base is not a simple "
            f"polygon), so the element is invalid (`valid` = {hs.valid(H)}). "
            f"The nearest of the 16 formula variants below gives {best:.4f}.",
        )
    ]
    table = {
        "title": "Formula variants tried for Ex. 7 (paper's printed formula pieces)",
        "header": ["BDAMe centre", "W[2,2]", "norm", "inverted tet det", "q(H)"],
        "rows": variants,
        "digits": 4,
    }
    return section(
        "Ex7",
        "§4.3",
        "Mean ratio of E7",
        "input E7; `hs.mean_ratio(H)` (centre = base vertex centroid, standard mean ratio "
        "docs/spec.md §2.3); printed value has 3 decimals, tolerance ±0.001",
        rows,
        tables=[table],
    )


def ex8(ex: dict, E: dict) -> dict:
    """Ex. 8: the direction vectors of (1) on E4 and the σ that equalize consecutive base edges."""
    H = E["E4"]
    pd = np.asarray(ex["printed_directions"], dtype=np.float64)
    d = scaled_normals(H, "paper", "unit")
    rows = node_rows(pd, d, 0.1, scan=lambda o, s: scaled_normals(H, o, s))
    for r in rows:
        r["label"] = "direction " + r["label"].rstrip("'")
    sig_printed = ex["printed_sigma_for_equal_consecutive_base_edges"]
    sig_from_printed = equal_edge_sigmas(H, pd)
    sig_exact = equal_edge_sigmas(H, d)
    tol_sig = 0.1
    rows.append(
        row(
            "σ from the printed directions",
            sig_printed,
            sig_from_printed,
            tol_sig,
            erratum=(
                f"Sign dropped: {sum(v < 0 for v in sig_from_printed)} of the five roots are "
                "negative, i.e. no σ > 0 makes those consecutive edges equal; the paper "
                "prints |σ|.",
                close(sig_printed, np.abs(sig_from_printed), tol_sig),
            ),
        )
    )
    rows.append(
        row(
            "σ from the exact unit normals",
            sig_printed,
            sig_exact,
            tol_sig,
            note="The printed σ come from the rounded directions; the exact ones differ.",
        )
    )
    return section(
        "Ex8",
        "§4.4",
        "Direction vectors of (1) on E4 and σ for equal consecutive base edges",
        options("E4", 1, scaling="unit", sigma="free", extra="tolerance ±0.1"),
        rows,
        notes=_ex8_notes(H),
    )


def _ex8_notes(H: np.ndarray) -> list[str]:
    """Ex. 8's notes: the tolerance of the directions, and why the σ roots prove nothing."""
    be = base_edges(H)
    return [
        "Directions: `paper` orientation with `unit` scaling, tolerance ±0.1 (one unit of "
        "the single printed decimal): h1, h2 look rounded, h3-h6 truncated "
        "(e.g. z = -0.983 printed -.9), so at ±0.05 h3 and h6 would fail. With the "
        "printed `sqrt` scaling the directions would not be unit vectors.",
        "σ: each equality of consecutive base edges of h + σd is a quadratic in σ; its "
        "other root is σ = 0 because all six base edges of E4 already have length "
        + ", ".join(f"{v:g}" for v in np.round(be, 6))
        + ". E4 is nevertheless not regular: its base is not in cyclic order "
        f"(signed volume {hs.volume(H):.3g}). The paper's conclusion (no σ makes H' "
        "regular in one step) is not contradicted, but its argument is flawed.",
    ]
