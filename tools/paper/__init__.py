"""Reproduction of the seed paper's examples: printed values beside computed ones.

Run from the repository root::

    python -m tools.paper [--output docs/reproduction.md] [--examples PATH] [--check]

It recomputes every example of the paper (Ex. 1-12 and the energy table of §6)
with the public API, compares with the values the paper prints (transcribed in
``hepsmooth/data/paper_examples.json``) and writes a Markdown report. The output is
deterministic: regenerating it gives an identical file.

Modules: :mod:`~tools.paper.data` (the examples file, σ, option sets, the equation
numbering), :mod:`~tools.paper.geometry` and :mod:`~tools.paper.sections` (the
computations, one module per part of the paper), :mod:`~tools.paper.rows` (rows,
sections, verdicts), :mod:`~tools.paper.compute` (all sections in document order),
:mod:`~tools.paper.render` (Markdown), :mod:`~tools.paper.__main__` (command line).
"""

from .compute import compute_results
from .data import (
    DEFAULT_OUTPUT,
    EQUATIONS,
    OPTION_SETS,
    SIGMA,
    W_PRINTED,
    W_REGULAR,
    load_examples,
)
from .geometry import (
    apex_plus_centroid_formula,
    base_edges,
    energy_iterates,
    equal_edge_sigmas,
    lateral_edges,
    regular_hexagonal_pyramid,
    scale_residual,
    tet_mean_ratio_variant,
    transform,
)
from .render import render_markdown
from .rows import (
    ERRATUM,
    NOT_REPRODUCIBLE,
    REPRODUCED,
    VERDICTS,
    overall_verdict,
    verdict_counts,
)

__all__ = [
    "DEFAULT_OUTPUT",
    "EQUATIONS",
    "ERRATUM",
    "NOT_REPRODUCIBLE",
    "OPTION_SETS",
    "REPRODUCED",
    "SIGMA",
    "VERDICTS",
    "W_PRINTED",
    "W_REGULAR",
    "apex_plus_centroid_formula",
    "base_edges",
    "compute_results",
    "energy_iterates",
    "equal_edge_sigmas",
    "lateral_edges",
    "load_examples",
    "overall_verdict",
    "regular_hexagonal_pyramid",
    "render_markdown",
    "scale_residual",
    "tet_mean_ratio_variant",
    "transform",
    "verdict_counts",
]
