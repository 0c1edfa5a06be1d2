"""Tests of hepsmooth.io: VTK and meshio formats, element batches, the registry, atomic writes."""
