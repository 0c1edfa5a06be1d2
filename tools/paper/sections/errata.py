"""The errata outside the examples: normals, mean ratio, regularization by (1), inputs."""

from __future__ import annotations

import numpy as np

import hepsmooth as hs

from ..data import W_PRINTED, W_REGULAR
from ..geometry import regular_hexagonal_pyramid, tet_mean_ratio_variant


def _normal_rows(H: np.ndarray) -> list[list[str]]:
    """Per face normal: does the paper's / the consistent normal point into ``H`` (in/out)?"""
    g = H.mean(axis=0)
    c = hs.face_centroids(H)
    signs = {o: np.einsum("ij,ij->i", hs.normals(H, o), g - c) for o in ("paper", "consistent")}
    return [
        [
            f"n{k + 1}",
            "in" if signs["paper"][k] > 0 else "out",
            "in" if signs["consistent"][k] > 0 else "out",
        ]
        for k in range(7)
    ]


def _mean_ratio_rows(tet: np.ndarray) -> list[list]:
    """Mean ratio of the regular tet (edge 1 and 2): standard, unsquared norm, printed W."""
    tet2 = 2.0 * tet
    return [
        [
            "standard: 3 det(S)^(2/3) / ‖S‖_F², W as in docs/spec.md §2.3",
            float(hs.tet_mean_ratio(tet)),
            float(hs.tet_mean_ratio(tet2)),
        ],
        [
            "printed: ‖S‖_F unsquared",
            tet_mean_ratio_variant(tet, W_REGULAR, squared=False),
            tet_mean_ratio_variant(tet2, W_REGULAR, squared=False),
        ],
        [
            "printed W[2,2] = √3/√2, squared norm",
            tet_mean_ratio_variant(tet, W_PRINTED),
            tet_mean_ratio_variant(tet2, W_PRINTED),
        ],
    ]


def _text(H: np.ndarray, E: dict, height: float) -> list[str]:
    """The paragraphs; ``TABLE:k`` marks where table k goes."""
    return [
        "**Face normals (paper §3.1).** The paper calls n1..n7 'inside oriented', but for a "
        f"positively oriented regular hexagonal pyramid (volume {hs.volume(H):.4f} > 0) its "
        'printed n5, n6 and n7 point out of the element. `orientation="paper"` keeps the '
        'printed formulas (needed for the tables above); `"consistent"` makes all seven '
        "point inward (docs/spec.md §1.1). Sign of n_k · (element centroid − face centroid):",
        "TABLE:0",
        "**Mean ratio (paper §4.3).** The paper prints 3 det(S)^(2/3) / ‖S‖_F with the norm "
        "unsquared (and defines ‖S‖ as trace √(SᵀS), which is not the Frobenius norm). "
        "Unsquared, the 'quality' of the regular tet is √3·edge, neither 1 nor scale "
        "invariant; `mean_ratio` uses the standard squared form (docs/spec.md §2.3). The "
        f"printed W has last entry √3/√2 = {np.sqrt(3) / np.sqrt(2):.4f}; the regular "
        f"reference tet with unit edge needs its height √2/√3 = {np.sqrt(2) / np.sqrt(3):.4f} "
        f"(computed height {height:.4f}). Mean ratio of the regular tet (edge 1, edge 2):",
        "TABLE:1",
        "**Regularization by (1) (paper §5, Observation 5.1, §7).** The claim that iterating "
        "the transformations regularizes any heptahedron is not supported for (1): see "
        "docs/spec.md §1.4 (iterated (1) converges to non-regular limits in either "
        "orientation; the `decomposition` transformation, GETMe on the BDAMe tets, is the "
        "one that regularizes). That is a separate numerical study, not repeated here.",
        "**Inputs.** E1's base is not in cyclic order (signed volume "
        f"{hs.volume(E['E1']):.4f}); E4's base is not in cyclic order either (signed volume "
        f"{hs.volume(E['E4']):.3g}, a self-intersecting hexagon); E7's base is not a simple "
        "polygon (3 of its 6 BDAMe tets are inverted); E11's base is a 4 × 8 rectangle "
        "with six equal edges (Ex. 11). The paper's tables are nevertheless computed on "
        "them as given, and so are ours.",
    ]


def errata(E: dict) -> dict:
    """The section: normals of a regular pyramid, mean-ratio variants, (1), the inputs."""
    H = regular_hexagonal_pyramid()
    tet = np.vstack([np.zeros(3), W_REGULAR.T])
    height = float(np.linalg.norm(tet[3] - tet[:3].mean(axis=0)))
    return {
        "kind": "extra",
        "id": "errata",
        "title": "Errata outside the examples",
        "text": _text(H, E, height),
        "tables": [
            {
                "title": "",
                "header": ["normal", "paper formula", "consistent"],
                "rows": _normal_rows(H),
                "digits": 0,
            },
            {
                "title": "",
                "header": ["formula", "edge 1", "edge 2"],
                "rows": _mean_ratio_rows(tet),
                "digits": 4,
            },
        ],
    }
