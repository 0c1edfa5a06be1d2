"""Regularization study: which transformation regularizes heptahedra, for which σ.

Run from the repository root::

    python -m tools.regularization [--n 10000] [--quick] [--out-dir docs]

Regenerates ``docs/regularization.md`` and the figures ``docs/figures/regularization_*.png``
(needs matplotlib: ``pip install hepsmooth[plot]``). Every random set is seeded, so
the document is deterministic apart from one clearly marked run-time line. The full
run takes minutes; ``--quick`` (N = 1000) and smaller ``--n`` and σ lists are for tests.

Measured (docs/spec.md §1.4, §2.4, §3; the claims of the earlier draft, §6.2):

* every transformation of ``hepsmooth.smooth`` × several σ on two random sets
  (Gaussian node noise on a regular pyramid; random valid star-shaped elements):
  share that becomes regular, iterations, final mean ratio and validity, and for
  the methods that do not regularize, what they converge to (median regularity
  measures, limit shape, whether the iteration stalled);
* ``normalize=False`` for ``decomposition`` and for the paper's (2); idempotency of (5);
* the limit shape of ``decomposition``; the draft's quantitative claims for σ = 0.5;
* stress sets (stronger noise, many invalid inputs; 10 × N random valid elements)
  for the choice of the default σ.

Modules: :mod:`~.data` (sets, seeds, settings), :mod:`~.geometry` (shape
descriptors), :mod:`~.runs` and :mod:`~.checks` (the measurements), :mod:`~.facts`
and :mod:`~.compute` (what the document states, the recommended σ), :mod:`~.render`
and :mod:`~.findings` (Markdown), :mod:`~.figures` (matplotlib), :mod:`~.__main__`
(command line).
"""

from .compute import best_sigma, compute, recommend
from .data import SEEDS, Config, noise_set, random_valid_set
from .figures import pyplot, write_figures
from .render import render

__all__ = [
    "SEEDS",
    "Config",
    "best_sigma",
    "compute",
    "noise_set",
    "pyplot",
    "random_valid_set",
    "recommend",
    "render",
    "write_figures",
]
