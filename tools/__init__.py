"""Repository tools (not part of the installed library): they regenerate documents in docs/.

* :mod:`tools.paper`: the seed paper's examples, ``docs/reproduction.md``
  (``python -m tools.paper``).
* :mod:`tools.regularization`: the σ / regularization study, ``docs/regularization.md``
  and ``docs/figures/regularization_*.png`` (``python -m tools.regularization``).
* :mod:`tools.bipyramids`: the bipyramid study (``family="bipyramid"``: which n regularize,
  the limit shape, the Theorem 2.1 bound), ``docs/bipyramids.md``
  (``python -m tools.bipyramids``).
* :mod:`tools.tables`: the Markdown table and number formatting both use.

Run them from the repository root; their tests are in ``tools/tests``.
"""
