"""Comparison rows and sections of the reproduction, as plain data, and their verdicts.

A *row* compares the values the paper prints with the computed ones: a dict with
``label``, ``printed``, ``computed``, ``tol``, ``max_dev``, ``digits``, ``verdict``
and ``note`` (``tol`` is ``None`` for a qualitative claim). A *section* is one
example (``kind`` ``"example"``: rows, notes, extra tables) or one extra study
(``kind`` ``"extra"``: paragraphs and tables).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..tables import fixed
from .data import EQUATIONS, OPTION_SETS, SIGMA
from .geometry import apex_plus_centroid_formula, scale_residual, transform

REPRODUCED = "reproduced"
ERRATUM = "erratum"
NOT_REPRODUCIBLE = "not reproducible"
VERDICTS = (REPRODUCED, ERRATUM, NOT_REPRODUCIBLE)

_EPS = 1e-9  # slack on tolerance comparisons (printed 2.5 vs computed 2.5000000001)

#: ``scan(orientation, scaling)``: the row's computed values under another option set.
Scan = Callable[[str, str], Any]


def as_list(x: Any) -> list[float]:
    """Any number or array as a flat list of floats."""
    return [float(v) for v in np.ravel(np.asarray(x, dtype=np.float64))]


def close(printed: Sequence[float], computed: Sequence[float], tol: float) -> bool:
    """Every ``|printed - computed| <= tol`` (with round-off slack)."""
    return bool(np.max(np.abs(np.subtract(printed, computed))) <= tol + _EPS)


def _scan(fn: Scan, printed: Sequence[float], tol: float) -> str:
    """Which orientation/scaling option sets reproduce ``printed``, as a sentence."""
    hits = [f"{o}/{s}" for o, s in OPTION_SETS if close(printed, as_list(fn(o, s)), tol)]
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
        f"{n} {fixed(a, None)} vs {fixed(b, digits)}"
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
    scan: Scan | None = None,
    note: str = "",
    names: Sequence[str] | None = None,
) -> dict[str, Any]:
    """A numeric comparison row.

    Verdict: ``reproduced`` if every ``|printed - computed| <= tol``; otherwise
    ``erratum`` if ``erratum = (explanation, holds)`` is given and its check
    ``holds`` (the explanation accounts for the printed value), else
    ``not reproducible``. ``scan(orientation, scaling)`` recomputes the row under
    the other option sets; their outcome is added to the note of a failing row.
    """
    p, c = as_list(printed), as_list(computed)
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


def node_rows(
    printed: Sequence,
    computed: np.ndarray,
    tol: float,
    errata: dict[int, tuple[str, bool]] | None = None,
    scan: Callable[[str, str], np.ndarray] | None = None,
) -> list[dict]:
    """One :func:`point_row` per node ``h1' ..``; ``errata`` by node index."""
    errata = errata or {}
    out = []
    for k, p in enumerate(printed):
        node_scan = None if scan is None else (lambda o, s, k=k: scan(o, s)[k])
        out.append(
            point_row(f"h{k + 1}'", p, computed[k], tol, erratum=errata.get(k), scan=node_scan)
        )
    return out


def scale_row(H: np.ndarray, eq: int) -> dict:
    """The claim ``(sH)' = sH'`` for s = 0.5 (paper §4.1), sqrt scaling."""
    r = scale_residual(H, eq, "sqrt")
    return claim_row(
        "(sH)' = sH' (s = 0.5)",
        "the two tables are identical",
        "max |(sH)' - sH'| < 1e-12" if r < 1e-12 else f"max |(sH)' - sH'| = {r:.3g}",
        r < 1e-12,
    )


def apex_erratum_row(label: str, H: np.ndarray, printed: Sequence, tol: float) -> dict:
    """The apex after (5), with the suspected erratum: the paper printed ``a + c_7 + σν_7``."""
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


def method_label(eq: int) -> str:
    """``(1) `face-normal``` etc.: equation number and method name."""
    return f"({eq}) `{EQUATIONS[eq]}`"


def options(
    input_: str,
    eq: int | str,
    orientation: str = "paper",
    scaling: str = "sqrt",
    sigma: float | str = SIGMA,
    extra: str = "",
) -> str:
    """The option-set sentence of an example (input, transformation, orientation, ...)."""
    method = method_label(eq) if isinstance(eq, int) else eq
    text = (
        f"input {input_}; transformation {method}; orientation `{orientation}`; "
        f"scaling `{scaling}`; σ = {sigma}"
    )
    return text + (f"; {extra}" if extra else "")


def section(sid: str, paper: str, title: str, opts: str, rows: list, **kw: Any) -> dict:
    """An example section: id, paper section, title, option sentence ``opts``, rows, notes,
    extra tables."""
    return {
        "kind": "example",
        "id": sid,
        "paper": paper,
        "title": title,
        "options": opts,
        "rows": rows,
        "notes": kw.get("notes", []),
        "tables": kw.get("tables", []),
    }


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
