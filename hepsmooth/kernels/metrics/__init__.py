"""Compiled kernels of the solver metrics (docs/spec.md §9): Verdict's element metrics and
the finite-volume metrics, each with a NumPy reference in :mod:`hepsmooth.testing`."""
