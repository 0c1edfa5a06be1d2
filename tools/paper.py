"""Reproduction of the seed paper's examples: printed values beside computed ones.

Run from the repository root::

    python -m hepsmooth.paper [--output docs/reproduction.md] [--examples data/paper_examples.json]

It recomputes every example of the paper (Ex. 1-12 and the energy table of §6)
with the public API, compares with the values the paper prints (transcribed in
``data/paper_examples.json``) and writes a Markdown report. The output is
deterministic: regenerating it gives an identical file.

Structure: :func:`load_examples` reads the JSON, :func:`compute_results` returns
plain data (a list of section dicts whose ``rows`` hold printed value, computed
value, tolerance, deviation and verdict), :func:`render_markdown` turns that into
the document, :func:`main` is the command line.

Node numbering in the report is the paper's ``h1 .. h7`` (``h1 .. h6`` = base
``b0 .. b5``, ``h7`` = apex).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import hepsmooth as hs

SIGMA = 0.1
DEFAULT_OUTPUT = "docs/reproduction.md"
DEFAULT_EXAMPLES = "data/paper_examples.json"

REPRODUCED = "reproduced"
ERRATUM = "erratum"
NOT_REPRODUCIBLE = "not reproducible"
VERDICTS = (REPRODUCED, ERRATUM, NOT_REPRODUCIBLE)

#: Option sets scanned when a row does not reproduce: (orientation, scaling).
OPTION_SETS = (
    ("paper", "sqrt"),
    ("paper", "unit"),
    ("consistent", "sqrt"),
    ("consistent", "unit"),
)

METHODS = {
    1: "getme",
    2: "apex",
    3: "centroid",
    4: "apex-centroid",
    5: "apex-centroid-fixed-base",
}

_EPS = 1e-9  # slack on tolerance comparisons (printed 2.5 vs computed 2.5000000001)


# --------------------------------------------------------------------------- input


def load_examples(path: str | Path) -> dict[str, Any]:
    """Read ``paper_examples.json``: heptahedra as ``(7, 3)`` arrays, examples by id."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"examples file not found: {path} (run from the repository root, or pass "
            f"--examples PATH to data/paper_examples.json)"
        )
    raw = json.loads(path.read_text(encoding="utf-8"))
    heptahedra = {k: np.asarray(v, dtype=np.float64) for k, v in raw["heptahedra"].items()}
    examples = {e["id"]: e for e in raw["examples"]}
    return {"heptahedra": heptahedra, "examples": examples}


# --------------------------------------------------------------------------- geometry


def transform(
    H: np.ndarray,
    eq: int,
    orientation: str = "paper",
    scaling: str = "sqrt",
    sigma: float = SIGMA,
) -> np.ndarray:
    """One step of the paper's transformation ``(eq)`` (1-5)."""
    return hs.transform(H, METHODS[eq], sigma=sigma, orientation=orientation, scaling=scaling)


def lateral_edges(H: np.ndarray) -> np.ndarray:
    """Lengths ``|h_k h_7|``, k = 1..6."""
    return np.linalg.norm(H[:6] - H[6], axis=1)


def base_edges(H: np.ndarray) -> np.ndarray:
    """Lengths ``|h_k h_(k+1)|`` of the base, k = 1..6 (cyclic)."""
    return np.linalg.norm(np.roll(H[:6], -1, axis=0) - H[:6], axis=1)


def apex_plus_centroid_formula(
    H: np.ndarray, orientation: str = "paper", scaling: str = "sqrt"
) -> float:
    """z of ``a + c_6 + σν_6``: what the paper printed for the apex of (5) and (3)."""
    return float(H[6, 2] + transform(H, 5, orientation, scaling)[6, 2])


def scale_residual(H: np.ndarray, eq: int, scaling: str, s: float = 0.5) -> float:
    """``max |T(sH) - s T(H)|`` (paper §4.1), paper orientation."""
    return float(
        np.max(
            np.abs(transform(s * H, eq, scaling=scaling) - s * transform(H, eq, scaling=scaling))
        )
    )


def equal_edge_sigmas(H: np.ndarray, directions: np.ndarray) -> list[float]:
    """Nonzero σ with ``|h'_k h'_(k+1)| = |h'_(k+1) h'_(k+2)|`` for ``h' = h + σ d``, k = 1..5.

    Each condition is a quadratic in σ; for the paper's Example 8 heptahedron its
    constant term vanishes (all base edges are equal at σ = 0), so the other root is
    ``-c1 / c2``. Signed: a negative root means no σ >= 0 except 0 itself.
    """
    b, d = H[:6], directions[:6]
    out = []
    for k in range(5):
        i, j, m = k, k + 1, (k + 2) % 6
        e0, e1 = b[i] - b[j], d[i] - d[j]
        f0, f1 = b[j] - b[m], d[j] - d[m]
        c2 = e1 @ e1 - f1 @ f1
        c1 = 2.0 * (e0 @ e1 - f0 @ f1)
        c0 = e0 @ e0 - f0 @ f0
        if abs(c0) > 1e-12:
            raise ValueError("equal_edge_sigmas assumes equal edges at sigma = 0")
        out.append(float(-c1 / c2))
    return out


