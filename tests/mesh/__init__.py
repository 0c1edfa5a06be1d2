"""Tests of hepsmooth.mesh: model, heptahedron recognition, quality, smoothing, generators."""
