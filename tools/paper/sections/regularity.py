"""Paper §4.5 and §5: the circumsphere (Ex. 9, 10) and the regularization of E11 and E4 by
(2)-(5) (Ex. 11, 12)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

import hepsmooth as hs

from ..data import EQUATIONS
from ..geometry import base_edges, lateral_edges, transform
from ..rows import (
    apex_erratum_row,
    claim_row,
    close,
    method_label,
    node_rows,
    options,
    point_row,
    row,
    section,
)


def ex9(ex: dict, E: dict) -> dict:
    """Ex. 9: (2) and (4) on E1 (apex, node table) and the distance from the circumsphere."""
    H = E["E1"]
    T2 = transform(H, 2)
    T4 = transform(H, 4)
    tol = 0.01
    rows = [
        point_row(
            "(2): h7'",
            ex["printed_apex"],
            T2[6],
            tol,
            scan=lambda o, s: transform(H, 2, o, s)[6],
        )
    ]
    p4 = ex["printed_transformation_4_nodes"]
    r4 = node_rows(p4, T4, tol, scan=lambda o, s: transform(H, 4, o, s))
    for r in r4:
        r["label"] = "(4): " + r["label"]
    r4[6]["note"] = (
        f"Printed z {p4[6][2]:g} is the z of the new base nodes (the lateral face "
        f"centroids, {T4[0, 2]:.3f}); (4) puts the apex at c_7 + σν_7 = {T4[6, 2]:.3f}. "
        + r4[6]["note"]
    )
    rows += r4
    return section(
        "Ex9",
        "§4.5",
        "Transformations (2) and (4) on E1 (circumsphere)",
        options("E1", "(2), (4)", extra="tolerance ±0.01"),
        rows,
        notes=[
            "All nodes of E1 lie on the unit sphere; after any of the transformations they "
            "do not (table below): the paper's claim holds."
        ],
        tables=[_sphere_table(H)],
    )


def _sphere_distance(X: np.ndarray) -> float:
    """Largest distance of a node of ``X`` from the unit sphere."""
    return float(np.max(np.abs(np.linalg.norm(X, axis=1) - 1)))


def _sphere_table(H: np.ndarray) -> dict:
    """Ex. 9's table: distance of E1's nodes from the unit sphere, before and after each step."""
    sphere = [[method_label(eq), _sphere_distance(transform(H, eq))] for eq in EQUATIONS]
    return {
        "title": "Distance from the unit sphere after one step (max over the nodes)",
        "header": ["transformation", "max abs(‖h'‖ − 1)"],
        "rows": [["E1 (input)", _sphere_distance(H)], *sphere],
        "digits": 4,
    }


def ex10(ex: dict, E: dict) -> dict:
    """Ex. 10: the apex after (5) on E1 (the printed value is ``a + c_7 + σν_7``)."""
    return section(
        "Ex10",
        "§4.5",
        "Transformation (5) on E1",
        options("E1", 5, extra="tolerance ±0.1 (printed 1.7)"),
        [apex_erratum_row("h7'", E["E1"], ex["printed_apex"], 0.1)],
    )


def _run(H: np.ndarray, o: str, s: str, *steps: int) -> np.ndarray:
    """``H`` after the transformations ``steps`` (equation numbers) in turn."""
    X = H
    for eq in steps:
        X = transform(X, eq, o, s)
    return X


def _edges(H: np.ndarray, *steps: int) -> Callable[[str, str], np.ndarray]:
    """``(orientation, scaling) ->`` lateral edges after ``steps``."""
    return lambda o, s: lateral_edges(_run(H, o, s, *steps))


def _apex(H: np.ndarray, *steps: int) -> Callable[[str, str], np.ndarray]:
    """``(orientation, scaling) ->`` apex after ``steps``."""
    return lambda o, s: _run(H, o, s, *steps)[6]


_P = "paper", "unit"  # Ex. 11's option set


def _scanned(label: str, printed, H: np.ndarray, what: str, steps: tuple[int, ...], tol: float):
    """A row comparing ``printed`` with the apex (``what="apex"``) or the lateral edges
    (``"edges"``) after ``steps``, computed with Ex. 11's options and scanned over all."""
    if what == "apex":
        fn = _apex(H, *steps)
        return point_row(label, printed, fn(*_P), tol, scan=fn)
    fn = _edges(H, *steps)
    return row(label, printed, fn(*_P), tol, scan=fn)