#: Reference tetrahedron difference matrix (SPEC §2.3); the paper prints W[2, 2] = √3/√2.
W_REGULAR = np.array(
    [[1.0, 0.5, 0.5], [0.0, np.sqrt(3) / 2, np.sqrt(3) / 6], [0.0, 0.0, np.sqrt(2) / np.sqrt(3)]]
)
W_PRINTED = W_REGULAR.copy()
W_PRINTED[2, 2] = np.sqrt(3) / np.sqrt(2)


def tet_mean_ratio_variant(
    T: np.ndarray, W: np.ndarray, squared: bool = True, inverted: str = "zero"
) -> float:
    """Mean ratio of one tet ``(4, 3)`` under the paper's formula variants (paper §4.3).

    ``squared``: ``||S||_F²`` (standard) or ``||S||_F`` (as printed). ``inverted``:
    ``"zero"`` (a tet with det <= 0 contributes 0, the standard) or ``"abs"`` (use |det|).
    """
    A = (T[1:] - T[0]).T
    S = A @ np.linalg.inv(W)
    det = float(np.linalg.det(S))
    if det <= 0.0:
        if inverted == "zero":
            return 0.0
        det = -det
    fro2 = float(np.sum(S * S))
    return 3.0 * det ** (2.0 / 3.0) / (fro2 if squared else np.sqrt(fro2))


def regular_hexagonal_pyramid(height: float = 1.0) -> np.ndarray:
    """Positively oriented regular hexagonal pyramid, base circumradius 1, base in z = 0."""
    t = np.arange(6) * np.pi / 3
    H = np.zeros((7, 3))
    H[:6, 0], H[:6, 1] = np.cos(t), np.sin(t)
    H[6, 2] = height
    return H


# --------------------------------------------------------------------------- rows


def _vec(x: Any) -> list[float]:
    return [float(v) for v in np.ravel(np.asarray(x, dtype=np.float64))]


def _close(printed: Sequence[float], computed: Sequence[float], tol: float) -> bool:
    return bool(np.max(np.abs(np.subtract(printed, computed))) <= tol + _EPS)


def _scan(fn: Callable[[str, str], Any], printed: Sequence[float], tol: float) -> str:
    """Which orientation/scaling option sets reproduce ``printed``, as a sentence."""
    hits = [f"{o}/{s}" for o, s in OPTION_SETS if _close(printed, _vec(fn(o, s)), tol)]
    if not hits:
        return "no orientation/scaling option set reproduces it."
    return "within tolerance only with " + ", ".join(hits) + "."


def _off_entries(
    p: Sequence[float], c: Sequence[float], tol: float, digits: int, names: Sequence[str] | None
) -> str:
    """Which entries of a failing row are out of tolerance, as a sentence."""
    if len(p) < 2:
        return ""
    names = names or tuple(f"#{i + 1}" for i in range(len(p)))
    off = [
        f"{n} {_fmt(a, None)} vs {_fmt(b, digits)}"
        for n, a, b in zip(names, p, c, strict=True)
        if abs(a - b) > tol + _EPS
    ]
    return "Off: " + ", ".join(off) + "."


def row(
    label: str,
    printed: Any,
    computed: Any,
    tol: float,
    *,
    digits: int = 3,
    erratum: tuple[str, bool] | None = None,
    scan: Callable[[str, str], Any] | None = None,
    note: str = "",
    names: Sequence[str] | None = None,
) -> dict[str, Any]:
    """A numeric comparison row (plain data).

    Verdict: ``reproduced`` if every ``|printed - computed| <= tol``; otherwise
    ``erratum`` if ``erratum = (explanation, holds)`` is given and its check
    ``holds`` (the explanation accounts for the printed value), else
    ``not reproducible``. ``scan(orientation, scaling)`` recomputes the row under
    the other option sets; their outcome is added to the note of a failing row.
    """
    p, c = _vec(printed), _vec(computed)
    if len(p) != len(c):
        raise ValueError(f"{label}: {len(p)} printed vs {len(c)} computed values")
    dev = float(np.max(np.abs(np.subtract(p, c))))
    notes = [note] if note else []
    if dev <= tol + _EPS:
        verdict = REPRODUCED
    elif erratum is not None and erratum[1]:
        verdict = ERRATUM
        notes.insert(0, erratum[0])
    else:
        verdict = NOT_REPRODUCIBLE
        if erratum is not None:
            notes.insert(0, f"(suspected erratum does not check out: {erratum[0]})")
        if len(p) > 1:
            notes.insert(0, _off_entries(p, c, tol, digits, names))
    if verdict != REPRODUCED and scan is not None:
        notes.append("Other option sets: " + _scan(scan, p, tol))
    return {
        "label": label,
        "printed": p,
        "computed": c,
        "tol": float(tol),
        "max_dev": dev,
        "digits": digits,
        "verdict": verdict,
        "note": " ".join(notes),
    }


