"""Paper §4.2, the vertex centroid: Example 4's node table, the centroid tables of Ex. 4-6,
and the computed shifts of all five transformations."""

from __future__ import annotations

import numpy as np

from ...tables import point
from ..data import EQUATIONS
from ..geometry import transform
from ..rows import close, method_label, node_rows, options, point_row, section


def printed_centroids(ex: dict) -> dict[int, list[float]]:
    """The centroids after a transformation that Ex. 4-6 print, by equation number."""
    printed = {1: ex["printed_centroid_after"]}
    printed.update({int(k): v for k, v in ex["printed_centroid_after_by_transformation"].items()})
    return printed


def ex4(ex: dict, E: dict) -> dict:
    """Ex. 4: the node table of (1) on E4 (unit scaling)."""
    H = E["E4"]
    T = transform(H, 1, scaling="unit")
    Ts = transform(H, 1, scaling="sqrt")
    p = ex["printed_nodes"]
    tol = 0.05
    slip = [4.0, p[3][1], p[3][2]]
    errata = {
        3: (
            f"Decimal slip: x printed {p[3][0]:g} for {T[3, 0]:.3f}; y, z agree.",
            close(slip, T[3], tol),
        )
    }
    rows = node_rows(p, T, tol, errata, scan=lambda o, s: transform(H, 1, o, s))
    notes = [
        "Scaling: the printed rows that reproduce are E4 + σ·d with the direction vectors d "
        "of Ex. 8 (unit normals, paper orientation), so this table is compared with `unit` "
        "scaling; h1' and h3' match no option set. "
        "With the "
        f"printed formula (`sqrt`) the nodes move much further, e.g. h3' z = {Ts[2, 2]:.3f} "
        f"and h7' z = {Ts[6, 2]:.3f}.",
        "Tolerance ±0.05 (correct rounding to the one decimal the paper mostly prints): "
        "with unit scaling and σ = 0.1 no coordinate moves by more than 0.1, so ±0.1 "
        "could not tell a transformed node from an untransformed one.",
        "The centroid tables of Ex. 4-6 are compared in the sections 'Ex4 centroid', "
        "'Ex5' and 'Ex6' below.",
    ]
    return section(
        "Ex4",
        "§4.2",
        "Transformation (1) on E4: node table",
        options("E4", 1, scaling="unit", extra="tolerance ±0.05"),
        rows,
        notes=notes,
    )


def _centroid_rows(ex: dict, E: dict) -> list[dict]:
    """Rows: E4's centroid before, and after each transformation whose result is printed."""
    H = E["E4"]
    tol = 0.05
    before = H.mean(axis=0)
    rows = [
        point_row(
            "centroid before",
            ex["printed_centroid_before"],
            before,
            tol,
            note="Correct rounding would print "
            + "("
            + ", ".join(f"{v:.1f}" for v in before)
            + ").",
        )
    ]
    printed = printed_centroids(ex)
    for eq in sorted(printed):
        rows.append(
            point_row(
                f"centroid after ({eq})",
                printed[eq],
                transform(H, eq, scaling="unit").mean(axis=0),
                tol,
                scan=lambda o, s, eq=eq: transform(H, eq, o, s).mean(axis=0),
            )
        )
    return rows


def ex4_6_centroids(ex: dict, E: dict) -> list[dict]:
    """Sections 'Ex4 centroid', 'Ex5', 'Ex6': the centroid tables (from Ex. 4's data)."""
    H = E["E4"]
    rows = _centroid_rows(ex, E)
    shifts = [
        float(np.linalg.norm(transform(H, eq, "paper", s).mean(axis=0) - H.mean(axis=0)))
        for eq in (1, 2)
        for s in ("sqrt", "unit")
    ]
    first = [
        "Tolerance ±0.05 (correct rounding to one decimal): the centroid moves by only "
        f"{min(shifts):.3f}-{max(shifts):.3f} under (1) and (2) (paper orientation, either "
        "scaling), so ±0.1 would accept the unmoved centroid. Unit scaling as in Ex. 4's "
        "node table. The §4.2 section below shows the computed shifts for all five "
        "transformations: the paper's claim (the centroid is not preserved) holds.",
    ]
    later = ["Tolerance and option set as in 'Ex4 centroid' above (same input E4)."]
    return [
        section(
            "Ex4 centroid",
            "§4.2",
            "Centroid before and after (1), (2) on E4 (Ex. 4 tables)",
            options("E4", "(1), (2)", scaling="unit", extra="tolerance ±0.05"),
            rows[:3],
            notes=first,
        ),
        section(
            "Ex5",
            "§4.2",
            "Centroid after (3) on E4",
            options("E4", 3, scaling="unit", extra="tolerance ±0.05"),
            [rows[3]],
            notes=later,
        ),
        section(
            "Ex6",
            "§4.2",
            "Centroid after (5) on E4",
            options("E4", 5, scaling="unit", extra="tolerance ±0.05"),
            [rows[4]],
            notes=later,
        ),
    ]


def centroid_not_preserved(ex: dict, E: dict) -> dict:
    """§4.2 for all five: E4's vertex centroid after one step, sqrt and unit scaling."""
    H = E["E4"]
    printed = printed_centroids(ex)
    before = H.mean(axis=0)
    rows = []
    for eq in EQUATIONS:
        cs = transform(H, eq, scaling="sqrt").mean(axis=0)
        cu = transform(H, eq, scaling="unit").mean(axis=0)
        p = printed.get(eq)
        rows.append(
            [
                method_label(eq),
                point(cs, 3),
                float(np.linalg.norm(cs - before)),
                point(cu, 3),
                float(np.linalg.norm(cu - before)),
                "-" if p is None else point(p, None),
            ]
        )
    return {
        "kind": "extra",
        "id": "centroid",
        "title": "§4.2 The vertex centroid is not preserved (E4, all five transformations)",
        "text": [
            f"Vertex centroid of E4 before: {point(before, 4)}. Paper orientation, σ = 0.1. "
            "Every transformation moves it, with either scaling (the paper's claim holds)."
        ],
        "tables": [
            {
                "title": "",
                "header": [
                    "transformation",
                    "after (sqrt)",
                    "shift (sqrt)",
                    "after (unit)",
                    "shift (unit)",
                    "printed",
                ],
                "rows": rows,
                "digits": 4,
            }
        ],
    }
