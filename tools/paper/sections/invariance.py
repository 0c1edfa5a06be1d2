"""Paper §4.1, scale invariance: Examples 1-3 (tables of (sH)' for s = 0.5)."""

from __future__ import annotations

from ..data import EQUATIONS
from ..geometry import apex_plus_centroid_formula, scale_residual, transform
from ..rows import (
    apex_erratum_row,
    close,
    method_label,
    node_rows,
    options,
    scale_row,
    section,
)


def _invariance_section(example: int, eq: int, E: dict, rows: list, tolerance: str) -> dict:
    """Ex. 1-3: the node rows of (eq) on 0.5·E1, then the scale-invariance row."""
    return section(
        f"Ex{example}",
        "§4.1",
        f"Scale invariance of ({eq}): table of (sH)'",
        options("0.5·E1", eq, extra=tolerance),
        [*rows, scale_row(E["E1"], eq)],
    )


def ex1(ex: dict, E: dict) -> dict:
    """Ex. 1: (1) on 0.5·E1, node table and scale invariance."""
    H = 0.5 * E["E1"]
    T = transform(H, 1)
    p = ex["printed_nodes"]
    tol = 0.02
    flipped = [-p[2][0], p[2][1], p[2][2]]
    errata = {
        2: (
            f"Sign typo: x printed {p[2][0]:g}, computed {T[2, 0]:.3f}; with the sign "
            f"flipped the row agrees.",
            close(flipped, T[2], tol),
        )
    }
    rows = node_rows(p, T, tol, errata, scan=lambda o, s: transform(H, 1, o, s))
    return _invariance_section(1, 1, E, rows, "tolerance ±0.02 (docs/spec.md §5)")


def ex2(ex: dict, E: dict) -> dict:
    """Ex. 2: (3) on 0.5·E1, node table (three misprints) and scale invariance."""
    H = 0.5 * E["E1"]
    T = transform(H, 3)
    p = ex["printed_nodes"]
    tol = 0.01
    apex_alt = apex_plus_centroid_formula(H)
    errata = {
        2: (
            f"Isolated misprint: x printed {p[2][0]:g}; computed h3' = "
            f"({T[2, 0]:.3f}, {T[2, 1]:.3f}, {T[2, 2]:.3f}) is the mirror image of h1', h2', "
            f"which the paper prints correctly as (±.15, ±.15, .40).",
            close([-0.15, 0.15, 0.40], T[2], tol),
        ),
        5: (
            f"Isolated misprint: y printed {p[5][1]:g}, computed {T[5, 1]:.3f} "
            f"(z printed {p[5][2]:g}, computed {T[5, 2]:.3f}); x agrees.",
            close(p[5][:1], T[5, :1], tol),
        ),
        6: (
            f"Printed z = {p[6][2]:g} is a + c_7 + σν_7 = {apex_alt:.3f} (as in Ex. 3); "
            f"formula (3) gives c_7 + σν_7 = {T[6, 2]:.3f}.",
            abs(apex_alt - p[6][2]) <= tol,
        ),
    }
    rows = node_rows(p, T, tol, errata, scan=lambda o, s: transform(H, 3, o, s))
    return _invariance_section(2, 3, E, rows, "tolerance ±0.01")


def ex3(ex: dict, E: dict) -> dict:
    """Ex. 3: (5) on 0.5·E1, node table (apex erratum) and scale invariance."""
    H = 0.5 * E["E1"]
    T = transform(H, 5)
    p = ex["printed_nodes"]
    tol = 0.01
    rows = node_rows(p[:6], T[:6], tol)
    rows.append(apex_erratum_row("h7'", H, p[6], tol))
    return _invariance_section(3, 5, E, rows, "tolerance ±0.01")


def scale_invariance(E: dict) -> dict:
    """§4.1 for all five: ``max |T(0.5·E1) - 0.5·T(E1)|`` with sqrt and unit scaling."""
    H = E["E1"]
    rows = []
    for eq in EQUATIONS:
        rows.append(
            [
                method_label(eq),
                scale_residual(H, eq, "sqrt"),
                scale_residual(H, eq, "unit"),
            ]
        )
    return {
        "kind": "extra",
        "id": "scale",
        "title": "§4.1 Scale invariance, all five transformations",
        "text": [
            "max |T(0.5·E1) - 0.5·T(E1)| over the nodes, paper orientation, σ = 0.1. With the "
            "printed `sqrt` scaling every transformation is scale invariant (residual at "
            "round-off); with `unit` scaling (used by the paper in Ex. 8, 11, 12) it is not."
        ],
        "tables": [
            {
                "title": "",
                "header": ["transformation", "sqrt scaling", "unit scaling"],
                "rows": rows,
                "digits": -1,
            }
        ],
    }
