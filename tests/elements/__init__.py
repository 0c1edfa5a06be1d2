"""Tests of hepsmooth.elements: cell tables, the element API, NumPy-reference and VTK checks."""
