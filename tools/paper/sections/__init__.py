"""The sections of the reproduction, grouped by the paper's sections.

Each builder takes the example's transcribed data (``examples[id]``) and the
heptahedra by name, and returns one section (see :mod:`tools.paper.rows`).
"""
