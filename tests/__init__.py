"""hepsmooth's test suite, by layer: elements/, mesh/, io/, cli/ (shared code in helpers.py)."""