def point_row(label: str, printed: Any, computed: Any, tol: float, **kw: Any) -> dict[str, Any]:
    """:func:`row` for a point (entries named x, y, z in notes)."""
    return row(label, printed, computed, tol, names=("x", "y", "z"), **kw)


def claim_row(label: str, printed: str, computed: str, holds: bool, note: str = "") -> dict:
    """A row for a qualitative claim of the paper (no tolerance)."""
    return {
        "label": label,
        "printed": printed,
        "computed": computed,
        "tol": None,
        "max_dev": None,
        "digits": 0,
        "verdict": REPRODUCED if holds else NOT_REPRODUCIBLE,
        "note": note,
    }


def _options(
    input_: str,
    eq: int | str,
    orientation: str = "paper",
    scaling: str = "sqrt",
    sigma: float | str = SIGMA,
    extra: str = "",
) -> str:
    method = f"({eq}) `{METHODS[eq]}`" if isinstance(eq, int) else eq
    text = (
        f"input {input_}; transformation {method}; orientation `{orientation}`; "
        f"scaling `{scaling}`; σ = {sigma}"
    )
    return text + (f"; {extra}" if extra else "")


def _section(sid: str, paper: str, title: str, options: str, rows: list, **kw: Any) -> dict:
    return {
        "kind": "example",
        "id": sid,
        "paper": paper,
        "title": title,
        "options": options,
        "rows": rows,
        "notes": kw.get("notes", []),
        "tables": kw.get("tables", []),
    }


def _node_rows(
    printed: Sequence,
    computed: np.ndarray,
    tol: float,
    errata: dict[int, tuple[str, bool]] | None = None,
    scan: Callable[[str, str], np.ndarray] | None = None,
) -> list[dict]:
    errata = errata or {}
    out = []
    for k, p in enumerate(printed):
        node_scan = None if scan is None else (lambda o, s, k=k: scan(o, s)[k])
        out.append(
            point_row(f"h{k + 1}'", p, computed[k], tol, erratum=errata.get(k), scan=node_scan)
        )
    return out


def _scale_row(H: np.ndarray, eq: int) -> dict:
    r = scale_residual(H, eq, "sqrt")
    return claim_row(
        "(sH)' = sH' (s = 0.5)",
        "the two tables are identical",
        "max |(sH)' - sH'| < 1e-12" if r < 1e-12 else f"max |(sH)' - sH'| = {r:.3g}",
        r < 1e-12,
    )


# --------------------------------------------------------------------------- examples


def _ex1(ex: dict, E: dict) -> dict:
    H = 0.5 * E["E1"]
    T = transform(H, 1)
    p = ex["printed_nodes"]
    tol = 0.02
    flipped = [-p[2][0], p[2][1], p[2][2]]
    errata = {
        2: (
            f"Sign typo: x printed {p[2][0]:g}, computed {T[2, 0]:.3f}; with the sign "
            f"flipped the row agrees.",
            _close(flipped, T[2], tol),
        )
    }
    rows = _node_rows(p, T, tol, errata, scan=lambda o, s: transform(H, 1, o, s))
    rows.append(_scale_row(E["E1"], 1))
    return _section(
        "Ex1",
        "§4.1",
        "Scale invariance of (1): table of (sH)'",
        _options("0.5·E1", 1, extra="tolerance ±0.02 (SPEC §5)"),
        rows,
    )


def _ex2(ex: dict, E: dict) -> dict:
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
            _close([-0.15, 0.15, 0.40], T[2], tol),
        ),
        5: (
            f"Isolated misprint: y printed {p[5][1]:g}, computed {T[5, 1]:.3f} "
            f"(z printed {p[5][2]:g}, computed {T[5, 2]:.3f}); x agrees.",
            _close(p[5][:1], T[5, :1], tol),
        ),
        6: (
            f"Printed z = {p[6][2]:g} is a + c_7 + σν_7 = {apex_alt:.3f} (as in Ex. 3); "
            f"formula (3) gives c_7 + σν_7 = {T[6, 2]:.3f}.",
            abs(apex_alt - p[6][2]) <= tol,
        ),
    }
    rows = _node_rows(p, T, tol, errata, scan=lambda o, s: transform(H, 3, o, s))
    rows.append(_scale_row(E["E1"], 3))
    return _section(
        "Ex2",
        "§4.1",
        "Scale invariance of (3): table of (sH)'",
        _options("0.5·E1", 3, extra="tolerance ±0.01"),
        rows,
    )


def _apex_erratum_row(label: str, H: np.ndarray, printed: Sequence, tol: float) -> dict:
    T = transform(H, 5)
    alt = apex_plus_centroid_formula(H)
    return point_row(
        label,
        printed,
        T[6],
        tol,
        erratum=(
            f"Printed z = {printed[2]:g} is a + c_7 + σν_7 = {alt:.3f}; the printed "
            f"formula (5), c_7 + σν_7, gives {T[6, 2]:.3f}.",
            abs(alt - printed[2]) <= tol,
        ),
        scan=lambda o, s: transform(H, 5, o, s)[6],
    )


