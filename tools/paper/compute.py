"""All sections of the reproduction document, in document order (plain data)."""

from __future__ import annotations

from typing import Any

from .sections.centroid import centroid_not_preserved, ex4, ex4_6_centroids
from .sections.energy import s6
from .sections.errata import errata
from .sections.invariance import ex1, ex2, ex3, scale_invariance
from .sections.quality import ex7, ex8
from .sections.regularity import ex9, ex10, ex11, ex12


def compute_results(data: dict[str, Any]) -> list[dict[str, Any]]:
    """Every example of the paper compared (Ex. 1-12, §6), then the extra sections.

    ``data``: :func:`tools.paper.data.load_examples`. Sections and rows: see
    :mod:`tools.paper.rows`.
    """
    E = data["heptahedra"]
    ex = data["examples"]
    return [
        ex1(ex["Ex1"], E),
        ex2(ex["Ex2"], E),
        ex3(ex["Ex3"], E),
        ex4(ex["Ex4"], E),
        *ex4_6_centroids(ex["Ex4"], E),
        ex7(ex["Ex7"], E),
        ex8(ex["Ex8"], E),
        ex9(ex["Ex9"], E),
        ex10(ex["Ex10"], E),
        ex11(ex["Ex11"], E),
        ex12(ex["Ex12"], E),
        s6(ex["S6"], E),
        scale_invariance(E),
        centroid_not_preserved(ex["Ex4"], E),
        errata(E),
    ]