def _ex11_rows_2_3(ex: dict, H: np.ndarray) -> list[dict]:
    """Ex. 11: E11 before, two steps of (2), one of (3) (lateral and base edges)."""
    rows = [
        row("lateral edges before", ex["printed_lateral_edges_before"], lateral_edges(H), 0.01),
        row("base edges before", [4] * 6, base_edges(H), 0.01),
        _scanned(
            "(2) step 1: lateral edges", ex["transformation_2_step1"], H, "edges", (2,), 0.01
        ),
        _scanned(
            "(2) step 2: lateral edges", ex["transformation_2_step2"], H, "edges", (2, 2), 0.01
        ),
    ]
    p3 = ex["transformation_3_step1"]
    e3 = _edges(H, 3)(*_P)
    rows.append(
        row(
            "(3): lateral edges",
            p3,
            e3,
            0.1,
            erratum=(
                f"Isolated misprint: the last edge is printed {p3[5]:g}, computed {e3[5]:.3f}; "
                "the other five agree.",
                close(p3[:5], e3[:5], 0.1),
            ),
            scan=_edges(H, 3),
        )
    )
    be3 = base_edges(_run(H, *_P, 3))
    rows.append(
        claim_row(
            "(3): base edges",
            "all equal ('the base points are regular')",
            ", ".join(f"{v:.3f}" for v in be3),
            bool(np.ptp(be3) < 0.01),
        )
    )
    return rows


def _ex11_rows_4_5(ex: dict, H: np.ndarray) -> list[dict]:
    """Ex. 11: (5) after (3), three steps of (4), (5) after (4) (apex and lateral edges)."""
    rows = [
        _scanned(
            "(5) after (3): h7''", ex["transformation_5_after_3_apex"], H, "apex", (3, 5), 0.1
        ),
        _scanned(
            "(5) after (3): lateral edges",
            ex["transformation_5_after_3_lateral_edges"],
            H,
            "edges",
            (3, 5),
            0.1,
        ),
    ]
    for k, a in enumerate(ex["transformation_4_apex_steps"]):
        rows.append(_scanned(f"(4) step {k + 1}: h7'", a, H, "apex", (4,) * (k + 1), 0.1))
    later = (
        ("(4) step 3: lateral edges", "transformation_4_step3_lateral_edges", "edges", (4, 4, 4)),
        ("(5) after (4): h7''", "transformation_5_after_4_apex", "apex", (4, 5)),
        (
            "(5) after (4): lateral edges",
            "transformation_5_after_4_lateral_edges",
            "edges",
            (4, 5),
        ),
    )
    rows += [_scanned(label, ex[key], H, what, steps, 0.1) for label, key, what, steps in later]
    return rows


def ex11(ex: dict, E: dict) -> dict:
    """Ex. 11: the regularization of E11 by (2), (3), (4), (5), unit scaling."""
    H = E["E11"]
    rows = _ex11_rows_2_3(ex, H) + _ex11_rows_4_5(ex, H)
    reg = hs.regularity(H)
    notes = [
        "Tolerance: one unit in the last printed digit of each list (±0.01 for the "
        "two-decimal lists, ±0.1 for the one-decimal ones), accepting rounding or "
        "truncation.",
        "E11's six base edges are all 4, but the base is a 4 × 8 rectangle with two "
        "extra nodes on its long sides, not a regular hexagon (short-diagonal CV "
        f"{reg.short_diagonal_cv:.3f}, docs/spec.md §2.4), so Observation 5.1's premise "
        "('regular base') does not hold here.",
    ]
    return section(
        "Ex11",
        "§5",
        "Regularization of E11 by (2), (3), (4), (5)",
        options("E11", "(2), (3), (4), (5)", scaling="unit"),
        rows,
        notes=notes,
    )


def ex12(ex: dict, E: dict) -> dict:
    """Ex. 12: (5) on E4 with unit scaling: apex and lateral edges."""
    H = E["E4"]
    T = transform(H, 5, scaling="unit")
    Ts = transform(H, 5, scaling="sqrt")
    return section(
        "Ex12",
        "§5",
        "Transformation (5) on E4",
        options("E4", 5, scaling="unit", extra="tolerance ±0.1 (one printed decimal)"),
        [
            point_row(
                "h7'",
                ex["printed_apex"],
                T[6],
                0.1,
                scan=lambda o, s: transform(H, 5, o, s)[6],
            ),
            row(
                "lateral edges",
                ex["printed_lateral_edges"],
                lateral_edges(T),
                0.1,
                scan=lambda o, s: lateral_edges(transform(H, 5, o, s)),
            ),
        ],
        notes=[
            f"With the printed `sqrt` scaling the apex would be at z = {Ts[6, 2]:.3f}; the "
            "printed 1.1 = 1 + σ needs unit scaling."
        ],
    )