def _ex3(ex: dict, E: dict) -> dict:
    H = 0.5 * E["E1"]
    T = transform(H, 5)
    p = ex["printed_nodes"]
    tol = 0.01
    rows = _node_rows(p[:6], T[:6], tol)
    rows.append(_apex_erratum_row("h7'", H, p[6], tol))
    rows.append(_scale_row(E["E1"], 5))
    return _section(
        "Ex3",
        "§4.1",
        "Scale invariance of (5): table of (sH)'",
        _options("0.5·E1", 5, extra="tolerance ±0.01"),
        rows,
    )


def _ex4(ex: dict, E: dict) -> dict:
    H = E["E4"]
    T = transform(H, 1, scaling="unit")
    Ts = transform(H, 1, scaling="sqrt")
    p = ex["printed_nodes"]
    tol = 0.05
    fixed = [4.0, p[3][1], p[3][2]]
    errata = {
        3: (
            f"Decimal slip: x printed {p[3][0]:g} for {T[3, 0]:.3f}; y, z agree.",
            _close(fixed, T[3], tol),
        )
    }
    rows = _node_rows(p, T, tol, errata, scan=lambda o, s: transform(H, 1, o, s))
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
    return _section(
        "Ex4",
        "§4.2",
        "Transformation (1) on E4: node table",
        _options("E4", 1, scaling="unit", extra="tolerance ±0.05"),
        rows,
        notes=notes,
    )


def _centroid_rows(ex: dict, E: dict) -> list[dict]:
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
    printed = {1: ex["printed_centroid_after"]}
    printed.update({int(k): v for k, v in ex["printed_centroid_after_by_transformation"].items()})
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


def _ex4_6_centroids(ex: dict, E: dict) -> list[dict]:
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
        _section(
            "Ex4 centroid",
            "§4.2",
            "Centroid before and after (1), (2) on E4 (Ex. 4 tables)",
            _options("E4", "(1), (2)", scaling="unit", extra="tolerance ±0.05"),
            rows[:3],
            notes=first,
        ),
        _section(
            "Ex5",
            "§4.2",
            "Centroid after (3) on E4",
            _options("E4", 3, scaling="unit", extra="tolerance ±0.05"),
            [rows[3]],
            notes=later,
        ),
        _section(
            "Ex6",
            "§4.2",
            "Centroid after (5) on E4",
            _options("E4", 5, scaling="unit", extra="tolerance ±0.05"),
            [rows[4]],
            notes=later,
        ),
    ]


def _ex7(ex: dict, E: dict) -> dict:
    H = E["E7"]
    q = hs.mean_ratio(H)
    tets = {"centroid": hs.decompose(H), "diagonals": hs.decompose(H, center="diagonals")}
    dets = np.linalg.det(np.swapaxes(tets["centroid"][:, 1:] - tets["centroid"][:, :1], 1, 2))
    n_bad = int(np.sum(dets <= 0))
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
    return _section(
        "Ex7",
        "§4.3",
        "Mean ratio of E7",
        "input E7; `hs.mean_ratio(H)` (centre = base vertex centroid, standard mean ratio "
        "SPEC §2.3); printed value has 3 decimals, tolerance ±0.001",
        rows,
        tables=[table],
    )


