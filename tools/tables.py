"""Markdown tables and number formatting shared by the repository tools.

Both generated documents (``docs/reproduction.md`` by :mod:`tools.paper`,
``docs/regularization.md`` by :mod:`tools.regularization`) build their tables and
numbers with these helpers, so that one rule formats a value everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """Lines of a Markdown table: header, ``|---|`` rule, one line per row (``|`` escaped)."""
    out = [_line(header), "|" + "|".join("---" for _ in header) + "|"]
    return out + [_line(r) for r in rows]


def _line(cells: Sequence[str]) -> str:
    """One table line, ``|`` inside cells escaped."""
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def fixed(x: float, digits: int | None) -> str:
    """``x`` with ``digits`` decimals (>= 0, no ``-0.000``), as printed (``None``: ``:g``),
    or for residuals (< 0: ``< 1e-12`` or three significant digits)."""
    if digits is None:
        return f"{x:g}"
    if digits < 0:
        return "< 1e-12" if abs(x) < 1e-12 else f"{x:.3g}"
    s = f"{x:.{digits}f}"
    return f"{0.0:.{digits}f}" if float(s) == 0.0 else s


def point(v: Any, digits: int | None) -> str:
    """A vector as ``(x, y, z)``, each entry formatted by :func:`fixed`."""
    return "(" + ", ".join(fixed(float(x), digits) for x in np.ravel(v)) + ")"


def compact(x: float | None, digits: int = 3) -> str:
    """``digits`` significant digits, scientific outside [1e-3, 1e4); ``–`` for NaN/None."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{max(digits - 1, 1)}e}"
    return f"{x:.{digits}g}"


def percent(x: float) -> str:
    """A share in [0, 1] as a percentage with enough digits to tell 100 % from 99.99 %."""
    if x == 1.0:
        return "100"
    if x == 0.0:
        return "0"
    return f"{100 * x:.2f}"