def _ex8(ex: dict, E: dict) -> dict:
    H = E["E4"]
    pd = np.asarray(ex["printed_directions"], dtype=np.float64)

    def unit_normals(o: str, s: str) -> np.ndarray:
        n = hs.normals(H, o)
        norm = np.linalg.norm(n, axis=1)[:, None]
        return n / (norm if s == "unit" else np.sqrt(norm))

    d = unit_normals("paper", "unit")
    rows = _node_rows(pd, d, 0.1, scan=unit_normals)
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
                _close(sig_printed, np.abs(sig_from_printed), tol_sig),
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
    be = base_edges(H)
    notes = [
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
    return _section(
        "Ex8",
        "§4.4",
        "Direction vectors of (1) on E4 and σ for equal consecutive base edges",
        _options("E4", 1, scaling="unit", sigma="free", extra="tolerance ±0.1"),
        rows,
        notes=notes,
    )


def _ex9(ex: dict, E: dict) -> dict:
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
    r4 = _node_rows(p4, T4, tol, scan=lambda o, s: transform(H, 4, o, s))
    for r in r4:
        r["label"] = "(4): " + r["label"]
    r4[6]["note"] = (
        f"Printed z {p4[6][2]:g} is the z of the new base nodes (the lateral face "
        f"centroids, {T4[0, 2]:.3f}); (4) puts the apex at c_7 + σν_7 = {T4[6, 2]:.3f}. "
        + r4[6]["note"]
    )
    rows += r4
    sphere = []
    for eq in METHODS:
        T = transform(H, eq)
        sphere.append(
            [f"({eq}) `{METHODS[eq]}`", float(np.max(np.abs(np.linalg.norm(T, axis=1) - 1)))]
        )
    table = {
        "title": "Distance from the unit sphere after one step (max over the nodes)",
        "header": ["transformation", "max abs(‖h'‖ − 1)"],
        "rows": [["E1 (input)", float(np.max(np.abs(np.linalg.norm(H, axis=1) - 1)))], *sphere],
        "digits": 4,
    }
    return _section(
        "Ex9",
        "§4.5",
        "Transformations (2) and (4) on E1 (circumsphere)",
        _options("E1", "(2), (4)", extra="tolerance ±0.01"),
        rows,
        notes=[
            "All nodes of E1 lie on the unit sphere; after any of the transformations they "
            "do not (table below): the paper's claim holds."
        ],
        tables=[table],
    )


def _ex10(ex: dict, E: dict) -> dict:
    return _section(
        "Ex10",
        "§4.5",
        "Transformation (5) on E1",
        _options("E1", 5, extra="tolerance ±0.1 (printed 1.7)"),
        [_apex_erratum_row("h7'", E["E1"], ex["printed_apex"], 0.1)],
    )


def _ex11(ex: dict, E: dict) -> dict:
    H = E["E11"]

    def run(o: str, s: str, *steps: int) -> np.ndarray:
        X = H
        for eq in steps:
            X = transform(X, eq, o, s)
        return X

    def edges(*steps: int) -> Callable[[str, str], np.ndarray]:
        return lambda o, s: lateral_edges(run(o, s, *steps))

    def apex(*steps: int) -> Callable[[str, str], np.ndarray]:
        return lambda o, s: run(o, s, *steps)[6]

    P = "paper", "unit"
    rows = [
        row("lateral edges before", ex["printed_lateral_edges_before"], lateral_edges(H), 0.01),
        row("base edges before", [4] * 6, base_edges(H), 0.01),
        row(
            "(2) step 1: lateral edges",
            ex["transformation_2_step1"],
            edges(2)(*P),
            0.01,
            scan=edges(2),
        ),
        row(
            "(2) step 2: lateral edges",
            ex["transformation_2_step2"],
            edges(2, 2)(*P),
            0.01,
            scan=edges(2, 2),
        ),
    ]
    p3 = ex["transformation_3_step1"]
    e3 = edges(3)(*P)
    rows.append(
        row(
            "(3): lateral edges",
            p3,
            e3,
            0.1,
            erratum=(
                f"Isolated misprint: the last edge is printed {p3[5]:g}, computed {e3[5]:.3f}; "
                "the other five agree.",
                _close(p3[:5], e3[:5], 0.1),
            ),
            scan=edges(3),
        )
    )
    C = run(*P, 3)
    be3 = base_edges(C)
    rows.append(
        claim_row(
            "(3): base edges",
            "all equal ('the base points are regular')",
            ", ".join(f"{v:.3f}" for v in be3),
            bool(np.ptp(be3) < 0.01),
        )
    )
    rows += [
        point_row(
            "(5) after (3): h7''",
            ex["transformation_5_after_3_apex"],
            apex(3, 5)(*P),
            0.1,
            scan=apex(3, 5),
        ),
        row(
            "(5) after (3): lateral edges",
            ex["transformation_5_after_3_lateral_edges"],
            edges(3, 5)(*P),
            0.1,
            scan=edges(3, 5),
        ),
    ]
    for k, a in enumerate(ex["transformation_4_apex_steps"]):
        steps = (4,) * (k + 1)
        rows.append(
            point_row(f"(4) step {k + 1}: h7'", a, apex(*steps)(*P), 0.1, scan=apex(*steps))
        )
    rows += [
        row(
            "(4) step 3: lateral edges",
            ex["transformation_4_step3_lateral_edges"],
            edges(4, 4, 4)(*P),
            0.1,
            scan=edges(4, 4, 4),
        ),
        point_row(
            "(5) after (4): h7''",
            ex["transformation_5_after_4_apex"],
            apex(4, 5)(*P),
            0.1,
            scan=apex(4, 5),
        ),
        row(
            "(5) after (4): lateral edges",
            ex["transformation_5_after_4_lateral_edges"],
            edges(4, 5)(*P),
            0.1,
            scan=edges(4, 5),
        ),
    ]
    reg = hs.regularity(H)
    notes = [
        "Tolerance: one unit in the last printed digit of each list (±0.01 for the "
        "two-decimal lists, ±0.1 for the one-decimal ones), accepting rounding or "
        "truncation.",
        "E11's six base edges are all 4, but the base is a 4 × 8 rectangle with two "
        "extra nodes on its long sides, not a regular hexagon (short-diagonal CV "
        f"{reg.short_diagonal_cv:.3f}, SPEC §2.4), so Observation 5.1's premise "
        "('regular base') does not hold here.",
    ]
    return _section(
        "Ex11",
        "§5",
        "Regularization of E11 by (2), (3), (4), (5)",
        _options("E11", "(2), (3), (4), (5)", scaling="unit"),
        rows,
        notes=notes,
    )


def _ex12(ex: dict, E: dict) -> dict:
    H = E["E4"]
    T = transform(H, 5, scaling="unit")
    Ts = transform(H, 5, scaling="sqrt")
    return _section(
        "Ex12",
        "§5",
        "Transformation (5) on E4",
        _options("E4", 5, scaling="unit", extra="tolerance ±0.1 (one printed decimal)"),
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


def energy_iterates(
    H: np.ndarray,
    center: Any,
    steps: int = 4,
    sigma: float = SIGMA,
    orientation: str = "paper",
    scaling: str = "sqrt",
) -> list[float]:
    """Energies ``f(H_0), ..., f(H_(steps-1))`` along iterates of (2), fixed BDAMe centre."""
    out = []
    X = H
    for _ in range(steps):
        out.append(float(hs.energy(X, center=center)))
        X = transform(X, 2, orientation, scaling, sigma)
    return out


def _s6(ex: dict, E: dict) -> dict:
    H = E["S6"]
    c = np.asarray(ex["center"], dtype=np.float64)
    e = energy_iterates(H, c)
    e2 = energy_iterates(H, c, sigma=0.2)

    def scan_e(o: str, s: str) -> list[float]:
        return energy_iterates(H, c, orientation=o, scaling=s)

    rows = [
        row(
            "energy, steps 1-4",
            ex["printed_energies"],
            e,
            1e-4,
            digits=4,
            scan=scan_e,
        ),
        row(
            "changing cost |f_k - f_(k+1)|",
            ex["printed_changes"],
            np.abs(np.diff(e)),
            1e-4,
            digits=4,
            scan=lambda o, s: np.abs(np.diff(scan_e(o, s))),
        ),
        row(
            "changing cost with σ = 0.2",
            ex["printed_changes"],
            np.abs(np.diff(e2)),
            1e-4,
            digits=4,
            note="Closest found: same trend and magnitude, not the printed digits.",
        ),
    ]
    others = {
        "base vertex centroid": float(hs.energy(H)),
        "least-squares diagonal point": float(hs.energy(H, center="diagonals")),
    }
    notes = [
        "Initial energy with the other BDAMe centres: "
        + ", ".join(f"{k} {v:.4f}" for k, v in others.items())
        + f" (paper: {ex['printed_energies'][0]:g}).",
        "In `consistent` orientation (2) moves the apex away from the base and the energy "
        "decreases instead: "
        + ", ".join(f"{v:.4f}" for v in energy_iterates(H, c, orientation="consistent"))
        + ".",
    ]
    return _section(
        "S6",
        "§6",
        "Energy along iterates of (2)",
        _options("S6", 2, extra="BDAMe centre (2.5, 4, 5) as printed; tolerance ±1e-4"),
        rows,
        notes=notes,
    )


# --------------------------------------------------------------------------- extra sections


def _scale_invariance(E: dict) -> dict:
    H = E["E1"]
    rows = []
    for eq in METHODS:
        rows.append(
            [
                f"({eq}) `{METHODS[eq]}`",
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


def _centroid_not_preserved(E: dict, printed: dict[int, list[float]]) -> dict:
    H = E["E4"]
    before = H.mean(axis=0)
    rows = []
    for eq in METHODS:
        cs = transform(H, eq, scaling="sqrt").mean(axis=0)
        cu = transform(H, eq, scaling="unit").mean(axis=0)
        p = printed.get(eq)
        rows.append(
            [
                f"({eq}) `{METHODS[eq]}`",
                _fmt_vec(cs, 3),
                float(np.linalg.norm(cs - before)),
                _fmt_vec(cu, 3),
                float(np.linalg.norm(cu - before)),
                "-" if p is None else _fmt_vec(p, None),
            ]
        )
    return {
        "kind": "extra",
        "id": "centroid",
        "title": "§4.2 The vertex centroid is not preserved (E4, all five transformations)",
        "text": [
            f"Vertex centroid of E4 before: {_fmt_vec(before, 4)}. Paper orientation, σ = 0.1. "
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


def _errata(E: dict) -> dict:
    H = regular_hexagonal_pyramid()
    g = H.mean(axis=0)
    c = hs.face_centroids(H)
    signs = {o: np.einsum("ij,ij->i", hs.normals(H, o), g - c) for o in ("paper", "consistent")}
    normal_rows = [
        [
            f"n{k + 1}",
            "in" if signs["paper"][k] > 0 else "out",
            "in" if signs["consistent"][k] > 0 else "out",
        ]
        for k in range(7)
    ]
    tet = np.vstack([np.zeros(3), W_REGULAR.T])
    tet2 = 2.0 * tet
    q_rows = [
        [
            "standard: 3 det(S)^(2/3) / ‖S‖_F², W as SPEC",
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
    height = float(np.linalg.norm(tet[3] - tet[:3].mean(axis=0)))
    text = [
        "**Face normals (paper §3.1).** The paper calls n1..n7 'inside oriented', but for a "
        f"positively oriented regular hexagonal pyramid (volume {hs.volume(H):.4f} > 0) its "
        'printed n5, n6 and n7 point out of the element. `orientation="paper"` keeps the '
        'printed formulas (needed for the tables above); `"consistent"` makes all seven '
        "point inward (SPEC §1.1). Sign of n_k · (element centroid − face centroid):",
        "TABLE:0",
        "**Mean ratio (paper §4.3).** The paper prints 3 det(S)^(2/3) / ‖S‖_F with the norm "
        "unsquared (and defines ‖S‖ as trace √(SᵀS), which is not the Frobenius norm). "
        "Unsquared, the 'quality' of the regular tet is √3·edge, neither 1 nor scale "
        "invariant; `mean_ratio` uses the standard squared form (SPEC §2.3). The printed W "
        f"has last entry √3/√2 = {np.sqrt(3) / np.sqrt(2):.4f}; the regular reference tet "
        f"with unit edge needs its height √2/√3 = {np.sqrt(2) / np.sqrt(3):.4f} "
        f"(computed height {height:.4f}). Mean ratio of the regular tet (edge 1, edge 2):",
        "TABLE:1",
        "**Regularization by (1) (paper §5, Observation 5.1, §7).** The claim that iterating "
        "the transformations regularizes any heptahedron is not supported for (1): see SPEC "
        "§1.4 (iterated (1) converges to non-regular limits in either orientation; the "
        "decomposition-based `bdame` transformation is the one that regularizes). That is "
        "a separate numerical study, not repeated here.",
        "**Inputs.** E1's base is not in cyclic order (signed volume "
        f"{hs.volume(E['E1']):.4f}); E4's base is not in cyclic order either (signed volume "
        f"{hs.volume(E['E4']):.3g}, a self-intersecting hexagon); E7's base is not a simple "
        "polygon (3 of its 6 BDAMe tets are inverted); E11's base is a 4 × 8 rectangle "
        "with six equal edges (Ex. 11). The paper's tables are nevertheless computed on "
        "them as given, and so are ours.",
    ]
    return {
        "kind": "extra",
        "id": "errata",
        "title": "Errata outside the examples",
        "text": text,
        "tables": [
            {
                "title": "",
                "header": ["normal", "paper formula", "consistent"],
                "rows": normal_rows,
                "digits": 0,
            },
            {"title": "", "header": ["formula", "edge 1", "edge 2"], "rows": q_rows, "digits": 4},
        ],
    }


def compute_results(data: dict[str, Any]) -> list[dict[str, Any]]:
    """All comparison sections, in document order (plain data; see :func:`row`)."""
    E = data["heptahedra"]
    ex = data["examples"]
    sections: list[dict[str, Any]] = [
        _ex1(ex["Ex1"], E),
        _ex2(ex["Ex2"], E),
        _ex3(ex["Ex3"], E),
        _ex4(ex["Ex4"], E),
        *_ex4_6_centroids(ex["Ex4"], E),
        _ex7(ex["Ex7"], E),
        _ex8(ex["Ex8"], E),
        _ex9(ex["Ex9"], E),
        _ex10(ex["Ex10"], E),
        _ex11(ex["Ex11"], E),
        _ex12(ex["Ex12"], E),
        _s6(ex["S6"], E),
    ]
    printed_centroids = {1: ex["Ex4"]["printed_centroid_after"]}
    printed_centroids.update(
        {int(k): v for k, v in ex["Ex4"]["printed_centroid_after_by_transformation"].items()}
    )
    sections += [
        _scale_invariance(E),
        _centroid_not_preserved(E, printed_centroids),
        _errata(E),
    ]
    return sections


def verdict_counts(section: dict[str, Any]) -> dict[str, int]:
    """Number of rows of each verdict in a section."""
    return {v: sum(r["verdict"] == v for r in section["rows"]) for v in VERDICTS}


def overall_verdict(section: dict[str, Any]) -> str:
    """Section verdict: reproduced, reproduced with errata, partly reproduced, not reproducible."""
    n = verdict_counts(section)
    if n[NOT_REPRODUCIBLE] == 0:
        return REPRODUCED if n[ERRATUM] == 0 else "reproduced with errata"
    if n[REPRODUCED] == 0 and n[ERRATUM] == 0:
        return NOT_REPRODUCIBLE
    return "partly reproduced"


# --------------------------------------------------------------------------- rendering


def _fmt(x: float, digits: int | None) -> str:
    """Fixed-point (``digits`` >= 0), as printed (``None``: shortest repr) or scientific (-1)."""
    if digits is None:
        s = f"{x:g}"
    elif digits < 0:
        s = "< 1e-12" if abs(x) < 1e-12 else f"{x:.3g}"
    else:
        s = f"{x:.{digits}f}"
        if float(s) == 0.0:
            s = f"{0.0:.{digits}f}"
    return s


def _fmt_vec(v: Any, digits: int | None) -> str:
    return "(" + ", ".join(_fmt(float(x), digits) for x in np.ravel(v)) + ")"


def _cell(x: Any, digits: int) -> str:
    if isinstance(x, str):
        return x
    return _fmt(float(x), digits if digits != 0 else 4)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = [
        "| " + " | ".join(c.replace("|", "\\|") for c in header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
    ]
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    return out


def _render_rows(rows: Sequence[dict]) -> list[str]:
    body = []
    for r in rows:
        if r["tol"] is None:
            printed, computed, dev, tol = r["printed"], r["computed"], "", ""
        else:
            printed = _fmt_vec(r["printed"], None)
            computed = _fmt_vec(r["computed"], r["digits"])
            dev = _fmt(r["max_dev"], r["digits"])
            tol = _fmt(r["tol"], None)
        body.append([r["label"], printed, computed, dev, tol, f"**{r['verdict']}**", r["note"]])
    return _table(["", "printed", "computed", "max abs dev", "tol", "verdict", "note"], body)


def _render_extra_table(t: dict) -> list[str]:
    out = [f"*{t['title']}*", ""] if t["title"] else []
    return out + _table(t["header"], [[_cell(c, t["digits"]) for c in r] for r in t["rows"]])


def render_markdown(sections: Sequence[dict[str, Any]]) -> str:
    """The reproduction document (a deterministic function of ``sections``)."""
    examples = [s for s in sections if s["kind"] == "example"]
    lines = [
        "> Generated by `python -m hepsmooth.paper` from `data/paper_examples.json`. "
        "Do not edit by hand: change `hepsmooth/paper.py` and regenerate.",
        "",
        "# Reproduction of the seed paper's examples",
        "",
        "Seed paper: *Regularization of heptahedra using geometric element transformation "
        "method* (`seed/heptahedra-getme-paper.md`). Every example (Ex. 1-12, §6) is "
        "recomputed with the public `hepsmooth` API and compared with the printed values "
        "(transcribed in `data/paper_examples.json`). See SPEC §5.",
        "",
        "Conventions:",
        "",
        "* Nodes are numbered as in the paper, h1..h7 (h1..h6 = base b0..b5, h7 = apex); "
        "face centroids c_k and normals n_k likewise (c_7 = base centroid, n_7 = base normal).",
        "* Option set of each example: `orientation` (`paper` = the printed normal formulas, "
        "`consistent` = all inward; SPEC §1.1), `scaling` (`sqrt`: ν = n/√|n|, the printed "
        "formula; `unit`: ν = n/|n|; SPEC §1.2), σ, BDAMe centre, and the input scaling "
        "(e.g. 0.5·E1).",
        "* Tolerance: one unit in the last printed digit (accepting rounding or truncation) "
        "unless an example states otherwise and why. *max abs dev* is the largest "
        "|printed − computed| over the row's entries.",
        f"* Verdicts: **{REPRODUCED}** (within tolerance), **{ERRATUM}** (the printed number "
        "or formula is wrong and the stated explanation accounts for it, checked "
        f"numerically), **{NOT_REPRODUCIBLE}** (no explanation found; the computed value "
        "is shown). For failing rows the note says whether any other orientation/scaling "
        "option set would reproduce the row.",
        "",
        "## Summary",
        "",
    ]
    summary = []
    for s in examples:
        n = verdict_counts(s)
        summary.append(
            [
                s["id"],
                s["paper"],
                s["title"],
                f"**{overall_verdict(s)}**",
                str(n[REPRODUCED]),
                str(n[ERRATUM]),
                str(n[NOT_REPRODUCIBLE]),
            ]
        )
    lines += _table(
        ["example", "paper", "content", "verdict", REPRODUCED, ERRATUM, NOT_REPRODUCIBLE], summary
    )
    lines.append("")
    for s in sections:
        if s["kind"] == "example":
            lines += [
                f"## {s['id']} ({s['paper']}): {s['title']}",
                "",
                f"Options: {s['options']}.",
                "",
            ]
            lines += _render_rows(s["rows"])
            lines.append("")
            for note in s["notes"]:
                lines += [f"* {note}"]
            if s["notes"]:
                lines.append("")
            for t in s["tables"]:
                lines += _render_extra_table(t)
                lines.append("")
        else:
            lines += [f"## {s['title']}", ""]
            tables = list(s["tables"])
            for para in s["text"]:
                if para.startswith("TABLE:"):
                    lines += _render_extra_table(tables[int(para[6:])])
                else:
                    lines.append(para)
                lines.append("")
            if not any(p.startswith("TABLE:") for p in s["text"]):
                for t in tables:
                    lines += _render_extra_table(t)
                    lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


# --------------------------------------------------------------------------- CLI


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: regenerate the reproduction document."""
    parser = argparse.ArgumentParser(
        prog="python -m hepsmooth.paper",
        description="Regenerate the reproduction document of the seed paper's examples.",
    )
    parser.add_argument(
        "--output",
        default=DEFAULT_OUTPUT,
        help=f"Markdown file to write (default: {DEFAULT_OUTPUT})",
    )
    parser.add_argument(
        "--examples",
        default=DEFAULT_EXAMPLES,
        help=f"paper_examples.json with the printed values (default: {DEFAULT_EXAMPLES})",
    )
    args = parser.parse_args(argv)
    try:
        data = load_examples(args.examples)
    except FileNotFoundError as exc:
        parser.error(str(exc))
    text = render_markdown(compute_results(data))
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
